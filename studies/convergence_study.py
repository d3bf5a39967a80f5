"""Resolution convergence of steady states and of their measurements.

    NUMBA_NUM_THREADS=1 python studies/convergence_study.py --C 1 --Ca 0.5 1 2 3 \
        --resolutions 10,1,8 14,1,8 18,1,8 [--from-states data/states/skalak_C1] \
        [--parquet data/convergence.parquet [--append]]

Each Ca is solved at the first resolution (by continuation along the list of
Ca, or from the dataset's state at that Ca with --from-states), then re-solved
at each further resolution from the previous one; prints one line of
measurements per (Ca, resolution) and optionally writes them as a table
(--append merges them into an existing one, replacing rows of the same law, C,
Ca and resolution: one table can hold several branches).
"""
import argparse
import time
from pathlib import Path

import capscale
from capscale.analysis.measure import measure

KEYS = ("Lc", "Sc", "Wc", "area_ratio", "volume_ratio", "C_xy", "C_xz", "tau_L_y", "tau_W_y",
        "tau_L_z", "tau_max")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--law", default="skalak")
    ap.add_argument("--C", type=float, default=1.0)
    ap.add_argument("--Ca", type=float, nargs="+", default=[0.5, 1.0, 2.0, 3.0])
    ap.add_argument("--resolutions", nargs="+", default=["14,1,8", "18,1,8"])
    ap.add_argument("--from-states", default=None,
                    help="folder of a sweep branch: start each Ca from its state there")
    ap.add_argument("--parquet", default=None, help="write the rows to this parquet file")
    ap.add_argument("--march", action="store_true",
                    help="solve each finer resolution by continuation in Ca along the list "
                         "(from that resolution's previous Ca) instead of from the coarser "
                         "state at the same Ca: needed where the coarse shape is outside the "
                         "fine discretisation's Newton basin (the pointed branch ends)")
    ap.add_argument("--tol", type=float, default=None,
                    help="the solves' tolerance max|u|/(G a) (default: the solver's, 1e-6); "
                         "an order study needs it far below the changes it measures")
    ap.add_argument("--append", action="store_true",
                    help="merge into an existing --parquet file instead of replacing it")
    a = ap.parse_args()
    print("Ca resolution seconds residual multiplier " + " ".join(KEYS))
    rows = []
    tol = {} if a.tol is None else dict(tol=a.tol)
    branch = None
    fine = {}   # resolution -> its last converged state (--march)
    for Ca in a.Ca:
        t = time.perf_counter()
        seed = None
        if a.from_states:
            f = Path(a.from_states) / f"Ca_{Ca:.5f}.npz"
            seed = capscale.load(f) if f.is_file() else None
        if seed is not None:
            st = capscale.solve(a.law, a.C, Ca, resolution=a.resolutions[0], initial=seed, **tol)
        else:
            branch = capscale.solve(a.law, a.C, Ca, resolution=a.resolutions[0],
                                    initial=branch, **tol)
            st = branch
        for i, res in enumerate(a.resolutions):
            if i:
                t = time.perf_counter()
                start = fine.get(res) if a.march and res in fine else st
                st = capscale.solve(a.law, a.C, Ca, resolution=res, initial=start, **tol)
                if st.converged:
                    fine[res] = st
            if not st.converged:
                print(Ca, res, "FAILED:", st.reason, flush=True)
                break
            m = measure(st)
            vals = " ".join(f"{getattr(m, k):.9g}" for k in KEYS)
            print(f"{Ca:g} {res} {time.perf_counter() - t:.1f} {st.residual:.1e} "
                  f"{st.multiplier:.1e} {vals}", flush=True)
            row = m.to_row()
            row.update(resolution=res, seconds=time.perf_counter() - t)
            rows.append(row)
        if a.parquet:
            write(rows, a.parquet, a.append)   # after every Ca: an interrupted run keeps its rows
        if seed is None and branch is not None and not branch.converged:
            break
    if a.parquet:
        print(f"{len(rows)} rows -> {a.parquet}")


def resolve_row(st, resolution, mesh_size: bool = False, save=None, **options) -> dict:
    """The measurement row of the state ``st`` re-solved from itself on
    ``resolution`` (labelled with it; solver ``options``), with the seconds
    and the Newton/GMRES counts of that solve (and the mesh's elements and
    nodes with ``mesh_size``); the failed row when the solve fails.  With
    ``save`` (a path) the re-solved state is written there, so that it can be
    measured again later without solving."""
    t = time.perf_counter()
    f = capscale.solve(st.law, st.C, st.Ca, resolution=resolution, initial=st, **options)
    sec = time.perf_counter() - t
    if save is not None:
        Path(save).parent.mkdir(parents=True, exist_ok=True)
        f.save(save)
    if not f.converged:
        return failed_row(f, resolution, sec)
    row = state_row(f, resolution, sec)
    if mesh_size:
        row.update(elements=f.mesh.n_elements, nodes=f.mesh.n_nodes)
    return row


def state_row(st, resolution, seconds) -> dict:
    """The measurement row of the converged state ``st``, labelled
    ``resolution``, with the seconds and the Newton/GMRES counts of its solve."""
    return dict(measure(st).to_row(), resolution=resolution, seconds=seconds,
                newton=st.iterations, gmres=st.linear_iterations)


def failed_row(st, resolution, seconds) -> dict:
    """The table row of a failed solve: what was asked, why it failed, its work."""
    return dict(law=st.law, C=st.C, Ca=st.Ca, converged=False, reason=st.reason,
                residual=st.residual, resolution=resolution, seconds=seconds,
                newton=st.iterations, gmres=st.linear_iterations)


def write(rows, path, append, key=("law", "C", "Ca", "resolution")):
    """Write the rows (merged into an existing table with ``append``,
    replacing the old rows whose ``key`` columns match a new row's).  The
    merge holds a lock on ``path``.lock and the table is replaced atomically,
    so that several runs can add rows to one table at the same time."""
    import fcntl
    import os

    import pandas as pd

    path = Path(path)
    with open(path.with_name(path.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        table = pd.DataFrame(rows)
        if append and path.is_file():
            old = pd.read_parquet(path)
            key = list(key)
            keep = ~old.set_index(key).index.isin(table.set_index(key).index)
            table = pd.concat([old[keep], table], ignore_index=True)
        tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
        table.to_parquet(tmp, index=False)
        os.replace(tmp, path)


if __name__ == "__main__":
    main()
