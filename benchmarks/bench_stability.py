"""The rightmost eigenvalues of the kinematic Jacobian of one steady state
(solver/stability.py): the Davidson iteration (seeded by the cheap operator,
and without the seed) against ARPACK, on the same products.

Run single-threaded:
``NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_stability.py``.
Reports, for each method, the median wall time over ``--repeat`` runs, the
Jacobian products, the largest relative residual and the eigenvalues, and the
ratio of the times.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import capscale
from _report import report   # benchmarks/ is on the path as a script
from capscale.solver.stability import METHODS, leading_modes


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--law", default="skalak")
    ap.add_argument("--C", type=float, default=1.0)
    ap.add_argument("--Ca", type=float, default=0.05, help="compressed at the top: growing modes")
    ap.add_argument("--resolution", default="6")
    ap.add_argument("--k", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    res = int(a.resolution) if a.resolution.isdigit() else a.resolution
    st = capscale.solve(a.law, a.C, a.Ca, resolution=res)
    if not st.converged:
        raise SystemExit(f"the state did not converge: {st.reason}")
    leading_modes(capscale.solve(a.law, a.C, a.Ca, resolution=4), k=1)   # compile
    out = dict(law=a.law, C=a.C, Ca=a.Ca, resolution=str(st.resolution),
               n_nodes=int(st.x.shape[0]), k=a.k)
    variants = [("davidson", "davidson", True), ("davidson_unseeded", "davidson", False)] + \
        [(m, m, True) for m in METHODS if m != "davidson"]
    for name, method, seed in variants:
        times = []
        for _ in range(a.repeat):
            t = time.perf_counter()
            r = leading_modes(st, k=a.k, method=method, seed=seed)
            times.append(time.perf_counter() - t)
        out.update({f"{name}_s": statistics.median(times), f"{name}_products": r.matvecs,
                    f"{name}_seed_products": r.seed_products,
                    f"{name}_residual": float(np.max(r.residuals)),
                    f"{name}_eigenvalues": [[float(v.real), float(v.imag)]
                                              for v in r.eigenvalues]})
    out["ratio_arnoldi_over_davidson"] = out["arnoldi_s"] / out["davidson_s"]
    out["ratio_unseeded_over_seeded"] = out["davidson_unseeded_s"] / out["davidson_s"]
    report(out, a.json, digits=6, width=28)


if __name__ == "__main__":
    main()
