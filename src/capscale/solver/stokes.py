"""The single-layer Stokes operator on the imaged octant surface.

For viscosity ratio lambda = 1 the boundary integral equation (eq. 2.1) reduces to

    u(x0) = u_inf(x0) - 1/(8 pi mu) int_S  S(x0 - x) . Delta f(x) dS(x),

(the double layer drops out).  The integral is discretised by collocation at
the GLL nodes with the traction interpolated on each element:

* far pairs (target farther than ``near`` element diameters): the element's
  own GLL rule;
* the target's own elements (singular) and near elements: a polar/Duffy
  split of the parameter square at the target or at its closest point, with a
  sinh-graded radial rule for near targets (kernels.polar_element_integral).

The operator is assembled as a dense matrix A with u_int = A f; the seven image
octants are folded into it, so A maps octant tractions to octant velocities.
"""
from __future__ import annotations

import numpy as np

from .geometry import OctantMesh
from .kernels import (classify_pairs, far_field_apply, far_field_matrix, near_field_apply,
                      near_field_matrix)
from .interpolation import packed_fields
from .projection import second_derivative_fields
from .quadrature import (COL_TARGET, DEFAULT_RULE, PROJECTIONS, TIER_UPSAMPLED, QuadratureRule,
                         SingleLayerPlan, target_offsets)
from .spectral import gauss
from .surface import gauss_surface, tangents


def _element_fields(mesh: OctantMesh, x: np.ndarray):
    xe = np.ascontiguousarray(mesh.gather(x))
    t1, t2 = tangents(mesh, xe)
    J = np.linalg.norm(np.cross(t1, t2), axis=-1)
    return xe, np.ascontiguousarray(t1), np.ascontiguousarray(t2), np.ascontiguousarray(J)


def plan_single_layer(mesh: OctantMesh, x: np.ndarray, rule: QuadratureRule | None = None,
                      images: np.ndarray | None = None, **overrides) -> SingleLayerPlan:
    """Classify all target-element pairs for the current shape ``x`` by the
    tiers of ``rule`` (default: :data:`~capscale.solver.quadrature.DEFAULT_RULE`;
    keywords near, polar, q, q_up override single fields); ``images``: the
    reflections that complete the surface (default: the mesh's own)."""
    rule = rule or DEFAULT_RULE
    images = mesh.images if images is None else images
    if overrides:
        rule = QuadratureRule.from_dict({**rule.__dict__, **overrides})
    F = packed_fields(mesh, x)
    code = PROJECTIONS.index(rule.projection)
    if rule.projection == "newton":
        F = second_derivative_fields(mesh.D, F)
    excl, rows = classify_pairs(np.ascontiguousarray(x), F, mesh.conn, mesh.fixed, images,
                                mesh.xi, mesh.bw, float(rule.near), float(rule.polar), code)
    rows = np.ascontiguousarray(rows[np.argsort(rows[:, COL_TARGET], kind="stable")])
    return SingleLayerPlan(excl, rows, target_offsets(rows, x.shape[0]), rule,
                           rule.polar_order(mesh.n), rule.upsampled_order(mesh.n))


def _upsampled_rule(mesh: OctantMesh, xe, plan: SingleLayerPlan):
    """Lagrange matrix, points and weights of the plan's upsampled Gauss rule
    (dummies when the plan has no such pairs, e.g. the Jacobian's plan)."""
    if plan.has_tier(TIER_UPSAMPLED):
        Lq, Xq, dA = gauss_surface(mesh, xe, plan.q_up)
        Wq = np.linalg.norm(dA, axis=-1)
    else:
        Lq, Xq, Wq = np.zeros((1, mesh.n)), np.zeros((1, 1, 1, 3)), np.zeros((1, 1, 1))
    return np.ascontiguousarray(Lq), np.ascontiguousarray(Xq), np.ascontiguousarray(Wq)


def _subdivided_rule(plan: SingleLayerPlan):
    """(eta, Gauss nodes, weights) of the plan's subdivided rule for the
    near-polar pairs (eta = 0: the polar rule; subdivided.py)."""
    g, w = gauss(plan.rule.subdivided_order())
    return float(plan.rule.subdivide), np.asarray(g), np.asarray(w)


def single_layer_matrix(mesh: OctantMesh, x: np.ndarray,
                        plan: SingleLayerPlan | None = None,
                        images: np.ndarray | None = None) -> np.ndarray:
    """Dense matrix A (3 nn, 3 nn) with (A f)_t = int_S S(x_t - x) f(x) dS over
    the whole surface (the octant's elements and their ``images``, default
    the mesh's own)."""
    images = mesh.images if images is None else images
    if plan is None:
        plan = plan_single_layer(mesh, x, images=images)
    x = np.ascontiguousarray(x, dtype=float)
    xe, t1, t2, J = _element_fields(mesh, x)
    nn = mesh.n_nodes
    A = np.zeros((nn, 3, nn, 3))
    far_field_matrix(x, xe, J, mesh.conn, mesh.wq, plan.excl, images, A)
    gr, wr = (np.asarray(a) for a in gauss(plan.q))
    Lq, Xq, Wq = _upsampled_rule(mesh, xe, plan)
    F = np.ascontiguousarray(np.concatenate([xe, t1, t2], axis=-1))   # (E, n, n, 9)
    FT = np.ascontiguousarray(F.transpose(0, 2, 1, 3))
    near_field_matrix(x, F, FT, mesh.conn, mesh.xi, mesh.bw, plan.rows, plan.offsets,
                      images, gr, wr, gr, wr, Xq, Wq, Lq, A, float(plan.rule.aniso),
                      *_subdivided_rule(plan))
    return A.reshape(3 * nn, 3 * nn)


def single_layer_apply(mesh: OctantMesh, x: np.ndarray, f: np.ndarray,
                       plan: SingleLayerPlan | None = None,
                       images: np.ndarray | None = None) -> np.ndarray:
    """int_S S(x_t - x) . f(x) dS at every node (nn, 3) without forming the
    matrix: the same quadrature as :func:`single_layer_matrix` (equal to
    round-off), at a fraction of its cost when only one product is needed."""
    images = mesh.images if images is None else images
    if plan is None:
        plan = plan_single_layer(mesh, x, images=images)
    x = np.ascontiguousarray(x, dtype=float)
    f = np.asarray(f, dtype=float).reshape(-1, 3)
    xe, t1, t2, J = _element_fields(mesh, x)
    fe = np.ascontiguousarray(mesh.gather(f))
    u = np.zeros((mesh.n_nodes, 3))
    far_field_apply(x, xe, J, fe, mesh.wq, plan.excl, images, u)
    gr, wr = (np.asarray(a) for a in gauss(plan.q))
    Lq, Xq, Wq = _upsampled_rule(mesh, xe, plan)
    fq = np.ascontiguousarray(np.einsum("pk,ql,eklc->epqc", Lq, Lq, fe)) if Xq.shape[1] > 1 \
        else np.zeros((1, 1, 1, 3))
    F = np.ascontiguousarray(np.concatenate([xe, t1, t2, fe], axis=-1))   # (E, n, n, 12)
    FT = np.ascontiguousarray(F.transpose(0, 2, 1, 3))
    near_field_apply(x, F, FT, mesh.xi, mesh.bw, plan.rows, plan.offsets, images,
                     gr, wr, gr, wr, Xq, Wq, fq, u, float(plan.rule.aniso),
                     *_subdivided_rule(plan))
    return u
