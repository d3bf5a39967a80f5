"""Which tension holds the capsule: the two terms of the normal stress balance.

Eq. 4.5 writes the capillary number as the sum of an elongation term
tau_L/L_c and a lateral term tau_W/W_c (tensions at the top point, y axis).
Eq. 4.9 estimates them as L_c^2.5 and C L_c^2, so that the lateral term
should win when C > L_c^(1/2); the paper's own wording is C >> L_c/a.  Here
the two terms are taken from the measured tensions, state by state, and
eq. 4.9 is fitted over all Skalak branches with one prefactor per term.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def stress_terms(table):
    """The table with the columns ``elongation_term`` (tau_L^y/L_c),
    ``lateral_term`` (tau_W^y/W_c), their sum ``balance`` (eq. 4.5 with unit
    prefactors) and ``lateral_share`` = lateral / (elongation + lateral)."""
    out = table.copy()
    out["elongation_term"] = out["tau_L_y"] / out["Lc"]
    out["lateral_term"] = out["tau_W_y"] / out["Wc"]
    out["balance"] = out["elongation_term"] + out["lateral_term"]
    out["lateral_share"] = out["lateral_term"] / out["balance"]
    return out


def crossover_length(C: float, rule: str = "eq4.9") -> float:
    """The length L_c at which the lateral term takes over at hardness C:
    from the two terms of eq. 4.9 (C = L_c^(1/2), ``"eq4.9"``) or the
    paper's C = L_c/a (``"paper"``, the edge of its C >> L_c/a)."""
    if rule == "eq4.9":
        return float(C) ** 2
    if rule == "paper":
        return float(C)
    raise ValueError(f"rule must be 'eq4.9' or 'paper', got {rule!r}")


def share_crossover(table, share: float = 0.5, min_Ca: float = 0.0):
    """For each Skalak branch whose lateral share crosses ``share`` (among
    states with Ca >= min_Ca), the (C, L_c) of the crossing, linearly
    interpolated in L_c between the two states that bracket it; a DataFrame
    with columns C, Lc, direction (+1: the share rises through it)."""
    import pandas as pd

    t = stress_terms(table[(table["law"] == "skalak") & (table["Ca"] >= min_Ca)])
    rows = []
    for C, r in t.groupby("C"):
        r = r.sort_values("Lc")
        s, L = r["lateral_share"].to_numpy() - share, r["Lc"].to_numpy()
        for i in np.flatnonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0):
            f = s[i] / (s[i] - s[i + 1])
            rows.append(dict(C=float(C), Lc=float(L[i] + f * (L[i + 1] - L[i])),
                             direction=int(np.sign(s[i + 1] - s[i]))))
    return pd.DataFrame(rows, columns=["C", "Lc", "direction"])


@dataclass
class CollapseFit:
    """Ca = a L_c^2.5 + b C L_c^2 (eq. 4.9) fitted over many branches."""

    a: float
    b: float
    a_se: float
    b_se: float
    n: int
    min_Lc: float
    rms_relative: float          # rms of (Ca_fit - Ca) / Ca over the fitted states
    by_branch: dict              # C -> rms relative misfit of that branch
    hardness: tuple              # (C_min, C_max) of the fitted branches

    def predict(self, Lc, C):
        Lc = np.asarray(Lc, dtype=float)
        return self.a * Lc ** 2.5 + self.b * C * Lc ** 2


def collapse_fit(table, min_Lc: float = 1.5, min_C: float = 0.5,
                 max_C: float = np.inf) -> CollapseFit:
    """Fit eq. 4.9 with one prefactor per term to every Skalak state with
    min_C <= C <= max_C (by default the spindle capsules and harder: the
    lamellar ones follow eq. 4.18 instead) and L_c >= min_Lc: weighted least
    squares (statsmodels WLS, weights 1/Ca^2, i.e. relative misfits) without
    intercept."""
    import statsmodels.api as sm

    t = table[(table["law"] == "skalak") & (table["C"] >= min_C) & (table["C"] <= max_C)
              & (table["Lc"] >= min_Lc)]
    if len(t) < 3 or t["C"].nunique() < 2:
        raise ValueError(f"collapse_fit needs states of two or more Skalak branches with "
                         f"{min_C} <= C <= {max_C} and L_c >= {min_Lc}; found {len(t)} states")
    L, C, Ca = (t[k].to_numpy(dtype=float) for k in ("Lc", "C", "Ca"))
    X = np.column_stack([L ** 2.5, C * L ** 2])
    res = sm.WLS(Ca, X, weights=1.0 / Ca ** 2).fit()
    (a, b), (sa, sb) = res.params, res.bse
    rel = (X @ res.params - Ca) / Ca
    by = {float(c): float(np.sqrt(np.mean(rel[C == c] ** 2))) for c in np.unique(C)}
    return CollapseFit(float(a), float(b), float(sa), float(sb), len(t), float(min_Lc),
                       float(np.sqrt(np.mean(rel ** 2))), by, (float(C.min()), float(C.max())))
