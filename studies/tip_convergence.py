"""Convergence of steady states at the pointed branch ends, one resolution
per run: the branch is followed by continuation in Ca at that resolution
(secant predictor), starting from the dataset's state at the first Ca.

At the pointed ends a coarse shape is outside a fine discretisation's Newton
basin, so every resolution follows the branch itself instead of being started
from another resolution's state at the same Ca.  Rows (one per Ca: the
measurements, seconds, Newton and GMRES counts) are merged into --parquet,
replacing rows of the same law, C, Ca and resolution; runs of different
resolutions can go in parallel to separate files.

    NUMBA_NUM_THREADS=1 python studies/tip_convergence.py --C 5 --Ca 3 3.5 4 4.5 \\
        --resolution auto --parquet out.parquet

``--resolution`` is a fixed mesh or a tip policy (``auto``, ``auto:12,0.5,30``:
order 12, tip elements of half the size, polar order 30); the rows record the
concrete mesh of every state (order, layers, ring_ratio) and the policy label
(resolution).  A failed solve ends the run with a row of converged = False and
its reason.  ``make convergence-tip`` runs it for data/convergence_tip.parquet,
``make reach-table`` for data/reach.parquet.
"""
import argparse
import time
from pathlib import Path

import capscale
from capscale.analysis.measure import measure
from convergence_study import failed_row, write   # studies/ is on the path as a script

KEYS = ("Lc", "Sc", "Wc", "area_ratio", "C_xy", "C_xz", "tau_L_y", "tau_W_y", "tau_L_z",
        "tau_max")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--law", default="skalak")
    ap.add_argument("--C", type=float, default=1.0)
    ap.add_argument("--Ca", type=float, nargs="+", required=True)
    ap.add_argument("--seeds", default=None,
                    help="folder of the dataset branch (Ca_*.npz; default: the dataset's own)")
    ap.add_argument("--resolution", required=True)
    ap.add_argument("--parquet", required=True)
    ap.add_argument("--states", default=None, help="also save the states in this folder")
    a = ap.parse_args()
    from capscale.dataset import data_dir
    from capscale.solver.laws import get_law

    seeds = Path(a.seeds) if a.seeds else data_dir() / "states" / get_law(a.law).branch_name(a.C)
    seed = capscale.load(seeds / f"Ca_{a.Ca[0]:.5f}.npz")
    prev, cur = None, seed
    rows = []
    for Ca in a.Ca:
        t = time.perf_counter()
        st = capscale.solve(a.law, a.C, Ca, resolution=a.resolution, initial=cur,
                            previous=prev)
        sec = time.perf_counter() - t
        if not st.converged:
            print(f"{Ca:g} {a.resolution} FAILED after {sec:.0f} s: {st.reason}", flush=True)
            rows.append(failed_row(st, a.resolution, sec))
            write(rows, a.parquet, append=True)
            break
        m = measure(st)
        row = m.to_row()
        row.update(resolution=a.resolution, seconds=sec, newton=st.iterations,
                   gmres=st.linear_iterations)
        rows.append(row)
        print(f"{Ca:g} {a.resolution} {sec:.1f}s newton={st.iterations} gmres="
              f"{st.linear_iterations} " + " ".join(f"{k}={getattr(m, k):.8g}" for k in KEYS),
              flush=True)
        if a.states:
            Path(a.states).mkdir(parents=True, exist_ok=True)
            st.save(Path(a.states) / f"{a.law}_C{a.C:g}_Ca_{Ca:.5f}_{a.resolution}.npz")
        write(rows, a.parquet, append=True)
        prev, cur = cur, st   # solve ignores a previous state of another mesh


if __name__ == "__main__":
    main()
