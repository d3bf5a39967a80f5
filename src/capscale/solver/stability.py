"""Linear stability of a steady state within the octant-symmetric subspace.

Near a steady state x*, a perturbation of the node positions evolves as
d(dx)/dt = J dx, J the Jacobian of the kinematic map dx/dt = u(x) + m n of
:mod:`~capscale.solver.dynamics` (eq. 2.2 at lambda = 1, volume held).  The
state is linearly stable when every eigenvalue of J has a negative real part;
the least stable mode is the eigenvector of the rightmost eigenvalue.

J is applied matrix-free by central differences of the full rate (the
residual's own quadrature, plan frozen at x*; not the cheap rule of the
Newton Jacobian), and its eigenvalues nearest a shift sigma are found by
shift-invert Arnoldi (:func:`scipy.sparse.linalg.eigs`), each inverse applied
by GMRES preconditioned with the LU factors of the dense approximation
P_n (Ca E - A K/8pi) - k n g^T/(g . n) - sigma I (P_n the projection of the
volume multiplier, g = dV/dx).  The volume mode is moved to -k with a large
volume relaxation k (STABILITY_VOLUME_RELAXATION), far left of the modes of
interest.

Rates are in Gs/(mu a) (the elastic unit of dynamics.py); ``growth_rate_G`` is
the rightmost real part in units of G (= rate / Ca).  Modes that break the
octant symmetry (among them the drift of the centroid along x away from the
stagnation point, which grows like e^{G t} in a code without symmetry and is
no instability of the shape) are not represented.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from .dynamics import Kinematics
from .newton import elastic_jacobian
from .problem import Problem
from .stokes import single_layer_matrix
from .surface import element_geometry, nodal_normals, volume_gradient

STABILITY_VOLUME_RELAXATION = 1e2
# relative step of the central-difference Jacobian products (error ~ step^2)
CENTRAL_EPS = 1e-7


@dataclass
class StabilityResult:
    """The eigenvalues of J nearest the shift (rightmost first, units
    Gs/(mu a)) and their modes (nodal displacement fields, complex)."""

    law: str
    C: float
    Ca: float
    eigenvalues: np.ndarray
    modes: np.ndarray            # (k, nodes, 3) complex, unit max-norm
    sigma: float
    matvecs: int                 # shift-invert solves (+ regular-mode products)
    residuals: np.ndarray = field(default_factory=lambda: np.zeros(0))  # |J v - lam v| / |lam|

    @property
    def rightmost(self) -> complex:
        return complex(self.eigenvalues[0])

    @property
    def growth_rate_G(self) -> float:
        """Real part of the rightmost eigenvalue in units of G (NaN at Ca = 0)."""
        return float(self.rightmost.real / self.Ca) if self.Ca > 0 else float("nan")

    @property
    def stable(self) -> bool:
        return bool(self.rightmost.real < 0.0)


def _kinematics(prob: Problem, x: np.ndarray) -> Kinematics:
    kin = Kinematics(prob, volume_relaxation=STABILITY_VOLUME_RELAXATION)
    kin.plan, kin.plan_x = prob.plan(x), np.array(x, dtype=float)
    kin.freeze_plan = True
    return kin


def jacobian_operator(prob: Problem, x: np.ndarray):
    """(J as a LinearOperator on the free coordinates, the Kinematics used)."""
    kin = _kinematics(prob, x)
    free = kin.free
    y0 = np.asarray(x, dtype=float).ravel()[free]
    scale = 1.0 + np.linalg.norm(y0)

    def jv(v):
        v = np.asarray(v)
        if np.iscomplexobj(v):
            return jv(v.real) + 1j * jv(v.imag)
        nv = np.linalg.norm(v)
        if nv == 0.0:
            return np.zeros_like(v)
        # central differences: second order, so that the products are linear
        # in v to ~1e-11 and the inner GMRES can reach its tolerance
        eps = CENTRAL_EPS * scale / nv
        up = kin.rate(kin.positions(y0 + eps * v, x))[0].ravel()[free]
        down = kin.rate(kin.positions(y0 - eps * v, x))[0].ravel()[free]
        return (up - down) / (2.0 * eps)

    n = y0.size
    return spla.LinearOperator((n, n), matvec=jv, dtype=float), kin


def dense_jacobian(prob: Problem, x: np.ndarray) -> np.ndarray:
    """J column by column (one rate evaluation each): for checks at low order."""
    J, _ = jacobian_operator(prob, x)
    n = J.shape[0]
    return np.column_stack([J.matvec(e) for e in np.eye(n)])


def approximate_jacobian(prob: Problem, x: np.ndarray, kin: Kinematics) -> np.ndarray:
    """P_n (Ca E - A K/8pi) - k n g^T/(g.n) on the free coordinates: J without
    the shape derivative of the Stokes operator (the GMRES preconditioner)."""
    mesh = prob.mesh
    free = mesh.free.ravel()
    A = single_layer_matrix(mesh, x, kin.plan)
    Ju = elastic_jacobian(prob, x, A)
    _, _, _, nrm, _ = element_geometry(mesh, x)
    n = nodal_normals(mesh, nrm).ravel()[free]
    g = volume_gradient(mesh, x).ravel()[free]
    gn = float(g @ n)
    return Ju - np.outer(n, g @ Ju) / gn - kin.volume_relaxation * np.outer(n, g) / gn


def leading_modes(state, k: int = 6, sigma: float | None = None, tol: float = 1e-8,
                  inner_tol: float = 1e-7, prob: Problem | None = None) -> StabilityResult:
    """The k rightmost eigenvalues of J (units Gs/(mu a)), or with ``sigma``
    the k nearest sigma, sorted by decreasing real part, with their modes, for
    a steady ``state`` (a State, or its node positions with ``prob``).

    Rightmost: ARPACK in regular mode (which='LR') on the products, then
    refined by shift-invert about the rightmost value found.  Shift-invert
    alone about 0 is not enough: it returns the eigenvalues nearest 0, and a
    compressed membrane has growing modes far from it (measured: Skalak C = 1,
    Ca = 0.05, order 6: nearest 0 the largest is +0.054, the rightmost +0.79)."""
    from .state import State

    if isinstance(state, State):
        prob = Problem.make(state.law, state.C, state.Ca, state.resolution, state.quadrature)
        x = np.asarray(state.x, dtype=float)
    else:
        if prob is None:
            raise ValueError("leading_modes: give a State, or positions with prob")
        x = np.asarray(state, dtype=float)
    if not (isinstance(k, (int, np.integer)) and k >= 1):
        raise ValueError(f"k must be a positive integer, got {k!r}")
    J, kin = jacobian_operator(prob, x)
    n = J.shape[0]
    if k >= n - 1:
        raise ValueError(f"k = {k} eigenvalues need more than {n} free coordinates")
    regular = 0
    if sigma is None:
        counted = [0]

        def jv(v):
            counted[0] += 1
            return J.matvec(v)

        lr = spla.eigs(spla.LinearOperator((n, n), matvec=jv), k=k, which="LR", tol=1e-6,
                       maxiter=100 * n, return_eigenvectors=False)
        regular = counted[0]
        # just right of the rightmost: shift-invert then returns the k rightmost
        sigma = float(lr.real.max()) + 1e-3 * (1.0 + abs(float(lr.real.max())))
    P = approximate_jacobian(prob, x, kin) - sigma * np.eye(n)
    lu = sla.lu_factor(P, check_finite=False)
    M = spla.LinearOperator((n, n), matvec=lambda r: sla.lu_solve(lu, r, check_finite=False))
    shifted = spla.LinearOperator((n, n), matvec=lambda v: J.matvec(v) - sigma * v)
    count = [0]

    def inverse(b):
        count[0] += 1
        # the products are linear in v only to ~1e-9 (finite differences), and
        # J - sigma is nearly singular when an eigenvalue lies near sigma, so the
        # true residual stalls near 1e-7: the inner solve stops there; the
        # accuracy of each eigenpair is measured afterwards (``residuals``)
        w, _ = spla.gmres(shifted, b, M=M, rtol=inner_tol, atol=0.0, restart=80, maxiter=2)
        return w

    OPinv = spla.LinearOperator((n, n), matvec=inverse, dtype=float)
    vals, vecs = spla.eigs(J, k=k, sigma=sigma, OPinv=OPinv, tol=tol, which="LM")
    order = np.argsort(-vals.real)
    vals, vecs = vals[order], vecs[:, order]
    res = np.array([np.linalg.norm(J.matvec(vecs[:, i]) - vals[i] * vecs[:, i])
                    / max(abs(vals[i]), 1e-300) / np.linalg.norm(vecs[:, i]) for i in range(k)])
    modes = np.zeros((k, prob.mesh.n_nodes * 3), dtype=complex)
    modes[:, kin.free] = vecs.T
    modes /= np.abs(modes).max(axis=1, keepdims=True)
    return StabilityResult(prob.law, prob.C, prob.Ca, vals, modes.reshape(k, -1, 3), sigma,
                           regular + count[0], res)
