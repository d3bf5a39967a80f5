"""The start-up measures (analysis/startup.py) on series whose answer is known."""
import numpy as np
import pytest

from capscale.analysis.startup import settling_time, tail_rate


def test_tail_rate_recovers_an_exponential_decay_and_ignores_the_transient():
    gt = np.linspace(0.0, 30.0, 301)
    # a fast transient, then the slow mode at rate 0.7 G, then a floor at the stop
    res = 5.0 * np.exp(-4.0 * gt) + 2e-2 * np.exp(-0.7 * gt)
    rate, n = tail_rate(gt, res, hi=1e-3, lo=1e-6)
    assert rate == pytest.approx(0.7, rel=1e-5)
    assert n >= 90     # the window spans ln(1000)/0.7 ~ 9.9 G t: about 99 outputs


def test_tail_rate_needs_three_points_in_its_window():
    gt = np.array([0.0, 1.0, 2.0])
    rate, n = tail_rate(gt, np.array([1.0, 1e-7, 1e-8]))
    assert np.isnan(rate) and n < 3


def test_settling_time_is_the_last_entry_into_the_band():
    gt = np.arange(10.0)
    d = np.array([0.0, 0.5, 1.2, 0.96, 1.02, 0.999, 1.0, 1.0, 1.0, 1.0])
    assert settling_time(gt, d, 1.0, 0.05) == 3.0      # 1.2 at G t = 2 is outside
    assert settling_time(gt, d, 1.0, 0.01) == 5.0      # 1.02 at G t = 4 is outside
    assert np.isnan(settling_time(gt, d[:5], 1.0, 0.01))
