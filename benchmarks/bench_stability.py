"""The rightmost eigenvalues of the kinematic Jacobian of one steady state
(solver/stability.py): the Davidson iteration (seeded by the cheap operator,
its corrections from inner solves on it or from P alone, and without the
seed) against ARPACK, on the same products.

Run single-threaded:
``NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_stability.py``.
Reports, for each method, the median wall time over ``--repeat`` runs, the
Jacobian products, the largest relative residual and the eigenvalues, and the
ratio of the times.  ``--state FILE`` takes a saved steady state (e.g. one of
the dataset's, on its tip rings) instead of solving one; ``--methods`` picks
the variants (ARPACK takes hours on tip rings).
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import capscale
from _report import report   # benchmarks/ is on the path as a script
from capscale.solver.stability import leading_modes

# name: (method, seed, inner solves)
VARIANTS = {"davidson": ("davidson", True, True),
            "davidson_plain": ("davidson", True, False),
            "davidson_unseeded": ("davidson", False, False),
            "arnoldi": ("arnoldi", True, False)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--law", default="skalak")
    ap.add_argument("--C", type=float, default=1.0)
    ap.add_argument("--Ca", type=float, default=0.05, help="compressed at the top: growing modes")
    ap.add_argument("--resolution", default="6")
    ap.add_argument("--k", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--state", default=None, help="a steady state file instead of a solve")
    ap.add_argument("--methods", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    if a.state:
        st = capscale.load(a.state)
    else:
        res = int(a.resolution) if a.resolution.isdigit() else a.resolution
        st = capscale.solve(a.law, a.C, a.Ca, resolution=res)
    if not st.converged:
        raise SystemExit(f"the state did not converge: {st.reason}")
    leading_modes(capscale.solve("skalak", 1.0, 0.05, resolution=4), k=1)   # compile
    out = dict(law=st.law, C=float(st.C), Ca=float(st.Ca), resolution=str(st.resolution),
               n_nodes=int(st.x.shape[0]), k=a.k)
    for name in a.methods:
        method, seed, inner = VARIANTS[name]
        times = []
        for _ in range(a.repeat):
            t = time.perf_counter()
            r = leading_modes(st, k=a.k, method=method, seed=seed, inner_solves=inner)
            times.append(time.perf_counter() - t)
        out.update({f"{name}_s": statistics.median(times), f"{name}_products": r.matvecs,
                    f"{name}_seed_products": r.seed_products,
                    f"{name}_residual": float(np.max(r.residuals)),
                    f"{name}_eigenvalues": [[float(v.real), float(v.imag)]
                                              for v in r.eigenvalues]})
    for name in a.methods:
        if name != "davidson" and "davidson" in a.methods:
            out[f"ratio_{name}_over_davidson"] = out[f"{name}_s"] / out["davidson_s"]
    report(out, a.json, digits=6, width=28)


if __name__ == "__main__":
    main()
