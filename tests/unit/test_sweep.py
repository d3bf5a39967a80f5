"""The sweep machinery: parsing, parallel branches, atomic resumable output,
recorded failures, and the dask.distributed path (LocalCluster)."""
import json

import pytest

from capscale.sweep import SweepError, collect, parse_spec, read_spec, run_sweep

TINY = "6,1,1"  # a coarse uniform mesh: seconds per state at Ca <= 0.02


def tiny_spec(**extra):
    return {"resolution": TINY, "branch": [
        dict(law="skalak", C=1.0, Ca_values=[0.01, 0.02]),
        dict(law="nh", Ca_values=[0.01, 0.02], **extra)]}


def test_parse_grid_and_errors(tmp_path):
    (b,) = parse_spec({"branch": [dict(law="skalak", C=0.5, Ca=[0.25, 1.0, 0.25],
                                       Ca_extra=[0.6])]})
    assert b.Ca == (0.25, 0.5, 0.6, 0.75, 1.0) and b.name == "skalak_C0.5"
    bad = [
        {"branch": []},
        {"branch": [dict(law="skalak", C=-1.0, Ca_values=[0.1])]},
        {"branch": [dict(law="rubber", Ca_values=[0.1])]},
        {"branch": [dict(law="skalak", C=1.0, Ca_values=[0.2, 0.1])]},
        {"branch": [dict(law="skalak", C=1.0, Ca=[1.0, 0.5, 0.1])]},
        {"branch": [dict(law="skalak", C=1.0)]},
        {"branch": [dict(law="skalak", C=1.0, Ca_values=[0.1]),
                    dict(law="skalak", C=1.0, Ca_values=[0.2])]},
    ]
    for spec in bad:
        with pytest.raises((SweepError, ValueError)):
            parse_spec(spec)
    f = tmp_path / "s.toml"
    f.write_text("resolution = [")
    with pytest.raises(SweepError, match="TOML"):
        read_spec(f)


def test_committed_sweep_file_parses():
    from capscale.dataset import data_dir

    names = [b.name for b in read_spec(data_dir() / "sweep.toml")]
    for n in ("skalak_C0.1", "skalak_C0.5", "skalak_C1", "skalak_C5", "neo-hookean"):
        assert n in names


def test_sweep_parallel_resume_and_failure(tmp_path):
    # one Newton step to a residual of 1e-13 makes every solve of the NH branch
    # fail: a failure must be recorded with its reason, never written as a state
    branches = parse_spec(tiny_spec(max_newton=1, tol=1e-13))
    res = run_sweep(branches, tmp_path, jobs=2, progress=False)
    by = {r["name"]: r for r in res}
    assert by["skalak_C1"]["solved"] == 2 and by["skalak_C1"]["failed"] is None
    assert by["neo-hookean"]["failed"] == 0.02  # 0.01 failed from the sphere, then 0.02
    files = sorted((tmp_path / "skalak_C1").glob("Ca_*.npz"))
    assert len(files) == 2
    assert not list((tmp_path / "neo-hookean").glob("*.npz"))
    fails = json.loads((tmp_path / "neo-hookean" / "failures.json").read_text())
    assert [f["Ca"] for f in fails] == [0.01, 0.02] and "Newton" in fails[0]["reason"]
    assert not list(tmp_path.rglob("*.tmp*"))  # atomic writes leave nothing behind
    # resume: delete one state, rerun; the other is loaded, not redone
    keep, gone = files
    mtime = keep.stat().st_mtime_ns
    gone.unlink()
    res = run_sweep(branches, tmp_path, jobs=1, progress=False)
    by = {r["name"]: r for r in res}
    assert by["skalak_C1"]["loaded"] == 1 and by["skalak_C1"]["solved"] == 1
    assert keep.stat().st_mtime_ns == mtime and gone.exists()
    assert "recorded failure" in by["neo-hookean"]["reason"]
    runs = json.loads((tmp_path / "sweep.json").read_text())["runs"]
    assert len(runs) == 2 and all("finished" in r and r["branches"] for r in runs)
    data, failures = collect(tmp_path)
    assert len(data) == 2 and set(data["branch"]) == {"skalak_C1"}
    assert (data["Lc"] > 1).all() and (data["Ca"].diff().dropna() > 0).all()
    assert len(failures) == 2 and set(failures["branch"]) == {"neo-hookean"}


SEEDED = {"resolution": TINY, "branch": [
    dict(law="skalak", C=0.5, Ca_values=[0.01, 0.02], start=0.02, seed="skalak_C1"),
    dict(law="skalak", C=1.0, Ca_values=[0.02])]}


def test_seeded_branch_continues_in_C_after_its_seed(tmp_path):
    res = run_sweep(parse_spec(SEEDED), tmp_path, jobs=2, progress=False, poll=0.2)
    by = {r["name"]: r for r in res}
    assert by["skalak_C0.5"]["solved"] == 2 and by["skalak_C1"]["solved"] == 1
    import capscale

    st = capscale.load(tmp_path / "skalak_C0.5" / "Ca_0.02000.npz")
    assert st.C == 0.5 and st.converged
    with pytest.raises(SweepError, match="seed"):
        parse_spec({"branch": [dict(law="skalak", C=0.5, Ca_values=[0.1], seed="x")]})


def test_seeded_branch_starts_once_its_seed_state_exists(tmp_path):
    # the seed branch climbs four more points after Ca = start: the seeded one
    # must not wait for them (on two workers it runs alongside)
    spec = {"resolution": TINY, "branch": [
        dict(law="skalak", C=0.5, Ca_values=[0.02], start=0.02, seed="skalak_C1"),
        dict(law="skalak", C=1.0, Ca_values=[0.02, 0.03, 0.04, 0.05, 0.06])]}
    res = run_sweep(parse_spec(spec), tmp_path, jobs=2, progress=False, poll=0.1)
    seeded, seed = res
    assert seeded["solved"] == 1 and seed["solved"] == 5
    seed_state = (tmp_path / "skalak_C1" / "Ca_0.02000.npz").stat().st_mtime
    assert seed_state <= seeded["started"] < seed["finished"]


def test_sweep_on_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        res = run_sweep(parse_spec(SEEDED), tmp_path, scheduler=cluster.scheduler_address,
                        progress=False, poll=0.2)
    assert [r["solved"] for r in res] == [2, 1]
    assert (tmp_path / "skalak_C0.5" / "Ca_0.01000.npz").is_file()


def test_branch_start_that_fails_from_the_sphere_is_filled_downwards(tmp_path, monkeypatch):
    import dataclasses

    import capscale.solver.steady as steady
    from capscale.sweep import run_branch

    real = steady.solve
    calls = []

    def flaky(law, C, Ca, initial=None, **kw):
        calls.append((Ca, None if initial is None else initial.Ca))
        st = real(law, C, Ca, initial=initial, **kw)
        if initial is None and Ca == 0.01:  # pretend the sphere start fails here
            st = dataclasses.replace(st, converged=False, reason="forced failure")
        return st

    monkeypatch.setattr(steady, "solve", flaky)
    (b,) = parse_spec({"resolution": TINY,
                       "branch": [dict(law="skalak", C=1.0, Ca_values=[0.01, 0.015, 0.02])]})
    r = run_branch(b, tmp_path)
    assert r["failed"] is None and r["solved"] == 3
    # 0.01 from the sphere (fails), 0.015 from the sphere, 0.01 downwards from 0.015, 0.02
    assert calls == [(0.01, None), (0.015, None), (0.01, 0.015), (0.02, 0.015)]
    assert len(list((tmp_path / "skalak_C1").glob("Ca_*.npz"))) == 3
    assert json.loads((tmp_path / "skalak_C1" / "failures.json").read_text()) == []


def test_a_point_below_start_that_failed_downwards_is_not_retried(tmp_path, monkeypatch):
    """A branch that starts above its lowest grid point and recorded a failure
    on the way down: resuming it loads its states and solves nothing (the
    failure stays), unless asked to retry."""
    import dataclasses

    import capscale.solver.steady as steady
    from capscale.sweep import run_branch

    real = steady.solve
    calls = []

    def failing_below(law, C, Ca, initial=None, **kw):
        calls.append(Ca)
        st = real(law, C, Ca, initial=initial, **kw)
        if Ca == 0.01:   # pretend the continuation down to 0.01 has no steady state
            st = dataclasses.replace(st, converged=False, reason="forced failure")
        return st

    monkeypatch.setattr(steady, "solve", failing_below)
    (b,) = parse_spec({"resolution": TINY, "branch": [
        dict(law="skalak", C=1.0, Ca_values=[0.01, 0.015, 0.02], start=0.015)]})
    first = run_branch(b, tmp_path)
    assert first["solved"] == 2 and calls == [0.015, 0.01, 0.02]
    fails = json.loads((tmp_path / "skalak_C1" / "failures.json").read_text())
    assert [(f["Ca"], f["direction"]) for f in fails] == [(0.01, "down")]
    calls.clear()
    again = run_branch(b, tmp_path)
    assert calls == [] and again["loaded"] == 2 and again["solved"] == 0
    run_branch(b, tmp_path, retry_failed=True)
    assert calls == [0.01]


def test_branch_start_above_the_lowest_grid_point(tmp_path):
    from capscale.sweep import run_branch

    (b,) = parse_spec({"resolution": TINY, "branch": [
        dict(law="skalak", C=1.0, Ca_values=[0.01, 0.02], start=0.02)]})
    assert b.start == 0.02
    r = run_branch(b, tmp_path)
    assert r["solved"] == 2 and r["failed"] is None
    # the branch's solve log: each solve, where it started, its Newton steps and its outcome
    log = (tmp_path / "skalak_C1" / "solve.log").read_text()
    assert "Ca = 0.02: solving from the sphere" in log
    assert "Ca = 0.01: solving from Ca = 0.02 (skalak)" in log
    assert log.count("newton ") >= 2 and log.count(": converged, residual") == 2
    with pytest.raises(SweepError, match="outside"):
        parse_spec({"branch": [dict(law="skalak", C=1.0, Ca_values=[0.01, 0.02], start=0.5)]})


def test_sweep_with_the_tip_policy_records_concrete_meshes(tmp_path):
    """resolution = "auto:<order>": each state carries the mesh it was solved
    on, one of the policy's, and a resumed sweep accepts them."""
    from capscale.solver.adaptive import TipPolicy

    spec = {"resolution": "auto:6", "branch": [dict(law="skalak", C=1.0,
                                                    Ca_values=[0.01, 0.02])]}
    (b,) = parse_spec(spec)
    assert b.resolution == TipPolicy(order=6)
    res = run_sweep([b], tmp_path, jobs=1, progress=False)
    assert res[0]["solved"] == 2
    import capscale

    st = capscale.load(tmp_path / "skalak_C1" / "Ca_0.02000.npz")
    assert b.resolution.admits(st.resolution) and st.resolution.order == 6
    res = run_sweep([b], tmp_path, jobs=1, progress=False)
    assert res[0]["loaded"] == 2 and res[0]["solved"] == 0
    runs = json.loads((tmp_path / "sweep.json").read_text())["runs"]
    assert runs[-1]["branches"][0]["resolution"]["policy"] == "auto"
    data, _ = collect(tmp_path)
    assert set(data["layers"]) == {0}
    # a state of a fixed mesh does not belong to an auto branch
    fixed = capscale.solve("skalak", 1.0, 0.01, resolution="6,1,1")
    assert "tip policy" in b.matches(fixed)
