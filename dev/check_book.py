"""Fail when the built book lacks a figure: every figure cell of the results
and scaling pages must have an embedded image in the HTML.

    python dev/check_book.py [book/_build/html]      (run by `make book`)
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

# page -> {section id prefix: number of figures drawn in that section}
EXPECTED = {
    "results.html": {"figure-1-": 1, "figure-2-": 1, "figures-3-and-4-": 2, "figure-5-": 1,
                     "figure-6-": 1, "figure-7-": 1, "figure-8-": 1, "figures-9": 3},
    "scaling.html": {"local-exponents": 1, "what-the-lateral-term-does": 1},
    "dynamics.html": {"start-up-from-rest": 2, "where-the-neo-hookean-branch-ends": 1},
}


def images_by_section(html: str) -> dict:
    """Count <img> tags between consecutive <section id=...> openings."""
    parts = re.split(r'<section id="([^"]+)"', html)
    return {parts[i]: len(re.findall(r"<img\b", parts[i + 1]))
            for i in range(1, len(parts) - 1, 2)}


def main(argv=None) -> int:
    root = Path((argv or sys.argv[1:] or ["book/_build/html"])[0])
    bad = []
    for page, want in EXPECTED.items():
        f = root / page
        if not f.is_file():
            bad.append(f"{f}: missing")
            continue
        got = images_by_section(f.read_text(encoding="utf-8"))
        for prefix, n in want.items():
            ids = [k for k in got if k.startswith(prefix)]
            if not ids:
                bad.append(f"{page}: no section {prefix}*")
            elif sum(got[k] for k in ids) < n:
                bad.append(f"{page}#{ids[0]}: {sum(got[k] for k in ids)} image(s), want {n}")
    for b in bad:
        print(f"check_book: {b}", file=sys.stderr)
    print(f"check_book: {sum(map(len, EXPECTED.values())) - len(bad)}/"
          f"{sum(map(len, EXPECTED.values()))} figure sections have their images")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
