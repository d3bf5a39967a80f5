"""The committed fold study (data/folds.parquet, `make folds` and `make folds-soft`,
studies/folds.py): the neo-Hookean branch and the C = -0.25 branch end in folds,
each located on several meshes."""
import numpy as np
import pytest

import capscale
from capscale.analysis.measure import measure
from capscale.dataset import DatasetError, data_dir, load_folds, load_table, select_branch


@pytest.fixture(scope="module")
def folds():
    try:
        return load_folds(law="neo-hookean")
    except DatasetError as exc:
        pytest.skip(str(exc))


@pytest.fixture(scope="module")
def soft():
    try:
        return load_folds(law="skalak", C=-0.25)
    except DatasetError as exc:
        pytest.skip(str(exc))


def test_the_neo_hookean_branch_turns_back_at_the_same_ca_on_every_mesh(folds):
    """Each mesh finds one fold, a maximum of Ca, located to 1e-5 relative; the
    meshes (orders 10 and 12, two or three tip rings) agree on Ca* to 1e-4
    relative (issue 15, item 1)."""
    table, _ = folds
    assert len(table) >= 2 and (table.folds == 1).all() and (table.kind == "maximum").all()
    assert (table.Ca_error / table.Ca_star <= 1e-5).all()
    spread = (table.Ca_star.max() - table.Ca_star.min()) / table.Ca_star.mean()
    assert spread <= 1e-4, table[["resolution", "Ca_star"]]


def test_the_fold_lies_beyond_every_dataset_state_and_the_branch_goes_back(folds):
    """Ca* is above the dataset's last neo-Hookean state (natural continuation
    in Ca ends before the fold), and the traced points past the fold are longer
    capsules at smaller Ca: the branch turns back, it does not end."""
    table, points = folds
    nh = select_branch(load_table(), "neo-hookean", 0.0)
    assert (table.Ca_star > nh.Ca.max()).all()
    for _, f in table.iterrows():
        b = points[points.resolution == f.resolution].sort_values("s")
        after = b[b.s > b[b.fold].s.iloc[0]]
        assert len(after) >= 2
        assert (after.Ca < f.Ca_star).all() and (after.Lc > f.Lc).all()
        assert np.all(np.diff(b.Lc.to_numpy()) > 0)          # L_c grows along s


def test_recompute_the_state_nearest_the_fold(folds):
    """The committed state nearest the fold (order 10) is a steady state: Newton
    from it on its own mesh stays put and measures as the table says."""
    table, _ = folds
    row = table[table.order == 10].iloc[0]
    name = f"neo-hookean_C0_{'_'.join(row.resolution.strip('()').split(', '))}.npz"
    st = capscale.load(data_dir() / "folds" / name)
    again = capscale.solve("neo-hookean", 0.0, st.Ca, resolution=st.resolution, initial=st)
    assert again.converged, again.reason
    m = measure(again)
    assert m.Lc == pytest.approx(row.Lc, rel=1e-4) and st.Ca == pytest.approx(row.Ca_point)


def test_the_decay_rate_vanishes_towards_the_fold_like_a_saddle_node(folds):
    """The stability table's neo-Hookean states (a computation apart from the
    arclength fold study) decay more and more slowly towards the fold: the local
    exponent of the decay rate in Gs/(mu a) against Ca* - Ca falls steadily over the
    last four intervals and ends below 1, on its way to the saddle-node's 1/2
    (measured: 1.24, 1.12, 0.95, 0.64 at Ca 0.3-0.4; the last state is 0.011 below Ca*)."""
    import pandas as pd

    from capscale.analysis.relaxation import approach_exponents

    table, _ = folds
    star = float(table.Ca_star.iloc[0])
    s = pd.read_parquet(data_dir() / "stability.parquet")
    nh = s[s.law == "neo-hookean"].sort_values("Ca")
    assert len(nh) >= 5 and (nh.rightmost_re < 0).all() and (nh.rightmost_im == 0).all()
    p = approach_exponents(nh.Ca, nh.rightmost_re, star)[-4:]
    print(dict(zip(nh.Ca.iloc[-4:], np.round(p, 3), strict=True)))
    assert np.all(np.diff(p) < 0) and p[-1] < 1.0 and p[0] > p[-1] + 0.3, p


def test_the_c_minus_025_branch_ends_in_a_fold_on_every_mesh(soft):
    """C = -0.25 (make folds-soft): on each mesh (orders 10, 12, 14) Ca passes
    through a maximum along the arclength, located to 1e-5 relative; the meshes
    place it within 0.5 % of each other (measured 0.3 %: the compressed tip is
    not converged, book/softer.md), and every Ca* lies above the dataset's last
    state and above where natural continuation stopped on the dataset's
    resolution (data/branch_ends.parquet): that stop was short of the fold."""
    import pandas as pd

    table, _ = soft
    assert len(table) >= 3 and (table.folds >= 1).all() and (table.kind == "maximum").all()
    assert (table.Ca_error / table.Ca_star <= 1e-5).all()
    spread = (table.Ca_star.max() - table.Ca_star.min()) / table.Ca_star.mean()
    assert spread <= 5e-3, table[["resolution", "Ca_star"]]
    branch = select_branch(load_table(), "skalak", -0.25)
    ends = pd.read_parquet(data_dir() / "branch_ends.parquet")
    stop = ends[(ends.branch == "skalak_C-0.25") & (ends.kind == "end")
                & (ends.resolution == "auto")].Ca.max()
    assert (table.Ca_star > branch.Ca.max()).all() and (table.Ca_star > stop).all()


def test_the_jacobian_is_nearly_singular_at_the_c_minus_025_fold(soft):
    """The second witness: where it was computed (orders 10 and 12, dense), the
    smallest singular value of J at the point nearest the fold is below a fifth
    of its value at the start, Ca = 0.011 (about 4 % below Ca*)."""
    table, _ = soft
    w = table.dropna(subset=["witness_fold"])
    assert len(w) >= 2
    assert (w.witness_fold < 0.2 * w.witness_start).all(), w[["resolution", "witness_start",
                                                              "witness_fold"]]


def test_the_c_minus_025_lengths_at_the_fold_agree_between_meshes(soft):
    """L_c, S_c and W_c of the point nearest the fold agree between the meshes to
    1e-3 relative, while the tip there does not (its curvature is not compared)."""
    table, _ = soft
    for q in ("Lc", "Sc", "Wc"):
        v = table[q].to_numpy()
        assert (v.max() - v.min()) / v.mean() <= 1e-3, (q, v)


def test_recompute_the_c_minus_025_state_nearest_the_fold(soft):
    """The committed state nearest the fold on the dataset's mesh (order 10) is
    steady: Newton from it on its own mesh and rule stays put (L_c to 1e-6)."""
    table, _ = soft
    row = table[table.order == 10].iloc[0]
    name = f"skalak_C-0.25_{'_'.join(row.resolution.strip('()').split(', '))}.npz"
    st = capscale.load(data_dir() / "folds" / name)
    again = capscale.solve("skalak", -0.25, st.Ca, resolution=st.resolution, initial=st,
                           quadrature=st.quadrature)
    assert again.converged, again.reason
    assert measure(again).Lc == pytest.approx(row.Lc, rel=1e-6)
    assert st.Ca == pytest.approx(row.Ca_point)
