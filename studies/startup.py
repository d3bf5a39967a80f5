"""Start-up from rest (issue 15, item 3): how a capsule released into the flow
reaches its steady state, and how fast.

For each case (law, C, Ca), on one fixed mesh:

1. the Newton solve from the sphere (timed), then the same state re-solved to
   1e-9 from itself, so on a quadrature plan made at its own shape
   (``plan_dLc``: how far the steady state of the discrete operator moves with
   the plan);
2. ``evolve`` from the rest sphere (timed) until max|dx/dt| <= ``--steady-tol``
   G a on a plan made at that shape, or until ``--t-end`` (1/G);
3. the rightmost eigenvalues of the Newton state (solver/stability.py).

From these: the times after which the deformation D stays within 1 % and
0.1 % of the steady value; the decay rate of max|dx/dt| over the tail (least
squares of its logarithm against G t, between ``--tail`` bounds), to compare
with the rightmost Re(lambda) in units G; the end of the evolution against the
Newton state; and evolve/solve, the cost of a steady state by time stepping.

    NUMBA_NUM_THREADS=1 python studies/startup.py --resolution 6 \\
        --cases skalak:1:0.5 neo-hookean:0:0.4 --parquet data/startup.parquet

Writes one row per case to ``--parquet`` and the time series (one row per
output) to the same name with ``_series``.  Resumable: a case already in the
table with the same resolution, version, t_end and steady_tol is skipped.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from convergence_study import write   # studies/ is on the path as a script

import capscale
from capscale.analysis.measure import measure_shape
from capscale.analysis.startup import settling_time, tail_rate
from capscale.solver.dynamics import evolve
from capscale.solver.stability import leading_modes

KEY = ("law", "C", "Ca", "resolution")


def parse_case(text: str) -> tuple[str, float, float]:
    law, C, Ca = text.split(":")
    return law, float(C), float(Ca)


def run_case(law, C, Ca, resolution, t_end, n_out, steady_tol, rtol, k, tail):
    t0 = time.perf_counter()
    st = capscale.solve(law, C, Ca, resolution=resolution)
    solve_s = time.perf_counter() - t0
    if not st.converged:
        raise RuntimeError(f"{law} C={C} Ca={Ca} on {resolution}: no steady state: {st.reason}")
    # to 1e-9, with the volume leak the first solve was accepted with (at 1e-6)
    own = capscale.solve(law, C, Ca, resolution=st.resolution, initial=st, tol=1e-9,
                         leak_tol=1e-6)
    if not own.converged:
        raise RuntimeError(f"{law} C={C} Ca={Ca}: the re-solve on its own plan failed: "
                           f"{own.reason}")
    newton = measure_shape(own.mesh, own.x, own.law, own.C)
    first = measure_shape(st.mesh, st.x, st.law, st.C)
    t0 = time.perf_counter()
    tr = evolve(law, C, Ca, t_end=t_end, resolution=resolution, n_out=n_out,
                steady_tol=steady_tol, rtol=rtol)
    evolve_s = time.perf_counter() - t0
    modes = leading_modes(own, k=k)
    tab = tr.table
    gt, d, res = (tab[c].to_numpy() for c in ("Gt", "D", "residual"))
    end = tab.iloc[-1]
    rate, n_tail = tail_rate(gt, res, *tail)
    lam = modes.eigenvalues / Ca
    steady = str(tr.stats["status"]).startswith("steady")
    row = dict(
        law=st.law, C=st.C, Ca=st.Ca, resolution=st.resolution.key,
        version=capscale.__version__, t_end=float(t_end), steady_tol=float(steady_tol),
        rtol=float(rtol), status=str(tr.stats["status"]), steady=steady,
        Gt_end=float(end["Gt"]),
        D=newton["D"], Lc=newton["Lc"], Sc=newton["Sc"], Wc=newton["Wc"],
        t_1pct=settling_time(gt, d, newton["D"], 1e-2),
        t_01pct=settling_time(gt, d, newton["D"], 1e-3),
        tail_rate=rate, tail_points=n_tail, tail_hi=float(tail[0]), tail_lo=float(tail[1]),
        lambda_re=float(lam[0].real), lambda_im=float(lam[0].imag),
        lambda2_re=float(lam[1].real) if lam.size > 1 else float("nan"),
        dLc=float(end["Lc"] - newton["Lc"]), dSc=float(end["Sc"] - newton["Sc"]),
        dWc=float(end["Wc"] - newton["Wc"]), plan_dLc=float(newton["Lc"] - first["Lc"]),
        solve_s=solve_s, solve_newton=int(st.iterations),
        solve_gmres=int(st.linear_iterations), evolve_s=evolve_s,
        evolve_steps=int(tr.stats["steps"]), evolve_rates=int(tr.stats["nfev"]),
        evolve_jacobians=int(tr.stats["njev"]), replans=int(tr.stats.get("replans", 0)),
        refinements=int(tr.stats.get("refinements", 0)), ratio=evolve_s / solve_s,
        eigen_products=int(modes.matvecs))
    series = tab.assign(law=st.law, C=st.C, Ca=st.Ca, resolution=row["resolution"])
    return row, series


def done_already(path: Path, law, C, Ca, resolution, t_end, steady_tol) -> bool:
    import pandas as pd

    if not path.is_file():
        return False
    t = pd.read_parquet(path)
    hit = t[(t.law == law) & np.isclose(t.C, C) & np.isclose(t.Ca, Ca)
            & (t.version == capscale.__version__) & np.isclose(t.t_end, t_end)
            & np.isclose(t.steady_tol, steady_tol)]
    return bool(len(hit)) and (hit.resolution.str.startswith(f"({resolution},")).any()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", nargs="+", required=True, help="law:C:Ca, e.g. skalak:1:0.5")
    ap.add_argument("--resolution", type=int, default=6, help="the mesh's order (6)")
    ap.add_argument("--t-end", type=float, default=500.0, help="longest run, 1/G (500)")
    ap.add_argument("--n-out", type=int, default=2000, help="outputs over t-end (2000)")
    ap.add_argument("--steady-tol", type=float, default=1e-7, help="max|dx/dt|, G a (1e-7)")
    ap.add_argument("--rtol", type=float, default=1e-6, help="BDF's rtol (1e-6)")
    ap.add_argument("--k", type=int, default=4, help="eigenvalues (4)")
    ap.add_argument("--tail", type=float, nargs=2, default=(1e-3, 1e-6),
                    help="window of max|dx/dt| for the tail's decay rate (1e-3 1e-6)")
    ap.add_argument("--parquet", required=True)
    a = ap.parse_args(argv)
    path = Path(a.parquet)
    series_path = path.with_name(path.stem + "_series" + path.suffix)
    for text in a.cases:
        law, C, Ca = parse_case(text)
        if done_already(path, law, C, Ca, a.resolution, a.t_end, a.steady_tol):
            print(f"{text}: in the table, skipped", flush=True)
            continue
        row, series = run_case(law, C, Ca, a.resolution, a.t_end, a.n_out, a.steady_tol,
                               a.rtol, a.k, a.tail)
        write([row], path, append=True, key=KEY)
        write(series, series_path, append=True, key=KEY)
        print(f"{text}: {row['status']}; t(1 %) = {row['t_1pct']:.3g}/G, tail "
              f"{row['tail_rate']:.4g} G against Re lambda {row['lambda_re']:.4g} G, "
              f"evolve/solve {row['ratio']:.3g}", flush=True)


if __name__ == "__main__":
    main()
