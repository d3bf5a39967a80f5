"""Time to a steady state from the rest sphere: `evolve` (dx/dt = u(x), BDF,
until max|dx/dt| <= steady-tol G a) against `solve` (Newton with the
continuation from the sphere), on the same mesh; issue 15 item 5.

Run single-threaded: ``NUMBA_NUM_THREADS=1 python benchmarks/bench_evolve.py``.
Reports the median wall times over ``--repeat`` runs, their ratio, and the
differences of Lc, Sc, Wc between the two end states (the accuracy at which the
times compare).  Optionally (--explicit) the explicit RK45 over the first
``--explicit-t`` (1/G) as the measure of the stiffness: its step is set by the
stability limit of the membrane's shortest modes.
"""
from __future__ import annotations

import argparse
import statistics
import time

import capscale
from _report import report   # benchmarks/ is on the path as a script
from capscale.analysis.measure import measure_shape
from capscale.solver.dynamics import evolve


def timed(fn):
    t = time.perf_counter()
    r = fn()
    return time.perf_counter() - t, r


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--C", type=float, default=1.0)
    ap.add_argument("--Ca", type=float, default=0.5)
    ap.add_argument("--resolution", default="6")
    ap.add_argument("--steady-tol", type=float, default=1e-7)
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--explicit", action="store_true")
    ap.add_argument("--explicit-t", type=float, default=0.5)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    res = a.resolution if not a.resolution.isdigit() else int(a.resolution)
    capscale.solve("skalak", a.C, 0.05, resolution=4)          # compile, not timed
    t_ev, t_so = [], []
    for _ in range(a.repeat):
        dt, tr = timed(lambda: evolve("skalak", a.C, a.Ca, t_end=60.0, resolution=res,
                                      n_out=120, steady_tol=a.steady_tol, rtol=a.rtol))
        t_ev.append(dt)
        dt, st = timed(lambda: capscale.solve("skalak", a.C, a.Ca, resolution=res))
        t_so.append(dt)
    want = measure_shape(st.mesh, st.x, "skalak", a.C)
    got = tr.table.iloc[-1]
    out = dict(C=a.C, Ca=a.Ca, resolution=str(res), evolve_s=statistics.median(t_ev),
               solve_s=statistics.median(t_so),
               ratio=statistics.median(t_ev) / statistics.median(t_so),
               evolve_status=tr.stats["status"], evolve_steps=tr.stats["steps"],
               evolve_rates=tr.stats["nfev"], evolve_jacobians=tr.stats["njev"],
               solve_newton=st.iterations, solve_gmres=st.linear_iterations,
               **{f"d{k}": float(abs(got[k] / want[k] - 1)) for k in ("Lc", "Sc", "Wc")})
    if a.explicit:
        dt, ex = timed(lambda: evolve("skalak", a.C, a.Ca, t_end=a.explicit_t, resolution=res,
                                      n_out=1, method="RK45", rtol=a.rtol))
        dtb, im = timed(lambda: evolve("skalak", a.C, a.Ca, t_end=a.explicit_t, resolution=res,
                                       n_out=1, rtol=a.rtol))
        out.update(explicit_t=a.explicit_t, rk45_s=dt, rk45_steps=ex.stats["steps"],
                   rk45_rates=ex.stats["nfev"], bdf_s=dtb, bdf_steps=im.stats["steps"],
                   bdf_rates=im.stats["nfev"])
    report(out, a.json, digits=4, width=18)


if __name__ == "__main__":
    main()
