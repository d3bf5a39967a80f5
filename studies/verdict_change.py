"""Where a branch changes stability, on several meshes: either side of tau_W^y = 0.

On the branches whose lowest states are compressed at the top point
(tau_W^y < 0), the stability table (make stability) turns from growing to
decaying between the last compressed dataset state and the first tensed one.
If the growing mode is the compressed membrane's own (rate ~ |tau| k / (4 mu),
cut off at the mesh scale: studies/compressed_rate.py), the rate rises on the
compressed side as the mesh is refined, while on the tensed side the decay rate
is a property of the shape and the meshes agree.  Measured (book/dynamics.md),
on orders 8 to 14: on each mesh the eigenvalues of the compressed states' mesh
mode (analysis/wrinkle.py) are one line, s |tau_min| - b, with 4 s h_top = 2.04
(h_top the node spacing at the top point) and b the branch's, so the turn sits
at a small compression b/s ~ h_top, which goes to tau_min = 0 as the mesh is
refined; at a fixed order on smaller elements at the top (make verdict-change-h)
the threshold falls in proportion to h_top too: the spacing sets it, not the order.

Each case is ``law:C:Ca1,Ca2,...``.  Each state is solved from the dataset
state of the branch nearest in Ca, on that state's mesh with its polynomial
order replaced by each of ``--orders`` (the tip rings and rim strips kept),
and with ``--mesh`` the other resolution fields changed as well: 2 x 2
elements a quarter face graded towards the top point, say, which refines the
spacing there at a fixed order (``nsub=2,tip=16,grade=2,layers=0,rim=0``).
A row holds the rightmost octant eigenvalue (k of them computed), tau_W^y,
tau_min, the smallest node spacing (at the tip), the node spacing at the top
point (where the compressed membrane wrinkles) and the work.

    NUMBA_NUM_THREADS=1 python studies/verdict_change.py \\
        --cases skalak:0.1:0.375,0.3775,0.38,0.385,0.4,0.5 --orders 8 10 12 14 \\
        --parquet data/verdict_change.parquet

The same rows serve ``make ring-mode`` (data/ring_mode.parquet): C = 300, tensed,
on the dataset's one-tip-ring mesh and on the mesh without the ring
(``--mesh layers=0``), where the ring mesh alone has a growing mode
(analysis/ring_mode.py).

The table is merged by (law, C, Ca, resolution); runs on different meshes may
write to it at once.  ``--backfill`` adds the top point's node spacing to rows that
lack it, by solving their states again (seconds to minutes each; no eigen solve).
"""
import argparse
import dataclasses

import numpy as np
from compressed_rate import solved_spectrum   # studies/ is on the path as a script
from convergence_study import write

import capscale
from capscale.dataset import data_dir, load_table, select_branch


KEY = ("law", "C", "Ca", "resolution")
"""A row is one state on one mesh."""


def nearest_state(law, C, Ca) -> str:
    """The dataset's state file (relative to data/states) of the branch (law, C)
    nearest to Ca."""
    b = select_branch(load_table(), law, C)
    if b.empty:
        raise ValueError(f"no dataset branch {law} C={C}")
    return b.loc[(b["Ca"] - Ca).abs().idxmin(), "file"]


def top_spacing(x) -> float:
    """The distance from the top point (the node of largest y) to its nearest
    neighbour: the node spacing where a compressed top wrinkles."""
    x = np.asarray(x, dtype=float)
    d = np.linalg.norm(x - x[np.argmax(x[:, 1])], axis=1)
    return float(np.sort(d)[1])


def mesh_changes(text: str) -> dict:
    """``"nsub=2,tip=16,grade=2,layers=0,rim=0"`` as Resolution field values."""
    fields = [f.name for f in dataclasses.fields(capscale.Resolution) if f.name != "order"]
    out = {}
    for item in filter(None, (t.strip() for t in text.split(","))):
        name, _, value = item.partition("=")
        if name not in fields:
            raise ValueError(f"--mesh: {name!r} is not a resolution field other than order "
                             f"({', '.join(fields)})")
        try:
            out[name] = int(value) if name in ("nsub", "layers", "rim") else float(value)
        except ValueError:
            raise ValueError(f"--mesh: {item!r} needs a number") from None
    return out


def study_mesh(law, C, Ca, order, changes=None):
    """The start (the dataset state nearest in Ca), its file and the resolution
    string of its mesh at the polynomial order ``order``, with the other
    resolution fields in ``changes`` (a dict) replaced."""
    start_file = nearest_state(law, C, Ca)
    start = capscale.load(data_dir() / "states" / start_file)
    res = dataclasses.replace(start.resolution, order=order, **(changes or {}))
    return start, start_file, ",".join(f"{v:g}" for v in res.as_tuple())


def verdict_row(law, C, Ca, order, k=4, changes=None) -> dict:
    """The row of one state on one mesh."""
    start, start_file, res = study_mesh(law, C, Ca, order, changes)
    st, modes, m, h, solve_seconds, stability_seconds = solved_spectrum(law, C, Ca, res, k,
                                                                        start)
    x = np.asarray(st.x, dtype=float)
    lam = modes.eigenvalues[0]
    return dict(law=st.law, C=st.C, Ca=st.Ca, order=order, resolution=res,
                start=start_file,
                nodes=int(x.shape[0]), node_spacing=h, top_spacing=top_spacing(x),
                tau_W_y=float(m.tau_W_y), tau_min=float(m.tau_min), Lc=float(m.Lc),
                rate=float(lam.real), rate_G=float(lam.real) / Ca, rate_imag=float(lam.imag),
                eigenvalues_re=[float(v.real) for v in modes.eigenvalues],
                eigen_residual=float(modes.residuals[0]), products=int(modes.matvecs),
                residual=float(st.residual), solve_seconds=solve_seconds,
                stability_seconds=stability_seconds, version=capscale.__version__)


def backfill(path):
    """Add top_spacing to the rows of the table that lack it, from their states
    solved again as verdict_row solves them (each row merged back on its own)."""
    import pandas as pd

    V = pd.read_parquet(path)
    if "top_spacing" not in V:
        V["top_spacing"] = np.nan
    for _, r in V[V["top_spacing"].isna()].iterrows():
        start, _, res = study_mesh(r.law, r.C, r.Ca, int(r.order))   # the older rows' meshes
        assert res == r.resolution, (res, r.resolution)
        st = capscale.solve(r.law, r.C, r.Ca, resolution=res, initial=start)
        if not st.converged:
            raise RuntimeError(f"{r.law} C={r.C} Ca={r.Ca} at {res}: {st.reason}")
        r["top_spacing"] = top_spacing(st.x)
        print(f"{r.law} C={r.C} Ca={r.Ca:g} order {r.order}: top spacing "
              f"{r.top_spacing:.5f}", flush=True)
        write([r.to_dict()], path, True, key=KEY)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", nargs="+", default=[],
                    help="law:C:Ca1,Ca2,..., e.g. skalak:0.1:0.375,0.4")
    ap.add_argument("--orders", nargs="+", type=int, default=[10, 12])
    ap.add_argument("--k", type=int, default=4)
    ap.add_argument("--mesh", default="",
                    help="resolution fields other than the order to change from the "
                         "dataset state's, e.g. nsub=2,tip=16,grade=2,layers=0,rim=0")
    ap.add_argument("--parquet", required=True)
    ap.add_argument("--backfill", action="store_true",
                    help="add the top point's node spacing to the rows that lack it")
    args = ap.parse_args()
    changes = mesh_changes(args.mesh)
    if args.backfill:
        backfill(args.parquet)
    for case in args.cases:
        law, C, Cas = case.split(":")
        for Ca in (float(v) for v in Cas.split(",")):
            for order in args.orders:
                try:
                    row = verdict_row(law, float(C), Ca, order, args.k, changes)
                except RuntimeError as exc:      # no steady state on this mesh: say so
                    print(f"{case} Ca {Ca} order {order}: {exc}", flush=True)
                    continue
                print(f"{law} C={C} Ca={Ca:g} {row['resolution']}: tau_W^y {row['tau_W_y']:+.5f}, "
                      f"tau_min {row['tau_min']:+.5f}, rate {row['rate_G']:+.4f} G "
                      f"({row['stability_seconds']:.0f} s)", flush=True)
                write([row], args.parquet, True, key=KEY)


if __name__ == "__main__":
    main()
