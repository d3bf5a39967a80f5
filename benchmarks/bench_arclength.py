"""Tracing a branch through its fold: secant step directions against exact
tangents (solver/arclength.py), on the neo-Hookean branch from a steady state
below its fold to ``--after`` points past it, on the same mesh.

Run single-threaded:
``NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_arclength.py``.
Reports, for each mode, the median wall time over ``--repeat`` tracings, the
Newton and GMRES counts, Ca* and its error, and the ratio of the times.
"""
from __future__ import annotations

import argparse
import statistics
import time

import capscale
from _report import report   # benchmarks/ is on the path as a script
from capscale.solver.arclength import trace_branch


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--Ca", type=float, default=0.3, help="start below the fold (0.3)")
    ap.add_argument("--resolution", default="6")
    ap.add_argument("--ds", type=float, default=0.1)
    ap.add_argument("--after", type=int, default=2, help="points past the fold (2)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    res = int(a.resolution) if a.resolution.isdigit() else a.resolution
    start = capscale.solve("neo-hookean", 0.0, a.Ca, resolution=res)
    if not start.converged:
        raise SystemExit(f"the start state did not converge: {start.reason}")
    trace_branch(start, ds=a.ds, max_points=2)           # compile, not timed
    out = dict(Ca=a.Ca, resolution=str(start.resolution), n_nodes=int(start.x.shape[0]))
    for mode in ("secant", "exact"):
        times = []
        for _ in range(a.repeat):
            t = time.perf_counter()
            br = trace_branch(start, ds=a.ds, max_points=12, after_fold=a.after,
                              tangents=mode)
            times.append(time.perf_counter() - t)
        fold = br.folds[0] if br.folds else None
        out.update({f"{mode}_s": statistics.median(times),
                    f"{mode}_points": len(br.points),
                    f"{mode}_newton": sum(p.iterations for p in br.points),
                    f"{mode}_gmres": sum(p.linear_iterations for p in br.points),
                    f"{mode}_fold_Ca": fold.Ca if fold else float("nan"),
                    f"{mode}_fold_Ca_error": fold.Ca_error if fold else float("nan")})
    out["ratio_exact_over_secant"] = out["exact_s"] / out["secant_s"]
    report(out, a.json, digits=7, width=24)


if __name__ == "__main__":
    main()
