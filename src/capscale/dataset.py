"""The committed dataset: the steady-state table and the state files.

``make data`` writes ``data/steady_states.parquet`` (one row per steady
state, all measurements and provenance), ``data/failures.csv`` and the states
``data/states/<branch>/Ca_<Ca>.npz``.  Functions here only read them.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

PAPER_BRANCHES = [("skalak", 0.1), ("skalak", 0.5), ("skalak", 1.0), ("skalak", 5.0),
                  ("neo-hookean", 0.0)]


class DatasetError(FileNotFoundError):
    """The dataset is missing or incomplete."""


def data_dir(path=None) -> Path:
    """The dataset folder: ``path``, $CAPSCALE_DATA, or the repository's data/."""
    if path is not None:
        return Path(path)
    if os.environ.get("CAPSCALE_DATA"):
        return Path(os.environ["CAPSCALE_DATA"])
    return Path(__file__).resolve().parents[2] / "data"


def load_table(path=None):
    """The steady-state table (pandas DataFrame)."""
    import pandas as pd

    f = data_dir(path) / "steady_states.parquet"
    if not f.is_file():
        raise DatasetError(f"{f}: no dataset (run `make data`)")
    return pd.read_parquet(f)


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
    return "NH" if law == "neo-hookean" else f"C = {C:g}"


def state_of(table, law: str, C: float, Ca: float | None = None, path=None):
    """Load the state of branch (law, C) at Ca (nearest on the branch; the
    highest Ca when ``Ca`` is None)."""
    from .solver.state import State

    sel = table["law"] == law
    if law == "skalak":
        sel &= np.isclose(table["C"], C)
    rows = table[sel]
    if rows.empty:
        raise DatasetError(f"no steady states of {label(law, C)} in the dataset")
    i = rows["Ca"].idxmax() if Ca is None else (rows["Ca"] - Ca).abs().idxmin()
    return State.load(data_dir(path) / "states" / rows.loc[i, "file"])
