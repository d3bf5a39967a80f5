"""The hard capsules (C = 30 ... 1000, issue 14) in the committed dataset,
against the scaling analysis of section 4: eq. 4.9's lateral term C L_c^2 and
eq. 4.8's tau_W ~ C L_c^1.5 (book/hardness.md)."""
import numpy as np
import pandas as pd
import pytest

import capscale
from capscale.analysis.fits import fit_branch
from capscale.analysis.regimes import stress_terms
from capscale.dataset import data_dir, load_table, select_branch

HARD = (30.0, 100.0, 300.0, 1000.0)
FITTED = (100.0, 300.0, 1000.0)           # the C >= 100
PREDICTED = {"Ca": 2.0, "tau_W_y": 1.5}   # eqs. 4.9 and 4.8 for C >> L_c
FIT_FROM = 1.8                           # L_c >= this: the elongated states


@pytest.fixture(scope="module")
def table():
    return load_table()


def _branch(table, C):
    r = select_branch(table, "skalak", C).sort_values("Ca")
    assert len(r) >= 8, f"C = {C:g} has {len(r)} states"
    return r


def _local_slopes(r, quantity, from_Lc=1.5):
    """d log q / d log L_c between neighbouring states, at their mean L_c."""
    L, q = r["Lc"].to_numpy(), r[quantity].to_numpy()
    s = np.diff(np.log(q)) / np.diff(np.log(L))
    Lm = np.sqrt(L[1:] * L[:-1])
    return Lm[Lm >= from_Lc], s[Lm >= from_Lc]


@pytest.mark.parametrize("C", HARD)
def test_each_hard_branch_reaches_lc_2_5_or_its_end_is_recorded(table, C):
    """Each branch reaches L_c = 2.5, or its last step is a recorded failure
    (the branch end, book/hardness.md); its states carry the hard-branch
    numerics (the Newton closest point, data/sweep.toml: the active-set routine with
    the exact Hessian, which 0.2 ran without it)."""
    r = _branch(table, C)
    fails = pd.read_csv(data_dir() / "failures.csv")
    ended = fails[(fails.law == "skalak") & np.isclose(fails.C, C)]
    assert r.Lc.max() >= 2.5 or len(ended) == 1, (C, r.Lc.max())
    if len(ended):
        assert ended.Ca.iloc[0] > r.Ca.max()
    st = capscale.load(data_dir() / "states" / r.file.iloc[-1])
    assert (st.quadrature or {}).get("projection") == "newton"


@pytest.mark.parametrize("C", HARD)
def test_hard_capsules_are_held_by_their_lateral_tension(table, C):
    """The lateral term tau_W^y/W_c carries more than half of eq. 4.5 on every
    elongated state of a hard branch (L_c >= 1.5): the third regime."""
    t = stress_terms(_branch(table, C))
    t = t[t.Lc >= 1.5]
    assert len(t) >= 3 and (t.lateral_share > 0.5).all(), t.lateral_share.min()


@pytest.mark.parametrize("quantity", list(PREDICTED))
@pytest.mark.parametrize("C", FITTED)
def test_local_exponents_fall_along_the_branch(table, C, quantity):
    """The local exponent of Ca and of tau_W^y in L_c (beyond L_c = 1.5) falls
    along each branch from well above the eq. 4.8/4.9 value: the asymptote is
    approached from above, slowly (book/hardness.md)."""
    Lm, s = _local_slopes(_branch(table, C), quantity)
    assert len(s) >= 4
    assert np.all(np.diff(s) < 0.02), np.round(s, 2)
    assert s[0] > PREDICTED[quantity] + 1.0


@pytest.mark.xfail(raises=AssertionError, strict=True,
                   reason="at L_c <= 2.6 the hard branches are not yet asymptotic: fitted "
                          "exponents over L_c >= 1.8 lie well above eqs. 4.8 and 4.9 "
                          "(measured in book/hardness.md)")
@pytest.mark.parametrize("quantity", list(PREDICTED))
@pytest.mark.parametrize("C", FITTED)
def test_fitted_exponents_match_eqs_4_8_and_4_9(table, C, quantity):
    """Power-law fit of Ca and tau_W^y against L_c over L_c >= 1.8 (the exponent
    of Ca/C and tau_W/C): within three standard errors of the prediction."""
    f = fit_branch(table, "skalak", C, quantity, lc_min=FIT_FROM)
    gap = f.exponent - PREDICTED[quantity]
    assert abs(gap) <= 3 * f.stderr, (f"C = {C:g} {quantity}: {f.exponent:.2f} +- "
                                      f"{f.stderr:.2f} against {PREDICTED[quantity]}")
