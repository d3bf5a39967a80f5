"""Hostile inputs and faults, as a user who makes mistakes would meet them:
every case must end in a clear one-line error (or a documented exit code),
never in a hang, a traceback, a silent wrong answer or a lost state.

Exit codes (README, ``capscale --help``): 0 ok, 1 solve failed, 2 bad input,
3 not identifiable.
"""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import capscale
from capscale.cli import main
from capscale.solver.state import State, StateFileError
from capscale.sweep import SweepError, collect, folder_lock, parse_spec, run_branch, run_sweep

TINY = "6,1,1"


@pytest.fixture(scope="module")
def tiny_state(tmp_path_factory):
    """A real converged state at a tiny resolution, and its file."""
    st = capscale.solve("skalak", 1.0, 0.01, resolution=TINY)
    assert st.converged
    path = tmp_path_factory.mktemp("state") / "tiny.npz"
    st.save(path)
    return st, path


def cli(capsys, *argv):
    """(exit code, stdout, stderr) of ``capscale argv`` in this process."""
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def edit_meta(src, dst, **changes):
    """Copy a state file with some metadata fields changed (None: removed)."""
    with np.load(src) as z:
        meta = json.loads(str(z["meta"]))
        x = z["x"]
    for k, v in changes.items():
        if v is None:
            meta.pop(k, None)
        else:
            meta[k] = v
    np.savez(dst, x=x, meta=np.array(json.dumps(meta)))
    return dst


# -- solve: arguments ----------------------------------------------------------
@pytest.mark.parametrize("argv,match", [
    (["--law", "rubber", "--Ca", "1"], "unknown membrane law"),
    (["--C", "-0.6", "--Ca", "1"], "C must be >= -0.5"),
    (["--Ca", "nan"], "Ca must be finite"),
    (["--Ca", "-1"], "Ca must be >= 0"),
    (["--Ca", "1", "--resolution", "inf"], "finite"),
    (["--Ca", "1", "--resolution", "1e400"], "finite"),
    (["--Ca", "1", "--resolution", "3"], "order must be an integer in"),
    (["--Ca", "1", "--resolution", "8,1,50"], "tip factor"),
    (["--Ca", "1", "--tol", "1e9"], "tol = 1000000000.0 is outside"),
    (["--Ca", "1", "--tol", "0"], "tol must be > 0"),
    (["--Ca", "1", "--tol", "-1"], "tol must be > 0"),
    (["--Ca", "1", "--slow-newton", "2"], "slow_newton = 2.0 is outside [0, 1]"),
    (["--Ca", "1", "--slow-newton", "-0.5"], "slow-newton must be >= 0"),
    (["--Ca", "1", "--from", "/nonexistent.npz"], "no such file"),
])
def test_solve_bad_arguments(capsys, argv, match):
    code, _, err = cli(capsys, "solve", *argv)
    assert code == 2
    assert match in err and "Traceback" not in err


def _no_solving(monkeypatch):
    """Make any solve fail the test: proves an error came before the work."""
    import capscale.solver.steady as steady

    def forbidden(*a, **kw):
        pytest.fail("a solve was started")

    monkeypatch.setattr(steady, "solve", forbidden)
    monkeypatch.setattr(steady, "march", forbidden)


def test_output_paths_are_checked_before_solving(capsys, tmp_path, monkeypatch):
    _no_solving(monkeypatch)
    for argv, match in [
        (["--out", str(tmp_path / "missing" / "st.npz")], "does not exist"),
        (["--vtk", str(tmp_path / "st.obj")], "unknown extension"),
        (["--out", "/dev/null"], "not a regular file"),
        (["--out", str(tmp_path)], "not a regular file"),
    ]:
        code, _, err = cli(capsys, "solve", "--Ca", "0.5", *argv)
        assert code == 2 and match in err, err
    assert not list(tmp_path.glob("*.npz"))


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into read-only folders")
def test_read_only_output_folder(capsys, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    code, _, err = cli(capsys, "solve", "--Ca", "0.5", "--out", str(ro / "st.npz"))
    assert code == 2 and "not writable" in err


def test_failed_solve_keeps_an_existing_state(capsys, tmp_path, tiny_state, monkeypatch):
    import dataclasses

    import capscale.solver.steady as steady

    st, src = tiny_state
    good = tmp_path / "good.npz"
    st.save(good)
    before = good.read_bytes()

    def failing(*a, **kw):
        return dataclasses.replace(st, converged=False, reason="forced failure",
                                   residual=float("nan"))

    monkeypatch.setattr(steady, "solve", failing)
    code, out, err = cli(capsys, "solve", "--Ca", "50", "--resolution", TINY, "--out",
                         str(good), "--out-failed", str(tmp_path / "failed.npz"), "--json")
    assert code == 1 and "forced failure" in err
    assert good.read_bytes() == before                     # the good state is untouched
    assert not State.load(tmp_path / "failed.npz").converged   # the failure went where asked
    assert json.loads(out, parse_constant=lambda c: pytest.fail(f"invalid JSON {c}"))[
        "residual"] is None                                # strict JSON, NaN -> null


# -- state files -----------------------------------------------------------------
@pytest.mark.parametrize("changes,match", [
    (dict(Ca=float("nan")), "field 'Ca' must be finite"),
    (dict(C="soft"), "field 'C' must be a number"),
    (dict(law=None), "missing field 'law'"),
    (dict(law="rubber"), "unknown membrane law"),
    (dict(resolution=[6, 1]), "resolution"),
    (dict(resolution=[8, 1, 1.0]), "do not match resolution"),
    (dict(converged="yes"), "converged"),
    (dict(iterations=-3), "iterations"),
    (dict(format="capscale-state-0"), "unknown state format"),
    (dict(quadrature=dict(qq=3)), "unknown quadrature keys"),
])
def test_bad_state_metadata_is_a_clear_error(tmp_path, tiny_state, changes, match):
    bad = edit_meta(tiny_state[1], tmp_path / "bad.npz", **changes)
    with pytest.raises(StateFileError, match=match) as exc:
        State.load(bad)
    assert str(bad) in str(exc.value)


def test_nan_ca_in_a_state_cannot_hang_solve(capsys, tmp_path, tiny_state, monkeypatch):
    bad = edit_meta(tiny_state[1], tmp_path / "nan.npz", Ca=float("nan"))
    _no_solving(monkeypatch)       # the file is refused before any continuation starts
    code, _, err = cli(capsys, "solve", "--Ca", "0.35", "--from", str(bad))
    assert code == 2 and "must be finite" in err and str(bad) in err


def test_truncated_state_and_measure_json(capsys, tmp_path, tiny_state):
    src = tiny_state[1]
    cut = tmp_path / "cut.npz"
    cut.write_bytes(src.read_bytes()[:200])
    code, _, err = cli(capsys, "measure", str(cut))
    assert code == 2 and "not a capscale state file" in err
    code, out, _ = cli(capsys, "measure", str(src), "--json")
    assert code == 0 and json.loads(out)["Lc"] > 1.0


def test_continuation_rejects_non_finite_parameters(tiny_state):
    from capscale.solver.continuation import march
    from capscale.solver.newton import SolverOptions

    st = tiny_state[0]
    with pytest.raises(ValueError, match="target must be finite"):
        march(lambda c: None, st.x, 0.01, float("nan"), 0.01, 0.5, SolverOptions())


def test_state_files_honour_the_umask_and_devices(tmp_path, tiny_state):
    old = os.umask(0o022)
    try:
        p = tiny_state[0].save(tmp_path / "m.npz")
    finally:
        os.umask(old)
    assert (p.stat().st_mode & 0o777) == 0o644
    with pytest.raises(StateFileError, match="not a regular file"):
        tiny_state[0].save("/dev/full")
    assert os.path.exists("/dev/full") and not os.path.isfile("/dev/full")


# -- the solver API ----------------------------------------------------------------
@pytest.mark.parametrize("kw,match", [
    (dict(tol=1e9), "tol = 1000000000.0 is outside"),
    (dict(tol=0.0), "tol = 0.0 is outside"),
    (dict(vol_tol=-1.0), "vol_tol"),
    (dict(max_newton=-1), "max_newton = -1 is outside"),
    (dict(max_newton=2.5), "max_newton must be an integer"),
    (dict(gmres_tol="tight"), "gmres_tol must be a number"),
    (dict(tolerance=1e-6), "did you mean 'tol'"),
])
def test_solver_options_are_validated_before_any_work(kw, match, monkeypatch):
    import capscale.solver.steady as steady

    def forbidden(*a, **kw):
        pytest.fail("the problem was built before the options were checked")

    monkeypatch.setattr(steady.Problem, "make", forbidden)
    with pytest.raises(ValueError, match=match):
        steady.solve("skalak", 1.0, 0.5, **kw)


def test_command_line_options_take_the_type_of_their_field():
    """key=value of the studies and benchmarks: an integer switch stays an
    integer (exact_stiffness=1 used to arrive as 1.0 and be refused), a
    float field takes an integer literal, and a bad item names its fault."""
    from capscale.solver.newton import SolverOptions

    items = ["exact_stiffness=1", "fd_spacing=1", " tol = 1e-8"]
    parsed = dict(SolverOptions.parse_item(t) for t in items)
    assert parsed == {"exact_stiffness": 1, "fd_spacing": 1.0, "tol": 1e-8}
    assert type(parsed["exact_stiffness"]) is int and type(parsed["fd_spacing"]) is float
    assert SolverOptions.from_mapping(parsed).exact_stiffness == 1
    for text, match in [("exact_stifness=1", "did you mean 'exact_stiffness'"),
                        ("exact_stiffness=0.5", "takes an integer"),
                        ("tol=abc", "takes a number"), ("fd_spacing", "key=value"),
                        ("=3", "key=value")]:
        with pytest.raises(ValueError, match=match):
            SolverOptions.parse_item(text)


def test_initial_may_be_a_path_but_not_anything(tiny_state):
    from capscale.solver.steady import _as_state

    st, path = tiny_state
    assert np.array_equal(_as_state(str(path), "initial").x, st.x)
    with pytest.raises(TypeError, match="path of a state file"):
        capscale.solve("skalak", 1.0, 0.02, initial=42)


# -- sweeps --------------------------------------------------------------------------
@pytest.mark.parametrize("spec,match", [
    ({"resolutoin": "6", "branch": [dict(Ca_values=[0.1])]}, "did you mean 'resolution'"),
    ({"branch": [dict(c=0.5, Ca_values=[0.1])]}, "did you mean 'C'"),
    ({"branch": [dict(C=1.0, Ca_values=[0.1], tol="tight")]}, "tol must be a number"),
    ({"branch": [dict(C=1.0, Ca_values=[0.1], max_newton=-1)]}, "max_newton = -1"),
    ({"branch": [dict(C=1.0, Ca=[0.1, 1e9, 1e-9])]}, "more than 2000"),
    ({"branch": [dict(C=1.0, Ca_values=["0.1"])]}, "list of numbers"),
    ({"branch": [dict(C=1.0, Ca=[0.1, float("inf"), 0.1])]}, "finite"),
    ({"branch": [dict(C=1.0, Ca_values=[0.1], resolution="inf")]}, "finite"),
])
def test_sweep_spec_errors(spec, match):
    with pytest.raises(SweepError, match=match):
        parse_spec(spec)


def test_branch_and_file_names_are_unique_to_their_values(tmp_path):
    a, b = parse_spec({"branch": [dict(C=1.0, Ca_values=[0.2, 0.200001]),
                                  dict(C=1.000001, Ca_values=[0.2])]})
    assert a.name == "skalak_C1" and b.name == "skalak_C1.000001"
    assert a.state_path(tmp_path, 0.2).name == "Ca_0.20000.npz"
    assert a.state_path(tmp_path, 0.2) != a.state_path(tmp_path, 0.200001)


def test_sweep_checks_a_file_before_counting_it_done(tmp_path, tiny_state):
    (b,) = parse_spec({"resolution": TINY, "branch": [dict(C=1.0, Ca_values=[0.01, 0.3])]})
    d = tmp_path / b.name
    d.mkdir()
    tiny_state[0].save(d / "Ca_0.30000.npz")   # a Ca = 0.01 state under another Ca's name
    tiny_state[0].save(d / "Ca_0.01000.npz")
    with pytest.raises(SweepError, match="its Ca is 0.01, not 0.3"):
        run_branch(b, tmp_path)
    (c,) = parse_spec({"resolution": TINY, "branch": [dict(C=2.0, Ca_values=[0.01])]})
    (tmp_path / c.name).mkdir()
    tiny_state[0].save(tmp_path / c.name / "Ca_0.01000.npz")   # a C = 1 state in the C = 2 folder
    with pytest.raises(SweepError, match="not skalak_C2"):
        run_branch(c, tmp_path)


def test_two_sweeps_cannot_share_a_folder(tmp_path):
    branches = parse_spec({"resolution": TINY, "branch": [dict(C=1.0, Ca_values=[0.01])]})
    with folder_lock(tmp_path):
        with pytest.raises(SweepError, match="another sweep"):
            run_sweep(branches, tmp_path, jobs=1, progress=False)
    assert not list(tmp_path.rglob("*.npz"))


@pytest.mark.parametrize("name", ["sweep.json", "skalak_C1/failures.json"])
def test_corrupt_sweep_bookkeeping_names_the_file(tmp_path, name):
    f = tmp_path / name
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_text("{not json")
    branches = parse_spec({"resolution": TINY, "branch": [dict(C=1.0, Ca_values=[0.01])]})
    with pytest.raises(SweepError, match=str(f)):
        run_sweep(branches, tmp_path, jobs=1, progress=False)


def test_table_names_a_bad_file_and_can_skip_it(capsys, tmp_path, tiny_state):
    d = tmp_path / "skalak_C1"
    d.mkdir()
    tiny_state[0].save(d / "Ca_0.01000.npz")
    (d / "Ca_0.02000.npz").write_bytes(b"garbage")
    with pytest.raises(SweepError, match="Ca_0.02000.npz"):
        collect(tmp_path)
    code, _, err = cli(capsys, "table", str(tmp_path), "--out", str(tmp_path / "t.parquet"))
    assert code == 2 and "Ca_0.02000.npz" in err
    code, out, err = cli(capsys, "table", str(tmp_path), "--out", str(tmp_path / "t.parquet"),
                         "--skip-bad")
    assert code == 0 and "skipped" in err and "Ca_0.02000.npz" in err
    assert len(pd.read_parquet(tmp_path / "t.parquet")) == 1


def test_rerun_retries_a_point_that_failed_from_the_sphere(tmp_path, monkeypatch):
    """Interrupted after Ca = 0.01 failed from the sphere and 0.015 was solved,
    before 0.01 was filled downwards: the rerun fills it."""
    import capscale.solver.steady as steady

    (b,) = parse_spec({"resolution": TINY,
                       "branch": [dict(C=1.0, Ca_values=[0.01, 0.015])]})
    d = tmp_path / b.name
    d.mkdir()
    capscale.solve("skalak", 1.0, 0.015, resolution=TINY).save(d / "Ca_0.01500.npz")
    (d / "failures.json").write_text(json.dumps([dict(
        Ca=0.01, law="skalak", C=1.0, reason="forced", residual=1.0, from_Ca=None,
        resolution=[6, 1, 1.0], wall_time=0.0, version="x")]))
    real, calls = steady.solve, []

    def spy(law, C, Ca, initial=None, **kw):
        calls.append((Ca, None if initial is None else initial.Ca))
        return real(law, C, Ca, initial=initial, **kw)

    monkeypatch.setattr(steady, "solve", spy)
    r = run_branch(b, tmp_path)
    assert calls == [(0.01, 0.015)] and r["solved"] == 1
    assert (d / "Ca_0.01000.npz").is_file()
    assert json.loads((d / "failures.json").read_text()) == []


def _tiny_sweep_file(tmp_path, n=6):
    spec = tmp_path / "tiny.toml"
    grid = ", ".join(f"{0.01 * (k + 1):.2f}" for k in range(n))
    spec.write_text(f'resolution = "{TINY}"\n[[branch]]\nlaw = "skalak"\nC = 1.0\n'
                    f"Ca_values = [{grid}]\n")
    return spec


def _wait_for(pred, timeout):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.2)
    return False


def test_sigkill_of_the_sweep_takes_its_worker_with_it(tmp_path):
    psutil = pytest.importorskip("psutil")
    spec, out = _tiny_sweep_file(tmp_path, n=40), tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "capscale.cli", "sweep", str(spec), "--out",
                          str(out), "--jobs", "1", "--no-progress"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    children = []
    try:
        assert _wait_for(lambda: list(out.glob("*/Ca_*.npz")), 180), "no state appeared"
        children = psutil.Process(p.pid).children(recursive=True)
        assert children
        p.send_signal(signal.SIGKILL)
        p.wait(30)
        gone, alive = psutil.wait_procs(children, timeout=15)
        assert not alive, f"orphaned: {[c.pid for c in alive]}"
        # the folder is free again: a new sweep may resume it
        with folder_lock(out):
            pass
    finally:   # never leave an orphan behind, even when the test fails
        if p.poll() is None:
            children += psutil.Process(p.pid).children(recursive=True)
            p.kill()
        for c in children:
            try:
                c.kill()
            except psutil.NoSuchProcess:
                pass


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_stopping_the_group_loses_nothing_and_resume_is_bitwise(tmp_path, sig):
    spec = _tiny_sweep_file(tmp_path, n=4)
    ref, out = tmp_path / "ref", tmp_path / "out"
    argv = [sys.executable, "-m", "capscale.cli", "sweep", str(spec), "--jobs", "1",
            "--no-progress", "--out"]
    subprocess.run(argv + [str(ref)], check=True, capture_output=True)
    p = subprocess.Popen(argv + [str(out)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True)
    assert _wait_for(lambda: list(out.glob("*/Ca_*.npz")), 180)
    os.killpg(p.pid, sig)
    p.wait(60)
    done = sorted(out.glob("*/Ca_*.npz"))
    assert done
    if sig == signal.SIGINT:                       # a SIGKILL may leave a temporary file
        assert not list(out.rglob("*.tmp*"))
    for f in done:                                 # what was finished is whole
        assert State.load(f).converged
    subprocess.run(argv + [str(out)], check=True, capture_output=True)
    assert not list(out.rglob("*.tmp*"))           # the resume clears leftovers
    for f in sorted(ref.glob("*/Ca_*.npz")):       # resumed = uninterrupted, to the bit
        g = out / f.relative_to(ref)
        assert np.array_equal(State.load(f).x, State.load(g).x), g


# -- identify --------------------------------------------------------------------------
def _experiment(tmp_path, **columns):
    f = tmp_path / "exp.csv"
    pd.DataFrame(columns).to_csv(f, index=False)
    return f


def test_identify_converts_each_sigma_by_its_own_unit(tmp_path):
    from capscale.analysis.identify import read_experiment

    f = _experiment(tmp_path, **{"G [1/s]": [10, 20], "Lc [um]": [1200, 1500],
                                 "Sc [um]": [900, 800], "sigma_Lc [m]": [6e-6, 6e-6],
                                 "sigma_Sc": [4, 4]})
    exp = read_experiment(f, mu=1.0, a=1e-3)
    assert np.allclose(exp.sL, 6e-3) and np.allclose(exp.sS, 4e-3)   # units of a


@pytest.mark.parametrize("cols,match", [
    ({"G": [10, 20], "Lc": [1.2, 1.5], "Sc": [0.9, 0.8]}, "read as metres"),
    ({"G": [10, 20], "Lc [um]": [1.2, 1.5], "Sc [um]": [0.9, 0.8]}, "implausible lengths"),
    ({"G": [10, 20], "Lc [a]": [1.2, 1.5], "Sc [a]": [0.9, 0.8],
      "sigma_Lc [m]": [1.0, 1.0]}, "exceeds its length"),
])
def test_identify_implausible_units(capsys, tmp_path, cols, match):
    f = _experiment(tmp_path, **cols)
    code, _, err = cli(capsys, "identify", str(f), "--mu", "1", "--a", "1e-3")
    assert code == 2 and match in err


def test_identify_one_flow_rate_twice_is_not_two(capsys, tmp_path):
    f = _experiment(tmp_path, **{"G [1/s]": [10, 10], "Lc [a]": [1.5, 1.5],
                                 "Sc [a]": [0.8, 0.8]})
    code, out, _ = cli(capsys, "identify", str(f), "--mu", "1", "--a", "1e-3")
    assert code == 3 and "two distinct flow rates" in out


def test_identify_rejects_a_fit_the_model_cannot_make(capsys, tmp_path, monkeypatch):
    """Shapes no Skalak capsule has (Sc growing with G) and tiny error bars:
    chi^2 is enormous, and the tool says so with exit code 3."""
    monkeypatch.chdir(tmp_path)
    f = _experiment(tmp_path, **{"G [1/s]": [20, 40, 60], "Lc [a]": [1.3, 1.8, 2.3],
                                 "Sc [a]": [0.80, 0.85, 0.9], "sigma_Lc [a]": [1e-3] * 3,
                                 "sigma_Sc [a]": [1e-3] * 3})
    code, out, _ = cli(capsys, "identify", str(f), "--mu", "1", "--a", "1e-3")
    assert code == 3 and "does not fit" in out
    assert not (tmp_path / "identify.png").exists()      # no plot unless asked


def test_dataset_without_a_column_is_a_clear_error(capsys, tmp_path):
    from capscale.dataset import data_dir

    t = pd.read_parquet(data_dir() / "steady_states.parquet").drop(columns=["Sc"])
    t.to_parquet(tmp_path / "steady_states.parquet")
    f = _experiment(tmp_path, **{"G [1/s]": [10, 20], "Lc [a]": [1.5, 1.8],
                                 "Sc [a]": [0.8, 0.7]})
    for argv in (["identify", str(f), "--mu", "1", "--a", "1e-3", "--data", str(tmp_path)],
                 ["figures", "--out", str(tmp_path / "fig"), "--data", str(tmp_path),
                  "--only", "figure1"]):
        code, _, err = cli(capsys, *argv)
        assert code == 2 and "missing column(s) ['Sc']" in err, err


def test_identify_accepts_a_good_experiment_between_branches(capsys, tmp_path):
    """An experiment made by the solver at C = 3.5 (between the dataset's
    branches), Ca 0.5 .. 2, lengths in um with 0.5 % error bars: identified,
    with the true moduli inside the intervals."""
    from capscale.dataset import data_dir, select_branch

    syn = select_branch(pd.read_parquet(data_dir() / "synthetic.parquet"), "skalak", 3.5)
    mu, a, gs = 1.0, 1e-3, 0.05
    rng = np.random.default_rng(3)
    L = syn.Lc.to_numpy() * (1 + 0.005 * rng.standard_normal(len(syn)))
    S = syn.Sc.to_numpy() * (1 + 0.005 * rng.standard_normal(len(syn)))
    f = _experiment(tmp_path, **{"G [1/s]": syn.Ca * gs / (mu * a), "Lc [um]": L * 1e3,
                                 "Sc [um]": S * 1e3, "sigma_Lc [um]": 0.005 * L * 1e3,
                                 "sigma_Sc [um]": 0.005 * S * 1e3})
    code, out, _ = cli(capsys, "identify", str(f), "--mu", "1", "--a", "1e-3", "--json")
    res = json.loads(out)
    assert code == 0, res["message"]
    assert res["C_ci95"][0] < 3.5 < res["C_ci95"][1]
    assert res["Gs_ci95"][0] < gs < res["Gs_ci95"][1]


def test_continuation_never_repeats_a_failed_solve(tiny_state, monkeypatch):
    """A failing step is retried at half the step actually taken: the same
    parameter is never solved twice from the same state (the nominal step of
    a step cut at the target would repeat it), and a re-solve at the start's
    own parameter (no distance to continue over) is tried once."""
    import types

    import capscale.solver.continuation as continuation
    from capscale.solver.newton import SolveResult, SolverOptions

    st = tiny_state[0]
    tried = []

    class FailsAfterFirst:
        def __init__(self, prob, guess, options, verbose):
            tried.append(prob.Ca)

        def run(self):
            ok = len(tried) == 1
            return SolveResult(st.x, 0.0, ok, "converged" if ok else "Newton stagnated")

    monkeypatch.setattr(continuation, "Newton", FailsAfterFirst)

    def make(c):
        return types.SimpleNamespace(Ca=c, mesh=st.mesh)

    # first step 0.9 succeeds, the doubled step is cut at the target 1.0 and fails
    out = continuation.march(make, st.x, 0.0, 1.0, 0.9, 1.0, SolverOptions())
    assert tried[:3] == [0.9, 1.0, pytest.approx(0.95)], tried
    assert len(tried) == len(set(tried)) and "stalled at 0.9" in out.reason
    tried[:] = [None]     # every solve fails from here
    out = continuation.march(make, st.x, 0.5, 0.5, 0.5, 0.5, SolverOptions())
    assert tried[1:] == [0.5] and not out.converged and "re-solve at Ca = 0.5" in out.reason
