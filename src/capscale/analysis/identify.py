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

One rectangular interpolant cannot span C = 0 ... 1000: a hard capsule needs
Ca of order C to deform, and the soft branches would lose their large-Ca part
to the hard ones' common range.  ``ShapeModel.panels`` builds overlapping
models (C = 0-1, 0 < C <= 10 in Ca, C >= 10 in Ca/K) and ``identify_best``
takes the identifiable fit with the smallest chi^2.  For a very hard capsule
the shape at a given Ca/K hardly depends on C (the lateral, area-dilatation
tension carries the load, book/hardness.md); then C is not separated from Gs,
and what the data do fix, Ga = Gs(1 + 2C), is given with its interval.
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
    """Smooth Lc(Ca, C), Sc(Ca, C) from the dataset's Skalak branches with
    C_min < C <= C_max.

    With ``scaled`` the branches are interpolated in x = Ca / K instead of Ca
    (K = 1 + 2C): a hard capsule needs Ca of order C to deform (eq. 4.9's
    lateral term), so its branches cover a common range of Ca/K, not of Ca.
    """

    def __init__(self, table, min_branches: int = 4, C_min: float = 0.0,
                 C_max: float = 10.0, scaled: bool = False, name: str = ""):
        from scipy.interpolate import CubicSpline, RectBivariateSpline

        # by default every Skalak branch with 0 < C <= 10: the C <= 0 branches end
        # early (C = 0 at Ca = 1.125, C = -0.25 at 0.011, book/softer.md) and would cut
        # the model's common Ca range to theirs; the hard ones (C > 10) deform on a
        # scale of Ca ~ C and get their own scaled model (``ShapeModel.panels``)
        sk = table[(table["law"] == "skalak") & (table["C"] > C_min) & (table["C"] <= C_max)]
        branches = []
        for C, rows in sk.groupby("C"):
            rows = rows.sort_values("Ca")
            if len(rows) >= 4:
                branches.append((float(C), rows))
        if len(branches) < min_branches:
            raise IdentificationError(
                f"the dataset has {len(branches)} Skalak branches with {C_min:g} < C <= "
                f"{C_max:g} and >= 4 states; identification needs >= {min_branches} "
                "(run `make data`)")
        self.scaled = bool(scaled)
        self.name = name or (f"{C_min:g} < C <= {C_max:g}" + (", in Ca/K" if scaled else ""))
        self.C_values = np.array([b[0] for b in branches])
        logK = np.log1p(2.0 * self.C_values)
        K = np.exp(logK)
        # every branch starts at the sphere (Ca = 0: Lc = Sc = 1) with the
        # first-order slope dLc/dCa = -dSc/dCa = dD/dCa = (5/4)(3 + 1/K), which
        # bridges the low-Ca gap where the bending-free membrane is compressed
        scale = K if self.scaled else np.ones_like(K)
        self.x_min = 0.0
        self.x_max = min(float(r["Ca"].max()) / k for (_, r), k in zip(branches, scale,
                                                                       strict=True))
        x = np.linspace(self.x_min, self.x_max, 61)

        def spline(C, k, rows, col, sign):
            xs = np.concatenate([[0.0], rows["Ca"].to_numpy() / k])
            y = np.concatenate([[1.0], rows[col].to_numpy()])
            if self.scaled:
                # no first-order slope: for a hard capsule it holds only while
                # Ca < ~1/(14 C) (where 3.75 Ca meets eq. 4.9's (Ca/C)^(1/2)), far
                # below the first computed state; beyond, Lc - 1 grows like (Ca/C)^(1/2)
                return CubicSpline(xs, y)(x)
            slope = sign * small_deformation_slope("skalak", C)
            return CubicSpline(xs, y, bc_type=((1, slope), "not-a-knot"))(x)

        Lg = np.array([spline(C, k, r, "Lc", 1.0) for (C, r), k in
                       zip(branches, scale, strict=True)]).T
        Sg = np.array([spline(C, k, r, "Sc", -1.0) for (C, r), k in
                       zip(branches, scale, strict=True)]).T
        self._L = RectBivariateSpline(x, logK, Lg, kx=3, ky=min(3, len(logK) - 1))
        self._S = RectBivariateSpline(x, logK, Sg, kx=3, ky=min(3, len(logK) - 1))
        self.first_computed_Ca = {C: float(r["Ca"].min()) for C, r in branches}
        self.logK_range = (float(logK.min()), float(logK.max()))

    @classmethod
    def panels(cls, table) -> list:
        """The models that together cover the dataset's Skalak hardnesses: C = 0 to 1
        on the common Ca range of the C = 0 branch (if it is in the table), 0 < C <= 10
        in Ca, and C >= 10 in Ca/K (if there are enough hard branches)."""
        out = []
        for kw in (dict(C_min=-1e-9, C_max=1.0, name="0 <= C <= 1"),
                   dict(name="0 < C <= 10"),
                   dict(C_min=9.999, C_max=np.inf, scaled=True, name="C >= 10, in Ca/K")):
            try:
                out.append(cls(table, **kw))
            except IdentificationError:
                continue
        if not out:
            raise IdentificationError("no Skalak branches to identify with (run `make data`)")
        return out

    @property
    def C_range(self):
        return tuple(float(np.expm1(v) / 2.0) for v in self.logK_range)

    @property
    def ca_min(self):
        """The smallest Ca of the model's range (at its largest C when scaled)."""
        return self.x_min * (np.exp(self.logK_range[1]) if self.scaled else 1.0)

    @property
    def ca_max(self):
        """The largest Ca of the model's range (at its smallest C when scaled)."""
        return self.x_max * (np.exp(self.logK_range[0]) if self.scaled else 1.0)

    def ca_range(self, C: float) -> tuple:
        """The Ca range the model covers at hardness C."""
        k = 1.0 + 2.0 * C if self.scaled else 1.0
        return self.x_min * k, self.x_max * k

    def __call__(self, Ca, C):
        """(Lc, Sc) at Ca (array) and hardness C."""
        return self._eval_logK(Ca, np.log1p(2.0 * C))

    def _eval_logK(self, Ca, logK):
        Ca = np.asarray(Ca, dtype=float)
        return self._eval_x(Ca / np.exp(logK) if self.scaled else Ca, logK)

    def _eval_x(self, x, logK):
        """(Lc, Sc) at the model's own variable x (Ca, or Ca/K when scaled)."""
        lk = logK * np.ones_like(x)
        return self._L.ev(x, lk), self._S.ev(x, lk)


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
    model: str = ""                 # which ShapeModel (panel) the result comes from

    def summary(self) -> str:
        if not self.identifiable:
            return f"not identifiable: {self.message}"
        where = f" (model {self.model})" if self.model else ""
        return (f"C  = {self.C:.4g}  (95 % CI {self.C_ci95[0]:.4g} .. {self.C_ci95[1]:.4g})\n"
                f"Gs = {self.Gs:.4g} N/m  (95 % CI {self.Gs_ci95[0]:.4g} .. "
                f"{self.Gs_ci95[1]:.4g})\n"
                f"Ga = Gs(1 + 2C) = {self.Ga:.4g} N/m  (95 % CI {self.Ga_ci95[0]:.4g} .. "
                f"{self.Ga_ci95[1]:.4g})\n"
                f"reduced chi^2 = {self.chi2_reduced:.3g}, corr(log Gs, log K) = "
                f"{self.correlation:.3f}; Ca of the points: "
                + ", ".join(f"{c:.3g}" for c in self.Ca) + where)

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
        edge = ("largest", model.x_max, "highest") if active[0] < 0 else \
            ("smallest", model.x_min, "lowest")
        var = "Ca/K" if model.scaled else "Ca"
        problems.append(f"the fit ran into the model's {edge[0]} {var} = {edge[1]:g} at the "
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
    """Weighted least squares for (log Gs, log K); see the module docstring.

    The unknowns are (log Gs + s log K, log K) with s = 1 for a scaled model
    (then the first is log Ga and x = Ca/K = mu G a / Ga) and s = 0 otherwise,
    so that the model's range of x is a box in them."""
    from scipy.optimize import least_squares

    lo_k, hi_k = model.logK_range
    s = 1.0 if model.scaled else 0.0
    base = exp.mu * exp.G * exp.a  # Ca * Gs, or x * Gs K when scaled

    def resid(p):
        lp, lk = p
        L, S = model._eval_x(base / np.exp(lp), lk)
        return np.concatenate([(L - exp.L) / exp.sL, (S - exp.S) / exp.sS])

    n = exp.G.size
    common = dict(identifiable=False, model_C_range=model.C_range,
                  model_Ca_range=(model.ca_min, model.ca_max), model=model.name)
    n_rates = np.unique(exp.G).size
    if n_rates < 2:
        return Identification(message=f"need at least two distinct flow rates, got {n_rates} "
                              f"in {n} rows (2 unknowns, and one rate gives only one shape)",
                              **common)
    # starts: for each of five K across the model's range, the Gs (from the most
    # deformed point) that fits best there; the fit runs from each (a hard capsule's
    # misfit has more than one valley along C) and keeps the least chi^2
    starts = []
    for lk0 in np.linspace(lo_k, hi_k, 5):
        best = None
        for x0 in np.linspace(0.1 * model.x_max, model.x_max, 7):
            lp0 = np.log(base.max() / x0)
            r = resid([lp0, lk0])
            c = float(r @ r)
            if best is None or c < best[0]:
                best = (c, lp0, lk0)
        starts.append(best)
    lp_lo = np.log(base.max() / model.x_max)
    lp_hi = np.log(base.min() / max(model.x_min, 1e-3 * model.x_max))
    if lp_lo > lp_hi:
        return Identification(message=(
            f"the flow rates span a factor {exp.G.max() / exp.G.min():.3g}, more than the "
            f"model's range of {'Ca/K' if model.scaled else 'Ca'} "
            f"{model.x_min:g}..{model.x_max:g} covers"), **common)
    sol = min((least_squares(resid, [np.clip(lp0, lp_lo, lp_hi), lk0],
                             bounds=([lp_lo, lo_k], [lp_hi, hi_k]), x_scale=[1, 1],
                             xtol=1e-12, ftol=1e-12, gtol=1e-12)
               for _, lp0, lk0 in starts), key=lambda s: s.cost)
    lp, lk = sol.x
    lgs = lp - s * lk
    J = sol.jac
    dof = max(2 * n - 2, 1)
    chi2 = float(sol.fun @ sol.fun) / dof
    from scipy.stats import chi2 as chi2_dist
    p_chi2 = float(chi2_dist.sf(chi2 * dof, dof))
    Ca = base / np.exp(lgs)
    try:
        cov_p = np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov_p = np.full((2, 2), np.inf)
    if not np.all(np.isfinite(cov_p)) or np.linalg.cond(J.T @ J) > 1e12:
        res = Identification(message="the Jacobian is singular: C and Gs are not separated",
                             Ca=Ca, chi2_reduced=chi2, chi2_p=p_chi2, **common)
        j0 = float(J[:, 0] @ J[:, 0])
        if model.scaled and j0 > 0 and p_chi2 >= CHI2_P_MIN:
            # the shape depends on x = mu G a / Ga alone: lp = log Ga is fixed
            h = z / np.sqrt(j0)
            res.Ga, res.Ga_ci95 = float(np.exp(lp)), (float(np.exp(lp - h)),
                                                      float(np.exp(lp + h)))
            res.message += _ga_clause(res.Ga_ci95)
        return res
    A = np.array([[1.0, -s], [0.0, 1.0]])      # (lp, lk) -> (log Gs, log K)
    cov = A @ cov_p @ A.T
    s_lgs, s_lk = np.sqrt(np.diag(cov))
    corr = float(cov[0, 1] / (s_lgs * s_lk))
    lk_ci = (lk - z * s_lk, lk + z * s_lk)
    C_of = lambda v: float(np.expm1(v) / 2.0)  # noqa: E731
    res = Identification(identifiable=True, message="", C=C_of(lk),
                         C_ci95=(C_of(lk_ci[0]), C_of(lk_ci[1])), Gs=float(np.exp(lgs)),
                         Gs_ci95=(float(np.exp(lgs - z * s_lgs)), float(np.exp(lgs + z * s_lgs))),
                         Ca=Ca, residuals=sol.fun, chi2_reduced=chi2, chi2_p=p_chi2,
                         correlation=corr, model_C_range=model.C_range,
                         model_Ca_range=(model.ca_min, model.ca_max), model=model.name)
    # Ga = Gs K: log Ga = lgs + lk, variance by the delta method
    s_lga = float(np.sqrt(cov[0, 0] + cov[1, 1] + 2 * cov[0, 1]))
    res.Ga = float(np.exp(lgs + lk))
    res.Ga_ci95 = (float(np.exp(lgs + lk - z * s_lga)), float(np.exp(lgs + lk + z * s_lga)))
    problems = _refusals(sol.active_mask, lk_ci, model, res, chi2, dof, p_chi2)
    if problems:
        res.identifiable = False
        res.message = "; ".join(problems)
        separable = not any("do not separate" in p for p in problems)
        fits = p_chi2 >= CHI2_P_MIN and sol.active_mask[0] == 0
        if not separable and fits:
            # the fit stands but C is not separated from Gs: say what the data do fix
            res.message += _ga_clause(res.Ga_ci95)
        keep = ("Ga",) if (not separable and fits) else ()
        for k in ("C", "Gs", "Ga"):
            if k in keep:
                continue
            setattr(res, k, np.nan)
            setattr(res, f"{k}_ci95", (np.nan, np.nan))
    return res


def _ga_clause(ci95) -> str:
    """What a fit that does not separate C from Gs still determines: Ga = Gs K."""
    return (f"; what they do determine is Ga = Gs(1 + 2C), 95 % within "
            f"{ci95[0]:.3g} .. {ci95[1]:.3g} N/m")


def identify_best(exp: Experiment, models: list) -> Identification:
    """``identify`` with each model of ``ShapeModel.panels``: the identifiable
    result with the smallest reduced chi^2; if none is identifiable, the
    refusal of the model that fits best, with the others' reasons appended."""
    results = [identify(exp, m) for m in models]
    ok = [r for r in results if r.identifiable]
    if ok:
        return min(ok, key=lambda r: r.chi2_reduced)
    fitted = [r for r in results if np.isfinite(r.chi2_reduced)]
    best = min(fitted, key=lambda r: r.chi2_reduced) if fitted else results[0]
    others = [f"[{r.model}] {r.message}" for r in results if r is not best]
    if others:
        best.message = f"[{best.model}] {best.message}; " + "; ".join(others)
    return best


def plot_identification(exp: Experiment, model: ShapeModel, result: Identification, path):
    """Data on the model curves Lc(Ca), Sc(Ca) (at the fitted C and at the
    dataset's branches), and the normalised residuals."""
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    def curve(C):
        return model(np.linspace(*model.ca_range(C), 200), C)

    for C in model.C_values:
        L, S = curve(C)
        axs[0].plot(L, S, color="0.8", lw=0.8)
        axs[0].text(L[-1], S[-1], f" C={C:g}", fontsize=7, color="0.5")
    if result.identifiable:
        L, S = curve(result.C)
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
