"""The stability table of a sweep folder (stability_table.py, `capscale
stability DIR --out`, `capscale table --stability`).

The bookkeeping (rows, resumption, every, branches, VTK) is tested with a
stand-in for the eigenvalue solver that counts its calls; the command-line
test runs the real one (order 4, the eigenvalue nearest 0 by shift-invert)."""
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

import capscale
import capscale.solver.stability as stability
from capscale.cli import main
from capscale.stability_table import _same_sigma, merge_stability, stability_table

CAS = (0.3, 0.4, 0.5)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """A sweep folder of three order-4 steady states of Skalak C = 1."""
    out = tmp_path_factory.mktemp("sweep")
    st = None
    for Ca in CAS:
        st = capscale.solve("skalak", 1.0, Ca, resolution=4, initial=st)
        assert st.converged, st.reason
        st.save(out / "skalak_C1" / f"Ca_{Ca:.5f}.npz")
    return out


@pytest.fixture
def calls(monkeypatch):
    """leading_modes replaced by a stand-in: eigenvalues -Ca +- i/10 and -2Ca
    (rightmost first), the states it was called for in ``calls``."""
    seen = []

    def fake(state, k=6, sigma=None, **kw):
        seen.append(state.Ca)
        lam = np.array([-state.Ca + 0.1j, -state.Ca - 0.1j, -2 * state.Ca])[:k]
        modes = np.ones((k, state.mesh.n_nodes, 3), dtype=complex)
        return stability.StabilityResult(state.law, state.C, state.Ca, lam, modes,
                                         0.0 if sigma is None else sigma, 7, np.full(k, 1e-9))

    monkeypatch.setattr(stability, "leading_modes", fake)
    return seen


def test_one_row_per_state_resumed_unless_the_state_changes(sweep, tmp_path, calls):
    tbl = tmp_path / "stability.parquet"
    df = stability_table(sweep, tbl, k=3)
    assert list(df["Ca"]) == list(CAS) and sorted(calls) == list(CAS) and tbl.is_file()
    row = df[df.Ca == 0.4].iloc[0]
    assert row.growth_rate_G == pytest.approx(-1.0) and bool(row.stable)
    assert row.rightmost_im == pytest.approx(0.1) and list(row.eigenvalues_re) == [-0.4,
                                                                                  -0.4, -0.8]
    assert row.law == "skalak" and row.version == capscale.__version__
    assert row.file == "skalak_C1/Ca_0.40000.npz" and row.branch == "skalak_C1"
    calls.clear()
    assert stability_table(sweep, tbl, k=3)["Ca"].tolist() == list(CAS) and calls == []
    f = sweep / "skalak_C1" / "Ca_0.50000.npz"
    kept = capscale.load(f)
    replace(kept, x=kept.x * (1.0 + 1e-9)).save(f)
    try:
        stability_table(sweep, tbl, k=3)
        assert calls == [0.5]
    finally:
        kept.save(f)
    calls.clear()
    stability_table(sweep, tbl, k=2)            # another k: every row again
    assert sorted(calls) == list(CAS)
    calls.clear()
    stability_table(sweep, tbl, k=2, sigma=0.0)  # another sigma: again
    assert sorted(calls) == list(CAS)


def test_rows_of_states_not_picked_stay_in_the_table(sweep, tmp_path, calls):
    """A run on fewer states (``every``, or other ``branches``) keeps the rows
    of the others: it computes the states picked, and drops nothing."""
    tbl = tmp_path / "stability.parquet"
    stability_table(sweep, tbl, k=1)
    calls.clear()
    df = stability_table(sweep, tbl, k=2, every=2)       # 0.3 and 0.5 again, with k = 2
    assert sorted(calls) == [0.3, 0.5]
    kept = pd.read_parquet(tbl).sort_values("Ca")
    assert kept["Ca"].tolist() == list(CAS) and df["Ca"].tolist() == list(CAS)
    assert kept["k"].tolist() == [2, 1, 2]


def test_states_picked_by_Ca(sweep, tmp_path, calls):
    """``Ca`` computes the states at those values only (not every n-th); a value with no
    state, or giving ``every`` as well, is an error that says so."""
    tbl = tmp_path / "stability.parquet"
    df = stability_table(sweep, tbl, k=1, Ca=[0.5, 0.3])
    assert sorted(calls) == [0.3, 0.5] and df["Ca"].tolist() == [0.3, 0.5]
    with pytest.raises(FileNotFoundError, match="no state at Ca = 0.35"):
        stability_table(sweep, tbl, k=1, Ca=[0.4, 0.35])
    with pytest.raises(ValueError, match="not both"):
        stability_table(sweep, tbl, k=1, Ca=[0.4], every=2)


def test_same_sigma():
    assert _same_sigma(None, None) and _same_sigma(float("nan"), None)
    assert _same_sigma(0.5, 0.5) and not _same_sigma(None, 0.0)
    assert not _same_sigma(0.0, None) and not _same_sigma(0.5, 0.25)


def test_every_branches_and_modes_as_vtk(sweep, tmp_path, calls):
    import meshio

    df = stability_table(sweep, tmp_path / "t.parquet", k=1, every=2,
                         branches=["skalak_C1"], vtk_dir=tmp_path / "modes")
    assert list(df["Ca"]) == [0.3, 0.5]   # every 2nd, and the last
    vtu = tmp_path / "modes" / "skalak_C1" / "Ca_0.50000.vtu"
    assert {"mode_0_re", "mode_0_im"} <= set(meshio.read(vtu).point_data)
    with pytest.raises(ValueError, match="no branch folder"):
        stability_table(sweep, tmp_path / "u.parquet", branches=["skalak_C7"])
    with pytest.raises(ValueError, match="every"):
        stability_table(sweep, tmp_path / "u.parquet", every=0)
    with pytest.raises(FileNotFoundError, match="no such sweep folder"):
        stability_table(tmp_path / "nowhere", tmp_path / "u.parquet")


def test_cli_real_eigenvalues_merged_into_the_steady_state_table(sweep, tmp_path, capsys):
    """Two states in two worker processes with the real solver; the growth
    rates go into `capscale table --stability` by state file."""
    tbl, steady = tmp_path / "s.parquet", tmp_path / "steady.parquet"
    assert main(["stability", str(sweep), "--out", str(tbl), "--k", "1", "--sigma", "0",
                 "--every", "2", "--jobs", "2", "--no-progress"]) == 0
    assert "2 states" in capsys.readouterr().out
    s = pd.read_parquet(tbl).sort_values("Ca")
    st = capscale.load(sweep / "skalak_C1" / "Ca_0.50000.npz")
    want = stability.leading_modes(st, k=1, sigma=0.0)
    got = s[s.Ca == 0.5].iloc[0]
    assert got.rightmost_re == pytest.approx(want.rightmost.real, rel=1e-5)
    assert got.growth_rate_G == pytest.approx(got.rightmost_re / 0.5)
    assert got.eigen_residual < 1e-4 and got.sigma == 0.0
    assert main(["table", str(sweep), "--out", str(steady), "--stability", str(tbl),
                 "--no-progress"]) == 0
    data = pd.read_parquet(steady).sort_values("Ca")
    assert data["growth_rate_G"].isna().tolist() == [False, True, False]   # 0.4 not computed
    assert data.loc[data.Ca == 0.5, "growth_rate_G"].iloc[0] == pytest.approx(got.growth_rate_G)
    # a stale row (its state changed since) is not merged
    s.loc[s.Ca == 0.3, "hash"] = "0" * 16
    s.to_parquet(tbl)
    assert merge_stability(data, tbl, sweep)["growth_rate_G"].isna().sum() == 2


@pytest.mark.parametrize("argv, message", [
    (["stability", "{sweep}"], "--out"),
    (["stability", "{sweep}", "--out", "x.csv"], "extension"),
    (["stability", "{sweep}", "--out", "{tmp}/t.parquet", "--vtk", "m.vtu"], "--vtk-dir"),
    (["stability", "{sweep}", "--out", "{tmp}/t.parquet", "--every", "0"], "positive"),
    (["stability", "{sweep}/skalak_C1/Ca_0.30000.npz", "--every", "2"], "sweep folder"),
    (["table", "{sweep}", "--out", "{tmp}/t.parquet", "--stability", "{tmp}/no.parquet"],
     "no such table"),
])
def test_cli_bad_arguments(sweep, tmp_path, capsys, argv, message):
    argv = [a.format(sweep=sweep, tmp=tmp_path) for a in argv]
    assert main(argv) != 0
    assert message in capsys.readouterr().err


def test_a_growing_mode_on_the_tip_rings_is_flagged():
    """mode_on_rings: the share of a mode's squared norm on the tip rings' nodes
    (NaN without rings); ring_flagged picks the growing rows above RING_MODE_SHARE,
    with the predicate the single-state command uses (on_the_rings)."""
    from capscale.solver.geometry import build_mesh, tip_ring_nodes
    from capscale.stability_table import RING_MODE_SHARE, mode_on_rings, on_the_rings, ring_flagged

    mesh = build_mesh("4,1,4,1,1,0.2")
    ring = tip_ring_nodes(mesh)
    on = np.zeros((mesh.n_nodes, 3), dtype=complex)
    on[ring] = 1j
    assert mode_on_rings(mesh, on) == pytest.approx(1.0)
    assert mode_on_rings(mesh, np.ones((mesh.n_nodes, 3))) == pytest.approx(ring.mean())
    assert np.isnan(mode_on_rings(build_mesh("4,1,4"), np.ones((build_mesh("4,1,4").n_nodes, 3))))
    df = pd.DataFrame(dict(file=["a", "b", "c", "d"], stable=[False, False, True, False],
                           mode_on_rings=[0.95, 0.5, 0.99, np.nan]))
    assert ring_flagged(df)["file"].tolist() == ["a"] and 0.5 < RING_MODE_SHARE < 0.95
    assert ring_flagged(df.drop(columns="mode_on_rings")).empty
    flags = on_the_rings(df["stable"].to_numpy(), df["mode_on_rings"])
    assert flags.tolist() == [True, False, False, False]
    assert [bool(on_the_rings(s, m)) for s, m in zip(df["stable"], df["mode_on_rings"],
                                                        strict=True)] == flags.tolist()


def test_the_table_rows_carry_the_modes_share_on_the_rings(sweep, tmp_path, calls):
    df = stability_table(sweep, tmp_path / "s.parquet", k=2)
    assert "mode_on_rings" in df and df["mode_on_rings"].isna().all()   # order 4, no rings


def test_the_command_line_warns_of_a_growing_mode_on_the_rings(capsys):
    from capscale.cli import _warn_ring_modes
    from capscale.stability_table import ring_flagged

    df = pd.DataFrame(dict(file=["skalak_C300/Ca_19.50000.npz", "x"], stable=[False, True],
                           mode_on_rings=[0.93, 0.99]))
    flagged = ring_flagged(df)
    _warn_ring_modes(list(zip(flagged["file"], flagged["mode_on_rings"], strict=True)))
    err = capsys.readouterr().err
    assert "warning" in err and "Ca_19.50000" in err and "(0.93)" in err and " x " not in err
    quiet = ring_flagged(df.iloc[1:])
    _warn_ring_modes(list(zip(quiet["file"], quiet["mode_on_rings"], strict=True)))
    assert capsys.readouterr().err == ""
