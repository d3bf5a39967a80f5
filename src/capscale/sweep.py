"""Branch sweeps: steady states along Ca for several (law, C), in parallel.

A sweep is described by a TOML file (``data/sweep.toml``)::

    resolution = "auto"             # the default: tip layers chosen from the tip
                                    # curvature, state by state; or a fixed mesh "14,1,8"
    [[branch]]
    law = "skalak"
    C = 0.5
    Ca = [0.25, 3.5, 0.25]          # start, stop, step (inclusive grid)
    # or:  Ca_values = [0.25, 0.5, 1.0]
    Ca_extra = [1.2]                # optional points merged into the grid
    start = 1.0                     # optional: the first solve is at this Ca, then the
                                    # branch continues down to the lower grid points and up
    seed = "skalak_C1"              # optional: that first solve starts from this
                                    # branch's state at `start` (continuation in C)
                                    # instead of from the sphere
    continuation = "arclength"      # optional (also at the top): pseudo-arclength
                                    # steps between grid points; a fold before the
                                    # next point ends the branch with its Ca*

Each branch is one task (one process locally, or one dask.distributed task
with ``scheduler=ADDRESS``).  A task walks up its Ca grid by continuation
(``solve(initial=previous state)``), the first state being solved from the
sphere.  Every finished state is written at once (atomic npz) to
``OUT/<branch>/Ca_<Ca>.npz``; a failed solve is appended to
``OUT/<branch>/failures.json`` with its reason and the branch stops there
(beyond the last steady state the solver finds, the paper reports none either).
Rerunning the same sweep resumes: finished states are loaded, not redone;
recorded failures are kept unless ``retry_failed``.  When the first grid point
cannot be reached from the sphere the next one is tried, and the points below
the first steady state are then filled by continuation downwards.
"""
from __future__ import annotations

import json
import os
import sys
import time
import tomllib
from contextlib import contextmanager, redirect_stdout
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from ._names import closest_name
from .solver.adaptive import DEFAULT_RESOLUTION, TipPolicy, is_policy
from .solver.geometry import Resolution
from .solver.laws import check_law, exact_label, get_law, same_branch
from .solver.newton import SolverOptions
from .solver.numerics import NUMERICS
from .solver.steady import CONTINUATIONS

SOLVER_OPTIONS = SolverOptions.names()
TOP_KEYS = ("resolution", "continuation", "branch", *SOLVER_OPTIONS)
BRANCH_KEYS = ("law", "C", "Ca", "Ca_values", "Ca_extra", "start", "seed", "resolution",
               "continuation", *SOLVER_OPTIONS)
MAX_GRID = 2000            # Ca values per branch


class SweepError(ValueError):
    """A sweep specification that cannot be run."""


@dataclass(frozen=True)
class Branch:
    """One branch: a law, a hardness C and an increasing Ca grid."""

    law: str
    C: float
    Ca: tuple
    resolution: Resolution | TipPolicy = TipPolicy.parse(DEFAULT_RESOLUTION)  # or a fixed mesh
    options: dict = field(default_factory=dict, hash=False, compare=False)
    start: float | None = None  # Ca of the first solve from the sphere (default: the lowest)
    seed: str | None = None     # start from this branch's state at `start` (continuation in C)
    continuation: str = "natural"   # or "arclength": steps through folds, a fold ends the branch

    @property
    def name(self) -> str:
        return get_law(self.law).branch_name(self.C)

    def state_path(self, out: Path, Ca: float) -> Path:
        """OUT/<branch>/Ca_<Ca>.npz, the name unique to the Ca solved."""
        return Path(out) / self.name / f"Ca_{exact_label(Ca, 5)}.npz"

    def matches(self, st) -> str | None:
        """Why the state ``st`` is not this branch's, or None when it is."""
        if not same_branch(st.law, st.C, self.law, self.C):
            return f"it is {get_law(st.law).long_label(st.C)}, not {self.name}"
        if not self.resolution.admits(st.resolution):
            what = ("one of the tip policy's" if isinstance(self.resolution, TipPolicy)
                    else "the branch's")
            return (f"its resolution {st.resolution.as_tuple()} is not {what} "
                    f"{resolution_record(self.resolution)}")
        return None

    def failures_path(self, out: Path) -> Path:
        return Path(out) / self.name / "failures.json"


def _floats(v, where: str, what: str) -> list:
    if not isinstance(v, (list, tuple)) or any(isinstance(x, (bool, str)) for x in v):
        raise SweepError(f"{where}: {what} must be a list of numbers, got {v!r}")
    try:
        return [float(x) for x in v]
    except (TypeError, ValueError) as exc:
        raise SweepError(f"{where}: {what} must be a list of numbers, got {v!r}") from exc


def _grid(spec, where: str) -> tuple:
    if "Ca_values" in spec:
        vals = _floats(spec["Ca_values"], where, "Ca_values")
    elif "Ca" in spec:
        g = _floats(spec["Ca"], where, "Ca = [start, stop, step]")
        if len(g) != 3:
            raise SweepError(f"{where}: Ca must be [start, stop, step], got {spec['Ca']!r}")
        start, stop, step = g
        if not all(np.isfinite(g)) or step <= 0 or stop < start:
            raise SweepError(f"{where}: Ca grid needs finite values, step > 0 and stop >= start")
        n = (stop - start) / step
        if n > MAX_GRID:
            raise SweepError(f"{where}: the Ca grid has {n:.3g} points, more than {MAX_GRID}")
        vals = [round(start + k * step, 10) for k in range(int(round(n)) + 1)]
    else:
        raise SweepError(f"{where}: give Ca = [start, stop, step] or Ca_values = [...]")
    if "Ca_extra" in spec:  # extra points (e.g. the Ca of a figure) merged into the grid
        vals = sorted(set(vals) | set(_floats(spec["Ca_extra"], where, "Ca_extra")))
    if len(vals) > MAX_GRID:
        raise SweepError(f"{where}: {len(vals)} Ca values, more than {MAX_GRID}")
    if not vals or any(not np.isfinite(v) or v <= 0 for v in vals):
        raise SweepError(f"{where}: Ca values must be finite and > 0")
    if any(b <= a for a, b in zip(vals, vals[1:], strict=False)):
        raise SweepError(f"{where}: Ca values must increase")
    return tuple(vals)


def _check_keys(d, allowed, where: str) -> None:
    """Reject keys a sweep does not know, naming the closest valid one."""
    if not isinstance(d, dict):
        raise SweepError(f"{where}: expected a table, got {d!r}")
    for k in d:
        if k not in allowed:
            close = closest_name(k, allowed)
            hint = f"; did you mean {close!r}?" if close else ""
            raise SweepError(f"{where}: unknown key {k!r}{hint} (valid: {', '.join(allowed)})")


def _parse_resolution(value):
    """A fixed resolution, or the tip policy for "auto" / "auto:<order>"
    (also the default, when the file gives none)."""
    if value is None:
        value = DEFAULT_RESOLUTION
    return TipPolicy.parse(value) if is_policy(value) else Resolution.parse(value)


def resolution_record(res) -> list | dict:
    """What a sweep's logs record of a branch's resolution."""
    if isinstance(res, TipPolicy):
        return dict(policy="auto", **res.as_dict())
    return list(res.as_tuple())


def parse_spec(spec: dict, resolution=None) -> list[Branch]:
    """Branches from a parsed TOML dict; ``resolution`` overrides the file's."""
    _check_keys(spec, TOP_KEYS, "the sweep file")
    try:
        res = _parse_resolution(resolution if resolution is not None else spec.get("resolution"))
    except ValueError as exc:
        raise SweepError(f"resolution: {exc}") from exc
    common = {k: spec[k] for k in SOLVER_OPTIONS if k in spec}
    branches = []
    if not isinstance(spec.get("branch", []), list):
        raise SweepError("branch must be an array of tables ([[branch]])")
    for i, b in enumerate(spec.get("branch", [])):
        where = f"branch {i + 1}"
        _check_keys(b, BRANCH_KEYS, where)
        try:
            law, C = check_law(b.get("law", "skalak"), b.get("C", 1.0))
            opts = dict(common, **{k: b[k] for k in SOLVER_OPTIONS if k in b})
            SolverOptions.from_mapping(opts)   # validate the values now, not mid-sweep
            bres = _parse_resolution(b["resolution"]) if "resolution" in b and resolution is None \
                else res
        except (ValueError, TypeError) as exc:
            raise SweepError(f"{where}: {exc}") from exc
        grid = _grid(b, where)
        start = b.get("start")
        if start is not None and not grid[0] <= float(start) <= grid[-1]:
            raise SweepError(f"{where}: start = {start} is outside the Ca grid")
        cont = b.get("continuation", spec.get("continuation", "natural"))
        if cont not in CONTINUATIONS:
            raise SweepError(f"{where}: continuation must be one of "
                             f"{', '.join(CONTINUATIONS)}, got {cont!r}")
        seed = b.get("seed")
        if seed is not None and start is None:
            raise SweepError(f"{where}: seed = {seed!r} needs start = <Ca of the seed state>")
        branches.append(Branch(law, C, grid, bres, opts,
                               None if start is None else float(start), seed, cont))
    if not branches:
        raise SweepError("the sweep has no [[branch]] entries")
    names = [b.name for b in branches]
    if len(set(names)) != len(names):
        raise SweepError(f"duplicate branches: {names}")
    seeded = {b.name for b in branches if b.seed is not None}
    for b in branches:
        if b.seed == b.name or b.seed in seeded:
            raise SweepError(f"{b.name}: its seed {b.seed!r} must be an unseeded branch")
    return branches


def read_spec(path, resolution=None) -> list[Branch]:
    path = Path(path)
    if not path.is_file():
        raise SweepError(f"{path}: no such sweep file")
    try:
        spec = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{path}: not valid TOML ({exc})") from exc
    return parse_spec(spec, resolution)


# ----------------------------------------------------------------------------
def _read_json(path: Path, default):
    """A sweep's own JSON file; a corrupt one is an error that names it."""
    if not path.is_file():
        return default
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SweepError(f"{path}: corrupt JSON ({exc}); repair or delete it") from exc


def _read_failures(path: Path) -> list:
    f = _read_json(path, [])
    if not isinstance(f, list) or not all(isinstance(r, dict) and "Ca" in r for r in f):
        raise SweepError(f"{path}: not a list of failure records; repair or delete it")
    return f


def _write_json_atomic(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(obj, indent=1))
    os.replace(tmp, path)


def _set_threads(threads):
    """numba threads of this process (an optimisation only: errors are ignored)."""
    if threads:
        try:
            import numba
            numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
        except Exception:  # noqa: BLE001 - threads are an optimisation only
            pass


def _finished_state(branch: Branch, path: Path, Ca: float):
    """The state file of a branch point if it exists (checked against the
    branch: law, C, Ca and resolution, not just its name), else None."""
    from .solver.state import State

    if not path.is_file():
        return None
    st = State.load(path)
    why = branch.matches(st) or (None if np.isclose(st.Ca, Ca, rtol=1e-12, atol=0)
                                 else f"its Ca is {st.Ca!r}, not {Ca!r}")
    if why:
        raise SweepError(f"{path}: this file does not belong here: {why}; move it away "
                         "and rerun")
    return st


def _logged_solve(branch: Branch, out: Path, Ca: float, initial, previous, verbose: bool):
    """One solve of a branch point, its Newton progress appended to the
    branch's solve log (:data:`SOLVE_LOG`)."""
    from .solver.steady import solve

    log_path = out / branch.name / SOLVE_LOG
    log_path.parent.mkdir(parents=True, exist_ok=True)
    if initial is None:
        start = "the sphere"
    elif initial.C == branch.C:
        start = f"Ca = {initial.Ca:g} ({initial.law})"
    else:
        start = f"Ca = {initial.Ca:g} ({initial.law}, C = {initial.C:g})"
    with open(log_path, "a", buffering=1) as log:
        def line(text):
            log.write(f"[{time.strftime('%Y-%m-%d %H:%M:%S')}] {branch.name} Ca = {Ca:g}: "
                      f"{text}\n")

        line(f"solving from {start}")
        with redirect_stdout(log):
            st = solve(branch.law, branch.C, Ca, resolution=branch.resolution, initial=initial,
                       previous=previous, verbose=True, continuation=branch.continuation,
                       **branch.options)
        line(f"{st.reason}, residual {st.residual:.2e}, {st.iterations} Newton, "
             f"{st.linear_iterations} GMRES, {st.wall_time:.0f} s")
    if verbose:
        print(f"{branch.name} Ca = {Ca:g}: {st.reason}", flush=True)
    return st


def run_branch(branch: Branch, out, retry_failed: bool = False, threads: int | None = None,
               verbose: bool = False) -> dict:
    """Solve one branch, writing each state as it is found.  Returns a summary
    dict (name, done, solved, failed, stopped_at, reason, wall time)."""
    from .solver.state import State

    _set_threads(threads)
    out = Path(out)
    t0 = time.perf_counter()
    fpath = branch.failures_path(out)
    failures = [] if retry_failed else _read_failures(fpath)
    failed_ca = {round(f["Ca"], 10) for f in failures}
    # points that also failed by continuation downwards are not tried again
    failed_down = {round(f["Ca"], 10) for f in failures if f.get("direction") == "down"}
    prev = prev2 = None
    solved = loaded = 0
    summary = dict(name=branch.name, law=branch.law, C=branch.C, solved=0, loaded=0,
                   failed=None, reason=None, started=time.time())
    below = []  # grid points below the first steady state that failed from the sphere

    def record_failure(Ca, st, start=None, direction="up"):
        nonlocal failures
        failures = [f for f in failures if round(f["Ca"], 10) != round(Ca, 10)]
        start = prev if start is None and direction == "up" else start
        failures.append(dict(Ca=Ca, law=branch.law, C=branch.C, reason=st.reason,
                             residual=st.residual, direction=direction,
                             from_Ca=None if start is None else start.Ca,
                             resolution=resolution_record(branch.resolution),
                             wall_time=st.wall_time, version=__version__))
        _write_json_atomic(fpath, failures)

    def fill_below(first):
        """Continue downwards from the first steady state into the points
        that could not be reached from the sphere."""
        nonlocal solved, failures
        st, p = first, None
        for Ca in sorted(below, reverse=True):
            st_new = _logged_solve(branch, out, Ca, st, p, verbose)
            if not st_new.converged:
                record_failure(Ca, st_new, start=st, direction="down")
                break
            st_new.save(branch.state_path(out, Ca))
            failures = [f for f in failures if round(f["Ca"], 10) != round(Ca, 10)]
            _write_json_atomic(fpath, failures)
            st, p, solved = st_new, st, solved + 1
        below.clear()

    for i, Ca in enumerate(branch.Ca):
        path = branch.state_path(out, Ca)
        st = _finished_state(branch, path, Ca)
        if st is not None:
            if st.converged:
                prev2, prev, loaded = prev, st, loaded + 1
                if below:
                    fill_below(st)
                continue
        if prev is None and branch.start is not None and Ca < branch.start - 1e-12:
            if round(Ca, 10) not in failed_down:   # a recorded failure downwards stays
                below.append(Ca)  # reached later by continuation down from `start`
            continue
        if round(Ca, 10) in failed_ca:
            if prev is None:  # failed from the sphere: the branch may start higher, and
                if round(Ca, 10) not in failed_down:   # is retried downwards from its
                    below.append(Ca)                   # first steady state
                continue
            summary.update(failed=Ca, reason="recorded failure (rerun with --retry-failed)")
            break
        initial = prev
        if prev is None and branch.seed is not None:
            seed_path = out / branch.seed / Path(branch.state_path(out, Ca)).name
            if not seed_path.is_file():
                summary.update(failed=Ca, reason=f"seed state {seed_path} does not exist")
                break
            initial = State.load(seed_path)
        st = _logged_solve(branch, out, Ca, initial, prev2, verbose)
        if st.converged:
            st.save(path)
            prev2, prev, solved = prev, st, solved + 1
            if below:
                fill_below(st)
            continue
        record_failure(Ca, st)
        if prev is None and i + 1 < len(branch.Ca):
            below.append(Ca)  # no steady state reached from the sphere here: try higher
            continue
        summary.update(failed=Ca, reason=st.reason)
        break
    if prev is None and summary["failed"] is None and failures:
        summary.update(failed=failures[-1]["Ca"],
                       reason="no steady state reached from the sphere (recorded failures)")
    summary.update(solved=solved, loaded=loaded, wall_time=time.perf_counter() - t0,
                   finished=time.time(),
                   last_Ca=None if prev is None else prev.Ca)
    return summary


LOCK_NAME = ".sweep.lock"
# each branch folder's log of its solves (the solver's verbose Newton progress, appended;
# not part of the dataset: git ignores it)
SOLVE_LOG = "solve.log"


@contextmanager
def folder_lock(out: Path):
    """Hold an exclusive lock on a sweep folder (OUT/.sweep.lock, flock): two
    sweeps never write into one folder at once.  The kernel drops the lock
    when its process dies, however it dies."""
    import fcntl

    out.mkdir(parents=True, exist_ok=True)
    f = open(out / LOCK_NAME, "a+")
    try:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "?"
            raise SweepError(f"{out}: another sweep (pid {holder}) is writing into this "
                             "folder; wait for it to finish or stop it") from None
        f.seek(0)
        f.truncate()
        f.write(str(os.getpid()))
        f.flush()
        yield
    finally:
        f.close()


def _die_with_parent():
    """Worker initialiser: a worker must not outlive the sweep that started it
    (a SIGKILLed sweep would leave it solving and writing, then hanging).
    Linux: PR_SET_PDEATHSIG; everywhere: a thread that exits when the parent
    is gone."""
    import signal
    import threading

    parent = os.getppid()
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass

    def watch():
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _run_after(branch, out, retry_failed, _dependency=None):
    """dask task: run_branch once ``_dependency`` (the seed's result) exists."""
    return run_branch(branch, out, retry_failed, 1)


def _count_finished(branches, out) -> int:
    n = 0
    for b in branches:
        d = Path(out) / b.name
        if d.is_dir():
            n += len(list(d.glob("Ca_*.npz")))
            n += len(_read_failures(b.failures_path(out)))
    return n


def run_sweep(branches: list[Branch], out, jobs: int | None = None, scheduler=None,
              retry_failed: bool = False, progress: bool = True, poll: float = 2.0) -> list:
    """Run branches in parallel (local processes, or a dask.distributed
    cluster at ``scheduler``: an address string or a ``distributed.Client``).
    A progress bar counts finished states (and failures) as files appear.
    The folder is locked for the run; local workers die with the sweep."""
    out = Path(out)
    with folder_lock(out):
        return _run_sweep_locked(branches, out, jobs, scheduler, retry_failed, progress, poll)


def _run_on_dask(branches, out, scheduler, retry_failed, poll, tick) -> list:
    """Every branch a dask.distributed task; a seeded one depends on its seed."""
    from distributed import Client

    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    names = {b.name for b in branches}
    futs = {}
    # unseeded branches first; a seeded one runs after its whole seed branch (a dask
    # dependency; a task polling for the seed state would hold a worker meanwhile)
    for b in sorted(branches, key=lambda b: b.seed in names):
        dep = futs.get(b.seed) if b.seed in names else None
        futs[b.name] = client.submit(_run_after, b, str(out), retry_failed, dep, pure=False)
    futs = [futs[b.name] for b in branches]
    while not all(f.done() for f in futs):
        time.sleep(poll)
        tick()
    results = [f.result() for f in futs]
    if client is not scheduler:
        client.close()
    return results


def _run_local(branches, out, jobs, retry_failed, poll, tick) -> list:
    """Every branch a local worker process (spawned; it dies with the sweep).
    A seeded branch is submitted as soon as its seed state (the seed branch's
    state at ``start``) exists, or when the seed branch has ended without it:
    it does not wait for the whole seed branch, so no core idles while a long
    seed branch climbs past ``start``."""
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    import multiprocessing as mp

    jobs = jobs or min(len(branches), os.cpu_count() or 1)
    threads = max(1, (os.cpu_count() or 1) // jobs)
    names = {b.name for b in branches}

    def seed_ready(b) -> bool:
        return (out / b.seed / b.state_path(out, b.start).name).is_file()

    waiting = [b for b in branches if b.seed in names and not seed_ready(b)]
    with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"),
                             initializer=_die_with_parent) as ex:
        futs = {b.name: ex.submit(run_branch, b, out, retry_failed, threads)
                for b in branches if b not in waiting}
        while len(futs) < len(branches) or not all(f.done() for f in futs.values()):
            pending = [f for f in futs.values() if not f.done()]
            if pending:
                wait(pending, timeout=poll, return_when=FIRST_COMPLETED)
            tick()
            for b in list(waiting):  # a seeded branch starts once its seed state exists
                if seed_ready(b) or (b.seed in futs and futs[b.seed].done()):
                    waiting.remove(b)
                    futs[b.name] = ex.submit(run_branch, b, out, retry_failed, threads)
        return [futs[b.name].result() for b in branches]


def _run_sweep_locked(branches, out, jobs, scheduler, retry_failed, progress, poll):
    # under the lock no one else writes here: temporary files are leftovers of a
    # killed run (atomic writes never leave a partial Ca_*.npz)
    for b in branches:
        for f in (out / b.name).glob("*.tmp*"):
            f.unlink()
    # provenance: every run (first and resumed) appends its command and branches
    log = out / "sweep.json"
    old = _read_json(log, {})
    runs = old.get("runs", [old] if old else [])
    runs.append(dict(
        version=__version__, numerics=NUMERICS, started=time.strftime("%Y-%m-%dT%H:%M:%S"),
        command=" ".join(sys.argv),
        branches=[dict(name=b.name, law=b.law, C=b.C, Ca=list(b.Ca),
                       resolution=resolution_record(b.resolution), options=b.options,
                       start=b.start, seed=b.seed, continuation=b.continuation) for b in branches]))
    _write_json_atomic(log, dict(runs=runs))
    total = sum(len(b.Ca) for b in branches)
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=total, desc="steady states", unit="state")
        bar.update(_count_finished(branches, out))

    def tick():
        if bar is not None:
            bar.n = min(total, _count_finished(branches, out))
            bar.refresh()

    try:
        if scheduler is not None:
            results = _run_on_dask(branches, out, scheduler, retry_failed, poll, tick)
        else:
            results = _run_local(branches, out, jobs, retry_failed, poll, tick)
        for r in results if bar is not None else []:
            if r["failed"] is not None:
                bar.write(f"{r['name']}: stopped at Ca = {r['failed']:g}: {r['reason']}")
    finally:
        if bar is not None:
            tick()
            bar.close()
    # re-read: another sweep may have logged its run into the same folder meanwhile
    mine = runs[-1]
    cur = _read_json(log, {}).get("runs", [])
    cur = [r for r in cur if (r.get("started"), r.get("command")) !=
           (mine["started"], mine["command"])]
    mine.update(finished=time.strftime("%Y-%m-%dT%H:%M:%S"), results=results)
    _write_json_atomic(log, dict(runs=cur + [mine]))
    return results


# ----------------------------------------------------------------------------
def collect(out, progress: bool = False, skip_bad: bool = False, skipped: list | None = None):
    """Measure every state of a sweep folder: (table of steady states,
    table of failures) as pandas DataFrames, one row per state/failure, with
    branch name and file path.  A file that cannot be measured (failed,
    NaN, unreadable) is an error naming it, or with ``skip_bad`` is left out
    and appended to ``skipped`` as (file, reason)."""
    import pandas as pd

    from .analysis.measure import measure

    out = Path(out)
    files = sorted(out.glob("*/Ca_*.npz"))
    it = files
    if progress:
        from tqdm.auto import tqdm
        it = tqdm(files, desc="measuring", unit="state")
    rows = []
    for f in it:
        try:
            m = measure(f)
        except ValueError as exc:   # MeasurementError, StateFileError
            if not skip_bad:
                raise SweepError(f"{f}: cannot be measured: {exc} (use --skip-bad to leave "
                                 "such files out)") from exc
            if skipped is not None:
                skipped.append((str(f), str(exc)))
            continue
        row = m.to_row()
        row.update(branch=f.parent.name, file=str(f.relative_to(out)))
        rows.append(row)
    fails = []
    for fj in sorted(out.glob("*/failures.json")):
        for r in _read_failures(fj):
            r = dict(r, branch=fj.parent.name)
            rr = r.get("resolution", [])
            r["resolution"] = "auto" if isinstance(rr, dict) else ",".join(str(v) for v in rr)
            fails.append(r)
    data = pd.DataFrame(rows)
    if len(data):
        data = data.sort_values(["law", "C", "Ca"]).reset_index(drop=True)
    return data, pd.DataFrame(fails)


def summary_of(result: dict) -> str:
    s = (f"{result['name']}: {result['solved']} solved, {result['loaded']} resumed, "
         f"last steady Ca = {result['last_Ca']}")
    if result.get("failed") is not None:
        s += f"; stopped at Ca = {result['failed']:g} ({result['reason']})"
    return s


__all__ = ["Branch", "SweepError", "parse_spec", "read_spec", "run_branch", "run_sweep",
           "collect", "summary_of"]
