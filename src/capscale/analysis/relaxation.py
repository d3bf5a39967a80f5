"""How fast a stable steady state relaxes: the least stable mode's decay rate
along the Skalak branches, and the curve the hard capsules approach.

The stability table gives the rightmost eigenvalue in units of G
(``growth_rate_G``).  Multiplied by -Ca it is the decay rate in units of
Gs/(mu a), the membrane's own time scale.  At a given L_c it rises with C
towards a limit, the hard capsules' curve (book/dynamics.md): the slowest mode
is then set by the shear modulus, the area modulus having dropped out.  Each
branch leaves that curve, below it, as it lengthens (:func:`gap_to_harder`).
"""
import numpy as np
import pandas as pd

from .fits import PowerLaw, fit_power_law

HARD = 100.0
"""The hardness from which the power law of :func:`hard_relaxation_curve` is
fitted (measured on 28 states of C = 100, 300 and 1000: within 5 % of it, and
C = 100 falls below C = 300 by up to 1.3 % at the same L_c)."""


def decay_rates(table: pd.DataFrame) -> pd.DataFrame:
    """The stable Skalak states of ``table`` (growth_rate_G < 0), with ``rate``
    the least stable mode's decay rate in units of Gs/(mu a), sorted by C and
    L_c.  ``table`` needs law, C, Ca, Lc and growth_rate_G."""
    missing = {"law", "C", "Ca", "Lc", "growth_rate_G"} - set(table.columns)
    if missing:
        raise KeyError(f"decay_rates needs the columns {sorted(missing)}")
    r = table[(table["law"] == "skalak") & (table["growth_rate_G"] < 0)]
    r = r.assign(rate=-r["growth_rate_G"] * r["Ca"])
    return r.sort_values(["C", "Lc"]).reset_index(drop=True)


def hard_relaxation_curve(rates: pd.DataFrame, C_min: float = HARD) -> PowerLaw:
    """The power law rate = A L_c^k through the states with C >= C_min
    (statsmodels OLS in log-log, with its standard error), from
    :func:`decay_rates`."""
    hard = rates[rates["C"] >= C_min]
    if (hard["rate"] <= 0).any():
        raise ValueError(f"a state with C >= {C_min:g} grows: "
                         f"{hard.loc[hard['rate'] <= 0, ['C', 'Ca']].to_dict('records')}")
    return fit_power_law(hard["Lc"].to_numpy(), hard["rate"].to_numpy(),
                         quantity="decay rate [Gs/(mu a)]", label=f"C >= {C_min:g}")


def departure(rates: pd.DataFrame, curve: PowerLaw) -> np.ndarray:
    """Each state's decay rate relative to the curve at its L_c, minus one."""
    return rates["rate"].to_numpy() / curve(rates["Lc"].to_numpy()) - 1.0


def gap_to_harder(rates: pd.DataFrame, C: float, harder: float) -> pd.DataFrame:
    """The decay rate of branch ``C`` relative to that of the harder branch
    ``harder`` at the same L_c, minus one, at each state of ``C`` inside the
    harder branch's range of L_c (``gap``).  The harder rate is interpolated
    linearly in log-log; ``interpolation`` is how far that is from a cubic
    spline through the same points (relative), the size of a gap the
    interpolation cannot tell from zero.  Both branches need >= 3 states."""
    from scipy.interpolate import CubicSpline

    soft, hard = (rates[np.isclose(rates["C"], c)].sort_values("Lc") for c in (C, harder))
    if len(soft) < 3 or len(hard) < 3:
        raise ValueError(f"gap_to_harder needs >= 3 stable states on C = {C:g} and on "
                         f"C = {harder:g}, got {len(soft)} and {len(hard)}")
    logL, logr = np.log(hard["Lc"].to_numpy()), np.log(hard["rate"].to_numpy())
    inside = soft[soft["Lc"].between(hard["Lc"].min(), hard["Lc"].max())]
    x = np.log(inside["Lc"].to_numpy())
    linear = np.exp(np.interp(x, logL, logr))
    cubic = np.exp(CubicSpline(logL, logr)(x))
    return pd.DataFrame(dict(C=float(C), harder=float(harder), Ca=inside["Ca"].to_numpy(),
                             Lc=inside["Lc"].to_numpy(),
                             gap=inside["rate"].to_numpy() / linear - 1.0,
                             interpolation=np.abs(linear / cubic - 1.0)))


def approach_exponents(Ca, rate, Ca_star: float) -> np.ndarray:
    """The local exponents p of |rate| ~ (Ca* - Ca)^p between consecutive
    states below a fold at Ca* (Ca increasing; ``rate`` the least stable
    eigenvalue's real part, in a unit that does not depend on Ca).  At a
    saddle-node the critical eigenvalue vanishes like (Ca* - Ca)^(1/2), so p
    tends to 1/2 as the states near the fold."""
    Ca = np.asarray(Ca, dtype=float)
    rate = np.abs(np.asarray(rate, dtype=float))
    if not (np.all(np.diff(Ca) > 0) and Ca.max() < Ca_star):
        raise ValueError("approach_exponents: the states must rise in Ca below Ca*")
    return np.diff(np.log(rate)) / np.diff(np.log(Ca_star - Ca))
