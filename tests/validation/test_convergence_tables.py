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
# the other branches on the default settings (beyond the paper: book/hardness.md)
OTHER = [("skalak", C) for C in (0.25, 0.75, 2.0, 3.0, 10.0)]

ALL = (0.0, np.inf)
# the branches with a state that has no fine row: the fine re-solve stalls where the tip
# has just gone slack (C = 0.5 at Ca 8.75 after 57 min; C = 1 at 8.5 at max|u|/Ca 2.4e-6,
# after 77 min), a bending-free tip under compression having no determined shape
# (book/limits.md; test_only_slack_tips_lack_a_fine_row)
PARTIAL = [("skalak", 0.5), ("skalak", 1.0)]
# the targets (issue 10): 1e-5 in the lengths and the area, 1 % in the curvatures
# and the tensions
TARGETS = [(SMOOTH, 1e-5), (CURVATURES, 1e-2), (TENSIONS, 1e-2)]
# (law, C, Ca range, columns, bound) as quoted in README ("Known limits") and
# book/validation.md: the largest relative change over the states in range (numerics 0.3;
# the finer discretisation auto:12,0.5,30,rim=3,rim_resolve=4)
BOUNDS = [
    ("neo-hookean", 0.0, ALL, SMOOTH, 1.5e-6), ("neo-hookean", 0.0, ALL, CURVATURES, 9.0e-6),
    ("neo-hookean", 0.0, ALL, TENSIONS, 8.4e-5),
    ("skalak", 0.1, ALL, SMOOTH, 6.0e-6), ("skalak", 0.1, ALL, CURVATURES, 7.5e-5),
    ("skalak", 0.1, ALL, TENSIONS, 2.9e-4),
    ("skalak", 0.5, ALL, SMOOTH, 1.8e-6), ("skalak", 0.5, ALL, CURVATURES, 3.5e-2),
    ("skalak", 0.5, (0.0, 6.0), CURVATURES, 5.9e-5),
    ("skalak", 0.5, ALL, TENSIONS, 4.6e-5),
    ("skalak", 1.0, ALL, SMOOTH, 3.3e-6), ("skalak", 1.0, ALL, CURVATURES, 4.2e-4),
    ("skalak", 1.0, ALL, TENSIONS, 3.8e-5),
    ("skalak", 5.0, ALL, SMOOTH, 7.9e-7), ("skalak", 5.0, ALL, CURVATURES, 1.7e-4),
    ("skalak", 5.0, ALL, TENSIONS, 3.7e-6),
    # beyond the paper (book/softer.md). C = 0: converged but for S_c at its lowest state,
    # Ca = 0.375, whose top is compressed (weakly determined)
    ("skalak", 0.0, ALL, SMOOTH, 6.0e-4), ("skalak", 0.0, (0.4, np.inf), SMOOTH, 6.8e-6),
    ("skalak", 0.0, ALL, ("Lc", "Wc", "area_ratio"), 6.8e-6),
    ("skalak", 0.0, ALL, CURVATURES, 5.6e-5), ("skalak", 0.0, ALL, TENSIONS, 2.2e-3),
    # C = -0.25: its tip is compressed along y, and its C_xy is still within 1 % on the fit
    ("skalak", -0.25, ALL, SMOOTH, 4.6e-6), ("skalak", -0.25, ALL, CURVATURES, 3.1e-3),
    ("skalak", -0.25, ALL, TENSIONS, 7.3e-3),
    # the other branches on the default settings (book/hardness.md)
    ("skalak", 0.25, ALL, SMOOTH, 6.2e-7), ("skalak", 0.25, ALL, CURVATURES, 1.9e-5),
    ("skalak", 0.25, ALL, TENSIONS, 6.9e-6),
    ("skalak", 0.75, ALL, SMOOTH, 1.2e-7), ("skalak", 0.75, ALL, CURVATURES, 2.5e-5),
    ("skalak", 0.75, ALL, TENSIONS, 1.1e-4),
    ("skalak", 2.0, ALL, SMOOTH, 6.4e-8), ("skalak", 2.0, ALL, CURVATURES, 1.9e-5),
    ("skalak", 2.0, ALL, TENSIONS, 7.4e-6),
    ("skalak", 3.0, ALL, SMOOTH, 2.3e-8), ("skalak", 3.0, ALL, CURVATURES, 1.2e-5),
    ("skalak", 3.0, ALL, TENSIONS, 7.6e-6),
    ("skalak", 10.0, ALL, SMOOTH, 3.4e-8), ("skalak", 10.0, ALL, CURVATURES, 7.6e-5),
    ("skalak", 10.0, ALL, TENSIONS, 2.1e-6),
] + [(law, C, ALL, cols, bound) for law, C in PAPER for cols, bound in TARGETS
       if cols != CURVATURES] + [
    (law, C, ALL, cols, bound) for law, C in OTHER for cols, bound in TARGETS] + [
    ("skalak", -0.25, ALL, cols, bound) for cols, bound in TARGETS] + [
    ("skalak", 0.0, (0.4, np.inf), cols, bound) for cols, bound in TARGETS]


@pytest.fixture(scope="module")
def dataset():
    return load_table()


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
    if not len(d) and (law, C) in PARTIAL:
        pytest.skip(f"no fine row of {law} C={C:g} yet (test_only_slack_tips_lack_a_fine_row)")
    assert len(d), f"no rows of {law} C={C}"
    rel = d[[f"{k}_rel" for k in columns]]
    print(pd.concat([d[["Ca"]], rel], axis=1).to_string(index=False,
                                                         float_format=lambda v: f"{v:.2e}"))
    worst = rel.max().max()
    assert worst <= bound, f"largest relative change {worst:.2e} > quoted {bound:g}"


@pytest.mark.parametrize("law,C", PAPER)
def test_curvatures_meet_the_target_where_the_tip_is_in_tension(changes, dataset, law, C):
    """Issue 10's 1 % on C_xy and C_xz holds at every state whose tip is in
    tension across the edge (the dataset's tau_W_x > 0).  A bending-free
    membrane compressed there has no determined tip shape (book/limits.md,
    "The tip goes slack"): those states may miss it, and their gaps are
    printed.  Measured: C = 0.5 at Ca = 9 (tau_W_x = -0.021), C_xy 3.4 %."""
    d = select(changes, law, C, ALL)
    if not len(d) and (law, C) in PARTIAL:
        pytest.skip(f"no fine row of {law} C={C:g} yet")
    ds = select(dataset, law, C, ALL).set_index("Ca")
    tip = ds.loc[d.Ca.to_numpy(), "tau_W_x"].to_numpy()
    rel = d[[f"{k}_rel" for k in CURVATURES]].max(axis=1).to_numpy()
    print(pd.DataFrame(dict(Ca=d.Ca, tau_W_x=tip, curvature_rel=rel)).to_string(index=False))
    assert len(d) and (tip > 0).any()
    assert (rel[tip > 0] <= 1e-2).all(), d.Ca[(tip > 0) & (rel > 1e-2)].tolist()


def coverage(table, ds, law, C):
    """(dataset Ca values with a converged fine row, those without)."""
    want = np.sort(ds[(ds.law == law) & np.isclose(ds.C, C)]["Ca"].to_numpy())
    ok = table[(table.resolution != COARSE) & table.converged]
    have = select(ok, law, C)["Ca"].to_numpy()
    done = np.array([np.isclose(have, c).any() for c in want], dtype=bool)
    return want[done], want[~done]


@pytest.mark.parametrize("law,C", [b for b in PAPER + SOFT + OTHER if b not in PARTIAL])
def test_the_table_covers_every_state_of_the_complete_branches(table, dataset, law, C):
    done, missing = coverage(table, dataset, law, C)
    assert len(done) >= 8 and not len(missing), f"{law} C={C:g}: no fine row at Ca {missing}"


@pytest.mark.parametrize("law,C", PARTIAL)
def test_only_slack_tips_lack_a_fine_row(table, dataset, law, C):
    """Every state whose tip is in tension across the edge (the dataset's
    tau_W_x > 0) has a converged fine row; the states without one are slack
    there (tau_W_x < 0), at most one per branch."""
    done, missing = coverage(table, dataset, law, C)
    ds = select(dataset, law, C, ALL).set_index("Ca")
    slack = ds.loc[missing, "tau_W_x"].to_numpy()
    print(f"{law} C={C:g}: {len(done)} states re-solved; none at Ca {missing} "
          f"(tau_W_x {slack})")
    assert len(done) >= 8 and len(missing) <= 1
    assert (slack < 0).all(), f"no fine row at Ca {missing[slack >= 0]}, whose tip is in tension"


def test_every_row_is_converged_and_finer(table, dataset):
    """Every row converged, except fine solves of states whose membrane is
    compressed somewhere (tau_min < 0 in the dataset: weakly determined, see
    book/limits.md), and at most one such state per branch."""
    bad = table[~table.converged]
    assert (bad.resolution != COARSE).all()
    ds = dataset.set_index(["law", "C", "Ca"])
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
    """The quickest fine row of the neo-Hookean branch (a capsule of L_c about 1.7,
    two Newton steps) solved again from the dataset's state, as the study solves it,
    agrees with its row."""
    import capscale
    from capscale.analysis.measure import measure

    fine = table[(table.resolution != COARSE) & (table.law == "neo-hookean")
                 & table.converged].sort_values("wall_time").iloc[0]
    st = capscale.load(data_dir() / "states" / "neo-hookean" / f"Ca_{fine.Ca:.5f}.npz")
    m = measure(capscale.solve("neo-hookean", 0.0, float(fine.Ca), resolution=fine.resolution,
                               initial=st))
    assert m.layers == fine.layers and m.order == fine.order
    for k in ("Lc", "Sc", "Wc", "area_ratio", "tau_max"):
        assert abs(getattr(m, k) / fine[k] - 1) < 1e-7, k


# --- the hard branches (issue 14): data/convergence_hard.parquet, `make convergence-hard`:
# every state of each branch re-solved two orders higher (auto:12; auto:16 for C = 1000),
# tip elements half as large, polar order 30, on the branches' own projection
HARD = (30.0, 100.0, 300.0, 1000.0)
# (hardnesses, Ca range, columns, bound) as README quotes them ("Hard capsules")
HARD_BOUNDS = [
    ((30.0,), ALL, SMOOTH, 1.4e-7), ((30.0,), ALL, CURVATURES, 1.7e-4),
    ((30.0,), ALL, TENSIONS, 2.8e-6),
    (HARD[1:], ALL, SMOOTH, 4.1e-8), (HARD[1:], ALL, CURVATURES, 1.4e-4),
    (HARD[1:], ALL, TENSIONS, 5.3e-7),
] + [(HARD, ALL, cols, bound) for cols, bound in TARGETS]


@pytest.fixture(scope="module")
def hard_table():
    return pd.read_parquet(data_dir() / "convergence_hard.parquet")


@pytest.mark.parametrize("hardness,ca_range,columns,bound", HARD_BOUNDS,
                         ids=[f"C{b[0][0]:g}-Ca{b[1][1]:g}-{b[2][0]}..-{b[3]:g}"
                              for b in HARD_BOUNDS])
def test_the_hard_branches_meet_the_quoted_bounds(hard_table, dataset, hardness, ca_range,
                                                  columns, bound):
    d = resolution_changes(hard_table, SMOOTH + CURVATURES + TENSIONS, fine="fine", strict=True)
    d = pd.concat([select(d, "skalak", C, ca_range) for C in hardness])
    assert len(d) == sum(len(select(dataset, "skalak", C, ca_range)) for C in hardness)
    worst = d[[f"{k}_rel" for k in columns]].max().max()
    assert worst <= bound, f"largest relative change {worst:.2e} > quoted {bound:g}"


def test_the_hard_table_covers_every_state_of_each_branch(hard_table, dataset):
    """Every state of each hard branch has a converged fine row, refined in
    order (two orders up) and not coarsened in tip rings."""
    coarse = hard_table[hard_table.resolution == COARSE]
    for C in HARD:
        done, missing = coverage(hard_table, dataset, "skalak", C)
        assert len(done) >= 8 and not len(missing), f"C={C:g}: no fine row at Ca {missing}"
    fine = hard_table[hard_table.resolution == "fine"].set_index(["C", "Ca"]).sort_index()
    crs = coarse.set_index(["C", "Ca"]).loc[fine.index]
    assert len(fine) == len(coarse)
    assert (fine.order == crs.order + 2).all() and (fine.layers >= crs.layers).all()
    assert fine.converged.all() and (fine.residual <= 1e-6).all()
