"""How fast a stable steady state relaxes: the least stable mode's decay rate
along the Skalak branches, and the one curve the hard capsules share.

The stability table gives the rightmost eigenvalue in units of G
(``growth_rate_G``).  Multiplied by -Ca it is the decay rate in units of
Gs/(mu a), the membrane's own time scale.  For C >= 100 the decay rates of
every branch lie on one power law of L_c (book/dynamics.md): the slowest mode
is set by the shear modulus, and the area modulus has dropped out.
"""
import numpy as np
import pandas as pd

from .fits import PowerLaw, fit_power_law

HARD = 100.0
"""The hardness from which the decay rates are one curve of L_c (measured:
C = 100, 300 and 1000 to 1.6 %; C = 30 leaves it as it lengthens)."""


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
