"""Which refinement removes the discretisation error of the smooth parts:
the order, or strips graded towards the rim of the flat capsules?

    NUMBA_NUM_THREADS=1 python studies/mesh_options.py \\
        --states data/states/skalak_C0.1/Ca_1.50000.npz data/states/skalak_C1/Ca_6.00000.npz \\
        --options auto auto:12 auto:10,rim=1 auto:10,rim=2 auto:10,rim=3 \\
        --reference auto:12,0.5,30,rim=3 --jobs 2 --parquet data/mesh_options.parquet

Every (state, option) is solved from the dataset's state alone, independently
of the others, and measured; one row each, with the mesh (elements, nodes),
the seconds and the Newton/GMRES counts of that solve and the option label in
``resolution``.  The reference option is one more row per state, the finest
tried.  Rows merge into the table as they finish (an interrupted run keeps
them; a rerun skips the rows it has).  ``make mesh-options`` makes
data/mesh_options.parquet; ``capscale.analysis.convergence.resolution_changes``
compares any option with the reference.
"""
import argparse
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from convergence_study import resolve_row, write   # studies/ is on the path as a script


def one_solve(path: str, option: str) -> dict:
    """The measurement row of the dataset state at ``path`` re-solved on ``option``."""
    import capscale

    return resolve_row(capscale.load(path), option, mesh_size=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", nargs="+", required=True, help="dataset state files")
    ap.add_argument("--options", nargs="+", required=True, help="resolutions or tip policies")
    ap.add_argument("--reference", required=True, help="the finest option, compared against")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--parquet", required=True)
    a = ap.parse_args()
    os.environ.update(NUMBA_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    import pandas as pd
    from tqdm.auto import tqdm

    import capscale

    done = set()
    if Path(a.parquet).is_file():
        old = pd.read_parquet(a.parquet)
        done = {(r.law, round(r.C, 10), round(r.Ca, 10), r.resolution) for r in old.itertuples()}
    tasks = []
    for p in a.states:
        st = capscale.load(p)
        for opt in [a.reference, *a.options]:
            if (st.law, round(st.C, 10), round(st.Ca, 10), opt) not in done:
                tasks.append((p, opt))
    with ProcessPoolExecutor(max_workers=a.jobs) as pool:
        futs = {pool.submit(one_solve, p, opt): (p, opt) for p, opt in tasks}
        for fut in tqdm(as_completed(futs), total=len(futs), unit="solve"):
            row = fut.result()
            write([row], a.parquet, append=True)
            p, opt = futs[fut]
            tqdm.write(f"{Path(p).parent.name}/{Path(p).name} {opt}: {row['seconds']:.0f} s"
                       + (f", {row['nodes']} nodes" if row.get("converged", True)
                          else f" FAILED ({row['reason']})"))
    print(f"{len(tasks)} solves -> {a.parquet}")


if __name__ == "__main__":
    main()
