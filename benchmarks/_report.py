"""The benchmarks' common output: one aligned line per measured quantity,
and optionally the same record as JSON."""
from __future__ import annotations

import json


def report(out: dict, json_path: str | None = None, digits: int = 6, width: int = 24) -> None:
    for key, v in out.items():
        text = f"{v:.{digits}g}" if isinstance(v, float) else f"{v}"
        print(f"{key:>{width}s}: {text}")
    if json_path:
        with open(json_path, "w") as fh:
            json.dump(out, fh, indent=1)
