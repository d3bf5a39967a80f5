"""Steady states of capsules softer in area than C = 0.1 (Skalak C <= 0):
continuation in the hardness C from a C = 0.1 state of the dataset at one Ca,
then continuation in Ca up (until Lc reaches --Lc-max or the branch ends) and
down (until it ends or --Ca-min), at one resolution.  The end of a direction
is where the adaptive continuation gives up (step below 1/64 of ca_step);
re-run at a second resolution to show that an end is physical.
The dataset's C <= 0 branches come from data/sweep.toml (`make data`) and
their ends from studies/branch_end.py (`make branch-ends`); this script is the
exploration that preceded them.

    NUMBA_NUM_THREADS=1 python experiments/soft_branches.py --C 0 -0.25 \\
        --resolution auto --parquet soft.parquet --states soft_states
"""
import argparse
import time
from pathlib import Path

import capscale
from capscale.analysis.measure import measure

SHOW = ("Lc", "Sc", "Wc", "area_ratio", "C_xy", "C_xz", "tau_L_y", "tau_W_y", "tau_max")


def record(rows, st, sec, a):
    m = measure(st)
    row = m.to_row()
    row.update(resolution=a.resolution, seconds=sec, newton=st.iterations,
               gmres=st.linear_iterations)
    rows.append(row)
    print(f"C={st.C:g} Ca={st.Ca:g} {sec:.0f}s " + " ".join(f"{k}={getattr(m, k):.6g}"
                                                           for k in SHOW), flush=True)
    if a.states:
        d = Path(a.states) / f"skalak_C{st.C:g}_{a.resolution}"
        d.mkdir(parents=True, exist_ok=True)
        st.save(d / f"Ca_{st.Ca:.5f}.npz")
    import pandas as pd
    pd.DataFrame(rows).to_parquet(a.parquet, index=False)
    return m


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--C", type=float, nargs="+", default=[0.0, -0.25])
    ap.add_argument("--seed", default="data/states/skalak_C0.1/Ca_1.00000.npz")
    ap.add_argument("--resolution", default="auto")
    ap.add_argument("--step", type=float, default=0.25, help="Ca step of the grid")
    ap.add_argument("--Lc-max", type=float, default=3.2)
    ap.add_argument("--Ca-min", type=float, default=0.05)
    ap.add_argument("--parquet", required=True)
    ap.add_argument("--states", default=None)
    a = ap.parse_args()
    seed = capscale.load(a.seed)
    rows = []
    for C in a.C:
        t = time.perf_counter()
        base = capscale.solve("skalak", C, seed.Ca, resolution=a.resolution, initial=seed)
        if not base.converged:
            print(f"C={C:g} Ca={seed.Ca:g}: no steady state by continuation in C "
                  f"({base.reason})", flush=True)
            continue
        record(rows, base, time.perf_counter() - t, a)
        for direction in (+1, -1):
            prev, cur = None, base
            Ca = seed.Ca
            while True:
                Ca = round(Ca + direction * a.step, 6)
                if Ca < a.Ca_min:
                    break
                t = time.perf_counter()
                st = capscale.solve("skalak", C, Ca, resolution=a.resolution, initial=cur,
                                    previous=prev)
                if not st.converged:
                    print(f"C={C:g} Ca={Ca:g} FAILED ({st.reason})", flush=True)
                    break
                m = record(rows, st, time.perf_counter() - t, a)
                prev, cur = cur, st
                if direction > 0 and m.Lc >= a.Lc_max:
                    break


if __name__ == "__main__":
    main()
