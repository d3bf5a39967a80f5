"""Edge curvature two ways: the spectral second derivative at the tip node
(what `measure` reports as C_xy, C_xz on numerics 0.2) against the even fit
of the same section curve over |u| < window / C (u the coordinate across the
tip; capscale.analysis.measure.edge_curvature, what 0.3 reports), for
several windows, at several resolutions.  If the two disagree, the point
value is dominated by the interpolant's behaviour at the element corner
rather than by the shape (studies/edge_curvature.py tabulates it for the
dataset).

    NUMBA_NUM_THREADS=2 python experiments/edge_curvature_fit.py \\
        data/states/skalak_C1/Ca_3.00000.npz --resolutions auto auto:12,0.5,30
"""
import argparse

import capscale
from capscale.analysis.measure import edge_curvature, section_curvature


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("state")
    ap.add_argument("--resolutions", nargs="+", required=True)
    ap.add_argument("--window", type=float, nargs="+", default=[0.125, 0.25, 0.5],
                    help="half-widths of the fit in radii of curvature")
    a = ap.parse_args()
    st0 = capscale.load(a.state)
    print("resolution  C_xy(point) " + " ".join(f"C_xy(w={w:g})" for w in a.window)
          + "  C_xz(point) " + " ".join(f"C_xz(w={w:g})" for w in a.window))
    for r in a.resolutions:
        st = capscale.solve(st0.law, st0.C, st0.Ca, resolution=r, initial=st0)
        if not st.converged:
            print(r, "not converged:", st.reason)
            continue
        tip = st.mesh.node_of("tip")
        pxy, pxz = (section_curvature(st.mesh, st.x, tip, pa) for pa in (2, 1))
        fxy = [edge_curvature(st.mesh, st.x, tip, 2, window=w) for w in a.window]
        fxz = [edge_curvature(st.mesh, st.x, tip, 1, window=w) for w in a.window]
        print(f"{r:10s}  {pxy:11.2f} " + " ".join(f"{v:11.2f}" for v in fxy)
              + f"  {pxz:11.3f} " + " ".join(f"{v:11.3f}" for v in fxz), flush=True)


if __name__ == "__main__":
    main()
