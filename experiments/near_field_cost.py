"""What one single-layer evaluation costs, and what the polar rule's orders buy.

    NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python experiments/near_field_cost.py \\
        data/states/skalak_C5/Ca_4.75000.npz data/states/skalak_C1/Ca_8.00000.npz

For each state, on its own mesh and quadrature rule: the seconds of the dense
operator (single_layer_matrix) against one matrix-free product with the same
plan (single_layer_apply), and then the velocity of the membrane load with the
polar rule's radial and angular orders set apart (the solver uses one order,
``q``, for both), each against a reference rule two levels finer (polar order
+15, upsampled order +10): the max error relative to max|u| and the cost
relative to the rule as it is.  Also the rule without the anisotropic angular
pieces.  Timings are single runs: on a busy machine read the ratios only.
"""
import sys
import time
from dataclasses import replace

import numpy as np

import capscale
from capscale.solver import stokes
from capscale.solver.kernels import far_field_apply, near_field_apply
from capscale.solver.spectral import gauss
from capscale.solver.steady import Problem


def apply_with_orders(mesh, x, f, plan, radial=None, angular=None):
    """single_layer_apply with the polar rule's radial and angular Gauss
    orders given apart (None: the plan's q)."""
    xe, t1, t2, J = stokes._element_fields(mesh, x)
    fe = np.ascontiguousarray(mesh.gather(f))
    u = np.zeros((mesh.n_nodes, 3))
    far_field_apply(x, xe, J, fe, mesh.wq, plan.excl, mesh.images, u)
    gr, wr = (np.asarray(a) for a in gauss(radial or plan.q))
    ga, wa = (np.asarray(a) for a in gauss(angular or plan.q))
    Lq, Xq, Wq = stokes._upsampled_rule(mesh, xe, plan)
    fq = (np.ascontiguousarray(np.einsum("pk,ql,eklc->epqc", Lq, Lq, fe)) if Xq.shape[1] > 1
          else np.zeros((1, 1, 1, 3)))
    F = np.ascontiguousarray(np.concatenate([xe, t1, t2, fe], axis=-1))
    FT = np.ascontiguousarray(F.transpose(0, 2, 1, 3))
    near_field_apply(x, F, FT, mesh.xi, mesh.bw, plan.rows, plan.offsets, mesh.images,
                     gr, wr, ga, wa, Xq, Wq, fq, u, float(plan.rule.aniso),
                     *stokes._subdivided_rule(plan))
    return u


def timed(fn, *args):
    t = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t


def study(path):
    st = capscale.load(path)
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
    mesh, x, rule = prob.mesh, np.ascontiguousarray(st.x), prob.rule
    n, f = mesh.n, prob.traction(st.x)
    q = rule.polar_order(n)
    plan = stokes.plan_single_layer(mesh, x, rule)
    apply_with_orders(mesh, x, f, plan)   # compile
    _, t_matrix = timed(lambda: stokes.single_layer_matrix(mesh, x, plan))
    u0, t0 = timed(lambda: apply_with_orders(mesh, x, f, plan))
    print(f"{path}: {mesh.n_nodes} nodes, rule {rule}\n"
          f"  dense operator {t_matrix:.1f} s, one product {t0:.1f} s "
          f"(ratio {t_matrix / t0:.2f})", flush=True)
    fine = stokes.plan_single_layer(mesh, x, replace(rule, q=q + 15,
                                                     q_up=rule.upsampled_order(n) + 10))
    ref = apply_with_orders(mesh, x, f, fine)
    scale = np.abs(ref).max()
    print(f"  radial/angular {q}/{q} (as is): error {np.abs(u0 - ref).max() / scale:.2e}")
    for radial, angular in ((q - 5, q), (q - 10, q), (q, q - 5), (q, q - 10)):
        u, t = timed(apply_with_orders, mesh, x, f, plan, radial, angular)
        print(f"  radial/angular {radial}/{angular}: error {np.abs(u - ref).max() / scale:.2e}, "
              f"cost {t / t0:.2f}", flush=True)
    if rule.aniso:
        iso = stokes.plan_single_layer(mesh, x, replace(rule, aniso=0.0))
        u, t = timed(lambda: apply_with_orders(mesh, x, f, iso))
        print(f"  without anisotropic pieces: error {np.abs(u - ref).max() / scale:.2e}, "
              f"cost {t / t0:.2f}", flush=True)


if __name__ == "__main__":
    for p in sys.argv[1:] or ["data/states/skalak_C5/Ca_4.75000.npz"]:
        study(p)
