"""The two estimators of the edge curvatures against refinement: the node
value (second derivative of the section's element edge at the tip node) and
the even fit over a quarter radius (capscale.analysis.measure.edge_curvature),
each on a dataset state and on its re-solve at the convergence study's finer
discretisation.

    python studies/edge_curvature.py --states data/states \\
        --fine-states build/convergence_states/data --parquet data/edge_curvature.parquet

The fine states are those that ``studies/convergence_dataset.py --save-states``
keeps (``make convergence`` writes them to build/convergence_states/); this
script solves nothing.  One row per (state, curvature): C_xy and C_xz at the
tip, C_yz at the front point, the node and fit values on both discretisations,
and the tip edge's extent across the section in units of the fit's window
(``edge_per_window``: below 1 the element is smaller than a quarter radius).
The rows are merged into ``--parquet`` by (law, C, Ca, quantity): a machine
that holds the fine states of some branches only adds to the table and
keeps the others' rows (``--fresh`` writes the table anew).
"""
import argparse
from pathlib import Path

import numpy as np
from convergence_study import write   # studies/ is on the path as a script

CURVATURES = (("C_xy", "tip", 2), ("C_xz", "tip", 1), ("C_yz", "front", 0))


def edge_per_window(mesh, x, node, plane_axis, kappa):
    """Extent across the section of the point's first element edge, in units
    of the fit's window EDGE_WINDOW / |kappa|."""
    from capscale.analysis.measure import EDGE_WINDOW, _section_chain, section_axes

    ed = _section_chain(mesh, node, plane_axis, max_edges=1)[0]
    _, other = section_axes(x, node, plane_axis)
    return float(np.abs(x[ed, other] - x[node, other]).max() * abs(kappa) / EDGE_WINDOW)


def rows_of(coarse, fine) -> list[dict]:
    from capscale.analysis.measure import edge_curvature, section_curvature

    rows = []
    for name, where, pa in CURVATURES:
        row = dict(law=coarse.law, C=coarse.C, Ca=coarse.Ca, quantity=name,
                   layers=coarse.resolution.layers, fine_layers=fine.resolution.layers,
                   order=coarse.resolution.order, fine_order=fine.resolution.order)
        for lab, st in (("coarse", coarse), ("fine", fine)):
            node = st.mesh.node_of(where)
            row[f"node_{lab}"] = section_curvature(st.mesh, st.x, node, pa)
            row[f"fit_{lab}"] = edge_curvature(st.mesh, st.x, node, pa)
            row[f"edge_per_window_{lab}"] = edge_per_window(st.mesh, st.x, node, pa,
                                                            row[f"fit_{lab}"])
        rows.append(row)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", required=True, help="the dataset's states folder")
    ap.add_argument("--fine-states", required=True,
                    help="the re-solved states, <branch>/Ca_*.npz (convergence_dataset.py "
                    "--save-states)")
    ap.add_argument("--parquet", required=True)
    ap.add_argument("--fresh", action="store_true",
                    help="replace the table instead of merging the rows into it")
    a = ap.parse_args()
    import pandas as pd

    import capscale

    rows = []
    for f in sorted(Path(a.fine_states).glob("*/Ca_*.npz")):
        coarse_f = Path(a.states) / f.parent.name / f.name
        if not coarse_f.is_file():
            continue
        fine, coarse = capscale.load(f), capscale.load(coarse_f)
        if fine.converged and coarse.converged:
            rows += rows_of(coarse, fine)
    if not rows:
        raise SystemExit(f"no pairs of states under {a.fine_states} and {a.states}")
    t = pd.DataFrame(rows)
    for m in ("node", "fit"):
        t[f"{m}_change"] = (t[f"{m}_coarse"] / t[f"{m}_fine"] - 1).abs()
    write(t.to_dict("records"), a.parquet, append=not a.fresh,
          key=("law", "C", "Ca", "quantity"))
    print(t.groupby("quantity")[["node_change", "fit_change"]].agg(["median", "max"]))
    print(f"{len(t)} rows ({len(t) // len(CURVATURES)} states) -> {a.parquet} "
          f"({len(pd.read_parquet(a.parquet))} rows in all)")


if __name__ == "__main__":
    main()
