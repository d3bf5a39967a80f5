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
from .wrinkle import nearest_distance, unshared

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
            dist = nearest_distance(eig, ref)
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


def load_term_rows(mechanism: pd.DataFrame, ring_modes: pd.DataFrame) -> pd.DataFrame:
    """The rows of data/ring_mechanism.parquet (studies/ring_mechanism.py) with
    what they say of the load term -A K/8pi, each mesh against the one without
    rings: ``load_own`` how many of its eigenvalues that mesh lacks (unshared,
    SHARED_RELATIVE of its largest |eigenvalue|), ``load_top`` the largest of
    them (NaN if none), ``load_top_ring`` that mode's share on the rings' nodes,
    ``load_own_ring_min`` the smallest share of any of them, ``fine_near`` and
    ``Ksym_near`` the eigenvalues nearest load_top with A on the finer rule and
    with K's skew part dropped; with ``ring_modes`` the count of J's own modes
    from :func:`ring_mode_rows` of the table ``ring_modes`` (0 without) and the
    mesh's ``layers`` and ``ratio``."""
    own_J = ring_mode_rows(ring_modes)
    own_J = own_J[own_J["order"] == own_J["plain_order"]].set_index(["Ca", "key"])["ring_modes"]
    plain = mechanism[mechanism["ring_share"] == 0]
    if len(plain) != 1:
        raise ValueError(f"{len(plain)} meshes without rings in the mechanism table (need one)")
    ref = np.asarray(plain["load_re"].iloc[0], dtype=float)
    out = []
    for r in mechanism.itertuples():
        load, share = np.asarray(r.load_re, dtype=float), np.asarray(r.load_ring, dtype=float)
        mine = (unshared(load, [ref], SHARED_RELATIVE * np.abs(ref).max()) if r.ring_share
                else np.zeros(load.size, dtype=bool))
        top = float(load[mine].max()) if mine.any() else np.nan
        m = Resolution.parse(r.resolution)
        out.append(dict(ring_modes=int(own_J.get((r.Ca, r.key), 0)), layers=m.layers,
                        ratio=m.ratio, load_own=int(mine.sum()), load_top=top,
                        load_top_ring=float(share[load == top][0]) if mine.any() else np.nan,
                        load_own_ring_min=float(share[mine].min()) if mine.any() else np.nan,
                        fine_near=_nearest(r.load_fine_re, top),
                        Ksym_near=_nearest(r.load_Ksym_re, top)))
    return pd.concat([mechanism.reset_index(drop=True), pd.DataFrame(out)], axis=1)


def _nearest(values, target: float) -> float:
    """The one of ``values`` nearest ``target`` (NaN for a NaN target)."""
    if not np.isfinite(target):
        return np.nan
    v = np.asarray(values, dtype=float)
    return float(v[np.abs(v - target).argmin()])
