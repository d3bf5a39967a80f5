"""The normal stress balance split into its two terms (analysis/regimes.py)."""
import numpy as np
import pandas as pd
import pytest

from capscale.analysis.regimes import (collapse_fit, crossover_length, share_crossover,
                                       stress_terms)


def _table(a=0.1, b=0.012, noise=0.0, seed=0):
    """Synthetic Skalak branches that obey Ca = a L^2.5 + b C L^2 exactly (with
    relative noise), tau_L = a L^3.5 and tau_W/W = b C L^2 (W = L^-1/2)."""
    rng = np.random.default_rng(seed)
    rows = []
    for C in (0.5, 1.0, 5.0, 100.0):
        for L in np.linspace(1.2, 4.0, 12):
            W = L ** -0.5
            Ca = (a * L ** 2.5 + b * C * L ** 2) * (1 + noise * rng.standard_normal())
            rows.append(dict(law="skalak", C=C, Ca=Ca, Lc=L, Wc=W, tau_L_y=a * L ** 3.5,
                             tau_W_y=b * C * L ** 2 * W))
    rows.append(dict(law="neo-hookean", C=0.0, Ca=0.3, Lc=2.0, Wc=0.7, tau_L_y=1.0,
                     tau_W_y=0.1))
    return pd.DataFrame(rows)


def test_terms_add_up_and_the_share_is_the_lateral_fraction():
    t = stress_terms(_table())
    assert np.allclose(t.balance, t.elongation_term + t.lateral_term)
    sk = t[t.law == "skalak"]
    assert np.allclose(sk.balance, sk.Ca)
    L, C = sk.Lc.to_numpy(), sk.C.to_numpy()
    want = 0.012 * C / (0.1 * L ** 0.5 + 0.012 * C)
    assert np.allclose(sk.lateral_share, want)


def test_collapse_fit_recovers_the_two_prefactors():
    f = collapse_fit(_table(), min_Lc=1.0)
    assert f.a == pytest.approx(0.1, rel=1e-10) and f.b == pytest.approx(0.012, rel=1e-10)
    assert f.rms_relative < 1e-12 and f.hardness == (0.5, 100.0) and f.n == 48
    noisy = collapse_fit(_table(noise=0.05, seed=3), min_Lc=1.0)
    assert abs(noisy.a - 0.1) < 4 * noisy.a_se and abs(noisy.b - 0.012) < 4 * noisy.b_se
    assert 0.02 < noisy.rms_relative < 0.08
    assert noisy.predict(2.0, 5.0) == pytest.approx(noisy.a * 2 ** 2.5 + noisy.b * 20)
    with pytest.raises(ValueError, match="two or more"):
        collapse_fit(_table(), min_Lc=10.0)


def test_share_crossover_where_the_terms_are_equal():
    """The share a/(a + b) crosses 0.6 where b C = 1.5 a L^0.5: with a = 0.1,
    b = 0.2 at L = 16/9 for C = 1 (on the grid 1.2-4), for C = 0.5 below it;
    the share falls with L (direction -1).  With b = 0.05 no branch crosses 1/2
    on the grid (C = 1 at L = 0.25, C = 5 at L = 6.25)."""
    assert share_crossover(_table(a=0.1, b=0.05)).empty
    x = share_crossover(_table(a=0.1, b=0.2), share=0.6)
    row = x[x.C == 1.0].iloc[0]
    assert row.Lc == pytest.approx(16 / 9, rel=2e-3) and row.direction == -1
    assert 0.5 not in set(x.C)


def test_crossover_length_rules():
    assert crossover_length(5.0) == 25.0 and crossover_length(5.0, "paper") == 5.0
    with pytest.raises(ValueError):
        crossover_length(5.0, "other")
