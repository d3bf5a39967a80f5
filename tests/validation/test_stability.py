"""Validation of the linear stability analysis (solver/stability.py) against
the linear theory of a spherical capsule, and against the time evolution."""
from dataclasses import replace

import numpy as np
import pytest

import capscale
from capscale.analysis import predictions as P
from capscale.solver.dynamics import evolve
from capscale.solver.problem import Problem
from capscale.solver.stability import leading_modes
from capscale.solver.surface import area_volume


def test_rest_sphere_spectrum_contains_the_l2_relaxation_rates():
    """Skalak C = 1 (K = 3) at rest, order 6: the two l = 2 rates of the linear
    theory, 0.248359 and 2.208784 Gs/(mu a), each appear twice (x^2 - y^2 and
    y^2 - z^2 are the octant-symmetric l = 2 harmonics); measured to 5
    digits.  (The rightmost eigenvalues of the unstressed sphere are not
    these: the slow branch falls like ~0.7/l with the degree l, so they belong
    to the finest modes the mesh carries.)"""
    prob = Problem.make("skalak", 1.0, 0.0, 6)
    x = prob.mesh.X.copy()
    x *= (4 * np.pi / 3 / area_volume(prob.mesh, x)[1]) ** (1 / 3)
    fast, slow = P.relaxation_rates("skalak", 1.0)
    for rate in (slow, fast):
        r = leading_modes(x, k=4, sigma=-rate, prob=prob)
        near = np.sort(np.abs(r.eigenvalues.real + rate))[:2]
        assert np.all(near < 1e-4 * rate), (rate, r.eigenvalues)


def test_growth_along_the_least_stable_mode_matches_its_eigenvalue():
    """Skalak C = 1 at Ca = 0.05, order 6: the membrane is compressed at the
    top (tau_W^y < 0) and the state has a band of growing modes in the
    octant-symmetric subspace (measured rightmost +0.791 Gs/(mu a), then
    +0.704, +0.599, ...).  A perturbation of 1e-7 a along the rightmost mode,
    evolved in time, grows at that rate (to 3 %)."""
    st = capscale.solve("skalak", 1.0, 0.05, resolution=6, tol=1e-11)
    r = leading_modes(st, k=4)
    lam = r.eigenvalues[0]
    assert abs(lam.imag) < 1e-9 and lam.real > 0.0 and r.growth_rate_G > 0.0
    assert np.all(r.eigenvalues.real <= lam.real)
    mode = r.modes[0].real
    start = replace(st, x=st.x + 1e-7 * mode)
    # t_end 0.25 / G = 5 mu a/Gs: growth by e^4
    tr = evolve("skalak", 1.0, 0.05, t_end=0.25, initial=start, n_out=5, rtol=1e-10,
                atol=1e-14)
    amp = np.array([np.abs(x - st.x).max() for _, _, x in tr.frames])
    rate = np.polyfit(tr.table["t"], np.log(amp), 1)[0]
    assert rate == pytest.approx(lam.real, rel=0.03), (rate, lam, amp)


def test_whole_surface_jacobian_holds_the_octant_modes_and_the_rigid_translations():
    """The check without symmetry (solver/symmetry.py), Skalak C = 1, Ca = 0.3,
    order 4.  On the closed surface, J must (a) have the octant's rightmost
    modes, continued symmetrically, as eigenvectors with the octant's
    eigenvalues (the (+, +, +) class is the octant problem), and (b) move the
    capsule rigidly at the flow's rates: J e_x = Ca e_x (the drift away from the
    stagnation point, growth rate +G), J e_y = -Ca e_y, J e_z = 0, exactly up to
    the finite differences."""
    from capscale.solver.stability import jacobian_operator
    from capscale.solver.symmetry import (parities, reflection_permutations, unfold_field,
                                          whole_surface)

    Ca = 0.3
    st = capscale.solve("skalak", 1.0, Ca, resolution="4,1,8")
    octant = leading_modes(st, k=2)
    prob, x, index = whole_surface(st)
    assert prob.mesh.images.shape[0] == 1
    # the unfolded state is steady on the closed mesh too (the same quadrature
    # up to the order of its pieces: measured 5.6e-5 G a)
    assert np.abs(prob.velocity(x)).max() < 1e-3 * Ca
    J, _ = jacobian_operator(prob, x)
    perm = reflection_permutations(prob.mesh)
    for lam, mode in zip(octant.eigenvalues, octant.modes, strict=True):
        v = unfold_field(mode.real, index, prob.mesh.n_nodes)
        assert parities(v, perm)[0] == (1, 1, 1)
        v = v.ravel()
        rel = np.linalg.norm(J.matvec(v) - lam.real * v) / abs(lam) / np.linalg.norm(v)
        assert rel < 1e-5, (lam, rel)
    for axis, rate in enumerate((1.0, -1.0, 0.0)):
        e = np.zeros_like(x)
        e[:, axis] = 1.0
        assert np.abs(J.matvec(e.ravel()) - rate * Ca * e.ravel()).max() < 1e-6 * Ca


def test_committed_whole_surface_table_is_consistent():
    """data/whole_surface.parquet (make whole-surface): each closed-surface mode
    lies in one symmetry class; the (+, +, +) ones in the octant's range are
    the octant's eigenvalues; a translation is at its exact rate, and the drift
    along x (+G) is present whenever the computed spectrum reaches +G."""
    import pandas as pd

    from capscale.dataset import data_dir

    T = pd.read_parquet(data_dir() / "whole_surface.parquet")
    assert len(T) and set(T["kind"]) == {"octant", "whole"} and T["version"].notna().all()
    exact = {"-++": 1.0, "+-+": -1.0, "++-": 0.0}
    for key, g in T.groupby(["law", "C", "Ca", "order"]):
        octant = g[g.kind == "octant"]["rate_G"].to_numpy()
        whole = g[g.kind == "whole"]
        assert len(octant) and len(whole), key
        assert (whole["departure"] < 1e-4).all(), key
        scale = np.abs(whole["rate_G"]).max()
        sym = whole[(whole.cls == "+++") & (whole.rate_G >= octant.min() - 1e-6 * scale)]
        for rate in sym["rate_G"]:
            assert np.abs(octant - rate).min() < 1e-5 * scale, (key, rate, octant)
        for _, r in whole[whole.rigid == "translation"].iterrows():
            assert abs(r.rate_G - exact[r.cls]) < 1e-5, (key, r.cls, r.rate_G)
        if whole["rate_G"].min() < 1.0:
            drift = whole[(whole.cls == "-++") & (abs(whole.rate_G - 1.0) < 1e-5)]
            assert len(drift) == 1, key
    # the table is the solver's: recompute one case's octant rates
    row = T[(T.kind == "octant") & (T.C == 1.0) & (T.Ca == 1.0) & (T.order == 4)]
    st = capscale.solve("skalak", 1.0, 1.0, resolution=row["resolution"].iloc[0])
    r = leading_modes(st, k=len(row))
    assert np.allclose(r.eigenvalues.real / st.Ca, row["rate_G"], rtol=1e-5)


def test_compressed_states_grow_at_the_mesh_scale():
    """data/compressed_rate.parquet (make compressed-rate): a compressed bending-free state
    (tau_min < 0 at the top) has a growing mode whose rate scales like 1/h with the node
    spacing h, as a flat compressed membrane's |tau| k / (4 mu) does at a wavelength fixed
    in node spacings: the slope of log rate against log h is -1 within 0.1, and that
    wavelength varies by less than 15 % from order 6 to 14.  The order-6 row is recomputed."""
    import pandas as pd

    from capscale.dataset import data_dir
    from tests.helpers import import_study

    T = pd.read_parquet(data_dir() / "compressed_rate.parquet")
    assert len(T) and T["version"].notna().all()
    assert (T["tau_min"] < 0).all() and (T["rate"] > 0).all()
    assert (T["eigen_residual"] < 1e-6).all() and (T["rate_imag"] == 0).all()
    for key, g in T.groupby(["law", "C", "Ca"]):
        assert g["order"].nunique() >= 4, key
        slope = np.polyfit(np.log(g["node_spacing"]), np.log(g["rate"]), 1)[0]
        assert abs(slope + 1) < 0.1, (key, slope)
        w = g["wavelength_over_h"]
        assert w.max() / w.min() < 1.15, (key, w.tolist())
    # the table is the solver's
    r = T[(T.C == -0.25) & (T.order == T.order.min())].iloc[0]
    rate_row = import_study("compressed_rate").rate_row
    row, _ = rate_row(r.law, r.C, r.Ca, int(r.order), float(r.resolution.split(",")[2]))
    assert np.isclose(row["rate"], r.rate, rtol=1e-6) and row["nodes"] == r.nodes


def test_verdict_changes_where_the_top_goes_into_tension_as_the_mesh_is_refined():
    """data/verdict_change.parquet (make verdict-change): states either side of
    tau_W^y = 0 on C = 0.1 and C = 0, on the dataset's meshes with the polynomial
    order set to 8, 10 (the dataset's), 12 and beyond, and C = 0.1 on meshes of
    smaller elements at the top point.  A tensed state (tau_min > 0)
    decays, at the same rate on every mesh (to 1 %: the rate is the shape's), and
    every growing state is compressed.  A compressed state has a mode of the mesh
    (the largest eigenvalue that the other meshes do not have: analysis/wrinkle.py),
    which grows the faster the finer the mesh at the top point.  Along each mesh its eigenvalues at
    a branch's compressed states lie on one line in |tau_min|, sigma = s |tau_min| - b, within
    5 % of the largest: a state grows beyond a threshold tau_c = b / s > 0.  Read
    as the flat membrane's |tau| k / (4 mu), the slope is a wavenumber k = 4 s in
    proportion to 1 / h_top, the node spacing at the top point (k h_top the same on
    every mesh and branch to 5 %), while b is the branch's (the same on every mesh
    to 5 %): the change of verdict sits at a compression in proportion to the node
    spacing, which vanishes as the mesh is refined.  It is the spacing, not the
    polynomial order: at one order, elements of a third the width at the top give
    a threshold smaller in proportion (to 5 %).  The rows at the dataset's own states
    and meshes are those of data/stability.parquet (to 1e-5 Gs/(mu a))."""
    import pandas as pd

    from capscale import Resolution
    from capscale.analysis.wrinkle import mesh_mode_lines, mesh_mode_rates
    from capscale.dataset import data_dir

    V = pd.read_parquet(data_dir() / "verdict_change.parquet")
    assert len(V) and V["version"].notna().all() and (V["rate_imag"] == 0).all()
    assert V["top_spacing"].notna().all()
    tensed = V[V["tau_min"] > 0]
    assert len(tensed) and (tensed["rate"] < 0).all(), tensed[["C", "Ca", "order", "rate"]]
    assert (V.loc[V["rate"] > 0, "tau_min"] < 0).all()
    assert {8, 10, 12, 14} <= set(V.loc[V["C"] == 0.1, "order"])
    # the mesh's own mode: the rightmost eigenvalue, or (where a smooth mode of the
    # shape lies to its right, as at C = 0, Ca 0.56 on order 8) the largest not shared
    V["wave"] = mesh_mode_rates(V)
    for (C, Ca), g in V.sort_values("top_spacing", ascending=False).groupby(["C", "Ca"]):
        if len(g) < 2:
            continue
        if g["tau_min"].iloc[0] < 0:     # finer at the top, faster growth of the mesh's mode
            assert np.all(np.diff(g["wave"]) > 0), (C, Ca, g[["resolution", "wave"]])
        else:
            assert np.allclose(g["rate"], g["rate"].iloc[0], rtol=0.01), (C, Ca, g["rate"])
    compressed = V[V["tau_min"] < 0].dropna(subset=["wave"])
    assert (compressed["wave"] <= compressed["rate"]).all()
    growing = compressed[compressed["rate"] > 0]
    assert len(growing) and (growing["wave"] == growing["rate"]).all()
    fit = mesh_mode_lines(V)
    assert (fit["s"] > 0).all() and (fit["b"] > 0).all(), fit
    assert (fit["departure"] < 0.05 * fit["largest"]).all(), fit
    assert (fit["C"] == 0.1).sum() >= 4 and fit["C"].nunique() >= 2, fit
    assert fit["kh"].max() / fit["kh"].min() < 1.05, fit    # one wave on every mesh and branch
    for _, f in fit.sort_values("h_top", ascending=False).groupby("C"):  # b the branch's,
        assert f["b"].max() / f["b"].min() < 1.05 and np.all(np.diff(f["tau_c"]) < 0), f
        assert f["tau_c_h"].max() / f["tau_c_h"].min() < 1.05, f       # so tau_c ~ h_top
    # the same order on elements of different sizes: the threshold follows h_top
    pairs = [(a, b) for _, f in fit.groupby(["C", "order"]) for a in f.itertuples()
             for b in f.itertuples() if a.h_top > 2 * b.h_top]
    assert pairs, fit[["C", "resolution", "h_top"]]
    for a, b in pairs:
        assert abs((a.tau_c / b.tau_c) / (a.h_top / b.h_top) - 1) < 0.05, (a, b)
    S = pd.read_parquet(data_dir() / "stability.parquet")
    same = V.merge(S[["law", "C", "Ca", "rightmost_re", "resolution"]], on=["law", "C", "Ca"],
                   suffixes=("", "_dataset"))
    # the dataset's own state on its own mesh (the stability table writes the resolution
    # as Resolution.key)
    own = [f.endswith(f"Ca_{Ca:.5f}.npz") and Resolution.parse(r).key == d
           for f, Ca, r, d in zip(same["start"], same["Ca"], same["resolution"],
                                  same["resolution_dataset"], strict=True)]
    same = same[np.array(own)]
    assert len(same) >= 2
    # the study solves the state again from the dataset's (to the same tolerance, 1e-6 G a),
    # so its eigenvalue agrees to about that, not to round-off
    assert np.allclose(same["rate"], same["rightmost_re"], rtol=0, atol=1e-5), same


def test_the_growing_mode_of_the_tensed_hard_states_is_the_tip_rings():
    """data/ring_mode.parquet (make ring-mode): the hard capsule C = 300, tensed
    everywhere (tau_min > 0), at Ca 15, 19.5 and 21 on order 10 with the one tip ring
    of the dataset's meshes and without it, and at Ca 21 on orders 8 and 12 with the
    ring.  On order 10 the shape is the same with and without the ring (L_c to 1e-6,
    every eigenvalue but one to 1e-4 of the largest).  Without the ring every state
    decays.  With it, the states from Ca 19.5 on have one eigenvalue that the
    ring-free mesh does not have, and it grows, the faster the larger Ca and the
    higher the order; on a ring of a larger ratio (0.27, 0.35) it is not there, on
    two rings of the same outer ring it is, and on a ring of ratio 0.1 there are
    three such eigenvalues, all growing.
    So the growth is the mesh's, not the capsule's: the stability table holds no
    tensed state that grows except one this table shows to be the ring's."""
    import pandas as pd

    from capscale.analysis.ring_mode import SHARED_RELATIVE, has_rings, ring_mode_rows
    from capscale.dataset import data_dir

    V = pd.read_parquet(data_dir() / "ring_mode.parquet")
    assert len(V) and V["version"].notna().all() and (V["tau_min"] > 0).all()
    plain = V[~V["resolution"].map(has_rings)]
    assert plain["Ca"].nunique() >= 3 and (plain["rate"] < 0).all(), plain
    R = ring_mode_rows(V)
    same = R[R["order"] == R["plain_order"]]          # the ring is all that differs
    assert len(same) >= 3 and (same["Lc_gap"] < 1e-6).all(), same
    assert (same["shape_gap"] < 1e-4).all(), same
    # on other orders the shape's modes differ by the order's error, well inside
    # the tolerance that tells the ring's mode from them
    assert (R["shape_gap"] < SHARED_RELATIVE).all(), R
    grows = R[R["rate"] > 0]
    assert grows["Ca"].nunique() >= 2 and (grows["ring_mode"] == grows["rate"]).all(), R
    # on the dataset's one ring (ratio 0.2) the ring's mode rises with Ca on order 10,
    # and at the last state with the order, as a mode of the discretisation does
    ring = grows[(grows["layers"] == 1) & (grows["ratio"] == 0.2)]
    o10 = ring[ring["order"] == 10].sort_values("Ca")
    assert len(o10) >= 2 and np.all(np.diff(o10["ring_mode"]) > 0), o10
    last = ring[ring["Ca"] == ring["Ca"].max()].sort_values("order")
    assert len(last) >= 3 and np.all(np.diff(last["ring_mode"]) > 0), last
    # and it goes with the ring's shape: the first growing state, on the same order
    # with a ring of another ratio, has no mode of its own and decays as without it
    first = same[(same["Ca"] == o10["Ca"].min()) & ~same.index.isin(ring.index)]
    quiet = first[first["ring_mode"].isna()]
    assert len(quiet) and np.allclose(quiet["rate"], quiet["plain"], rtol=1e-4), first
    # while two rings of the same ratio, whose outer ring is the one ring's, grow
    # as one does (to 1 %: two runs of one state give the ring's mode to 0.4 %)
    outer = first[first["ratio"] == 0.2]
    assert len(outer) and np.allclose(outer["ring_mode"], o10["ring_mode"].iloc[0], rtol=1e-2)
    # and on one ring of the dataset's kind, the smaller its ratio (the smaller the tip
    # square inside it), the more eigenvalues of its own and the faster the fastest;
    # from some ratio on it has none (the rates of those agree to the shape's modes')
    one = same[(same["Ca"] == o10["Ca"].min()) & (same["layers"] == 1)].sort_values("ratio")
    assert len(one) >= 3 and one["ratio"].nunique() == len(one), one
    assert np.all(np.diff(one["ring_modes"]) <= 0), one
    assert np.all(np.diff(one["rate"]) <= 1e-4 * one["plain"].abs().max()), one
    assert one["ring_modes"].iloc[0] > 1 and one["ring_modes"].iloc[-1] == 0, one


def test_the_ring_mode_is_in_the_load_term_and_is_no_quadrature_error():
    """data/ring_mechanism.parquet (make ring-mechanism), on the meshes of
    data/ring_mode.parquet at Ca 19.5.  The load term -A K/8pi of J (volume held;
    K the exact stiffness, A the single layer at the state) has an eigenvalue that
    the ring-free mesh's lacks, its mode on the ring's nodes, on exactly the ring
    meshes where J has a mode of the ring.  The largest such eigenvalue stays
    within 1 % with A on a much finer quadrature rule and with K's skew part
    dropped.  The single layer's form diag(a) A has negative directions, the more
    the smaller the ring's ratio, mostly on the ring's nodes; the finer rule
    leaves their number, and on the smaller ratios much of their size, while it
    shrinks the ring-free mesh's."""
    import pandas as pd

    from capscale.analysis.ring_mode import load_term_rows
    from capscale.dataset import data_dir

    M = load_term_rows(pd.read_parquet(data_dir() / "ring_mechanism.parquet"),
                       pd.read_parquet(data_dir() / "ring_mode.parquet"))
    plain = M[M["ring_share"] == 0]
    assert len(plain) == 1 and M["version"].notna().all(), M
    plain = plain.iloc[0]
    rings = M[M["ring_share"] > 0]
    assert len(rings) >= 4 and (rings["ring_modes"] > 0).any() and (rings["ring_modes"] == 0).any()
    assert ((rings["load_own"] > 0) == (rings["ring_modes"] > 0)).all(), rings
    own = rings[rings["load_own"] > 0]
    assert (own["load_own_ring_min"] > 0.8).all(), own
    for col in ("fine_near", "Ksym_near"):
        assert ((own[col] - own["load_top"]).abs() < 1e-2 * own["load_top"].abs()).all(), own
    # the single layer's negative directions: more as the ratio falls, on the ring
    one = rings[rings["layers"] == 1].sort_values("ratio")
    for col in ("single_layer_negative", "fine_rule_negative"):
        assert np.all(np.diff(one[col].to_numpy()) <= 0), one
        assert one[col].iloc[0] > one[col].iloc[-1] >= plain[col], one
    assert (one["fine_rule_negative"] == one["single_layer_negative"]).all(), one
    many = one[one["single_layer_negative"] > plain["single_layer_negative"]]
    assert len(many) >= 2 and (many["fine_rule_ring_share"] > 1.5 * many["ring_share"]).all(), many
    # the finer rule shrinks the ring-free mesh's negative eigenvalue, not the small ratios'
    assert abs(plain["fine_rule_min"]) < 0.2 * abs(plain["single_layer_min"])
    lowest = one.iloc[:2]
    assert (lowest["fine_rule_min"].abs() > 0.4 * lowest["single_layer_min"].abs()).all(), lowest
    assert (lowest["fine_rule_min"].abs() > 5 * abs(plain["fine_rule_min"])).all(), lowest


def test_ring_mechanism_table_is_the_studys():
    """The ring-free row of data/ring_mechanism.parquet, recomputed (about 20 s)."""
    import pandas as pd

    from capscale.dataset import data_dir
    from tests.helpers import import_study

    M = pd.read_parquet(data_dir() / "ring_mechanism.parquet")
    r = M[M["ring_share"] == 0].iloc[0]
    row = import_study("ring_mechanism").mechanism_row(r.law, r.C, r.Ca, int(r.order),
                                                       dict(layers=0))
    assert row["key"] == r.key and row["nodes"] == r.nodes
    assert np.allclose(row["P_re"], r.P_re, rtol=1e-6)
    assert np.allclose(row["load_re"], r.load_re, rtol=1e-6)
    for k in ("stiffness_negative", "single_layer_negative", "fine_rule_negative"):
        assert row[k] == r[k], k
    assert np.isclose(row["fine_rule_min"], r.fine_rule_min, rtol=1e-3)


@pytest.mark.slow
def test_ring_mode_table_states_are_the_solvers():
    """The states of data/ring_mode.parquet at its first growing Ca, with and
    without the ring, solved again on their meshes (about 2 min; the eigenvalues
    come from the same study as data/verdict_change.parquet, whose row is
    recomputed whole above)."""
    import dataclasses

    import pandas as pd

    import capscale
    from capscale.analysis.measure import measure
    from capscale.dataset import data_dir
    from tests.helpers import import_study

    study = import_study("verdict_change")
    V = pd.read_parquet(data_dir() / "ring_mode.parquet")
    Ca = V.loc[V["rate"] > 0, "Ca"].min()
    for r in V[(V["Ca"] == Ca) & (V["order"] == 10)].itertuples():
        mesh = dataclasses.asdict(capscale.Resolution.parse(r.resolution))
        start, _, res = study.study_mesh(r.law, r.C, r.Ca, mesh.pop("order"), mesh)
        assert res == r.resolution
        st = capscale.solve(r.law, r.C, r.Ca, resolution=res, initial=start)
        m = measure(st)
        assert st.converged and st.x.shape[0] == r.nodes, res
        assert np.isclose(m.Lc, r.Lc, rtol=1e-7) and np.isclose(m.tau_min, r.tau_min, rtol=1e-5)


@pytest.mark.slow
def test_verdict_change_table_is_the_solvers():
    """The quickest row of data/verdict_change.parquet, recomputed on its mesh (a few
    minutes)."""
    import dataclasses

    import pandas as pd

    import capscale
    from capscale.dataset import data_dir
    from tests.helpers import import_study

    V = pd.read_parquet(data_dir() / "verdict_change.parquet")
    r = V.loc[(V["solve_seconds"] + V["stability_seconds"]).idxmin()]
    mesh = dataclasses.asdict(capscale.Resolution.parse(r.resolution))
    order = mesh.pop("order")
    row = import_study("verdict_change").verdict_row(r.law, r.C, r.Ca, order, changes=mesh)
    assert row["nodes"] == r.nodes and row["resolution"] == r.resolution
    assert np.isclose(row["top_spacing"], r.top_spacing, rtol=1e-6)
    assert np.isclose(row["rate"], r.rate, rtol=1e-5) and np.isclose(row["tau_min"], r.tau_min)


def test_committed_stability_table_is_the_solvers_on_the_dataset():
    """data/stability.parquet (make stability): every row is of a dataset state
    as it is now (the file's hash), its eigenpairs were solved (residual at most
    1e-6 against the row's largest eigenvalue), and the quickest row recomputed
    gives the same eigenvalues to 1e-6.
    Along C = 1 the least stable mode relaxes ever more slowly as the capsule
    lengthens, and no state of it is unstable; in units of Gs/(mu a) its rate at a
    given L_c rises with C towards the hard capsules' curve, each branch below the
    next harder one (what book/dynamics.md says)."""
    import pandas as pd

    from capscale.analysis.relaxation import decay_rates, gap_to_harder
    from capscale.analysis.ring_mode import ring_mode_rows
    from capscale.dataset import data_dir, data_file, select_branch
    from capscale.stability_table import file_hash, stability_row
    from tests.helpers import skip_unless_default_numerics

    f = data_file("stability.parquet")
    skip_unless_default_numerics(f)
    S = pd.read_parquet(f)
    states = data_dir() / "states"
    # the iteration converges each residual against the largest |eigenvalue| of the row
    # (DAVIDSON_TOL), so the largest residual relative to its own eigenvalue is bounded by
    # that tolerance times max|lambda| / min|lambda| (here with a margin of 10)
    lam = [np.abs(np.asarray(re) + 1j * np.asarray(im))
           for re, im in zip(S["eigenvalues_re"], S["eigenvalues_im"], strict=True)]
    spread = np.array([v.max() / v.min() for v in lam])
    assert len(S) and (S["eigen_residual"] <= 1e-6 * spread).all(), \
        S.loc[S["eigen_residual"] > 1e-6 * spread, ["branch", "Ca", "eigen_residual"]]
    for r in S.itertuples():
        assert file_hash(states / r.file) == r.hash, f"{r.file}: state changed, rerun the row"
    c1 = select_branch(S, "skalak", 1.0)
    assert len(c1) >= 3 and c1["stable"].all()
    assert np.all(np.diff(c1["growth_rate_G"]) > 0)
    # what book/dynamics.md says of every branch in the table: a state whose
    # membrane is in tension everywhere (tau_min > 0) is stable, and one
    # compressed at the top (tau_W^y < 0) has a growing mode
    steady = pd.read_parquet(data_file("steady_states.parquet"))
    m = S.merge(steady[["law", "C", "Ca", "tau_min", "tau_W_y"]], on=["law", "C", "Ca"])
    assert len(m) == len(S)
    tensed, compressed = m[m["tau_min"] > 0], m[m["tau_W_y"] < 0]
    # a tensed state may grow only by the tip rings' mode, shown to be the mesh's in
    # data/ring_mode.parquet (the same state, mesh and rate there, absent without rings)
    rings = ring_mode_rows(pd.read_parquet(data_dir() / "ring_mode.parquet"))
    rings = rings[rings["rate"] > 0].drop(columns="resolution").rename(
        columns={"key": "resolution"})
    grows = tensed[~tensed["stable"]].merge(rings, on=["law", "C", "Ca", "resolution"],
                                            how="left")
    assert np.allclose(grows["rightmost_re"], grows["ring_mode"], rtol=1e-5), grows
    assert (compressed["growth_rate_G"] > 0).all(), compressed[["branch", "Ca"]]
    # at the same L_c the decay rate (units Gs/(mu a)) rises with C towards the hard
    # capsules' curve: each branch from C = 5 on relaxes more slowly than the next
    # harder one, by more than the interpolation along the harder branch can blur; the
    # gap shrinks as C grows (C = 300 against 1000 is closer than 100 against 300), and
    # C = 100 leaves the curve steadily as it lengthens.  The power law through C >= 100
    # describes the curve; it is no bound (C = 100 falls below it at its longest states)
    rate = decay_rates(m.merge(steady[["law", "C", "Ca", "Lc"]]))
    hard = rate[rate["C"] >= 100]
    assert hard["C"].nunique() >= 3 and len(hard) >= 6, hard
    chain = [5.0, 10.0, 30.0, 100.0, 300.0, 1000.0]
    gaps = {(a, b): gap_to_harder(rate, a, b) for a, b in zip(chain[:-1], chain[1:], strict=True)}
    for g in gaps.values():
        assert len(g) >= 2 and (g["gap"] < -g["interpolation"]).all(), g
    assert gaps[300.0, 1000.0]["gap"].abs().max() < gaps[100.0, 300.0]["gap"].abs().min()
    assert len(gaps[100.0, 300.0]) >= 4 and np.all(np.diff(gaps[100.0, 300.0]["gap"]) < 0)
    r = S.loc[S["seconds"].idxmin()]
    sigma = None if np.isnan(r.sigma) else float(r.sigma)
    row = stability_row(states / r.file, k=int(r.k), sigma=sigma, method=r.method)
    assert np.allclose(row["eigenvalues_re"], r.eigenvalues_re, rtol=1e-6, atol=1e-9)
    assert np.allclose(row["eigenvalues_im"], r.eigenvalues_im, rtol=1e-6, atol=1e-9)
