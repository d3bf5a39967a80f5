"""The linear stability of every state of a sweep folder, as a table.

For each steady state ``OUT/<branch>/Ca_*.npz`` the rightmost eigenvalues of
the kinematic Jacobian (:func:`~capscale.solver.stability.leading_modes`,
octant-symmetric modes only) become one row: the growth rate of the least
stable mode in units of G, the k eigenvalues, their measured residuals and
the work.  With ``vtk_dir`` each state is also written with its modes as
point data (``VTK_DIR/<branch>/Ca_*.vtu``, ``mode_i_re``/``mode_i_im``).

The table is resumable: a row is kept when its state file is unchanged (same
content hash) and the version, k and sigma are the same; the rest is recomputed.
It is rewritten (atomically) after every state.
"""
from __future__ import annotations

import hashlib
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from . import __version__

KEY = "file"


def file_hash(path) -> str:
    """The sha256 of a file's bytes (first 16 hex digits)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def stability_row(path, k: int = 4, vtk=None, sigma: float | None = None,
                  method: str = "davidson") -> dict:
    """The stability row of one steady state file (and its modes as VTK):
    the k rightmost eigenvalues, or with ``sigma`` the k nearest it, by the
    eigen solver ``method`` of :func:`~capscale.solver.stability.leading_modes`."""
    from .solver.stability import leading_modes
    from .solver.state import State

    t0 = time.perf_counter()
    st = State.load(path)
    if not st.converged:
        raise ValueError(f"{path}: not a steady state ({st.reason})")
    r = leading_modes(st, k=k, sigma=sigma, method=method)
    if vtk is not None:
        fields = {}
        for i, mode in enumerate(r.modes):
            fields[f"mode_{i}_re"] = mode.real
            fields[f"mode_{i}_im"] = mode.imag
        Path(vtk).parent.mkdir(parents=True, exist_ok=True)
        st.to_vtk(vtk, fields=fields)
    lam = r.eigenvalues
    return dict(law=st.law, C=float(st.C), Ca=float(st.Ca),
                mode_on_rings=mode_on_rings(st.mesh, r.modes[0]),
                resolution=st.resolution.key,
                growth_rate_G=r.growth_rate_G, stable=r.stable,
                rightmost_re=float(lam[0].real), rightmost_im=float(lam[0].imag),
                eigenvalues_re=[float(v.real) for v in lam],
                eigenvalues_im=[float(v.imag) for v in lam],
                eigen_residual=float(np.max(r.residuals)), products=int(r.matvecs),
                seed_products=int(r.seed_products),
                k=int(k), sigma=np.nan if sigma is None else float(sigma), method=method,
                seconds=time.perf_counter() - t0, version=__version__)


def _job(args):
    """(file, hash, row or None, error or None) of one state, in a worker."""
    from .sweep import _set_threads

    path, rel, h, k, vtk, sigma, method, threads = args
    _set_threads(threads)
    try:
        return rel, h, stability_row(path, k, vtk, sigma, method), None
    except Exception as exc:  # noqa: BLE001 - reported per state, the table goes on
        return rel, h, None, f"{type(exc).__name__}: {exc}"


def _write_atomic(df, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    df.to_parquet(tmp, index=False)
    os.replace(tmp, path)


RING_MODE_SHARE = 0.8
"""A growing mode with more of its squared norm than this on the tip rings'
nodes is flagged by ``capscale stability``: on a hard capsule it may be the
rings' own mode (book/dynamics.md, make ring-mode; measured: the growing mode of
the dataset's C = 300, Ca = 19.5 state has 0.97 of its norm there, on nodes that
hold 44 % of the unknowns; the load term's ring modes 0.87-0.99), and on a slack
tip it is the bending-free model's ill-posedness (book/limits.md)."""


def mode_on_rings(mesh, mode) -> float:
    """The share of a mode's squared norm (a nodal field (nn, 3)) on the nodes
    of the tip rings' elements (geometry.tip_ring_nodes); NaN without rings."""
    from .solver.geometry import tip_ring_nodes

    ring = tip_ring_nodes(mesh)
    if not ring.any():
        return float("nan")
    m = np.abs(np.asarray(mode)) ** 2
    return float(m[ring].sum() / m.sum())


def on_the_rings(stable, share):
    """Whether a rightmost mode is a growing one with more than RING_MODE_SHARE
    of its squared norm on the tip rings (``share``: mode_on_rings, NaN without
    rings, which is never flagged); scalars or arrays alike."""
    return np.logical_not(stable) & (np.asarray(share, dtype=float) > RING_MODE_SHARE)


def ring_flagged(df):
    """The rows of a stability table whose growing rightmost mode lives on the
    tip rings (:func:`on_the_rings`)."""
    if "mode_on_rings" not in df or not len(df):
        return df.iloc[:0]
    return df[on_the_rings(df["stable"].astype(bool).to_numpy(), df["mode_on_rings"])]


def stability_table(out, table, k: int = 4, branches=None, every: int = 1, vtk_dir=None,
                    jobs: int = 1, progress: bool = False, errors: list | None = None,
                    sigma: float | None = None, method: str = "davidson", Ca=None):
    """Compute (or resume) the stability table of the sweep folder ``out``
    into the parquet file ``table``; returns it as a DataFrame sorted by
    (law, C, Ca).  Rows of states not picked this time (other branches,
    states skipped by ``every``) are kept.  ``branches`` restricts it to those branch folders,
    ``every`` takes every n-th state of each branch (by Ca; the last always),
    ``jobs`` states are computed at once in worker processes; with ``sigma``
    the rows hold the k eigenvalues nearest sigma, not the rightmost; ``method`` is
    the eigen solver (a row made by another is recomputed); ``Ca`` (a list) takes, instead
    of every n-th, the states at these Ca in each branch picked.  States that
    fail are appended to ``errors`` as (file, reason) and left out."""
    import pandas as pd

    _check_arguments(k, every, jobs, method, Ca)
    out, table = Path(out), Path(table)
    files = _pick_files(out, branches, every, Ca)
    old = pd.read_parquet(table) if table.is_file() else pd.DataFrame(columns=[KEY])
    done = {r[KEY]: r for r in old.to_dict("records")}
    picked = {str(f.relative_to(out)) for f in files}
    # the rows of states not picked this time (other branches, other states
    # than every n-th) stay in the table as they are
    rows = [r for key, r in done.items() if key not in picked]
    todo = []
    for f in files:
        rel = str(f.relative_to(out))
        h = file_hash(f)
        r = done.get(rel)
        if r is not None and r.get("hash") == h and r.get("version") == __version__ \
                and r.get("k") == k and _same_sigma(r.get("sigma"), sigma) \
                and r.get("method", "arnoldi") == method:
            rows.append(r)
        else:
            vtk = None if vtk_dir is None else Path(vtk_dir) / f.parent.name / f"{f.stem}.vtu"
            todo.append((str(f), rel, h, k, None if vtk is None else str(vtk), sigma, method,
                         None if jobs == 1 else max(1, (os.cpu_count() or 1) // jobs)))
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=len(files), initial=len(files) - len(todo), desc="stability",
                   unit="state")
    pool = None
    try:
        if jobs == 1 or len(todo) <= 1:
            results = map(_job, todo)
        else:
            import multiprocessing as mp

            from .sweep import _die_with_parent
            # spawned, not forked: numba's OpenMP layer cannot be forked
            pool = ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"),
                                       initializer=_die_with_parent)
            results = pool.map(_job, todo)
        for rel, h, row, err in results:
            if err is None:
                row.update(branch=Path(rel).parent.name, file=rel, hash=h)
                rows.append(row)
                _write_atomic(_frame(rows), table)
            elif errors is not None:
                errors.append((rel, err))
            if bar is not None:
                bar.update(1)
                bar.set_postfix(last=rel)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
        if bar is not None:
            bar.close()
    df = _frame(rows)
    _write_atomic(df, table)
    return df


def _check_arguments(k, every, jobs, method, Ca=None) -> None:
    from .solver.stability import METHODS

    for name, v in (("k", k), ("every", every), ("jobs", jobs)):
        if not (isinstance(v, (int, np.integer)) and v >= 1):
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if Ca is not None and every != 1:
        raise ValueError("give either every (n-th states) or Ca (states at given Ca), not both")


def _pick_files(out: Path, branches, every: int, Ca=None) -> list:
    """The state files of the sweep folder ``out``: every n-th of each branch
    folder (by Ca; the last always), only ``branches`` when given; with ``Ca``,
    the states at those values (each must be found in some branch)."""
    if not out.is_dir():
        raise FileNotFoundError(f"{out}: no such sweep folder")
    folders = sorted(p for p in out.iterdir() if p.is_dir())
    if branches:
        unknown = set(branches) - {p.name for p in folders}
        if unknown:
            raise ValueError(f"no branch folder(s) {sorted(unknown)} in {out}")
        folders = [p for p in folders if p.name in branches]
    wanted = None if Ca is None else np.asarray(Ca, dtype=float)
    found = set()
    files = []
    for p in folders:
        fs = sorted(p.glob("Ca_*.npz"), key=lambda f: float(f.stem[3:]))
        if wanted is None:
            picked = fs[::every]
            if fs and fs[-1] not in picked:
                picked.append(fs[-1])
        else:
            picked = []
            for f in fs:
                hit = np.flatnonzero(np.isclose(float(f.stem[3:]), wanted, rtol=1e-9, atol=0))
                if hit.size:
                    picked.append(f)
                    found.update(hit.tolist())
        files += picked
    if wanted is not None:
        missing = [f"{c:g}" for i, c in enumerate(wanted) if i not in found]
        if missing:
            raise FileNotFoundError(f"{out}: no state at Ca = {', '.join(missing)} in the "
                                    "branch folders picked")
    if not files:
        raise FileNotFoundError(f"{out}: no states (Ca_*.npz) in its branch folders")
    return files


def _same_sigma(old, new) -> bool:
    old_none = old is None or (isinstance(old, float) and np.isnan(old))
    return old_none if new is None else (not old_none and float(old) == float(new))


def _frame(rows):
    import pandas as pd

    df = pd.DataFrame(rows)
    if len(df):
        df = df.sort_values(["law", "C", "Ca"]).reset_index(drop=True)
    return df


MERGED = ("growth_rate_G", "stable", "rightmost_im")


def merge_stability(data, table, out):
    """The steady-state table ``data`` (from :func:`capscale.sweep.collect`
    on the folder ``out``) with the stability columns MERGED of the table
    file ``table``, joined by state file; a state whose file changed since its
    stability was computed (other hash) gets NaN."""
    import pandas as pd

    s = pd.read_parquet(table)
    current = {f: file_hash(Path(out) / f) for f in data["file"]}
    s = s[[current.get(f) == h for f, h in zip(s["file"], s["hash"], strict=True)]]
    merged = data.drop(columns=[c for c in MERGED if c in data.columns])
    merged = merged.merge(s[["file", *MERGED]], on="file", how="left")
    merged["stable"] = merged["stable"].astype("boolean")
    return merged
