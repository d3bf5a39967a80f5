"""Discretisation errors from the committed convergence table.

``make convergence`` (studies/convergence_dataset.py) stores every state of
the dataset's paper branches twice: as the dataset has it (resolution label
"dataset", the default tip policy) and re-solved on a finer discretisation
(order 12, tip elements of half the size, polar order 30).  The change of a
measurement between the two is its measured discretisation error in the
dataset.
"""
from __future__ import annotations

import numpy as np

TABLE = "convergence"
COARSE = "dataset"
# the measurements the convergence targets are stated for, in their three groups
# (issue 10: 1e-5 for the lengths and the area, 1 % for the curvatures and the tensions)
GROUPS = {"lengths, area": ("Lc", "Sc", "Wc", "area_ratio"),
          "edge curvatures": ("C_xy", "C_xz"),
          "tensions": ("tau_L_y", "tau_W_y", "tau_L_z", "tau_max")}


def resolution_changes(table, quantities, coarse: str = COARSE, fine: str | None = None,
                       strict: bool = False):
    """One row per (law, C, Ca) with columns ``<q>_err`` = |q(coarse) - q(fine)|
    and ``<q>_rel`` = that over |q(fine)|, rows told apart by their
    ``resolution`` label (``fine``: the one other label of the table).  A
    state lacking one of the two, or whose fine solve failed, is left out, or
    with ``strict`` is an error."""
    import pandas as pd

    labels = sorted(set(table["resolution"]) - {coarse})
    if fine is None:
        if len(labels) != 1:
            raise ValueError(f"the table has resolutions {labels} besides {coarse!r}: "
                             "say which is the fine one")
        fine = labels[0]
    rows = []
    for (law, C, Ca), g in table.groupby(["law", "C", "Ca"]):
        a, b = g[g["resolution"] == coarse], g[g["resolution"] == fine]
        ok = len(a) == 1 and len(b) == 1 and bool(b["converged"].iloc[0])
        if not ok:
            if strict:
                raise ValueError(f"{law} C={C} Ca={Ca}: not one converged state each at "
                                 f"{coarse!r} and {fine!r}")
            continue
        row = dict(law=law, C=C, Ca=Ca)
        for q in quantities:
            va, vb = float(a[q].iloc[0]), float(b[q].iloc[0])
            row.update({f"{q}_err": abs(va - vb), f"{q}_rel": abs(va / vb - 1)})
        rows.append(row)
    return pd.DataFrame(rows)


def load_changes(quantities, data=None, strict: bool = False):
    """``resolution_changes`` of the committed table (empty when there is none)."""
    import pandas as pd

    from ..dataset import data_dir

    f = data_dir(data) / f"{TABLE}.parquet"
    if not f.is_file():
        return pd.DataFrame()
    return resolution_changes(pd.read_parquet(f), quantities, strict=strict)


def select(changes, law, C, ca_range=(-np.inf, np.inf)):
    """The rows of one branch within a Ca range."""
    return changes[(changes["law"] == law) & np.isclose(changes["C"], C)
                   & (changes["Ca"] >= ca_range[0] - 1e-9) & (changes["Ca"] <= ca_range[1] + 1e-9)]


def worst_by_group(changes, groups=None):
    """The largest relative change of each group of ``GROUPS`` (or ``groups``)
    over the rows of ``changes`` (``resolution_changes``), as a dict."""
    groups = GROUPS if groups is None else groups
    return {name: float(changes[[f"{q}_rel" for q in qs]].max().max())
            for name, qs in groups.items()}
