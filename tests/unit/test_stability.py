"""Linear stability (solver/stability.py): the matrix-free shift-invert
eigenvalues against the dense Jacobian, and the Jacobian products."""
import numpy as np
import pytest

from capscale.solver.problem import Problem
from capscale.solver.stability import (approximate_jacobian, dense_jacobian, jacobian_operator,
                                       leading_modes)
from capscale.solver.surface import area_volume


def _rest_sphere(order):
    """The unstressed capsule at Ca = 0, scaled to the exact rest volume (the
    discrete sphere's volume differs by its quadrature error)."""
    prob = Problem.make("skalak", 1.0, 0.0, order)
    x = prob.mesh.X.copy()
    return prob, x * (4 * np.pi / 3 / area_volume(prob.mesh, x)[1]) ** (1 / 3)


def test_matrix_free_eigenvalues_equal_the_dense_jacobians():
    """Order 4: the 6 eigenvalues of J nearest 0 by shift-invert Arnoldi on
    central-difference products are those of the dense Jacobian."""
    prob, x = _rest_sphere(4)
    dense = np.linalg.eigvals(dense_jacobian(prob, x))
    dense = dense[np.argsort(np.abs(dense))][:6]
    r = leading_modes(x, k=6, sigma=0.0, prob=prob)
    # the inner GMRES stops at 1e-7 on a nearly singular J: agreement to ~5e-6
    assert np.sort(r.eigenvalues.real) == pytest.approx(np.sort(dense.real), rel=1e-4)
    assert r.residuals.max() < 1e-4
    assert r.modes.shape == (6, prob.mesh.n_nodes, 3)


def test_jacobian_products_are_linear_and_match_the_preconditioner_at_rest():
    """At the unstressed sphere the traction vanishes, so the shape derivative
    of the Stokes operator drops out and J equals its dense approximation."""
    prob, x = _rest_sphere(4)
    J, kin = jacobian_operator(prob, x)
    P = approximate_jacobian(prob, x, kin)
    rng = np.random.default_rng(3)
    v, w = rng.standard_normal((2, J.shape[0]))
    Jv = J.matvec(v)
    assert np.linalg.norm(Jv - P @ v) < 1e-6 * np.linalg.norm(Jv)
    assert np.linalg.norm(J.matvec(v + w) - Jv - J.matvec(w)) < 1e-7 * np.linalg.norm(Jv)


def test_leading_modes_rejects_bad_input():
    prob, x = _rest_sphere(4)
    with pytest.raises(ValueError, match="positive integer"):
        leading_modes(x, k=0, prob=prob)
    with pytest.raises(ValueError, match="give a State"):
        leading_modes(x, k=2)
