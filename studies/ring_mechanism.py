"""Which term of the linearisation carries the tip ring's growing mode.

The ring meshes of the hard capsule C = 300 (make ring-mode, analysis/ring_mode.py)
have growing eigenvalues of J that the mesh without rings lacks: one on the
dataset's ring (ratio 0.2), three on a ring of ratio 0.1, none at 0.27 or 0.35.
J = P + D, with P = P_n (Ca E - A K / 8 pi) - k n g^T / (g . n) the dense
approximation of solver/stability.py (the exact stiffness K = d(Delta f)/dx and
the exact single-layer matrix A at the state) and D the shape derivative of the
Stokes operator, which only the difference products carry.  For each mesh this
study solves the state (from the dataset's, as make ring-mode does) and records

* the rightmost eigenvalues of the load term -A K / 8 pi (volume held), with the
  share of each mode's norm on the nodes of the ring's elements
  (geometry.tip_ring_nodes): an eigenvalue the ring-free mesh lacks, living
  on the ring, is the ring's mode in that term; the same with A on a much finer
  quadrature rule (FINE_RULE), with K's skew part (in the a-weighted form)
  dropped, and the largest with A's dropped;
* P's rightmost eigenvalues;
* the eigenvalues of the symmetric parts of diag(a) K (the discrete energy's
  Hessian, a the lumped nodal areas) and of diag(a) A (the single layer's
  dissipation form, a_i G_ij a_j): below zero, the number of each and the
  smallest relative to the largest, and the share of the negative
  eigenvectors' norm on the ring's nodes.  The single layer of the Stokes
  equations dissipates, so its exact form is positive; the same count on the
  finer rule tells a quadrature error from a property of the discretisation
  (collocation at the nodes of stretched elements).

    NUMBA_NUM_THREADS=1 python studies/ring_mechanism.py --Ca 19.5 \\
        --meshes layers=0 layers=1,ratio=0.1 ... --parquet data/ring_mechanism.parquet

(``make ring-mechanism``: seconds per mesh; no eigen solve of J.)
"""
import argparse
import dataclasses

import numpy as np
import scipy.linalg as sla
from convergence_study import write   # studies/ is on the path as a script
from verdict_change import mesh_changes, study_mesh

import capscale
from capscale.solver.geometry import Resolution, tip_ring_nodes
from capscale.solver.problem import Problem
from capscale.solver.stability import approximate_jacobian, jacobian_operator, volume_held
from capscale.solver.stokes import plan_single_layer, single_layer_matrix
from capscale.solver.surface import membrane_stiffness, nodal_areas

KEY = ("law", "C", "Ca", "resolution")
RIGHTMOST = 8       # eigenvalues kept of P and of the load term
# the finer single-layer rule: polar order 40 (default order + 5 = 15 at order 10), 60
# upsampled points per direction, polar and upsampled tiers out to 0.8 and 1.5 element
# diameters (0.2 and 0.6)
FINE_RULE = dict(q=40, q_up=60, near=1.5, polar=0.8)


def negative_part(M: np.ndarray, where: np.ndarray):
    """(count, smallest / largest, share of the norm on ``where``) of the
    negative eigenvalues of the symmetric part of M."""
    w, V = sla.eigh(0.5 * (M + M.T))
    neg = w < 0
    share = float(np.mean(np.sum(V[where][:, neg] ** 2, axis=0))) if neg.any() else np.nan
    return int(neg.sum()), float(w[0] / w[-1]), share


def rightmost(M: np.ndarray, where: np.ndarray, k: int = RIGHTMOST):
    """The k rightmost eigenvalues of M (real parts) and the share of each
    eigenvector's norm on ``where``."""
    w, V = np.linalg.eig(M)
    o = np.argsort(-w.real)[:k]
    V = np.abs(V[:, o]) ** 2
    return [float(v) for v in w[o].real], [float(s) for s in V[where].sum(0) / V.sum(0)]


def mechanism_row(law, C, Ca, order, changes) -> dict:
    start, start_file, res = study_mesh(law, C, Ca, order, changes)
    st = capscale.solve(law, C, Ca, resolution=res, initial=start)
    if not st.converged:
        raise RuntimeError(f"no steady state on {res}: {st.reason}")
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
    x = np.asarray(st.x, dtype=float)
    _, kin = jacobian_operator(prob, x)      # the Kinematics of the stability solver
    free = kin.free
    A = single_layer_matrix(prob.mesh, x, kin.plan)
    P = approximate_jacobian(prob, x, kin, A)
    lam = np.linalg.eigvals(P)
    lam = lam[np.argsort(-lam.real)][:RIGHTMOST]
    K = membrane_stiffness(prob.mesh, prob.ref, x, prob.law, prob.C).toarray()[np.ix_(free, free)]
    A = A[np.ix_(free, free)]
    fine = plan_single_layer(prob.mesh, x, dataclasses.replace(prob.rule, **FINE_RULE))
    Af = single_layer_matrix(prob.mesh, x, fine)[np.ix_(free, free)]
    a = np.repeat(nodal_areas(prob.mesh, x), 3)[free]
    ring = np.repeat(tip_ring_nodes(prob.mesh), 3)[free]
    H, S = a[:, None] * K, a[:, None] * A
    Ks = 0.5 * (H + H.T) / a[:, None]           # K with its a-weighted skew part dropped
    As = 0.5 * (S + S.T) / a[:, None]           # A likewise
    load, load_ring = rightmost(volume_held(prob, x, kin, -A @ K / (8 * np.pi)), ring)
    load_fine, _ = rightmost(volume_held(prob, x, kin, -Af @ K / (8 * np.pi)), ring)
    load_Ksym, _ = rightmost(volume_held(prob, x, kin, -A @ Ks / (8 * np.pi)), ring)
    load_Asym, _ = rightmost(volume_held(prob, x, kin, -As @ K / (8 * np.pi)), ring, 1)
    nK, minK, shareK = negative_part(H, ring)
    nA, minA, shareA = negative_part(S, ring)
    nF, minF, shareF = negative_part(a[:, None] * Af, ring)
    return dict(law=st.law, C=st.C, Ca=st.Ca, order=order, resolution=res,
                key=Resolution.parse(res).key, start=start_file, nodes=prob.mesh.n_nodes,
                ring_share=float(ring.mean()), residual=float(st.residual),
                P_re=[float(v.real) for v in lam], P_im=[float(v.imag) for v in lam],
                load_re=load, load_ring=load_ring, load_fine_re=load_fine,
                load_Ksym_re=load_Ksym, load_Asym_max=load_Asym[0],
                stiffness_negative=nK, stiffness_min=minK, stiffness_ring_share=shareK,
                single_layer_negative=nA, single_layer_min=minA,
                single_layer_ring_share=shareA, fine_rule_negative=nF, fine_rule_min=minF,
                fine_rule_ring_share=shareF, version=capscale.__version__)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="skalak:300", help="law:C")
    ap.add_argument("--Ca", type=float, nargs="+", default=[19.5])
    ap.add_argument("--order", type=int, default=10)
    ap.add_argument("--meshes", nargs="+", default=["layers=0"],
                    help="resolution changes from the dataset state's, one mesh each")
    ap.add_argument("--parquet", required=True)
    args = ap.parse_args()
    law, C = args.case.split(":")
    for Ca in args.Ca:
        for text in args.meshes:
            row = mechanism_row(law, float(C), Ca, args.order, mesh_changes(text))
            print(f"{law} C={C} Ca={Ca:g} {row['resolution']}: load term "
                  f"{np.round(row['load_re'][:4], 3)} (on the ring "
                  f"{np.round(row['load_ring'][:4], 2)}); negative sym(aK) "
                  f"{row['stiffness_negative']}, "
                  f"sym(aA) {row['single_layer_negative']} "
                  f"(on the ring {row['single_layer_ring_share']:.2f}; finer rule "
                  f"{row['fine_rule_negative']})", flush=True)
            write([row], args.parquet, True, key=KEY)


if __name__ == "__main__":
    main()
