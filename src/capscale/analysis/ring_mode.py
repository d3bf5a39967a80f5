"""A mode of the tip rings: one state's spectrum with and without them.

The dataset's meshes add geometric rings of elements round the +x tip as the
edge sharpens (solver/geometry.tip_layers).  The steady state on a ring mesh is
the one without rings to the solver's tolerance.  Its spectrum need not be: at
the hard capsule C = 300 from Ca 19.5 on, the dataset's ring mesh (ratio 0.2)
has one eigenvalue more than the mesh without rings, a growing one, whose mode
lives on the ring's two elements, is tangential and alternates from node to
node (book/dynamics.md); a ring of ratio 0.1 has three.  The ring's own
eigenvalues are those the ring-free mesh does not have, within the range it
computed (analysis/wrinkle.unshared, as for the compressed membrane's mode,
but against one reference mesh and with a tolerance relative to its spectrum).
"""
import numpy as np
import pandas as pd

from ..solver.geometry import Resolution
from .wrinkle import unshared

SHARED_RELATIVE = 1e-3
"""Two eigenvalues of one state on two meshes within this fraction of the
largest |eigenvalue| are one mode of the shape (measured at C = 300, order 10:
the shape's modes agree to <= 7e-5 relative between the meshes, orders 8-12,
the ring's mode is O(1) away from every one of them)."""


def has_rings(resolution: str) -> bool:
    """Whether the mesh of a resolution string has tip rings."""
    return Resolution.parse(resolution).layers > 0


def ring_mode_rows(table: pd.DataFrame) -> pd.DataFrame:
    """One row per state (law, C, Ca) and mesh with tip rings in ``table`` (the
    rows of studies/verdict_change.py), compared with the same state on the
    mesh without rings (``plain_resolution``, of order ``plain_order``):
    ``ring_mode`` the largest eigenvalue the ring-free mesh does not have above
    its smallest computed one (NaN if there is none), ``ring_modes`` how many
    there are, ``rate`` the rightmost, ``plain``
    the ring-free mesh's rightmost, ``shape_gap`` the largest relative distance
    of the ring mesh's other eigenvalues from the ring-free mesh's, and
    ``Lc_gap`` the relative difference of L_c; ``layers``, ``ratio`` and ``key``
    (:attr:`Resolution.key`, the stability table's resolution column) are the
    ring mesh's."""
    table = table.reset_index(drop=True)      # by position: labels may repeat
    mesh = table["resolution"].map(Resolution.parse)
    rings = mesh.map(lambda m: m.layers > 0)
    out = []
    for state, g in table.groupby(["law", "C", "Ca"]):
        on_rings = rings[g.index]
        plain = g[~on_rings]
        if len(plain) != 1:
            raise ValueError(f"{state}: {len(plain)} meshes without rings (need one)")
        p = plain.iloc[0]
        ref = np.asarray(p["eigenvalues_re"], dtype=float)
        scale = np.abs(ref).max()
        for r in g[on_rings].itertuples():
            eig = np.sort(np.asarray(r.eigenvalues_re, dtype=float))[::-1]
            apart = unshared(eig, [ref], SHARED_RELATIVE * scale)
            dist = np.abs(eig[:, None] - ref[None, :]).min(axis=1)   # to the nearest shared
            own = float(eig[apart].max()) if apart.any() else np.nan
            m = mesh[r.Index]
            out.append(dict(law=state[0], C=state[1], Ca=state[2], resolution=r.resolution,
                            key=m.key, order=int(r.order), layers=m.layers, ratio=m.ratio,
                            plain_resolution=p["resolution"], plain_order=int(p["order"]),
                            tau_min=r.tau_min, Lc=r.Lc, rate=float(eig[0]), ring_mode=own,
                            ring_modes=int(apart.sum()), plain=float(ref.max()),
                            shape_gap=float(dist[~apart].max(initial=0.0) / scale),
                            Lc_gap=abs(r.Lc / p["Lc"] - 1.0)))
    return pd.DataFrame(out)
