"""The committed convergence table bears out the bounds that README ("Known
limits") and book/validation.md quote: every state of the paper's branches in
the dataset (default tip policy) against a finer discretisation (order 12, tip
elements of half the size, polar order 30), relative change of each
measurement.

data/convergence.parquet is made by ``make convergence``
(studies/convergence_dataset.py) from the committed dataset.
"""
import numpy as np
import pandas as pd
import pytest

from capscale.analysis.convergence import COARSE, resolution_changes, select
from capscale.dataset import data_dir, load_table

SMOOTH = ("Lc", "Sc", "Wc", "area_ratio")
CURVATURES = ("C_xy", "C_xz")
TENSIONS = ("tau_L_y", "tau_W_y", "tau_L_z", "tau_max")
PAPER = [("skalak", 0.1), ("skalak", 0.5), ("skalak", 1.0), ("skalak", 5.0),
         ("neo-hookean", 0.0)]
SOFT = [("skalak", 0.0), ("skalak", -0.25)]   # beyond the paper (book/softer.md)

ALL = (0.0, np.inf)
# (law, C, Ca range, columns, bound) as quoted in README ("Known limits") and
# book/validation.md: the largest relative change over the states in range
BOUNDS = [
    ("skalak", 0.5, ALL, SMOOTH, 2.2e-5), ("skalak", 0.5, (0, 4.25), SMOOTH, 1e-5),
    ("skalak", 0.5, ALL, CURVATURES, 3.1e-3), ("skalak", 0.5, ALL, TENSIONS, 2.4e-4),
    ("skalak", 1.0, ALL, SMOOTH, 7.1e-5), ("skalak", 1.0, (0, 4.25), SMOOTH, 1e-5),
    ("skalak", 1.0, ALL, CURVATURES, 6.5e-3), ("skalak", 1.0, ALL, TENSIONS, 1.2e-4),
    ("skalak", 5.0, ALL, SMOOTH, 5.9e-5), ("skalak", 5.0, (0, 4.25), SMOOTH, 1e-5),
    ("skalak", 5.0, ALL, CURVATURES, 1.5e-2), ("skalak", 5.0, (0, 5.5), CURVATURES, 1e-2),
    ("skalak", 5.0, ALL, TENSIONS, 2.4e-4),
    ("skalak", 0.1, ALL, SMOOTH, 3.2e-4), ("skalak", 0.1, ALL, ("Lc", "Wc", "area_ratio"), 9.5e-5),
    ("skalak", 0.1, ALL, CURVATURES, 1.7e-3), ("skalak", 0.1, ALL, TENSIONS, 9.2e-3),
    ("skalak", 0.1, ALL, ("tau_L_y", "tau_L_z", "tau_max"), 3.8e-3),
    ("neo-hookean", 0.0, ALL, SMOOTH, 7.6e-5), ("neo-hookean", 0.0, ALL, CURVATURES, 8.1e-4),
    ("neo-hookean", 0.0, ALL, TENSIONS, 1.6e-3),
    # beyond the paper (book/softer.md): C = -0.25 is converged except its tip
    # curvature C_xy near the end (the tip is compressed along y)
    ("skalak", -0.25, ALL, SMOOTH, 4.5e-6), ("skalak", -0.25, ALL, ("C_xz",), 7.2e-3),
    ("skalak", -0.25, (0, 0.006), ("C_xy",), 6.0e-3), ("skalak", -0.25, ALL, TENSIONS, 7.3e-3),
    # C = 0: the flat capsule's widths and curvatures are not converged (book/softer.md)
    ("skalak", 0.0, ALL, SMOOTH, 7.3e-3), ("skalak", 0.0, ALL, ("Lc", "Wc"), 4.1e-4),
    ("skalak", 0.0, ALL, CURVATURES, 2.3e-2), ("skalak", 0.0, ALL, TENSIONS, 7.9e-3),
]


@pytest.fixture(scope="module")
def table():
    return pd.read_parquet(data_dir() / "convergence.parquet")


@pytest.fixture(scope="module")
def changes(table):
    # states whose fine solve failed are left out (test_every_row_is_converged_and_finer
    # says which may fail)
    return resolution_changes(table, SMOOTH + CURVATURES + TENSIONS)


@pytest.mark.parametrize("law,C,ca_range,columns,bound", BOUNDS,
                         ids=[f"{b[0]}-C{b[1]:g}-Ca{b[2][1]:g}-{b[3][0]}..-{b[4]:g}"
                              for b in BOUNDS])
def test_quoted_bounds_hold(changes, law, C, ca_range, columns, bound):
    d = select(changes, law, C, ca_range)
    assert len(d), f"no rows of {law} C={C}"
    rel = d[[f"{k}_rel" for k in columns]]
    print(pd.concat([d[["Ca"]], rel], axis=1).to_string(index=False,
                                                         float_format=lambda v: f"{v:.2e}"))
    worst = rel.max().max()
    assert worst <= bound, f"largest relative change {worst:.2e} > quoted {bound:g}"


# states without a row: their fine solve was stopped by hand (book/softer.md)
MISSING = {("skalak", 0.0): [1.125]}   # no convergence after 45 min on the finer policy


def test_the_table_covers_every_state_of_the_paper_and_soft_branches(table):
    ds = load_table()
    for law, C in PAPER + SOFT:
        have = np.sort(select(table[table.resolution == COARSE], law, C)["Ca"].to_numpy())
        want = ds[(ds.law == law) & np.isclose(ds.C, C)]["Ca"].to_numpy()
        want = np.sort([c for c in want if not np.isclose(c, MISSING.get((law, C), [])).any()])
        np.testing.assert_allclose(have, want, err_msg=f"{law} C={C}")


def test_every_row_is_converged_and_finer(table):
    """Every row converged, except fine solves of states whose membrane is
    compressed somewhere (tau_min < 0 in the dataset: weakly determined, see
    book/limits.md), and at most one such state per branch."""
    bad = table[~table.converged]
    assert (bad.resolution != COARSE).all()
    ds = load_table().set_index(["law", "C", "Ca"])
    for (law, C, Ca), _ in bad.groupby(["law", "C", "Ca"]):
        assert ds.loc[(law, C, Ca), "tau_min"] < 0, (law, C, Ca)
    assert not bad.duplicated(["law", "C"]).any()
    ok = table[table.converged]
    assert (ok.residual <= 1e-6).all()
    table = ok
    fine = table[table.resolution != COARSE].set_index(["law", "C", "Ca"])
    coarse = table[table.resolution == COARSE].set_index(["law", "C", "Ca"]).loc[fine.index]
    assert (fine.order > coarse.order).all()
    assert (fine.layers >= coarse.layers).all()


def test_a_fine_row_is_the_solvers(table):
    """The cheapest fine row (C = 0.5, Ca = 0.25) solved again from the
    dataset's state, as the study solves it, agrees with its row."""
    import capscale
    from capscale.analysis.measure import measure

    fine = table[(table.resolution != COARSE) & (table.law == "skalak")
                 & np.isclose(table.C, 0.5)].sort_values("Ca").iloc[0]
    st = capscale.load(data_dir() / "states" / "skalak_C0.5" / f"Ca_{fine.Ca:.5f}.npz")
    m = measure(capscale.solve("skalak", 0.5, float(fine.Ca), resolution=fine.resolution,
                               initial=st))
    assert m.layers == fine.layers and m.order == fine.order
    for k in ("Lc", "Sc", "Wc", "area_ratio", "tau_max"):
        assert abs(getattr(m, k) / fine[k] - 1) < 1e-7, k


# --- the hard branches (issue 14): data/convergence_hard.parquet, `make convergence-hard`:
# six states of each branch re-solved two orders higher (auto:12; auto:16 for C = 1000),
# tip elements half as large, polar order 30, on the branches' own projection
HARD = (30.0, 100.0, 300.0, 1000.0)
# (hardnesses, Ca range, columns, bound) as README quotes them ("Hard capsules")
HARD_BOUNDS = [
    ((30.0,), ALL, SMOOTH, 5.0e-5), ((30.0,), (0, 6.0), SMOOTH, 1e-5),
    ((30.0,), ALL, CURVATURES, 6.8e-3), ((30.0,), ALL, TENSIONS, 9.5e-5),
    (HARD[1:], ALL, SMOOTH, 4.1e-8), (HARD[1:], ALL, CURVATURES, 4.5e-3),
    (HARD[1:], ALL, TENSIONS, 5.3e-7),
]


@pytest.fixture(scope="module")
def hard_table():
    return pd.read_parquet(data_dir() / "convergence_hard.parquet")


@pytest.mark.parametrize("hardness,ca_range,columns,bound", HARD_BOUNDS,
                         ids=[f"C{b[0][0]:g}-Ca{b[1][1]:g}-{b[2][0]}..-{b[3]:g}"
                              for b in HARD_BOUNDS])
def test_the_hard_branches_meet_the_quoted_bounds(hard_table, hardness, ca_range, columns,
                                                  bound):
    d = resolution_changes(hard_table, SMOOTH + CURVATURES + TENSIONS, fine="fine", strict=True)
    d = pd.concat([select(d, "skalak", C, ca_range) for C in hardness])
    assert len(d) >= 6 * len(hardness) - 1
    worst = d[[f"{k}_rel" for k in columns]].max().max()
    assert worst <= bound, f"largest relative change {worst:.2e} > quoted {bound:g}"


def test_the_hard_table_samples_each_branch_from_its_first_to_its_last_state(hard_table):
    """Six or more states of each hard branch, its first and last among them, each
    refined in order (two orders up) and not coarsened in tip rings."""
    ds = load_table()
    coarse = hard_table[hard_table.resolution == COARSE]
    for C in HARD:
        b = ds[(ds.law == "skalak") & np.isclose(ds.C, C)]
        have = np.sort(coarse[np.isclose(coarse.C, C)].Ca.to_numpy())
        assert len(have) >= 6 and np.isclose(have[0], b.Ca.min()) and np.isclose(
            have[-1], b.Ca.max()), (C, have)
    fine = hard_table[hard_table.resolution == "fine"].set_index(["C", "Ca"]).sort_index()
    crs = coarse.set_index(["C", "Ca"]).loc[fine.index]
    assert (fine.order == crs.order + 2).all() and (fine.layers >= crs.layers).all()
    assert fine.converged.all() and (fine.residual <= 1e-6).all()
