"""Spectral convergence of the default discretisation on the smooth parts:
data/convergence_orders.parquet (make convergence-orders) holds Skalak C = 1
at three Ca on the tip policy at orders 8, 10, 12 and 14 (same ring rule).
The changes of the lengths relative to order 14 must fall exponentially with
the order (pytential-style: the order is measured, not just the error); the
area is at its floor (about 1e-7: the polar quadrature order on the rings is
the same at every order) already at order 8.  The states are solved to
max|u| <= 1e-9 G a, so that the solver's tolerance does not hide the
changes."""
import numpy as np
import pandas as pd
import pytest

from capscale.dataset import data_file
from tests.helpers import assert_convergence

LENGTHS = ("Lc", "Sc", "Wc")


@pytest.fixture(scope="module")
def table():
    return pd.read_parquet(data_file("convergence_orders.parquet"))


def test_the_table_has_every_order_at_every_Ca(table):
    assert (table.residual <= 1e-9).all()
    for _, g in table.groupby("Ca"):
        assert sorted(g.order) == [8, 10, 12, 14]
        assert g.layers.nunique() == 1   # the orders differ, the rings do not


@pytest.mark.parametrize("q", LENGTHS)
def test_lengths_converge_exponentially(table, q):
    """Each +2 orders must gain at least a factor e^(2 * 0.5) = 2.7 on average
    (rate d ln e / dN <= -0.5), above a floor of 1e-9 (the level of the
    solver's tolerance, 1e-9 G a, in the shape)."""
    for Ca, g in table.groupby("Ca"):
        g = g.sort_values("order")
        err = np.abs(g[q].to_numpy()[:-1] / g[q].to_numpy()[-1] - 1)
        assert_convergence(g.order.to_numpy()[:-1], err, -0.5, name=f"{q}, Ca = {Ca:g}",
                           floor=1e-9)


def test_area_is_converged_at_every_order(table):
    for Ca, g in table.groupby("Ca"):
        g = g.sort_values("order")
        err = np.abs(g.area_ratio.to_numpy()[:-1] / g.area_ratio.to_numpy()[-1] - 1)
        assert err.max() <= 1e-7, (Ca, err)
