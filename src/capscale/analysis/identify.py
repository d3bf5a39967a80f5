"""Membrane moduli from a four-roll-mill experiment (end of section 3).

At a given length Lc the width Sc of a Skalak capsule is monotonic in the
hardness C (fig. 2a), and Lc(Ca) then fixes Ca = mu G a / Gs (fig. 1).  So
steady (Lc, Sc) measured at a few strain rates G identify both Gs and
Ga = Gs (1 + 2C) -- independently of the viscosity ratio.

The model interpolates the dataset's Skalak branches smoothly: along each
branch a cubic spline in Ca that starts at the sphere with the first-order
slope (5/4)(3 + 1/K) (the small-deformation theory the solver is validated
against), across branches a bicubic spline in (Ca, log K) with
K = Ga/Gs = 1 + 2C.  The fit is a weighted least-squares
problem in (log Gs, log K) (scipy.optimize.least_squares); uncertainties come
from the Jacobian at the optimum.  When the 95 % interval of C does not fit
inside the model's range of C (for example when all points are at small Ca,
where to first order Lc - 1 = 1 - Sc and only D/Ca is measured), the data do
not separate C from Gs and ``identifiable`` is False; no moduli are given.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .predictions import small_deformation_slope

LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6,
                "micron": 1e-6, "nm": 1e-9}
RATE_UNITS = {"1/s": 1.0, "s^-1": 1.0, "s-1": 1.0, "hz": 1.0, "1/min": 1.0 / 60.0}


# a fit whose chi^2 is less probable than this (model right, errors right) is rejected
CHI2_P_MIN = 1e-4


class IdentificationError(ValueError):
    """Input that cannot be used (bad CSV, out of the model's range)."""


# ----------------------------------------------------------------------------
class ShapeModel:
    """Smooth Lc(Ca, C), Sc(Ca, C) from the dataset's Skalak branches."""

    def __init__(self, table, min_branches: int = 4, C_min: float = 0.0):
        from scipy.interpolate import CubicSpline, RectBivariateSpline

        # every Skalak branch with C > C_min: the C <= 0 branches end early (C = 0 at
        # Ca = 1.125, C = -0.25 at 0.011, book/softer.md) and would cut the model's
        # common Ca range to theirs
        sk = table[(table["law"] == "skalak") & (table["C"] > C_min)]
        branches = []
        for C, rows in sk.groupby("C"):
            rows = rows.sort_values("Ca")
            if len(rows) >= 4:
                branches.append((float(C), rows))
        if len(branches) < min_branches:
            raise IdentificationError(
                f"the dataset has {len(branches)} Skalak branches with >= 4 states; "
                f"identification needs >= {min_branches} (run `make data`)")
        self.C_values = np.array([b[0] for b in branches])
        # every branch starts at the sphere (Ca = 0: Lc = Sc = 1) with the
        # first-order slope dLc/dCa = -dSc/dCa = dD/dCa = (5/4)(3 + 1/K), which
        # bridges the low-Ca gap where the bending-free membrane is compressed
        self.ca_min = 0.0
        self.ca_max = min(float(r["Ca"].max()) for _, r in branches)
        ca = np.linspace(self.ca_min, self.ca_max, 61)
        logK = np.log1p(2.0 * self.C_values)

        def spline(C, rows, col, sign):
            slope = sign * small_deformation_slope("skalak", C)
            x = np.concatenate([[0.0], rows["Ca"].to_numpy()])
            y = np.concatenate([[1.0], rows[col].to_numpy()])
            return CubicSpline(x, y, bc_type=((1, slope), "not-a-knot"))(ca)

        Lg = np.array([spline(C, r, "Lc", 1.0) for C, r in branches]).T
        Sg = np.array([spline(C, r, "Sc", -1.0) for C, r in branches]).T
        self._L = RectBivariateSpline(ca, logK, Lg, kx=3, ky=min(3, len(logK) - 1))
        self._S = RectBivariateSpline(ca, logK, Sg, kx=3, ky=min(3, len(logK) - 1))
        self.first_computed_Ca = {C: float(r["Ca"].min()) for C, r in branches}
        self.logK_range = (float(logK.min()), float(logK.max()))

    @property
    def C_range(self):
        return tuple(float(np.expm1(v) / 2.0) for v in self.logK_range)

    def __call__(self, Ca, C):
        """(Lc, Sc) at Ca (array) and hardness C."""
        Ca = np.asarray(Ca, dtype=float)
        lk = np.log1p(2.0 * C) * np.ones_like(Ca)
        return self._L.ev(Ca, lk), self._S.ev(Ca, lk)

    def _eval_logK(self, Ca, logK):
        lk = logK * np.ones_like(Ca)
        return self._L.ev(Ca, lk), self._S.ev(Ca, lk)


# ----------------------------------------------------------------------------
@dataclass
class Experiment:
    """Steady lengths at strain rates G, lengths scaled by a."""

    G: np.ndarray
    L: np.ndarray
    S: np.ndarray
    sL: np.ndarray
    sS: np.ndarray
    mu: float
    a: float
    source: str = ""


def _unit(name: str):
    m = re.match(r"^\s*([A-Za-z_]+)\s*(?:[\[(]\s*([^\])]*)\s*[\])])?\s*$", name)
    if not m:
        return name.strip(), None
    return m.group(1), (m.group(2).strip() if m.group(2) is not None else None)


def read_experiment(path, mu: float, a: float, scaled: bool = False,
                    rel_sigma: float = 0.01) -> Experiment:
    """Read a CSV with columns G, Lc, Sc (optional sigma_Lc, sigma_Sc).  Units in
    the header, e.g. ``G [1/s]``, ``Lc [um]``, or ``[a]`` for lengths already
    scaled by the rest radius; without units G is in 1/s and lengths in metres
    (or scaled by a with ``scaled=True``).  Without uncertainty columns every
    length gets ``rel_sigma`` relative uncertainty."""
    import pandas as pd

    if not (np.isfinite(mu) and mu > 0):
        raise IdentificationError(f"viscosity mu must be > 0 (Pa s), got {mu}")
    if not (np.isfinite(a) and a > 0):
        raise IdentificationError(f"rest radius a must be > 0 (m), got {a}")
    path = Path(path)
    if not path.is_file():
        raise IdentificationError(f"{path}: no such file")
    try:
        df = pd.read_csv(path, comment="#", skipinitialspace=True)
    except Exception as exc:  # noqa: BLE001 - any parse failure is a user error
        raise IdentificationError(f"{path}: not a readable CSV ({exc})") from exc
    cols = {}
    for c in df.columns:
        base, unit = _unit(str(c))
        cols[base.lower()] = (c, unit)
    need = {"g": "G", "lc": "Lc", "sc": "Sc"}
    missing = [v for k, v in need.items() if k not in cols]
    if missing:
        raise IdentificationError(f"{path}: missing column(s) {missing}; found "
                                  f"{list(df.columns)} (need G, Lc, Sc)")

    def values(key):
        c = cols[key][0]
        v = pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=float)
        if not np.all(np.isfinite(v)):
            raise IdentificationError(f"{path}: column {c!r} has empty or non-numeric values")
        return v

    def length_factor(key):
        unit = cols[key][1]
        if unit is None:
            return 1.0 if scaled else 1.0 / a
        u = unit.lower().replace(" ", "")
        if u in ("a", "-", "1", "/a"):
            return 1.0
        if u not in LENGTH_UNITS:
            raise IdentificationError(f"{path}: unknown length unit {unit!r} in column "
                                      f"{cols[key][0]!r} (use m, mm, um, nm or a)")
        return LENGTH_UNITS[u] / a

    G = values("g") * _rate_factor(path, cols["g"][1])
    if len(G) == 0:
        raise IdentificationError(f"{path}: no data rows")
    if np.any(G <= 0):
        raise IdentificationError(f"{path}: strain rates G must be > 0")
    L = values("lc") * length_factor("lc")
    S = values("sc") * length_factor("sc")
    if np.any(L <= 0) or np.any(S <= 0):
        raise IdentificationError(f"{path}: lengths must be > 0")
    _check_plausible(path, L, S, cols, scaled)

    def sigma(skey, key, v):
        if skey not in cols:
            return rel_sigma * v
        # a sigma column in its own unit, else in the unit of its length column
        return values(skey) * length_factor(skey if cols[skey][1] is not None else key)

    sL, sS = sigma("sigma_lc", "lc", L), sigma("sigma_sc", "sc", S)
    if np.any(sL <= 0) or np.any(sS <= 0):
        raise IdentificationError(f"{path}: uncertainties must be > 0")
    if np.any(sL > L) or np.any(sS > S):
        raise IdentificationError(f"{path}: an uncertainty exceeds its length (check the "
                                  "sigma columns' units)")
    return Experiment(G, L, S, sL, sS, float(mu), float(a), str(path))


def _rate_factor(path, unit) -> float:
    if unit is None:
        return 1.0
    u = unit.lower().replace(" ", "")
    if u not in RATE_UNITS:
        raise IdentificationError(f"{path}: unknown strain-rate unit {unit!r} (use 1/s)")
    return RATE_UNITS[u]


def _check_plausible(path, L, S, cols, scaled):
    """Steady capsules in planar extension have 1 <= Lc/a and Sc/a <= 1 (to
    the measurement error); far outside, the lengths' unit is wrong."""
    ok = (L > 0.5) & (L < 30.0) & (S > 0.02) & (S < 2.0)
    if np.all(ok):
        return
    unitless = [cols[k][0] for k in ("lc", "sc") if cols[k][1] is None]
    how = (f"columns {unitless} have no unit and are read as "
           + ("lengths scaled by a" if scaled else "metres") if unitless else "check the units")
    raise IdentificationError(
        f"{path}: implausible lengths Lc/a in {L.min():.3g} .. {L.max():.3g}, Sc/a in "
        f"{S.min():.3g} .. {S.max():.3g} (a steady capsule has Lc/a >= 1 >= Sc/a): {how}; "
        "give units in the header, e.g. 'Lc [um]', or --scaled")


# ----------------------------------------------------------------------------
@dataclass
class Identification:
    """Result of ``identify``.  Moduli in N/m; intervals are 95 %."""

    identifiable: bool
    message: str
    C: float = np.nan
    C_ci95: tuple = (np.nan, np.nan)
    Gs: float = np.nan
    Gs_ci95: tuple = (np.nan, np.nan)
    Ga: float = np.nan
    Ga_ci95: tuple = (np.nan, np.nan)
    Ca: np.ndarray = field(default_factory=lambda: np.array([]))
    residuals: np.ndarray = field(default_factory=lambda: np.array([]))
    chi2_reduced: float = np.nan
    chi2_p: float = np.nan          # probability of a chi^2 this large if the model is right
    correlation: float = np.nan
    model_C_range: tuple = (np.nan, np.nan)
    model_Ca_range: tuple = (np.nan, np.nan)

    def summary(self) -> str:
        if not self.identifiable:
            return f"not identifiable: {self.message}"
        return (f"C  = {self.C:.4g}  (95 % CI {self.C_ci95[0]:.4g} .. {self.C_ci95[1]:.4g})\n"
                f"Gs = {self.Gs:.4g} N/m  (95 % CI {self.Gs_ci95[0]:.4g} .. "
                f"{self.Gs_ci95[1]:.4g})\n"
                f"Ga = Gs(1 + 2C) = {self.Ga:.4g} N/m  (95 % CI {self.Ga_ci95[0]:.4g} .. "
                f"{self.Ga_ci95[1]:.4g})\n"
                f"reduced chi^2 = {self.chi2_reduced:.3g}, corr(log Gs, log K) = "
                f"{self.correlation:.3f}; Ca of the points: "
                + ", ".join(f"{c:.3g}" for c in self.Ca))

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        for k, v in d.items():
            if isinstance(v, np.ndarray):
                d[k] = v.tolist()
            elif isinstance(v, tuple):
                d[k] = [float(t) for t in v]
        return d


def _refusals(active, lk_ci, model, res, chi2, dof, p_chi2) -> list:
    """Why a fit cannot be reported: a parameter at a bound of the model
    (named), an interval of C outside the model's range, or a chi^2 the model
    cannot make.  Empty when the fit stands."""
    lo_k, hi_k = model.logK_range
    problems = []
    if active[0] != 0:
        # log Gs at its lower bound: the most deformed point at the model's largest Ca;
        # at its upper bound: the least deformed point at the model's smallest Ca
        edge = ("largest", model.ca_max, "highest") if active[0] < 0 else \
            ("smallest", model.ca_min, "lowest")
        problems.append(f"the fit ran into the model's {edge[0]} Ca = {edge[1]:g} at the "
                        f"{edge[2]} flow rate (Gs is bounded there, the dataset's branches "
                        "end); the data lie outside the model")
    if lk_ci[0] < lo_k or lk_ci[1] > hi_k:
        problems.append(f"the data do not separate C from Gs: the 95 % interval of C "
                        f"({res.C_ci95[0]:.3g} .. {res.C_ci95[1]:.3g}) is not inside the "
                        f"model's range {model.C_range[0]:g} .. {model.C_range[1]:g}"
                        + (" (C ran into that bound)" if active[1] != 0 else "")
                        + "; measure at larger Ca, where Sc at given Lc depends on C")
    if p_chi2 < CHI2_P_MIN:
        problems.append(f"the model does not fit the data: reduced chi^2 = {chi2:.3g} on "
                        f"{dof} degrees of freedom (p = {p_chi2:.2g}); check the units and "
                        "the uncertainties, or the capsule is not a Skalak membrane")
    return problems


def identify(exp: Experiment, model: ShapeModel, z: float = 1.959963984540054) -> Identification:
    """Weighted least squares for (log Gs, log K); see the module docstring."""
    from scipy.optimize import least_squares

    lo_k, hi_k = model.logK_range
    base = exp.mu * exp.G * exp.a  # Ca * Gs

    def resid(p):
        lgs, lk = p
        Ca = base / np.exp(lgs)
        L, S = model._eval_logK(Ca, lk)
        return np.concatenate([(L - exp.L) / exp.sL, (S - exp.S) / exp.sS])

    n = exp.G.size
    common = dict(identifiable=False, model_C_range=model.C_range,
                  model_Ca_range=(model.ca_min, model.ca_max))
    n_rates = np.unique(exp.G).size
    if n_rates < 2:
        return Identification(message=f"need at least two distinct flow rates, got {n_rates} "
                              f"in {n} rows (2 unknowns, and one rate gives only one shape)",
                              **common)
    # start: Gs from the length of the most deformed point at mid-range K
    best = None
    for lk0 in np.linspace(lo_k, hi_k, 5):
        for ca0 in np.linspace(0.1 * model.ca_max, model.ca_max, 7):
            lgs0 = np.log(base.max() / ca0)
            r = resid([lgs0, lk0])
            c = float(r @ r)
            if best is None or c < best[0]:
                best = (c, lgs0, lk0)
    lgs_lo = np.log(base.max() / model.ca_max)
    lgs_hi = np.log(base.min() / max(model.ca_min, 1e-3 * model.ca_max))
    if lgs_lo > lgs_hi:
        return Identification(message=(
            f"the flow rates span a factor {exp.G.max() / exp.G.min():.3g}, more than the "
            f"model's Ca range {model.ca_min:g}..{model.ca_max:g} covers"), **common)
    x0 = [np.clip(best[1], lgs_lo, lgs_hi), best[2]]
    sol = least_squares(resid, x0, bounds=([lgs_lo, lo_k], [lgs_hi, hi_k]), x_scale=[1, 1],
                        xtol=1e-12, ftol=1e-12, gtol=1e-12)
    lgs, lk = sol.x
    J = sol.jac
    dof = max(2 * n - 2, 1)
    chi2 = float(sol.fun @ sol.fun) / dof
    from scipy.stats import chi2 as chi2_dist
    p_chi2 = float(chi2_dist.sf(chi2 * dof, dof))
    Ca = base / np.exp(lgs)
    try:
        cov = np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((2, 2), np.inf)
    if not np.all(np.isfinite(cov)) or np.linalg.cond(J.T @ J) > 1e12:
        return Identification(message="the Jacobian is singular: C and Gs are not separated",
                              Ca=Ca, **common)
    s_lgs, s_lk = np.sqrt(np.diag(cov))
    corr = float(cov[0, 1] / (s_lgs * s_lk))
    lk_ci = (lk - z * s_lk, lk + z * s_lk)
    C_of = lambda v: float(np.expm1(v) / 2.0)  # noqa: E731
    res = Identification(identifiable=True, message="", C=C_of(lk),
                         C_ci95=(C_of(lk_ci[0]), C_of(lk_ci[1])), Gs=float(np.exp(lgs)),
                         Gs_ci95=(float(np.exp(lgs - z * s_lgs)), float(np.exp(lgs + z * s_lgs))),
                         Ca=Ca, residuals=sol.fun, chi2_reduced=chi2, chi2_p=p_chi2,
                         correlation=corr,
                         model_C_range=model.C_range, model_Ca_range=(model.ca_min, model.ca_max))
    # Ga = Gs K: log Ga = lgs + lk, variance by the delta method
    s_lga = float(np.sqrt(cov[0, 0] + cov[1, 1] + 2 * cov[0, 1]))
    res.Ga = float(np.exp(lgs + lk))
    res.Ga_ci95 = (float(np.exp(lgs + lk - z * s_lga)), float(np.exp(lgs + lk + z * s_lga)))
    problems = _refusals(sol.active_mask, lk_ci, model, res, chi2, dof, p_chi2)
    if problems:
        res.identifiable = False
        res.message = "; ".join(problems)
        for k in ("C", "Gs", "Ga"):
            setattr(res, k, np.nan)
            setattr(res, f"{k}_ci95", (np.nan, np.nan))
    return res


def plot_identification(exp: Experiment, model: ShapeModel, result: Identification, path):
    """Data on the model curves Lc(Ca), Sc(Ca) (at the fitted C and at the
    dataset's branches), and the normalised residuals."""
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    ca = np.linspace(model.ca_min, model.ca_max, 200)
    for C in model.C_values:
        L, S = model(ca, C)
        axs[0].plot(L, S, color="0.8", lw=0.8)
        axs[0].text(L[-1], S[-1], f" C={C:g}", fontsize=7, color="0.5")
    if result.identifiable:
        L, S = model(ca, result.C)
        axs[0].plot(L, S, "k-", lw=2, label=f"model, C = {result.C:.3g}")
        Lf, Sf = model(result.Ca, result.C)
        axs[0].plot(Lf, Sf, "kx", label="model at fitted Ca")
        k = np.arange(result.residuals.size // 2)
        axs[1].plot(k, result.residuals[: k.size], "o", label="Lc")
        axs[1].plot(k, result.residuals[k.size:], "s", label="Sc")
        axs[1].axhline(0, color="k", lw=0.8)
        axs[1].set_xlabel("point (increasing G)")
        axs[1].set_ylabel("residual / sigma")
        axs[1].legend(frameon=False)
    else:
        axs[1].text(0.5, 0.5, "not identifiable:\n" + result.message, ha="center",
                    va="center", wrap=True, fontsize=8, transform=axs[1].transAxes)
        axs[1].set_axis_off()
    axs[0].errorbar(exp.L, exp.S, xerr=exp.sL, yerr=exp.sS, fmt="o", color="tab:red",
                    label="experiment")
    axs[0].set_xlabel("$L_c/a$")
    axs[0].set_ylabel("$S_c/a$")
    axs[0].legend(frameon=False, fontsize=8)
    fig.suptitle("Identification of (C, Gs) from steady (Lc, Sc)")
    fig.savefig(path, dpi=150, bbox_inches="tight")
    plt.close(fig)
    return Path(path)
