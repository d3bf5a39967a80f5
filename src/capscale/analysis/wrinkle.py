"""The compressed membrane's grid-scale mode, told apart from the shape's modes.

A bending-free membrane under compression tau < 0 has a mode that grows like the
flat membrane's |tau| k / (4 mu), with k set by the mesh (k h ~ 2 at the top
point; book/dynamics.md).  Its eigenvalue moves with the mesh; the eigenvalues
of the smooth shape modes do not.  When a state's spectrum is computed on
several meshes, the mesh's mode on one of them is therefore the largest of its
eigenvalues that none of the other meshes has.
"""
import numpy as np
import pandas as pd

SHARED = 1e-4
"""Two eigenvalues (Gs/(mu a)) within this of each other are the same mode of
the shape.  Measured in data/verdict_change.parquet: at a tensed state, where
every computed mode is the shape's, the meshes agree to 2e-5 or better, while
the mesh's mode moves by 4e-3 or more from one order to the next; a smooth mode
and the mesh's may still come within 1e-3 of each other (C = 0, Ca = 0.565)."""


def unshared(eigenvalues, others, shared: float = SHARED) -> np.ndarray:
    """Bool mask over ``eigenvalues`` (real parts): those within ``shared`` of
    none of the eigenvalues of the other meshes (``others``: a list of arrays)
    and above the smallest of those.  Below it the other meshes computed
    nothing, so an eigenvalue there may be one they did not reach rather than
    one they lack (the rightmost few are computed on each mesh)."""
    e = np.asarray(eigenvalues, dtype=float)
    other = np.concatenate([np.asarray(o, dtype=float) for o in others])
    return (nearest_distance(e, other) > shared) & (e > other.min())


def nearest_distance(eigenvalues, other) -> np.ndarray:
    """The distance of each of ``eigenvalues`` to the nearest of ``other``."""
    e, o = np.asarray(eigenvalues, dtype=float), np.asarray(other, dtype=float)
    return np.abs(e[:, None] - o[None, :]).min(axis=1)


def mesh_mode_rate(eigenvalues, others, shared: float = SHARED) -> float:
    """The largest of ``eigenvalues`` that the other meshes lack
    (:func:`unshared`); NaN if there is none."""
    e = np.asarray(eigenvalues, dtype=float)
    own = e[unshared(e, others, shared)]
    return float(own.max()) if own.size else np.nan


def mesh_mode_rates(table: pd.DataFrame, shared: float = SHARED) -> pd.Series:
    """For each row of a table of spectra (columns law, C, Ca, order and
    eigenvalues_re, the rightmost few), the rate of the mesh's own mode: NaN
    where the state is computed on only one mesh, or where every eigenvalue
    is shared with another mesh."""
    T = table.reset_index(drop=True)      # by position: the index may repeat labels
    out = np.full(len(T), np.nan)
    for _, g in T.groupby(["law", "C", "Ca"]):
        for i in g.index:
            others = [g.at[j, "eigenvalues_re"] for j in g.index if j != i]
            if others:
                out[i] = mesh_mode_rate(g.at[i, "eigenvalues_re"], others, shared)
    return pd.Series(out, index=table.index, name="mesh_mode_rate")


def mesh_mode_lines(table: pd.DataFrame, min_states: int = 3) -> pd.DataFrame:
    """The line sigma = s |tau_min| - b through the mesh's mode at the compressed
    states (tau_min < 0) of each branch on each mesh (C, resolution; the column
    order is kept) with at least ``min_states`` of them
    (least squares), read as the flat membrane's |tau| k / (4 mu): k = 4 s, the
    threshold tau_c = b / s, and both against h_top, the median node spacing at
    the top point (column top_spacing).  ``departure`` is the largest distance
    of a state from its line, ``largest`` the largest |sigma| it fits."""
    T = table.assign(wave=mesh_mode_rates(table))
    rows = []
    compressed = T[T["tau_min"] < 0].dropna(subset=["wave"])
    for (law, C, res), g in compressed.groupby(["law", "C", "resolution"]):
        if len(g) < min_states:
            continue
        x, y = g["tau_min"].abs().to_numpy(), g["wave"].to_numpy()
        s, c = np.polyfit(x, y, 1)
        h = float(g["top_spacing"].median())
        rows.append(dict(law=law, C=C, resolution=res, order=int(g["order"].iloc[0]),
                         states=len(g), h_top=h, s=s, b=-c, k=4 * s,
                         kh=4 * s * h, tau_c=-c / s, tau_c_h=-c / s / h,
                         departure=float(np.abs(y - (s * x + c)).max()),
                         largest=float(np.abs(y).max())))
    return pd.DataFrame(rows)
