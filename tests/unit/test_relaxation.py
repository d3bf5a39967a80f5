"""The decay rates of the stability table, the hard capsules' curve and the
gaps between branches."""
import numpy as np
import pandas as pd
import pytest

from capscale.analysis.relaxation import (decay_rates, departure, gap_to_harder,
                                         hard_relaxation_curve)


def table(rows):
    return pd.DataFrame(rows, columns=["law", "C", "Ca", "Lc", "growth_rate_G"])


def test_decay_rate_is_in_membrane_units_and_keeps_the_stable_skalak_rows():
    t = table([("skalak", 300.0, 9.0, 1.75, -0.25), ("skalak", 1.0, 1.0, 1.3, np.nan),
               ("neo-hookean", 0.0, 0.2, 1.2, -1.0), ("skalak", 100.0, 3.0, 1.4, -0.8)])
    r = decay_rates(t)
    assert list(r["C"]) == [100.0, 300.0]                 # sorted, NaN and NH dropped
    assert np.allclose(r["rate"], [2.4, 2.25])            # -growth_rate_G * Ca
    with pytest.raises(KeyError, match="Lc"):
        decay_rates(t.drop(columns="Lc"))


def test_hard_curve_is_fitted_on_the_hard_states_only_and_departures_are_relative():
    L = np.array([1.3, 1.5, 1.8, 2.1, 2.4])
    Cs = [100, 100, 300, 300, 1000]
    hard = [("skalak", C, 1.0, l, -1.17 * l**1.35) for C, l in zip(Cs, L, strict=True)]
    soft = [("skalak", 10.0, 1.0, 1.6, -0.5 * 1.17 * 1.6**1.35)]
    r = decay_rates(table(hard + soft))
    curve = hard_relaxation_curve(r)
    assert curve.n == 5 and np.isclose(curve.exponent, 1.35) and np.isclose(curve.prefactor, 1.17)
    off = departure(r, curve)
    assert np.allclose(off[r["C"] >= 100], 0, atol=1e-12)
    assert np.isclose(off[r["C"] == 10][0], -0.5)
    # a growing state has no decay rate: left out, and refused by the fit if given
    grow = table(hard + [("skalak", 300.0, 21.0, 2.4, 0.35)])
    assert len(decay_rates(grow)) == len(hard)
    with pytest.raises(ValueError, match="grows"):
        hard_relaxation_curve(grow.assign(rate=-grow["growth_rate_G"] * grow["Ca"]))


def test_gap_to_harder_is_relative_at_the_same_length_and_knows_its_interpolation_error():
    L = np.linspace(1.3, 2.5, 7)
    hard = [("skalak", 300.0, 1.0, l, -1.2 * l**1.3) for l in L]
    # the softer branch: 2 % slower at every L_c, one state outside the harder range
    soft = [("skalak", 100.0, 1.0, l, -0.98 * 1.2 * l**1.3) for l in (1.2, 1.45, 1.9, 2.3)]
    g = gap_to_harder(decay_rates(table(hard + soft)), 100, 300)
    assert list(g["Lc"]) == [1.45, 1.9, 2.3]
    # a power law is a line in log-log: linear interpolation is exact, and so is the spline
    assert np.allclose(g["gap"], -0.02, atol=1e-12) and (g["interpolation"] < 1e-12).all()
    # a curved harder branch: the interpolation error is reported, of the size of the
    # error of linear interpolation between its states
    bent = [("skalak", 300.0, 1.0, l, -np.exp(np.sin(3 * l))) for l in L]
    g = gap_to_harder(decay_rates(table(bent + soft)), 100, 300)
    assert (g["interpolation"] > 1e-4).any()
    with pytest.raises(ValueError, match=">= 3"):
        gap_to_harder(decay_rates(table(hard + soft[:2])), 100, 300)


def test_approach_exponents_of_a_square_root_law_are_one_half():
    from capscale.analysis.relaxation import approach_exponents

    Ca = np.array([0.1, 0.2, 0.3, 0.35])
    p = approach_exponents(Ca, -3.0 * np.sqrt(0.4 - Ca), 0.4)
    assert np.allclose(p, 0.5)
    with pytest.raises(ValueError, match="below Ca"):
        approach_exponents([0.1, 0.5], [1.0, 2.0], 0.4)
    with pytest.raises(ValueError, match="rise"):
        approach_exponents([0.2, 0.1], [1.0, 2.0], 0.4)
