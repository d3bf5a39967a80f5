"""Command-line interface: ``capscale solve``, ``capscale measure``, ``capscale demo``."""
from __future__ import annotations

import argparse
import json
import sys

from . import __version__


class CLIError(Exception):
    """A user-facing error: printed as one line, exit code 2."""


def _positive_float(name):
    def conv(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}")
        if v != v or v in (float("inf"), float("-inf")):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return v
    return conv


def _cmd_solve(args) -> int:
    from .solver.state import State
    from .solver.steady import solve

    initial = State.load(args.from_state) if args.from_state else None
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    st = solve(args.law, args.C, args.Ca, resolution=args.resolution, initial=initial,
               tol=args.tol, verbose=args.verbose, progress=progress)
    if args.out:
        st.save(args.out)
    if args.vtk:
        st.to_vtk(args.vtk)
    if args.json:
        print(json.dumps(st.summary()))
    else:
        print(st.summary_line())
    if not st.converged:
        print(f"capscale: error: solve failed: {st.reason}", file=sys.stderr)
        return 1
    return 0


def _cmd_measure(args) -> int:
    from .analysis.measure import measure

    m = measure(args.state)
    d = m.to_dict()
    if args.json:
        print(json.dumps(d))
    else:
        for k, v in d.items():
            print(f"{k:>18s}: {v}")
    return 0


def _cmd_demo(args) -> int:
    ns = argparse.Namespace(law="skalak", C=1.0, Ca=0.5, resolution=args.resolution,
                            from_state=None, tol=1e-6, verbose=False, out=args.out,
                            progress=None,
                            vtk=None, json=False)
    print("capscale demo: Skalak C = 1 capsule, Ca = 0.5, resolution "
          f"{args.resolution} (order[,nsub[,tip]])")
    return _cmd_solve(ns)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="capscale", description=__doc__)
    p.add_argument("--version", action="version", version=f"capscale {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("solve", help="find a steady state")
    s.add_argument("--law", default="skalak", help="skalak or neo-hookean (nh)")
    s.add_argument("--C", type=_positive_float("C"), default=1.0,
                   help="Skalak hardness C >= -0.5 (ignored for neo-Hookean)")
    s.add_argument("--Ca", type=_positive_float("Ca"), required=True,
                   help="capillary number mu G a / Gs")
    s.add_argument("--resolution", default=None,
                   help="polynomial order, or 'order,nsub[,tip]' (default 12)")
    s.add_argument("--from", dest="from_state", default=None,
                   help="start from this state file (continuation)")
    s.add_argument("--tol", type=_positive_float("tol"), default=1e-6,
                   help="max |u| / (G a) at convergence")
    s.add_argument("--out", default=None, help="write the state (npz)")
    s.add_argument("--vtk", default=None, help="write the surface for ParaView (.vtu/.vtk)")
    s.add_argument("--json", action="store_true", help="print the summary as JSON")
    s.add_argument("-v", "--verbose", action="store_true", help="print Newton progress")
    s.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help="show a progress bar of the continuation (default: on a terminal)")
    s.add_argument("--no-progress", dest="progress", action="store_false")
    s.set_defaults(func=_cmd_solve)

    m = sub.add_parser("measure", help="measure a steady state file")
    m.add_argument("state", help="state file (npz) written by `capscale solve --out`")
    m.add_argument("--json", action="store_true", help="print the record as JSON")
    m.set_defaults(func=_cmd_measure)

    d = sub.add_parser("demo", help="solve a small default case and print it")
    d.add_argument("--resolution", default="8", help="resolution of the demo (default 8)")
    d.add_argument("--out", default=None, help="write the state (npz)")
    d.set_defaults(func=_cmd_demo)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, TypeError, OSError) as exc:  # includes StateFileError
        print(f"capscale: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
