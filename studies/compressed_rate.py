"""How the growth rate of a compressed bending-free state depends on the mesh.

A membrane without bending stiffness under a compressive tension tau < 0 is
ill-posed: a flat one between two fluids of viscosity mu has normal modes that
grow at |tau| k / (4 mu), faster the shorter the wavelength.  A discretised
membrane then grows fastest at its shortest resolvable wavelength, so the
rightmost eigenvalue of a compressed steady state should scale like 1/h with
the node spacing h and never converge.

For each case (law, C, Ca) the steady state is solved on fixed meshes of
rising polynomial order (one element per face, the pole remap ``tip``); each
row holds the rightmost octant eigenvalue, the smallest node spacing, the most
compressive principal tension and the wavelength that |tau| k / 4 gives for
that rate, in node spacings.

    NUMBA_NUM_THREADS=1 python studies/compressed_rate.py \\
        --cases skalak:-0.25:0.005 skalak:1:0.05 --orders 6 8 10 12 14 \\
        --parquet data/compressed_rate.parquet

The table is merged by (law, C, Ca, order): re-running a case replaces its rows.
"""
import argparse
import time

import numpy as np
from convergence_study import write   # studies/ is on the path as a script

import capscale
from capscale.analysis.measure import measure
from capscale.solver.newton import node_spacing
from capscale.solver.stability import leading_modes


def solved_spectrum(law, C, Ca, res, k, initial=None):
    """The steady state on the mesh ``res``, its k rightmost octant eigenpairs, its
    measurements, its smallest node spacing and the seconds of the solve and of the
    eigen solve.  RuntimeError when the state does not converge."""
    t0 = time.perf_counter()
    st = capscale.solve(law, C, Ca, resolution=res, initial=initial)
    if not st.converged:
        raise RuntimeError(f"{law} C={C} Ca={Ca} at {res}: {st.reason}")
    t1 = time.perf_counter()
    modes = leading_modes(st, k=k)
    t2 = time.perf_counter()
    return st, modes, measure(st), node_spacing(st.mesh, np.asarray(st.x, float)), t1 - t0, t2 - t1


def rate_row(law, C, Ca, order, tip, k=2, initial=None) -> tuple[dict, object]:
    """The row of one case at one order, and its state (the next order's start)."""
    res = f"{order},1,{tip:g}"
    st, modes, m, h, solve_seconds, stability_seconds = solved_spectrum(law, C, Ca, res, k,
                                                                        initial)
    x = np.asarray(st.x, dtype=float)
    sigma = float(modes.eigenvalues[0].real)
    tau = float(m.tau_min)
    # |tau| k / 4 = sigma  ->  k = 4 sigma / |tau|, wavelength 2 pi / k
    wavelength = 2 * np.pi * abs(tau) / (4 * sigma) if sigma > 0 and tau < 0 else np.nan
    return dict(law=st.law, C=st.C, Ca=st.Ca, order=order, resolution=res,
                nodes=int(x.shape[0]), node_spacing=h, tau_W_y=float(m.tau_W_y),
                tau_min=tau, Lc=float(m.Lc), rate=sigma, rate_G=sigma / Ca,
                rate_imag=float(modes.eigenvalues[0].imag),
                eigen_residual=float(modes.residuals[0]), wavelength=wavelength,
                wavelength_over_h=wavelength / h, products=int(modes.matvecs),
                residual=float(st.residual), solve_seconds=solve_seconds,
                stability_seconds=stability_seconds, version=capscale.__version__), st


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", nargs="+", required=True, help="law:C:Ca, e.g. skalak:1:0.05")
    ap.add_argument("--orders", nargs="+", type=int, default=[6, 8, 10, 12, 14])
    ap.add_argument("--tip", type=float, default=4.0)
    ap.add_argument("--k", type=int, default=2)
    ap.add_argument("--parquet", required=True)
    args = ap.parse_args()
    for case in args.cases:
        law, C, Ca = case.split(":")
        st = None
        for order in sorted(args.orders):
            try:
                row, st = rate_row(law, float(C), float(Ca), order, args.tip, args.k, st)
            except RuntimeError as exc:      # no steady state on this mesh: say so, go on
                print(f"{case} order {order}: {exc}", flush=True)
                continue
            print(f"{case} order {order:2d}: {row['nodes']} nodes, h {row['node_spacing']:.4f}, "
                  f"tau_min {row['tau_min']:+.5f}, rate {row['rate']:+.4f} "
                  f"({row['rate_G']:+.2f} G), wavelength {row['wavelength_over_h']:.2f} h",
                  flush=True)
            write([row], args.parquet, True, key=("law", "C", "Ca", "order"))


if __name__ == "__main__":
    main()
