"""Where a branch of steady states ends, at two or more resolutions.

From the dataset's last state of a branch, the continuation in Ca goes on at
each resolution in steps that halve on every failure, until a step smaller
than ``--min-step`` fails.  Every converged state is a row (kind "state"); the
end is a row (kind "end": the last converged Ca, the Ca that failed and why).
If the branch ends at a fold (a saddle-node: dCa/dLc -> 0), Ca(Lc) is a
parabola near its maximum; a quadratic fit of Ca against Lc over the last
states gives the fold's Ca* and Lc* (columns fold_Ca, fold_Lc of the end row,
NaN when the fitted parabola opens upwards).

    NUMBA_NUM_THREADS=1 python studies/branch_end.py --branch skalak_C-0.25 \\
        --resolutions auto auto:12,0.5,30 --step 0.0005 --min-step 2e-6 \\
        --parquet data/branch_ends.parquet

``--previous`` gives the first step a secant predictor (as a sweep has it),
``--save-states`` keeps every converged state (a later run goes on from the
last with ``--seed``), and ``--options`` passes solver options to every solve
(e.g. ``fd_spacing=0.001 exact_stiffness=1``, as the sweep spec gives them for
C = 0.5).

The table is merged by (branch, resolution): re-running one replaces its rows.
The rows are written after every converged state, so a run that is stopped
keeps them; ``--resume`` goes on with such a run from its last saved state
(``--seed``, or by default the last state saved under ``--save-states``),
keeping the rows up to it, with the step that reached that state.
"""
import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
from convergence_dataset import solver_option   # studies/ is on the path as a script
from convergence_study import write

import capscale
from capscale.analysis.measure import measure
from capscale.dataset import data_dir, load_table, state_of
from capscale.solver.laws import get_law


# a saved state of the run is taken as the resumed run's seed without a new
# solve when its residual, recomputed with a plan made at its shape, is within
# this (the solve's 1e-6 and the frozen plan's quadrature error)
RESUME_TOL = 2e-6


def fold_fit(Ca, Lc, n=5):
    """(Ca*, Lc*) of the parabola Ca = a + b Lc + c Lc^2 through the last n
    states (least squares); NaN when it has no maximum (c >= 0)."""
    Ca, Lc = np.asarray(Ca)[-n:], np.asarray(Lc)[-n:]
    if len(Ca) < 3:
        return np.nan, np.nan
    c, b, a = np.polyfit(Lc, Ca, 2)
    if c >= 0:
        return np.nan, np.nan
    L = -b / (2 * c)
    return float(a + b * L + c * L**2), float(L)


def run(law, C, seed, resolution, step, min_step, ca_max, max_states, log, options=None,
        save_dir=None, previous=None, earlier=(), on_state=None, grow=1.0, max_step=None,
        verbose=False, seed_solved=False):
    """The continuation from ``seed`` at one resolution: its state rows and the
    end row.  ``earlier`` are state rows of the same run before the seed (a
    resumed run); ``on_state(rows)`` is called with all state rows so far after
    each converged state (so that a killed run keeps them).  After a converged
    step the next is ``grow`` times longer, up to ``max_step`` (default: the
    first step), except for the two steps after a failure.  ``seed_solved``:
    the seed is a state of this run (a resume), used as it is when its
    recomputed residual shows it at rest, instead of being solved again."""
    max_step = step if max_step is None else max_step
    rows = list(earlier)
    options = options or {}
    t0 = time.perf_counter()
    if seed_solved and seed.converged and capscale.steady_residual(seed) <= RESUME_TOL:
        cur = seed
    else:
        cur = capscale.solve(law, C, seed.Ca, resolution=resolution, initial=seed, **options)
    if not cur.converged:
        raise SystemExit(f"{resolution}: the seed Ca = {seed.Ca} does not converge "
                         f"({cur.reason})")
    # the first step's secant goes through ``previous`` (any mesh with mesh_secant)
    prev, h, fail = previous, step, None

    def add(st, sec):
        m = measure(st)
        rows.append(dict(kind="state", Ca=st.Ca, Lc=m.Lc, Sc=m.Sc, Wc=m.Wc,
                         area_ratio=m.area_ratio, C_xy=m.C_xy, C_xz=m.C_xz,
                         tau_W_y=m.tau_W_y, tau_W_x=m.tau_W_x,
                         residual=st.residual, seconds=sec, newton=st.iterations))
        log(f"{resolution}: Ca = {st.Ca:.6g} Lc = {m.Lc:.6f} C_xy = {m.C_xy:.4g} "
            f"tau_W_x = {m.tau_W_x:.3g} "
            f"residual {st.residual:.1e} ({sec:.0f} s)")
        if save_dir is not None:   # a later run can go on from here with --seed
            st.save(Path(save_dir) / f"Ca_{st.Ca:.6f}.npz")
        if on_state is not None:
            on_state(pd.DataFrame(rows))

    if not rows or abs(rows[-1]["Ca"] - cur.Ca) > 1e-12:   # a resumed run has its seed's row
        add(cur, time.perf_counter() - t0)
    n0 = len(rows) - 1
    calm = 0
    while h >= min_step and len(rows) - n0 < max_states and cur.Ca < ca_max - 1e-12:
        Ca = min(round(cur.Ca + h, 12), ca_max)
        t = time.perf_counter()
        if verbose:
            log(f"{resolution}: step to Ca = {Ca:.6g}")
        st = capscale.solve(law, C, Ca, resolution=resolution, initial=cur, previous=prev,
                            min_step_fraction=1.0, verbose=verbose, **options)
        if st.converged:
            add(st, time.perf_counter() - t)
            prev, cur = cur, st
            if calm:   # the step grows again only two steps after a failure
                calm -= 1
            else:
                h = min(h * grow, max_step)
        else:
            fail = (Ca, st.reason)
            log(f"{resolution}: Ca = {Ca:.6g} failed ({st.reason}); step {h:g} -> {h / 2:g}")
            h /= 2
            calm = 2
    states = pd.DataFrame(rows)
    fCa, fLc = fold_fit(states.Ca, states.Lc)
    end = dict(kind="end", Ca=cur.Ca, Lc=float(states.Lc.iloc[-1]),
               C_xy=float(states.C_xy.iloc[-1]), residual=cur.residual,
               failed_Ca=np.nan if fail is None else fail[0],
               reason="" if fail is None else fail[1],
               ended=bool(h < min_step), fold_Ca=fCa, fold_Lc=fLc,
               seconds=time.perf_counter() - t0)
    return pd.concat([states, pd.DataFrame([end])], ignore_index=True)


def last_saved(folder, law, C):
    """The converged states of (law, C) saved in ``folder``, by Ca."""
    if folder is None or not Path(folder).is_dir():
        return []
    states = [capscale.load(f) for f in Path(folder).glob("Ca_*.npz")]
    return sorted((s for s in states if s.converged and (s.law, s.C) == (law, C)),
                  key=lambda s: s.Ca)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--branch", default=None,
                    help="dataset branch name, e.g. skalak_C0 (with --seed: the seed's branch)")
    ap.add_argument("--resolutions", nargs="+", default=["auto", "auto:12,0.5,30"])
    ap.add_argument("--from-Ca", type=float, default=None,
                    help="start from the dataset's state at this Ca (default: its last)")
    ap.add_argument("--seed", default=None, help="start from this state file instead")
    ap.add_argument("--step", type=float, required=True, help="first Ca step")
    ap.add_argument("--min-step", type=float, required=True,
                    help="the end is where a step below this fails")
    ap.add_argument("--grow", type=float, default=1.0,
                    help="after a converged step the next is this many times longer "
                         "(default 1: steps only halve)")
    ap.add_argument("--max-step", type=float, default=None,
                    help="longest step with --grow (default: --step)")
    ap.add_argument("--verbose", action="store_true",
                    help="print the Newton and GMRES iterations of every step")
    ap.add_argument("--Ca-max", type=float, default=np.inf)
    ap.add_argument("--max-states", type=int, default=200)
    ap.add_argument("--parquet", default=str(data_dir() / "branch_ends.parquet"))
    ap.add_argument("--options", nargs="*", type=solver_option, default=[],
                    help="solver options of every solve, key=value (e.g. fd_spacing=0.001)")
    ap.add_argument("--previous", default=None,
                    help="a state file, or the Ca of a dataset state of the branch, through "
                         "which the first step's secant predictor goes (default: none, the "
                         "first step starts from the seed itself)")
    ap.add_argument("--save-states", default=None,
                    help="save each converged state to <this>/<branch>/<resolution>/")
    ap.add_argument("--resume", action="store_true",
                    help="go on with the table's run of this branch and resolution: keep "
                         "its state rows up to the seed's Ca; without --seed, the seed and "
                         "the secant's previous state are the last two in --save-states")
    a = ap.parse_args()
    if a.seed:
        seed = capscale.load(a.seed)
        law, C = seed.law, seed.C
        a.branch = a.branch or get_law(law).branch_name(C)
    elif a.branch is None:
        raise SystemExit("give --branch (a dataset branch) or --seed (a state file)")
    else:
        T = load_table()
        rows = T[T.branch == a.branch]
        if rows.empty:
            raise SystemExit(f"no branch {a.branch!r} in the dataset")
        law, C = rows.law.iloc[0], float(rows.C.iloc[0])
        seed = state_of(T, law, C, a.from_Ca)
    previous = None
    if a.previous is not None:
        try:
            at = float(a.previous)
        except ValueError:   # not a number: a state file
            previous = capscale.load(a.previous)
        else:
            previous = state_of(load_table(), law, C, at)
        if (previous.law, previous.C) != (law, C) or previous.Ca == seed.Ca:
            raise SystemExit(f"--previous {a.previous}: not another state of {a.branch}")
        print(f"first secant through Ca = {previous.Ca:g}", flush=True)
    out = Path(a.parquet)
    options = " ".join(f"{k}={v:g}" for k, v in a.options)

    def labelled(d, res):
        d = d.copy()
        d.insert(0, "resolution", res)
        d.insert(0, "C", C)   # 0 for a law without hardness, as in the dataset
        d.insert(0, "law", law)
        d.insert(0, "branch", a.branch)
        d["version"] = capscale.__version__
        d["options"] = options
        return d

    for res in a.resolutions:
        save_dir = (None if a.save_states is None
                    else Path(a.save_states) / a.branch / res.replace(":", "_"))
        seed_r, previous_r, solved, step = seed, previous, False, a.step
        if a.resume and a.seed is None:   # go on from the run's last two saved states
            saved = last_saved(save_dir, law, C)
            if saved:
                seed_r, previous_r = saved[-1], (saved[-2] if len(saved) > 1 else previous)
                solved = True
                if len(saved) > 1:   # with the step that reached it, as the run would have
                    step = min(saved[-1].Ca - saved[-2].Ca, a.max_step or a.step)
                print(f"{res}: resuming from the saved state at Ca = {seed_r.Ca:g}, "
                      f"step {step:g}", flush=True)
        earlier = []
        if a.resume and out.is_file():
            old = pd.read_parquet(out)
            old = old[(old.branch == a.branch) & (old.resolution == res)
                      & (old.kind == "state") & (old.Ca < seed_r.Ca + 1e-12)]
            if (old.options.fillna("") != options).any():
                raise SystemExit(f"--resume: the table's run of {a.branch} {res} has other "
                                 f"solver options ({set(old.options)} against {options!r})")
            cols = [c for c in old.columns if c not in
                    ("branch", "law", "C", "resolution", "version", "options")]
            earlier = old[cols].dropna(axis=1, how="all").to_dict("records")
            print(f"{res}: resuming after {len(earlier)} states of the table", flush=True)
        d = run(law, C, seed_r, res, step, a.min_step, a.Ca_max, a.max_states,
                lambda s: print(s, flush=True), options=dict(a.options),
                save_dir=save_dir, previous=previous_r, earlier=earlier,
                grow=a.grow, max_step=a.max_step, verbose=a.verbose, seed_solved=solved,
                # the rows so far, replacing the run's rows: a killed run keeps them
                on_state=lambda rows, res=res: write(labelled(rows, res), out, append=True,
                                                     key=("branch", "resolution")))
        d = labelled(d, res)
        write(d, out, append=True, key=("branch", "resolution"))   # a re-run replaces its run
        e = d[d.kind == "end"].iloc[0]
        print(f"{a.branch} {res}: last Ca = {e.Ca:.6g} (Lc {e.Lc:.5f}), failed at "
              f"{e.failed_Ca:.6g}; fold fit Ca* = {e.fold_Ca:.6g}, Lc* = {e.fold_Lc:.5f}",
              flush=True)


if __name__ == "__main__":
    main()
