"""Scaling predictions of section 4, as plain functions of the capsule
half-length L = Lc/a (and the hardness C).

They are scaling laws: the right-hand sides fix the exponents, not the
prefactors.  Figures draw them as lines ``prefactor * f(L)`` with the prefactor
taken from the data (see ``anchor``); tests compare fitted exponents with
``EXPONENTS``.

Spindle-like capsules (C >= 0.5, section 4.1) approximate the principal
stretches at the top point by lambda_1 ~ L and lambda_2 ~ W with the depth
from volume conservation; lamellar capsules (C = 0.1, section 4.3) have
W ~ L^0.15 (the paper's fit 4.16) and S ~ 1/L.
"""
from __future__ import annotations

import numpy as np


def depth_spindle(L):
    """Eq. 4.1: W/a ~ (L/a)^(-1/2) (volume L W^2 ~ a^3)."""
    return np.asarray(L, dtype=float) ** -0.5


def tau_L_spindle(L, C, full: bool = True):
    """Eq. 4.7: tau_L ~ L^3.5 + C L^1.5 (leading term L^3.5)."""
    L = np.asarray(L, dtype=float)
    return L**3.5 + C * L**1.5 if full else L**3.5


def tau_W_spindle(L, C, full: bool = True):
    """Eq. 4.8: tau_W ~ -L^-1.5 + C L^1.5 (leading term C L^1.5)."""
    L = np.asarray(L, dtype=float)
    return -(L**-1.5) + C * L**1.5 if full else C * L**1.5


def ca_spindle(L, C, full: bool = True):
    """Eq. 4.9: Ca ~ tau_L/L + tau_W/W ~ L^2.5 + C L^2 (leading term L^2.5)."""
    L = np.asarray(L, dtype=float)
    return L**2.5 + C * L**2 if full else L**2.5


def tension_ratio(S, W):
    """Eq. 4.13: tau_L^y / tau_L^z ~ S_c / W_c (tau_L ~ 1/lambda_2)."""
    return np.asarray(S, dtype=float) / np.asarray(W, dtype=float)


def bubble_length(Ca_d):
    """Eq. 4.14 (Acrivos 1983): slender bubble, Ca_d ~ L^0.5, i.e. L ~ Ca_d^2."""
    return np.asarray(Ca_d, dtype=float) ** 2


def width_lamellar(L):
    """Eq. 4.15: S/a ~ (L/a)^-1 (volume L W S ~ a^3 with W = O(a))."""
    return np.asarray(L, dtype=float) ** -1.0


def depth_lamellar(L, exponent: float = 0.15):
    """Eq. 4.16: W/a ~ (L/a)^0.15, the paper's fitted depth law of C = 0.1
    (W/L^2 ~ L^-1.85)."""
    return np.asarray(L, dtype=float) ** exponent


def tau_L_lamellar(L, C, full: bool = True):
    """Eq. 4.17: tau_L ~ L^2.85 + C L^3.45 (leading term C L^3.45)."""
    L = np.asarray(L, dtype=float)
    return L**2.85 + C * L**3.45 if full else C * L**3.45


def ca_lamellar(L, C):
    """Eq. 4.18: Ca ~ tau_L / L ~ C L^2.45."""
    return C * np.asarray(L, dtype=float) ** 2.45


def ca_lamellar_constant_depth(L, C):
    """Eq. 4.20: with W = O(a) exactly, Ca ~ (1 + C) L^2."""
    return (1.0 + C) * np.asarray(L, dtype=float) ** 2


# exponents of the leading terms, keyed by (regime, quantity); quantities are
# dataset columns or derived columns (see fits.derived).  Only predictions:
# the paper's fitted exponents (e.g. W/L^2 ~ L^-1.85 of eq. 4.16) are in
# analysis/paper.py, not here
EXPONENTS = {
    ("spindle", "Wc"): (-0.5, "4.1"),
    ("spindle", "tau_L_y"): (3.5, "4.7/4.11"),
    ("spindle", "tau_W_y"): (1.5, "4.8"),
    ("spindle", "Ca"): (2.5, "4.9/4.11"),
    ("spindle", "tau_L_y_over_L"): (2.5, "4.5/4.11"),
    ("lamellar", "Sc"): (-1.0, "4.15"),
    ("lamellar", "S_over_L"): (-2.0, "4.15"),
    ("lamellar", "tau_L_y"): (3.45, "4.17"),
    ("lamellar", "Ca"): (2.45, "4.18"),
    ("lamellar", "tau_L_y_over_L"): (2.45, "4.18"),
    ("lamellar_constant_depth", "Ca"): (2.0, "4.20"),
}


def predicted_exponent(regime: str, quantity: str) -> float:
    """Exponent of the leading scaling term (KeyError if none)."""
    return EXPONENTS[(regime, quantity)][0]


def regime_of(law: str, C: float) -> str:
    """The paper's regimes: lamellar for C = 0.1 (and below), spindle for C >= 0.5;
    the neo-Hookean capsule is lamellar too (no prediction is made for it)."""
    from ..solver.laws import get_law

    if not get_law(law).has_hardness:
        return "lamellar"
    return "lamellar" if C < 0.3 else "spindle"


def anchor(L, y, f_values):
    """Prefactor k so that k f(L) passes through the data in the least-squares
    sense in log space: log k = mean(log y - log f)."""
    L, y, f_values = (np.asarray(v, dtype=float) for v in (L, y, f_values))
    ok = (y > 0) & (f_values > 0)
    return float(np.exp(np.mean(np.log(y[ok]) - np.log(f_values[ok]))))


def small_deformation_slope(law: str, C: float = 0.0) -> float:
    """First-order slope dD/dCa = dLc/dCa = -dSc/dCa = (5/4)(3 + 1/K) of a
    spherical capsule in planar extension, K = Ga/Gs the small-strain
    area-dilatation modulus (1 + 2C for Skalak, 3 for neo-Hookean); the
    classical small-deformation result (Barthes-Biesel & Rallison 1981)."""
    from ..solver.laws import get_law

    K = get_law(law).area_modulus(C)
    return 1.25 * (3.0 + 1.0 / K)


# The l = 2 shape modes of a spherical capsule at lambda = 1 (no flow).  A
# displacement xi = a Y n + b grad_s Y (Y a degree-2 surface harmonic) of a
# linear membrane (shear modulus 1, area modulus K, no pre-tension) loads the
# fluid with q = Q_n Y n + Q_t grad_s Y, (Q_n, Q_t) = KMEM (a, b); the
# single layer of an equal-viscosity sphere answers (Lamb's solution inside and
# outside, continuous velocity, stress jump -q) with the surface velocity
# (U_n, U_t) = M (Q_n, Q_t), M = [[4, 6], [1, 5]] / 35 (units Gs, mu, a).  The
# same matrices with the extensional forcing (1, 1/2) of u_inf . give the
# first-order slope (5/4)(3 + 1/K) of small_deformation_slope: the check of
# the derivation (tests/unit/test_predictions.py).
STOKES_L2 = np.array([[4.0, 6.0], [1.0, 5.0]]) / 35.0


def membrane_l2(K: float) -> np.ndarray:
    """d(Q_n, Q_t)/d(a, b) for the degree-2 modes of a linear membrane on the
    unit sphere (shear modulus 1, area modulus K): tr(tau) = 2K(2a - 6b),
    q_n = -tr(tau), q_t = div_s(tau) = [(K - 1)(2a - 6b) + 2(a - 5b)] grad_s Y."""
    return np.array([[-4.0 * K, 12.0 * K], [2.0 * K, -6.0 * K - 4.0]])


def relaxation_matrix(law: str, C: float = 0.0) -> np.ndarray:
    """d(a, b)/dt = R (a, b) for the l = 2 modes after the flow stops, time in
    mu a/Gs: R = STOKES_L2 . membrane_l2(K), K the small-strain area modulus."""
    from ..solver.laws import get_law

    return STOKES_L2 @ membrane_l2(get_law(law).area_modulus(C))


def relaxation_rates(law: str, C: float = 0.0) -> tuple[float, float]:
    """The two decay rates (fast, slow), in Gs/(mu a), of the l = 2 shape
    modes of a spherical capsule with equal viscosities:
    [(11K + 10) +- sqrt(121K^2 - 4K + 100)] / 35.  For K = 3 (Skalak C = 1,
    neo-Hookean) 2.2088 and 0.24836."""
    ev = np.sort(-np.linalg.eigvals(relaxation_matrix(law, C)).real)
    return float(ev[1]), float(ev[0])


def small_deformation_relaxation(law: str, C: float, Ca: float, t) -> np.ndarray:
    """(Lc - 1)(t) after the flow stops, linear theory, starting from the
    first-order steady state at Ca (a, b) = Ca (5(3K + 1)/(4K), 5/4): at the
    tip Y = 1 and grad_s Y = 0, so Lc - 1 = a."""
    from scipy.linalg import expm

    R = relaxation_matrix(law, C)
    ab0 = -np.linalg.solve(R, np.array([1.0, 0.5])) * Ca
    return np.array([(expm(R * float(tt)) @ ab0)[0] for tt in np.atleast_1d(t)])


# -- the exact Skalak expressions behind the leading terms -------------------
def spindle_exact(L, C):
    """tau_L, tau_W (eq. 2.4) and Ca ~ tau_L/L + tau_W/W (eq. 4.5) with the
    stretches of eq. 4.6 for a spindle, lambda_1 = L, lambda_2 = W = L^-1/2:
    the expressions whose leading terms are eqs. 4.7-4.9."""
    from ..solver.laws import skalak_tensions

    L = np.asarray(L, dtype=float)
    W = depth_spindle(L)
    tL, tW = skalak_tensions(L, W, C)
    return tL, tW, tL / L + tW / W


def lamellar_exact(L, C, depth_exponent: float = 0.15):
    """tau_L (eq. 2.4) and Ca ~ tau_L/L (eq. 4.18) with lambda_1 = L,
    lambda_2 = W = L^0.15 (the paper's depth fit 4.16): the expressions whose
    leading terms are eqs. 4.17-4.18."""
    from ..solver.laws import skalak_tensions

    L = np.asarray(L, dtype=float)
    tL, _ = skalak_tensions(L, depth_lamellar(L, depth_exponent), C)
    return tL, tL / L


def log_slope(L, y):
    """d ln y / d ln L of a closed-form y(L) sampled on a fine grid."""
    return np.gradient(np.log(y), np.log(L))
