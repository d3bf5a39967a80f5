"""The rightmost eigenvalues of the kinematic Jacobian at states whose tip is in
tension and at states whose tip has gone slack, in three stages of accuracy.

    NUMBA_NUM_THREADS=1 python experiments/slack_tip_spectrum.py --max-products 300 \\
        data/states/skalak_C0.5/Ca_8.50000.npz \\
        "data/branch_end_states/skalak_C0.5/auto_curvature=fit,refine_start=1/Ca_9.890625.npz"

For each state (its own mesh and quadrature rule, solver/stability.py):
1. P, the dense approximation of J without the shape derivative of the Stokes
   operator (the Davidson preconditioner): its rightmost eigenvalues;
2. the seed operator (that shape derivative on the Newton Jacobian's cheap
   rule): the Davidson iteration to stability.SEED_TOL or ``--max-products``;
3. the exact central-difference products, from stage 2's Ritz vectors, to
   ``--tol`` or ``--max-products``, whichever comes first.
Each stage's values are printed as it ends (units Gs/(mu a); growth rates in G
are value / Ca), so that a long run can be read while it goes; ``--json``
appends one line per state.  ``capscale stability`` is stage 3 to 1e-7.
"""
import argparse
import json
import time

import numpy as np

import capscale
from capscale.analysis.measure import measure
from capscale.solver import stability as sb
from capscale.solver.stokes import single_layer_matrix


def spectrum(st, k, tol, max_products):
    prob = sb.Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
    x = np.asarray(st.x, dtype=float)
    J, kin = sb.jacobian_operator(prob, x)
    t0 = time.perf_counter()
    A = single_layer_matrix(prob.mesh, x, kin.plan)
    P = sb.DenseSpectrum.of(sb.approximate_jacobian(prob, x, kin, A))
    order = np.argsort(-P.lam.real)[:k]
    lamP = P.lam[order]
    # where the rightmost mode of P lives: the node of its largest displacement,
    # and the share of its norm within 0.05 a of the +x tip
    mode = np.zeros(prob.mesh.n_nodes * 3, dtype=complex)
    mode[kin.free] = P.S[:, order[0]]
    amp = np.linalg.norm(mode.reshape(-1, 3), axis=1)
    near_tip = np.linalg.norm(x - [x[:, 0].max(), 0.0, 0.0], axis=1) < 0.05
    out = dict(P=lamP, P_seconds=time.perf_counter() - t0,
               mode_peak_at=x[np.argmax(amp)].tolist(),
               mode_share_near_tip=float(np.sum(amp[near_tip] ** 2) / np.sum(amp ** 2)),
               node_spacing=float(sb.node_spacing(prob.mesh, x)))
    yield "P", out
    t0 = time.perf_counter()
    seed = sb.seed_operator(prob, x, kin, A)
    vs, V0, ns, rs = sb.davidson_eigenpairs(seed.matvec, P, k, None, sb.SEED_TOL,
                                            max_products=max_products)
    out.update(seed=vs, seed_products=ns, seed_residuals=rs, seed_seconds=time.perf_counter() - t0)
    yield "seed", out
    t0 = time.perf_counter()
    v, _, n, r = sb.davidson_eigenpairs(J.matvec, P, k, None, tol, start=2 * k, V0=V0,
                                        max_products=max_products)
    out.update(exact=v, exact_products=n, exact_residuals=r,
               exact_seconds=time.perf_counter() - t0)
    yield "exact", out


def show(values):
    return " ".join(f"{z.real:+.5f}{z.imag:+.4f}i" for z in values)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("states", nargs="+")
    ap.add_argument("--k", type=int, default=4)
    ap.add_argument("--tol", type=float, default=1e-6)
    ap.add_argument("--max-products", type=int, default=300)
    ap.add_argument("--json", default=None, help="append one line per state to this file")
    ap.add_argument("--only-P", action="store_true", help="stage 1 only (minutes a state)")
    a = ap.parse_args()
    for f in a.states:
        st = capscale.load(f)
        m = measure(st)
        print(f"{f}: C = {st.C:g}, Ca = {st.Ca:g}, tau_W_x = {m.tau_W_x:+.4f}, "
              f"{st.x.shape[0]} nodes", flush=True)
        for stage, out in spectrum(st, a.k, a.tol, a.max_products):
            if stage == "P":
                print(f"  P      ({out['P_seconds']:.0f} s): {show(out['P'])}; rightmost mode "
                      f"peaks at x = {np.round(out['mode_peak_at'], 5).tolist()}, "
                      f"{out['mode_share_near_tip']:.3f} of it within 0.05 a of the tip; "
                      f"node spacing {out['node_spacing']:.2e}", flush=True)
                if a.only_P:
                    break
            elif stage == "seed":
                print(f"  seed   ({out['seed_products']} products, {out['seed_seconds']:.0f} s, "
                      f"residual <= {out['seed_residuals'].max():.1e}): {show(out['seed'])}",
                      flush=True)
            else:
                print(f"  exact  ({out['exact_products']} products, "
                      f"{out['exact_seconds']:.0f} s, residuals "
                      f"{' '.join(f'{e:.1e}' for e in out['exact_residuals'])}): "
                      f"{show(out['exact'])}", flush=True)
        if a.json:
            row = dict(file=f, C=st.C, Ca=st.Ca, tau_W_x=m.tau_W_x, nodes=int(st.x.shape[0]),
                       **{key: ([[z.real, z.imag] for z in val] if isinstance(val, np.ndarray)
                                and np.iscomplexobj(val) else
                                (val.tolist() if isinstance(val, np.ndarray) else val))
                          for key, val in out.items()})
            with open(a.json, "a") as fh:
                fh.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
