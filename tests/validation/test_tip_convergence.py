"""The tip-layer policy at the pointed ends of Skalak C = 5 and C = 1, from
data/convergence_tip.parquet (make convergence-tip): the bounds README and
book/limits.md quote, that every state's tip was resolved by the rule of the
policy, how far the branch reaches, and one row recomputed."""
import numpy as np
import pandas as pd
import pytest

from capscale.analysis.convergence import resolution_changes, select
from capscale.dataset import data_dir, data_file, load_table
from capscale.solver.adaptive import TipPolicy
from tests.helpers import skip_unless_default_numerics

BASE, FINE = "auto", "auto:12,0.5,30"
SMOOTH = ("Lc", "Sc", "Wc", "area_ratio")
# (law, C, Ca range, columns, bound) as quoted in README / book/limits.md
CURVATURES = ("C_xy", "C_xz")
TENSIONS = ("tau_L_y", "tau_W_y", "tau_L_z", "tau_max")
BOUNDS = [
    ("skalak", 5.0, (3.0, 4.5), SMOOTH, 5e-6),
    ("skalak", 5.0, (3.0, 5.0), SMOOTH, 1.5e-5),
    ("skalak", 5.0, (3.0, 5.0), CURVATURES, 3e-3),
    ("skalak", 5.0, (3.0, 5.0), TENSIONS, 7e-5),
    ("skalak", 1.0, (3.0, 4.0), SMOOTH, 7e-6),
    ("skalak", 1.0, (3.0, 5.0), SMOOTH, 2e-5),
    ("skalak", 1.0, (3.0, 5.0), CURVATURES, 1.2e-3),
    ("skalak", 1.0, (3.0, 5.0), TENSIONS, 5e-5),
]


def table():
    return pd.read_parquet(data_file("convergence_tip.parquet"))


def changes(law, C, ca_range, columns):
    """|auto / finer - 1| of each state that both policies reached."""
    d = select(resolution_changes(table(), columns, coarse=BASE, fine=FINE), law, C, ca_range)
    return d.set_index("Ca")[[f"{q}_rel" for q in columns]]


@pytest.mark.parametrize("law,C,ca_range,columns,bound", BOUNDS,
                         ids=[f"{b[0]}-C{b[1]:g}-{b[3][0]}..-{b[4]:g}" for b in BOUNDS])
def test_quoted_tip_bounds_hold(law, C, ca_range, columns, bound):
    d = changes(law, C, ca_range, columns)
    assert len(d) >= 3, "too few states with both policies"
    print(d.to_string(float_format=lambda v: f"{v:.2e}"))
    assert d.max().max() <= bound


def test_every_state_is_converged_and_its_tip_resolved():
    t = table()
    assert (t.residual <= 1e-6).all()
    for label in (BASE, FINE):
        p = TipPolicy.parse(label)
        r = t[t.resolution == label]
        assert len(r) and (r.order == p.order).all()
        tip = np.maximum(r.C_xy.abs(), r.C_xz.abs())
        sizes = np.array([p.tip_size(L) for L in r.layers])
        assert np.all(sizes * tip <= p.resolve), r[["Ca", "layers", "C_xy", "C_xz"]]
    # the rings follow the tip along each branch: more of them as it sharpens
    grew = False
    for _, b in t[t.resolution == BASE].groupby(["law", "C"]):
        b = b.sort_values("Ca")
        assert (np.diff(b.layers) >= 0).all()
        grew |= b.layers.iloc[-1] > b.layers.iloc[0]
    assert grew


def test_dataset_agrees_with_the_independent_tip_runs():
    """The dataset (tip policy since 0.2.0, continued from the sphere in steps
    of 0.25) and the tip table's 'auto' runs (continued from Ca = 3 in steps
    of 0.5, started from the pre-0.2 dataset) reach the same states by
    different paths: they agree to within the discretisation error the
    convergence table measures (1e-5 lengths, 1 % curvatures), and on their
    common states the rings are the same or one apart."""
    skip_unless_default_numerics(data_file("convergence_tip.parquet"))
    t = table()
    d = load_table()
    n = 0
    for C in (5.0, 1.0):
        b = t[(t.resolution == BASE) & np.isclose(t.C, C)].set_index("Ca")
        r = d[(d.law == "skalak") & np.isclose(d.C, C)].set_index("Ca")
        common = [c for c in b.index if c in r.index]
        n += len(common)
        rel = (r.loc[common, list(SMOOTH + CURVATURES)]
               / b.loc[common, list(SMOOTH + CURVATURES)] - 1).abs()
        print(C, rel.max().to_dict())
        assert (rel[list(SMOOTH)] < 1e-5).all().all()
        assert (rel[list(CURVATURES)] < 1e-2).all().all()
        assert ((r.loc[common, "layers"] - b.loc[common, "layers"]).abs() <= 1).all()
    assert n >= 8


def test_recomputed_row_matches_the_table():
    """The first state of the C = 5 run (Ca = 3), solved again by one
    continuation step from the dataset's state at Ca = 2.75 (another path to
    the same state), agrees with its row to the solver's tolerance."""
    skip_unless_default_numerics(data_file("convergence_tip.parquet"))
    import capscale
    from capscale.analysis.measure import measure

    row = table().query("resolution == @BASE and C == 5.0 and Ca == 3.0").iloc[0]
    seed = capscale.load(data_dir() / "states" / "skalak_C5" / "Ca_2.75000.npz")
    m = measure(capscale.solve("skalak", 5.0, 3.0, resolution=BASE, initial=seed))
    assert m.layers == row.layers
    assert abs(m.Lc / row.Lc - 1) < 1e-6 and abs(m.C_xy / row.C_xy - 1) < 1e-3
