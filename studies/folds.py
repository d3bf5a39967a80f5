"""Where a branch ends in a fold (issue 15, item 1): pseudo-arclength
continuation (solver/arclength.py) through the turning point of a branch, at
several resolutions, so that Ca* is given with its resolution error.

For each resolution: the steady state at ``--start-Ca`` (from the sphere, or
from ``--from``, a state file resampled onto the resolution's mesh), then
``trace_branch`` up in Ca through the fold and ``--after-fold`` points round
it.  One row per resolution goes to ``--parquet`` (Ca* with the locator's
error, the measurements of the point solved nearest the fold, the work), the
traced points to the same name with ``_branch``, and the state nearest each
fold to ``--states``/<law>_C<C>_<resolution>.npz.

    NUMBA_NUM_THREADS=1 python studies/folds.py --law neo-hookean --start-Ca 0.3 \\
        --resolutions 6 8 --parquet data/folds.parquet --states data/folds

A resolution may also be a tip policy ("auto", "auto:12,0.5,30"): the start is
then re-solved on the mesh and rule that policy picks there, and the branch is
traced on that mesh (column ``spec`` keeps what was asked).  ``--witness dense``
adds the smallest singular value of the kinematic Jacobian J (volume held,
column by column: low orders only) at the start and at the point solved
nearest the first fold (``witness_start``, ``witness_fold``, units Gs/(mu a));
``eigen`` |the eigenvalue of J nearest 0| instead (arclength.fold_witness).

Resumable: a resolution already in the table with the same version is skipped.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
from convergence_study import write   # studies/ is on the path as a script

import capscale
from capscale.analysis.measure import measure
from capscale.solver.arclength import fold_witness, trace_branch
from capscale.solver.geometry import Resolution
from capscale.solver.problem import Problem

KEY = ("law", "C", "resolution")


def run(law, C, start_Ca, resolution, ds, max_points, after_fold, initial=None,
        ds_min=1e-4, witness=None):
    t0 = time.perf_counter()
    st = capscale.solve(law, C, start_Ca, resolution=resolution, initial=initial)
    if not st.converged:
        raise RuntimeError(f"{law} C={C} Ca={start_Ca} on {resolution}: {st.reason}")
    br = trace_branch(st, ds=ds, ds_min=ds_min, max_points=max_points, after_fold=after_fold)
    wall = time.perf_counter() - t0
    table = br.table()
    res = st.resolution.key
    row = dict(law=st.law, C=st.C, resolution=res, spec=str(resolution),
               order=st.resolution.order,
               nodes=st.mesh.n_nodes,
               start_Ca=float(start_Ca), folds=len(br.folds), stopped=br.reason,
               points=len(br.points), wall_time=wall, version=capscale.__version__,
               Ca_max_traced=float(table["Ca"].max()))
    fold_state = None
    if br.folds:
        f = br.folds[0]
        fold_state = br.state(f.point)
        m = measure(fold_state)
        row.update(Ca_star=f.Ca, Ca_error=f.Ca_error, kind=f.kind, Ca_point=f.point.Ca,
                   solves=f.solves, Lc=m.Lc, Sc=m.Sc, Wc=m.Wc, area_ratio=m.area_ratio,
                   C_xy=m.C_xy, C_xz=m.C_xz, tau_max=m.tau_max,
                   residual=f.point.residual)
        if witness is not None:
            prob = Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
            row.update(witness_how=witness,
                       witness_start=fold_witness(prob, st.x, st.Ca, witness),
                       witness_fold=fold_witness(prob, f.point.x, f.point.Ca, witness))
    return row, table.assign(law=st.law, C=st.C, resolution=res), fold_state


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--law", default="neo-hookean")
    ap.add_argument("--C", type=float, default=0.0)
    ap.add_argument("--start-Ca", type=float, required=True)
    ap.add_argument("--from", dest="initial", default=None,
                    help="state file to start from (default: the sphere)")
    ap.add_argument("--resolutions", nargs="+", required=True,
                    help="meshes (orders such as 6, or strings such as 8,1,8)")
    ap.add_argument("--ds", type=float, default=0.1)
    ap.add_argument("--ds-min", type=float, default=1e-4,
                    help="give up when the step falls below this")
    ap.add_argument("--witness", choices=("dense", "eigen"), default=None,
                    help="measure how nearly singular J is at each fold")
    ap.add_argument("--max-points", type=int, default=14)
    ap.add_argument("--after-fold", type=int, default=2)
    ap.add_argument("--parquet", required=True)
    ap.add_argument("--states", default=None, help="folder for the states nearest the folds")
    a = ap.parse_args(argv)
    path = Path(a.parquet)
    branch_path = path.with_name(path.stem + "_branch" + path.suffix)
    for spec in a.resolutions:
        resolution = int(spec) if spec.isdigit() else spec
        if path.is_file():
            old = pd.read_parquet(path)
            if str(spec).startswith("auto"):   # a tip policy: what was asked
                same = old["spec"] == spec if "spec" in old else np.zeros(len(old), bool)
            else:
                same = old.resolution == Resolution.parse(resolution).key
            done = old[(old.law == a.law) & np.isclose(old.C, a.C) & same
                       & (old.version == capscale.__version__)]
            if len(done):
                print(f"{spec}: in the table, skipped", flush=True)
                continue
        row, table, fold_state = run(a.law, a.C, a.start_Ca, resolution, a.ds, a.max_points,
                                     a.after_fold, a.initial, a.ds_min, a.witness)
        write([row], path, append=True, key=KEY)
        write(table, branch_path, append=True, key=KEY)
        if fold_state is not None and a.states:
            Path(a.states).mkdir(parents=True, exist_ok=True)
            name = f"{a.law}_C{a.C:g}_{'_'.join(row['resolution'].strip('()').split(', '))}.npz"
            fold_state.save(Path(a.states) / name)
        print(f"{spec}: {row.get('folds')} fold(s); Ca* = {row.get('Ca_star', float('nan')):.7g}"
              f" +- {row.get('Ca_error', float('nan')):.1e}, Lc = {row.get('Lc', float('nan')):.5g}"
              f", {row['wall_time']:.0f} s", flush=True)


if __name__ == "__main__":
    main()
