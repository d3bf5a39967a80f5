"""Discretisation error of every state of the dataset's branches: each state
is re-solved on a finer discretisation, refined both in polynomial order and
in tip grading, from the dataset's own state at the same Ca, and both are
measured.

    NUMBA_NUM_THREADS=1 python studies/convergence_dataset.py \\
        --branches skalak_C0.1 skalak_C0.5 skalak_C1 skalak_C5 neo-hookean \\
        --fine auto:12,0.5,30 --jobs 2 --parquet data/convergence.parquet

One row per (state, resolution): the dataset's state as it is (resolution
label "dataset", capscale.analysis.convergence.COARSE; its concrete mesh in
order/layers/ring_ratio) and the fine one (resolution label --label, default
--fine; the policy it was solved with in the ``policy`` column), with
seconds, Newton and GMRES counts of the fine solve.  ``--options`` passes
solver options to the fine solves (e.g. precond_extension=0 for the hard
branches: it changes the Newton path, not the state); ``--sample N`` takes N
states of each branch, evenly spaced in the branch's order and including its
first and last.

The hard branches (C = 30 ... 1000, data/convergence_hard.parquet) are
refined from their own policy: order +2 (auto:12 for order 10, auto:16 for
C = 1000's order 14), tip elements of half the size, polar order 30
(``make convergence-hard``).  The states are
independent tasks, run by --jobs processes, the most expensive (highest Ca)
first; each state's rows are merged into the table as it finishes, so an
interrupted run keeps its rows, and a rerun skips the states already in it.
``--save-states DIR`` keeps the re-solved states (outside git) so that a
new measurement can be applied to them without solving again, each with the
log of its solve (Ca_*.log: the solver's Newton progress).
``make convergence`` runs it for data/convergence.parquet;
capscale.analysis.convergence compares the two rows of each state.
"""
import argparse
import os
from contextlib import ExitStack, redirect_stdout
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
from convergence_study import resolve_row, state_row, write   # studies/ is on the path

from capscale.solver.newton import SolverOptions


def one_state(path: str, fine: str, label: str | None = None,
              options: dict | None = None, save_dir: str | None = None,
              reuse: bool = False) -> list[dict]:
    """The measurement rows of a dataset state and of its re-solve at ``fine``
    (labelled ``label``, default ``fine``; solver ``options``); the re-solved
    state goes to ``save_dir``/<branch>/<file name> when given.  With
    ``reuse``, a converged state already there (solved earlier, e.g. by a
    branch-end study from the same dataset state) is measured instead of
    solved again; its row keeps that solve's seconds and counts."""
    import capscale
    from capscale.analysis.convergence import COARSE

    st = capscale.load(path)
    save = None if save_dir is None else Path(save_dir) / Path(path).parent.name / Path(path).name
    f = capscale.load(save) if reuse and save is not None and save.is_file() else None
    if f is not None and f.converged and (f.law, f.C, f.Ca) == (st.law, st.C, st.Ca) \
            and _made_by(f, fine):
        row = state_row(f, fine, f.wall_time)
    else:
        with ExitStack() as stack:
            if save is not None:   # the solve's Newton progress goes to <save>.log (tail -f it)
                save.parent.mkdir(parents=True, exist_ok=True)
                stack.enter_context(redirect_stdout(stack.enter_context(
                    open(save.with_suffix(".log"), "w", buffering=1))))
                print(f"{path} re-solved on {fine} (options {options or {}})")
            row = resolve_row(st, fine, save=save, verbose=save is not None, **(options or {}))
    row.update(resolution=label or fine, policy=fine)
    return [state_row(st, COARSE, st.wall_time), row]


def _made_by(state, fine: str) -> bool:
    """Whether a saved state can be the solve on ``fine``: a fixed mesh must be
    that mesh, a tip policy's state must be on the policy's order (a state of
    another order was solved on another discretisation)."""
    from capscale.solver.adaptive import TipPolicy, is_policy
    from capscale.solver.geometry import Resolution

    if is_policy(fine):
        return state.resolution.order == TipPolicy.parse(fine).order
    return state.resolution == Resolution.parse(fine)


def evenly(items: list, n: int | None) -> list:
    """``n`` of the items, evenly spaced, the first and the last among them
    (all of them when n is None or not smaller)."""
    if n is None or n >= len(items):
        return list(items)
    if n < 2:
        raise ValueError("--sample takes at least 2 states per branch")
    idx = sorted({round(i * (len(items) - 1) / (n - 1)) for i in range(n)})
    return [items[i] for i in idx]


def solver_option(text: str):
    """argparse type of one ``--options`` item (SolverOptions.parse_item)."""
    try:
        return SolverOptions.parse_item(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", default=None, help="the dataset's folder (default data/states)")
    ap.add_argument("--branches", nargs="+", required=True, help="branch folders in it")
    ap.add_argument("--fine", default="auto:12,0.5,30", help="the finer resolution or policy")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--parquet", required=True)
    ap.add_argument("--Ca-max", type=float, default=None, help="only states up to this Ca")
    ap.add_argument("--Ca-min", type=float, default=None, help="only states from this Ca on")
    ap.add_argument("--label", default=None, help="resolution label of the fine rows "
                    "(default: --fine)")
    ap.add_argument("--options", nargs="*", type=solver_option, default=[],
                    help="solver options of the fine solves, key=value")
    ap.add_argument("--sample", type=int, default=None,
                    help="only this many states per branch (first and last included)")
    ap.add_argument("--save-states", default=None, metavar="DIR",
                    help="write each re-solved state to DIR/<branch>/ (for measuring them "
                    "again without solving; not committed: a few hundred kB each)")
    ap.add_argument("--reuse", action="store_true",
                    help="measure a converged fine state already in --save-states instead of "
                    "solving it again")
    ap.add_argument("--retry", action="store_true",
                    help="solve again the states whose fine solve failed (e.g. with other "
                    "--options; they do not change the converged state, only the path)")
    ap.add_argument("--remeasure", action="store_true",
                    help="solve nothing: measure again the table's rows of these branches, "
                    "the dataset rows from --states and the fine rows from --save-states "
                    "(rows whose fine state was not saved are left as they are)")
    a = ap.parse_args()
    label = a.label or a.fine
    if a.remeasure:
        if not a.save_states:
            ap.error("--remeasure reads the fine states from --save-states")
        remeasure(a, label)
        return
    options = dict(a.options)
    # one thread per worker, set before numba is first imported (the workers fork from here)
    os.environ.update(NUMBA_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    import pandas as pd
    from tqdm.auto import tqdm

    import capscale
    from capscale.dataset import data_dir

    root = Path(a.states) if a.states else data_dir() / "states"
    done = set()
    if Path(a.parquet).is_file():
        old = pd.read_parquet(a.parquet)
        rows = old[old.resolution == label]
        if a.retry:   # a fine solve that failed is not done
            rows = rows[rows.converged.fillna(False).astype(bool)]
        done = {(r.law, round(r.C, 10), round(r.Ca, 10)) for r in rows.itertuples()}
    tasks = []
    for b in a.branches:
        states = sorted(((capscale.load(f), f) for f in (root / b).glob("Ca_*.npz")),
                        key=lambda sf: sf[0].Ca)
        if a.Ca_max is not None:
            states = [(st, f) for st, f in states if st.Ca <= a.Ca_max + 1e-12]
        if a.Ca_min is not None:
            states = [(st, f) for st, f in states if st.Ca >= a.Ca_min - 1e-12]
        for st, f in evenly(states, a.sample):
            if (st.law, round(st.C, 10), round(st.Ca, 10)) not in done:
                tasks.append((st.Ca, str(f)))
    tasks.sort(reverse=True)   # the sharpest tips (the longest solves) first
    with ProcessPoolExecutor(max_workers=a.jobs) as pool:
        futs = {pool.submit(one_state, p, a.fine, label, options, a.save_states, a.reuse): p
                for _, p in tasks}
        for fut in tqdm(as_completed(futs), total=len(futs), unit="state"):
            new = fut.result()
            write(new, a.parquet, append=True)   # an interrupted run keeps its rows
            r = new[-1]
            tqdm.write(f"{Path(futs[fut]).parent.name} Ca={r['Ca']:g} {label}: "
                       f"{r['seconds']:.0f} s, newton {r['newton']}"
                       + ("" if r.get("converged", True) else f" FAILED ({r['reason']})"))
    print(f"{len(tasks)} states -> {a.parquet}")


def remeasure(a, label: str):
    """The table's rows of ``a.branches`` measured again from the states (the
    solve's own columns, seconds, Newton and GMRES counts, are kept)."""
    import pandas as pd

    import capscale
    from capscale.analysis.convergence import COARSE
    from capscale.analysis.measure import measure
    from capscale.dataset import data_dir

    root = Path(a.states) if a.states else data_dir() / "states"
    table = pd.read_parquet(a.parquet)
    keep = ("resolution", "policy", "seconds", "newton", "gmres")
    n = 0
    for b in a.branches:
        for f in sorted((Path(a.save_states) / b).glob("Ca_*.npz")):
            fine, coarse = capscale.load(f), capscale.load(root / b / f.name)
            for st, lab in ((coarse, COARSE), (fine, label)):
                at = ((table.law == st.law) & np.isclose(table.C, st.C)
                      & np.isclose(table.Ca, st.Ca) & (table.resolution == lab))
                if at.sum() != 1 or not st.converged:
                    continue
                row = measure(st).to_row()
                for k, v in row.items():
                    if k not in keep and k in table.columns:
                        table.loc[at, k] = v
                n += 1
    table.to_parquet(a.parquet, index=False)
    print(f"{n} rows measured again -> {a.parquet}")


if __name__ == "__main__":
    main()
