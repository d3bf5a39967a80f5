"""Linear stability (solver/stability.py): the matrix-free shift-invert
eigenvalues against the dense Jacobian, and the Jacobian products."""
import numpy as np
import pytest

from capscale.solver.problem import Problem
from capscale.solver.stability import (approximate_jacobian, davidson_eigenpairs,
                                       dense_jacobian, jacobian_operator, leading_modes,
                                       seed_operator)
from capscale.solver.stokes import single_layer_matrix
from capscale.solver.surface import area_volume


def _rest_sphere(order):
    """The unstressed capsule at Ca = 0, scaled to the exact rest volume (the
    discrete sphere's volume differs by its quadrature error)."""
    prob = Problem.make("skalak", 1.0, 0.0, order)
    x = prob.mesh.X.copy()
    return prob, x * (4 * np.pi / 3 / area_volume(prob.mesh, x)[1]) ** (1 / 3)


@pytest.mark.parametrize("method", ["davidson", "arnoldi"])
def test_matrix_free_eigenvalues_equal_the_dense_jacobians(method):
    """Order 4: the 6 eigenvalues of J nearest 0 by either eigen solver on
    central-difference products are those of the dense Jacobian."""
    prob, x = _rest_sphere(4)
    dense = np.linalg.eigvals(dense_jacobian(prob, x))
    dense = dense[np.argsort(np.abs(dense))][:6]
    r = leading_modes(x, k=6, sigma=0.0, prob=prob, method=method)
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


def test_difference_step_is_capped_by_the_node_spacing_on_tip_rings():
    """On a mesh with four tip rings (nodes 2.7e-5 a apart) the relative step
    moves the tip nodes by a fair part of their spacing, and the product of a
    rough direction carries the truncation of the difference.  At rest J = P,
    so the error is measured: it falls as the square of the cap."""
    prob = Problem.make("skalak", 1.0, 0.0, "6,1,4,1,4,0.2")
    x = prob.mesh.X.copy()
    x *= (4 * np.pi / 3 / area_volume(prob.mesh, x)[1]) ** (1 / 3)
    v = np.random.default_rng(3).standard_normal(int(prob.mesh.free.sum()))
    err = {}
    for spacing in (None, 1e-3, 1e-4):
        J, kin = jacobian_operator(prob, x, spacing=spacing)
        Pv = approximate_jacobian(prob, x, kin) @ v
        err[spacing] = np.linalg.norm(J.matvec(v) - Pv) / np.linalg.norm(Pv)
    assert err[None] > 1e-5
    assert err[1e-4] < 1e-6 and err[1e-4] < 0.05 * err[1e-3] < 0.05 * err[None]
    # the seed operator (= P at rest, no load) takes the same cap
    J, kin = jacobian_operator(prob, x)
    P = approximate_jacobian(prob, x, kin)
    A = single_layer_matrix(prob.mesh, x, kin.plan)
    seed = {s: np.linalg.norm(seed_operator(prob, x, kin, A, spacing=s).matvec(v) - P @ v)
            for s in (None, 1e-4)}
    assert seed[None] > 1e-5 * np.linalg.norm(P @ v)
    assert seed[1e-4] < 0.05 * seed[None]


def test_leading_modes_rejects_bad_input():
    prob, x = _rest_sphere(4)
    with pytest.raises(ValueError, match="positive integer"):
        leading_modes(x, k=0, prob=prob)
    with pytest.raises(ValueError, match="give a State"):
        leading_modes(x, k=2)
    with pytest.raises(ValueError, match="method must be"):
        leading_modes(x, k=2, prob=prob, method="lanczos")


def _test_matrix(n=120, seed=5):
    """A nonsymmetric matrix with a known spectrum: real eigenvalues spread
    over [-50, -0.5], three complex pairs among the rightmost, and a copy
    with every entry perturbed by 2 % (random) as the approximation P."""
    rng = np.random.default_rng(seed)
    lam = -np.geomspace(0.5, 50.0, n)
    B = np.diag(lam)
    for i, (re, im) in enumerate([(0.3, 0.7), (-0.2, 1.5), (-0.9, 0.2)]):
        j = 2 * i
        B[j:j + 2, j:j + 2] = [[re, im], [-im, re]]
    S = np.eye(n) + 0.3 * rng.standard_normal((n, n)) / np.sqrt(n)
    J = S @ B @ np.linalg.inv(S)
    P = J * (1.0 + 0.02 * rng.standard_normal((n, n)))
    return J, P


@pytest.mark.parametrize("sigma", [None, -5.0])
def test_davidson_finds_the_wanted_eigenvalues_of_a_known_spectrum(sigma):
    J, P = _test_matrix()
    exact = np.linalg.eigvals(J)
    k = 5
    want = (exact[np.argsort(-exact.real)][:k] if sigma is None
            else exact[np.argsort(np.abs(exact - sigma))][:k])
    steps = []
    vals, vecs, products, rel = davidson_eigenpairs(
        lambda v: J @ v, P, k, sigma, tol=1e-9,
        monitor=lambda n, theta, r: steps.append((n, theta.copy(), r.copy())))
    assert rel.max() <= 1e-9
    # the monitor sees every Rayleigh-Ritz step, the last one being the result
    assert [n for n, _, _ in steps] == sorted(n for n, _, _ in steps)
    assert steps[-1][0] == products and np.array_equal(steps[-1][1], vals)
    assert steps[0][2].max() > 1e-9
    got = sorted(vals, key=lambda z: (round(z.real, 6), z.imag))
    assert got == pytest.approx(sorted(want, key=lambda z: (round(z.real, 6), z.imag)),
                                abs=1e-7)
    # each is an eigenpair of J itself, not of P
    for lam, u in zip(vals, vecs.T, strict=True):
        assert np.linalg.norm(J @ u - lam * u) <= 1e-8 * abs(lam) * np.linalg.norm(u)
    # fewer products than the dense J would take
    assert products < J.shape[0]


@pytest.mark.slow
def test_davidson_and_arnoldi_agree_on_a_stressed_capsule():
    """Order 4, Skalak C = 1 at Ca = 0.05 (compressed at the top, growing
    modes): the four rightmost eigenvalues by the Davidson iteration equal
    ARPACK's (regular mode, then shift-invert), with far fewer products
    (measured: 46 against 406; slow: ARPACK's regular mode took 124 s of the
    test on a loaded machine).  The fast suite checks both solvers against the
    dense Jacobian, and Davidson against the time evolution
    (tests/validation/test_stability.py)."""
    from capscale.solver.steady import solve

    st = solve("skalak", 1.0, 0.05, resolution=4)
    assert st.converged
    d = leading_modes(st, k=4, method="davidson", tol=1e-7)
    a = leading_modes(st, k=4, method="arnoldi")
    assert d.eigenvalues == pytest.approx(a.eigenvalues, rel=1e-5)
    lam = np.abs(d.eigenvalues)     # the iteration's test: against max|theta|
    assert d.rightmost.real > 0 and (d.residuals * lam).max() <= 1e-7 * lam.max()
    assert d.matvecs < a.matvecs


def test_a_start_space_close_to_the_eigenvectors_saves_products():
    """Davidson started from the eigenvectors of a nearby matrix (1e-4
    perturbation) converges to J's own eigenpairs in fewer products than from
    P's; a useless start space (random vectors) still gives J's eigenpairs."""
    J, P = _test_matrix()
    k = 4
    exact = np.linalg.eigvals(J)
    want = np.sort_complex(exact[np.argsort(-exact.real)][:k])
    rng = np.random.default_rng(11)
    near = J * (1.0 + 1e-4 * rng.standard_normal(J.shape))
    w, V = np.linalg.eig(near)
    V0 = V[:, np.argsort(-w.real)[:k]]
    plain = davidson_eigenpairs(lambda v: J @ v, P, k, tol=1e-9)
    seeded = davidson_eigenpairs(lambda v: J @ v, P, k, tol=1e-9, start=2 * k, V0=V0)
    junk = davidson_eigenpairs(lambda v: J @ v, P, k, tol=1e-9,
                               V0=rng.standard_normal((J.shape[0], k)))
    for vals, _, _, rel in (plain, seeded, junk):
        assert rel.max() <= 1e-9
        assert np.sort_complex(vals) == pytest.approx(want, abs=1e-7)
    assert seeded[2] < plain[2]


@pytest.mark.parametrize("gap", [1e-3, 1e-1])
def test_inner_solves_on_a_close_operator_give_the_eigenpairs_of_j_itself(gap):
    """Corrections from the Jacobi-Davidson equation on an operator M close to
    J (relative perturbation ``gap``) converge to the eigenpairs of J, not of
    M; when M is close (1e-3) they take fewer products of J than the
    corrections from P, and when it is far (1e-1) they still converge."""
    J, P = _test_matrix()
    k = 4
    exact = np.linalg.eigvals(J)
    want = np.sort_complex(exact[np.argsort(-exact.real)][:k])
    rng = np.random.default_rng(5)
    M = J * (1.0 + gap * rng.standard_normal(J.shape))
    inner = [0]

    def m_product(v):
        inner[0] += 1
        return M @ v

    plain = davidson_eigenpairs(lambda v: J @ v, P, k, tol=1e-9)
    jd = davidson_eigenpairs(lambda v: J @ v, P, k, tol=1e-9, inner=m_product)
    vals, vecs, products, rel = jd
    lam = np.abs(vals)      # the iteration's test: against max|theta|
    assert (rel * lam).max() <= 1e-9 * lam.max() and inner[0] > 0
    assert np.sort_complex(vals) == pytest.approx(want, abs=1e-7)
    for lam, u in zip(vals, vecs.T, strict=True):
        assert np.linalg.norm(J @ u - lam * u) <= 1e-8 * np.abs(vals).max() * np.linalg.norm(u)
    if gap < 1e-2:
        assert products < plain[2]


def test_seed_operator_is_close_to_the_jacobian_on_a_stressed_capsule():
    """Order 4, Skalak C = 1, Ca = 0.3: the seed operator (cheap rule for the
    shape derivative only) is linear and differs from J by a small part of
    J's norm, but not by nothing: the shape derivative is not dropped (P, which
    drops it, is much farther)."""
    from capscale.solver.steady import solve
    from capscale.solver.stability import seed_operator
    from capscale.solver.stokes import single_layer_matrix

    st = solve("skalak", 1.0, 0.3, resolution=4)
    assert st.converged
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution)
    J, kin = jacobian_operator(prob, st.x)
    A = single_layer_matrix(prob.mesh, st.x, kin.plan)
    Js = seed_operator(prob, st.x, kin, A)
    P = approximate_jacobian(prob, st.x, kin, A)
    rng = np.random.default_rng(4)
    v, w = rng.standard_normal((2, J.shape[0]))
    Jv, Jsv = J.matvec(v), Js.matvec(v)
    assert np.linalg.norm(Js.matvec(v + w) - Jsv - Js.matvec(w)) < 1e-7 * np.linalg.norm(Jsv)
    d_seed = np.linalg.norm(Jsv - Jv) / np.linalg.norm(Jv)
    d_P = np.linalg.norm(P @ v - Jv) / np.linalg.norm(Jv)
    assert 0.0 < d_seed < 0.2 * d_P


def test_seeded_davidson_finds_the_same_eigenpairs_as_the_plain_one():
    """Order 5, Skalak C = 1, Ca = 0.5: the two-stage iteration (seed operator
    first, then the exact products from its Ritz vectors) gives the four
    rightmost eigenvalues of J itself (residuals on the exact products), equal
    to those of the iteration on the exact products alone."""
    from capscale.solver.steady import solve

    st = solve("skalak", 1.0, 0.5, resolution=5)
    assert st.converged
    plain = leading_modes(st, k=4, seed=False)
    ticks = []
    seeded = leading_modes(st, k=4, progress=lambda: ticks.append(1))
    assert seeded.seed_products > 0 and plain.seed_products == 0
    # the progress callback sees every product, seed and exact
    assert len(ticks) == seeded.matvecs + seeded.seed_products
    # converged as the iteration tests it, |J u - theta u| <= tol max|theta| |u|
    # (``residuals`` are relative to each |theta|, so a smaller one may exceed tol)
    lam = np.abs(seeded.eigenvalues)
    assert (seeded.residuals * lam).max() <= 1e-7 * lam.max()
    assert np.sort_complex(seeded.eigenvalues) == pytest.approx(
        np.sort_complex(plain.eigenvalues), rel=1e-6)
