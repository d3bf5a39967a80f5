"""The committed dataset: the steady-state table and the state files.

``make data`` writes ``data/steady_states.parquet`` (one row per steady
state, all measurements and provenance), ``data/failures.csv`` and the states
``data/states/<branch>/Ca_<Ca>.npz``.  Functions here only read them.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .analysis.paper import PAPER_BRANCHES  # (re-exported: the paper's branches)
from .solver.laws import get_law

# beyond the paper: the Skalak capsules softer in area than C = 0.1 (issue 10,
# item 3), which the paper could compute only in "very limited" cases (§3)
SOFT_BRANCHES = [("skalak", 0.0), ("skalak", -0.25)]
# the branches drawn as curves in figures 1, 2 and 5-7
FIGURE_BRANCHES = PAPER_BRANCHES + SOFT_BRANCHES


# columns that figures, fits and identification read
REQUIRED_COLUMNS = ("law", "C", "Ca", "Lc", "Sc", "Wc", "area_ratio", "tau_L_y", "tau_W_y",
                    "tau_L_z", "tau_max", "C_xy", "C_xz", "file")


class DatasetError(FileNotFoundError):
    """The dataset is missing or incomplete."""


def data_dir(path=None) -> Path:
    """The dataset folder: ``path``, $CAPSCALE_DATA, or the repository's data/."""
    if path is not None:
        return Path(path)
    if os.environ.get("CAPSCALE_DATA"):
        return Path(os.environ["CAPSCALE_DATA"])
    return Path(__file__).resolve().parents[2] / "data"


# the tables not yet regenerated on the default numerics stay on the set that made them,
# in a folder of that name (data/numerics-0.2/), until `make <target>` writes the new one
OLDER_NUMERICS = ("0.2",)


def data_file(name: str, path=None) -> Path:
    """The table ``name`` of the dataset folder: the folder's own file, or, when it has none
    yet, the one kept from an older numerics set (see :func:`file_numerics`)."""
    root = data_dir(path)
    if (root / name).exists():
        return root / name
    for old in OLDER_NUMERICS:
        if (root / f"numerics-{old}" / name).exists():
            return root / f"numerics-{old}" / name
    return root / name


def file_numerics(f) -> str:
    """The numerics set a table of :func:`data_file` was made on: the older set whose folder
    holds it, else the default."""
    from .solver.numerics import DEFAULT_NUMERICS

    parent = Path(f).parent.name
    return parent.removeprefix("numerics-") if parent.startswith("numerics-") else DEFAULT_NUMERICS


def load_stability(path=None):
    """The stability table (data/stability.parquet) with, for the states it does not hold
    yet, the rows kept from an older numerics set; column ``numerics`` says which set made
    each row.  Empty when there is no stability table at all."""
    import pandas as pd

    root = data_dir(path)
    frames = []
    if (root / "stability.parquet").is_file():
        frames.append(pd.read_parquet(root / "stability.parquet").assign(
            numerics=file_numerics(root / "stability.parquet")))
    for old in OLDER_NUMERICS:
        f = root / f"numerics-{old}" / "stability.parquet"
        if f.is_file():
            frames.append(pd.read_parquet(f).assign(numerics=old))
    if not frames:
        return pd.DataFrame()
    S = pd.concat(frames, ignore_index=True)    # the current row of a state comes first
    S = S.drop_duplicates(["law", "C", "Ca"], keep="first")
    return S.sort_values(["branch", "Ca"], ignore_index=True)


def load_table(path=None):
    """The steady-state table (pandas DataFrame)."""
    import pandas as pd

    f = data_dir(path) / "steady_states.parquet"
    if not f.is_file():
        raise DatasetError(f"{f}: no dataset (run `make data`)")
    try:
        table = pd.read_parquet(f)
    except Exception as exc:  # noqa: BLE001 - any unreadable file is a dataset error
        raise DatasetError(f"{f}: not a readable parquet table ({exc})") from exc
    missing = [c for c in REQUIRED_COLUMNS if c not in table.columns]
    if missing:
        raise DatasetError(f"{f}: missing column(s) {missing}: not a capscale steady-state "
                           "table (regenerate it with `make table`)")
    return table


def load_failures(path=None):
    import pandas as pd

    f = data_dir(path) / "failures.csv"
    if not f.is_file() or f.stat().st_size == 0:
        return pd.DataFrame()
    try:
        return pd.read_csv(f)
    except pd.errors.EmptyDataError:
        return pd.DataFrame()


def label(law: str, C: float) -> str:
    """Legend label of a branch ('C = 0.5', 'NH')."""
    return get_law(law).branch_label(C)


def select_branch(table, law: str, C: float | None = None):
    """The rows of one branch (law, C) of a table, sorted by Ca (possibly
    empty).  The hardness is matched with np.isclose; laws without a hardness
    ignore C."""
    entry = get_law(law)
    sel = table["law"] == entry.name
    if entry.has_hardness:
        sel &= np.isclose(table["C"], C)
    return table[sel].sort_values("Ca")


def _load_study(path, names, what: str, target: str):
    """The tables ``names`` of one committed study, read together; a missing
    one is a DatasetError that names the make target that writes it."""
    import pandas as pd

    files = [data_dir(path) / n for n in names]
    for f in files:
        if not f.is_file():
            raise DatasetError(f"{f}: no {what} (run `make {target}`)")
    return tuple(pd.read_parquet(f) for f in files)


def load_startup(path=None):
    """The start-up study (studies/startup.py, ``make startup``): a table with
    one row per case (law, C, Ca, settling times, tail rate, rightmost
    eigenvalue, costs) and the time series of every case (Gt, D, residual, ...)."""
    return _load_study(path, ("startup.parquet", "startup_series.parquet"), "start-up study",
                       "startup")


def load_folds(path=None, law: str | None = None, C: float | None = None):
    """The fold study (studies/folds.py, ``make folds`` and ``make folds-soft``):
    one row per branch and mesh (Ca*, its error, the measurements nearest the
    fold) and the traced points of every mesh (s, Ca, dCa/ds, Lc, ...); with
    ``law`` (and ``C``), the rows of that branch only."""
    folds, points = _load_study(path, ("folds.parquet", "folds_branch.parquet"), "fold study",
                                "folds")
    if law is None:
        return folds, points
    entry = get_law(law)

    def mine(t):
        keep = t["law"] == entry.name
        return keep & np.isclose(t["C"], C) if entry.has_hardness and C is not None else keep

    folds, points = folds[mine(folds)], points[mine(points)]
    if folds.empty:
        raise DatasetError(f"the fold study has no rows of {label(law, C or 0.0)} "
                           "(run `make folds` or `make folds-soft`)")
    return folds.reset_index(drop=True), points.reset_index(drop=True)


def state_of(table, law: str, C: float, Ca: float | None = None, path=None):
    """Load the state of branch (law, C) at Ca (nearest on the branch; the
    highest Ca when ``Ca`` is None)."""
    from .solver.state import State

    rows = select_branch(table, law, C)
    if rows.empty:
        raise DatasetError(f"no steady states of {label(law, C)} in the dataset")
    i = rows["Ca"].idxmax() if Ca is None else (rows["Ca"] - Ca).abs().idxmin()
    return State.load(data_dir(path) / "states" / rows.loc[i, "file"])
