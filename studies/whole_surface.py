"""Stability without symmetry, at low order: do modes that break the octant
symmetry grow before the octant-symmetric ones?

For each case (law, C, Ca) a steady state is solved on a fixed low-order mesh;
its rightmost eigenvalues are computed in the octant (the (+, +, +) class) and
on the closed, unfolded surface (all eight classes, solver/symmetry.py).  Each
whole-surface eigenvalue is a row with its class, its distance from a single
class, its relative residual, and whether it is a rigid motion: a translation
(rates +G, -G, 0 along x, y, z, known exactly) or a rotation of the reference
sphere (neutral: rate ~0; classes (+,-,-), (-,+,-), (-,-,+) about x, y, z).  The octant's own
rightmost rates are rows with class "octant".

    NUMBA_NUM_THREADS=1 python studies/whole_surface.py --order 4 \\
        --cases skalak:1:0.05 skalak:1:0.3 skalak:0.1:1 --k 12 \\
        --parquet data/whole_surface.parquet

The table is merged by (law, C, Ca, order): re-running a case replaces its rows.
"""
import argparse
import time

from convergence_study import write   # studies/ is on the path as a script

import capscale
from capscale.solver.stability import leading_modes, whole_surface_modes
from capscale.solver.symmetry import class_label, rigid_kind


def run_case(law, C, Ca, order, k, tip):
    res = f"{order},1,{tip:g}"
    t0 = time.perf_counter()
    st = capscale.solve(law, C, Ca, resolution=res)
    if not st.converged:
        raise RuntimeError(f"{law} C={C} Ca={Ca} at {res}: {st.reason}")
    octant = leading_modes(st, k=4)
    t1 = time.perf_counter()
    whole, classes, departures = whole_surface_modes(st, k=k)
    t2 = time.perf_counter()
    base = dict(law=st.law, C=st.C, Ca=st.Ca, order=order, resolution=res,
                residual=st.residual, version=capscale.__version__)
    rows = [dict(base, kind="octant", cls="octant", rate_G=float(lam.real / Ca),
                 imag_G=float(lam.imag / Ca), departure=0.0, rel_residual=float(r),
                 rigid="", products=octant.matvecs, seconds=t1 - t0)
            for lam, r in zip(octant.eigenvalues, octant.residuals, strict=True)]
    for lam, cls, dep, r in zip(whole.eigenvalues, classes, departures, whole.residuals,
                                strict=True):
        rate = float(lam.real / Ca)
        rows.append(dict(base, kind="whole", cls=class_label(cls),
                         rate_G=rate, imag_G=float(lam.imag / Ca), departure=float(dep),
                         rel_residual=float(r), rigid=rigid_kind(cls, rate),
                         products=whole.matvecs, seconds=t2 - t1))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", nargs="+", required=True, help="law:C:Ca, e.g. skalak:1:0.05")
    ap.add_argument("--order", type=int, default=4)
    ap.add_argument("--tip", type=float, default=8.0)
    ap.add_argument("--k", type=int, default=12)
    ap.add_argument("--parquet", required=True)
    args = ap.parse_args()
    for case in args.cases:
        law, C, Ca = case.split(":")
        try:
            rows = run_case(law, float(C), float(Ca), args.order, args.k, args.tip)
        except RuntimeError as exc:      # no steady state at this order: say so, go on
            print(f"{case} order {args.order}: {exc}", flush=True)
            continue
        for r in rows:
            print(f"{case} order {args.order} {r['kind']:6s} {r['cls']:6s} "
                  f"{r['rate_G']:+.6f}{r['imag_G']:+.4f}i  dep {r['departure']:.1e} "
                  f"res {r['rel_residual']:.1e} {r['rigid']}", flush=True)
        write(rows, args.parquet, True, key=("law", "C", "Ca", "order"))
        shape = [r for r in rows if r["kind"] == "whole" and not r["rigid"]]
        if shape:
            top = max(shape, key=lambda r: r["rate_G"])
            print(f"{case}: rightmost shape mode {top['rate_G']:+.4f} G in class {top['cls']}")


if __name__ == "__main__":
    main()
