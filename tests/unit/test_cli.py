import json
import subprocess
import sys

import pytest

from capscale.cli import main


def test_solve_json_and_state_file(tmp_path, capsys):
    out = tmp_path / "st.npz"
    rc = main(["solve", "--law", "skalak", "--C", "1", "--Ca", "0.5", "--resolution", "8",
               "--out", str(out), "--json"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert s["status"] == "converged" and s["Lc_nodes"] > 1.1 and out.exists()
    rc = main(["solve", "--Ca", "0.6", "--from", str(out)])
    assert rc == 0
    assert "converged" in capsys.readouterr().out


def test_solve_with_the_tip_policy(tmp_path, capsys):
    import capscale

    out = tmp_path / "auto.npz"
    rc = main(["solve", "--C", "1", "--Ca", "0.05", "--resolution", "auto:6", "--out", str(out)])
    assert rc == 0
    st = capscale.load(out)
    assert st.resolution.order == 6 and st.resolution.tip == 4.0 and st.converged


def test_solve_options_not_given_keep_the_numerics_defaults(monkeypatch, capsys):
    """--slow-newton and --precond-extension reach the solver only when given:
    otherwise the numerics set's defaults ($CAPSCALE_NUMERICS) apply."""
    import capscale.solver.steady as steady

    seen = []

    def capture(*args, **kw):
        seen.append(kw)
        raise SystemExit(0)

    monkeypatch.setattr(steady, "solve", capture)
    with pytest.raises(SystemExit):
        main(["solve", "--C", "1", "--Ca", "0.5", "--resolution", "4"])
    with pytest.raises(SystemExit):
        main(["solve", "--C", "1", "--Ca", "0.5", "--slow-newton", "0.5",
              "--precond-extension", "0"])
    assert "slow_newton" not in seen[0] and "precond_extension" not in seen[0]
    assert (seen[1]["slow_newton"], seen[1]["precond_extension"]) == (0.5, 0.0)


def test_demo_solves_and_prints(tmp_path, capsys):
    out = tmp_path / "demo.npz"
    assert main(["demo", "--resolution", "6", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "capscale demo" in text and "converged" in text and out.exists()


def test_evolve_writes_series_snapshots_and_final_state(tmp_path, capsys):
    import pandas as pd

    import capscale

    series, final, vtk = tmp_path / "s.parquet", tmp_path / "f.npz", tmp_path / "vtk"
    rc = main(["evolve", "--C", "1", "--Ca", "0.5", "--t-end", "0.05", "--n-out", "2",
               "--resolution", "4", "--out", str(series), "--final", str(final),
               "--vtk-dir", str(vtk), "--json"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert s["status"] == "t_end reached" and s["unit"] == "1/G" and s["Lc"] > 1.0
    d = pd.read_parquet(series)
    assert list(d["Gt"]) == pytest.approx([0.0, 0.025, 0.05])
    for col in ("t", "Lc", "Sc", "Wc", "D", "area_ratio", "tau_max", "residual", "law", "C",
                "Ca", "version", "method"):
        assert col in d.columns
    assert capscale.load(final).Ca == 0.5
    assert sorted(p.name for p in vtk.iterdir()) == [
        "frame_0000.vtu", "frame_0001.vtu", "frame_0002.vtu", "frames.pvd"]


def test_stability_prints_json_and_writes_modes(tmp_path, capsys):
    import meshio

    st, vtk = tmp_path / "st.npz", tmp_path / "modes.vtu"
    assert main(["solve", "--C", "1", "--Ca", "0.5", "--resolution", "4", "--out", str(st)]) == 0
    capsys.readouterr()
    assert main(["stability", str(st), "--k", "3", "--sigma", "0", "--vtk", str(vtk),
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert len(s["eigenvalues_re"]) == 3 and s["eigenvalues_re"] == sorted(
        s["eigenvalues_re"], reverse=True)
    assert s["stable"] == (s["eigenvalues_re"][0] < 0)
    assert {"mode_0", "mode_1", "mode_2", "displacement"} <= set(meshio.read(vtk).point_data)
    # without symmetry the rightmost mode is the drift along x, a rigid translation at
    # rate +G (asked for with --sigma 0.5 instead, Davidson's harmonic Ritz values took
    # about 300 products, 120 s; sigma is tested on the octant in test_stability)
    assert main(["stability", str(st), "--k", "1", "--whole-surface", "--json"]) == 0
    w = json.loads(capsys.readouterr().out)
    assert w["classes"] == [[-1, 1, 1]] and w["rigid"] == ["translation"]
    assert w["eigenvalues_re"][0] == pytest.approx(0.5, rel=1e-6)


@pytest.mark.parametrize("argv", [
    ["stability", "/nonexistent.npz"],
    ["stability", "/nonexistent.npz", "--whole-surface", "--vtk", "m.vtu"],
    ["evolve", "--Ca", "1", "--t-end", "-1"],
    ["evolve", "--Ca", "1", "--t-end", "1", "--method", "Euler", "--resolution", "4"],
    ["evolve", "--Ca", "1", "--t-end", "1", "--out", "x.csv"],
    ["solve", "--C", "-2", "--Ca", "1", "--resolution", "6"],
    ["solve", "--Ca", "1", "--resolution", "auto:x"],
    ["solve", "--Ca", "abc"],
    ["solve", "--Ca", "1", "--resolution", "3"],
    ["solve", "--Ca", "1", "--law", "rubber"],
    ["solve", "--Ca", "1", "--from", "/nonexistent.npz"],
    ["solve", "--Ca", "1", "--continuation", "arclength", "--resolution", "4"],
    ["solve", "--Ca", "1", "--continuation", "pseudo"],
    ["branch", "/nonexistent.npz", "--out", "b"],
    ["branch", "x.npz", "--out", "b", "--ds", "-1"],
])
def test_bad_arguments_one_line_error(argv):
    p = subprocess.run([sys.executable, "-m", "capscale.cli", *argv], capture_output=True,
                       text=True)
    assert p.returncode != 0
    assert "Traceback" not in p.stderr
    assert "error:" in p.stderr.strip().splitlines()[-1]  # one error line at the end


def test_not_a_state_file(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_text("hello")
    p = subprocess.run([sys.executable, "-m", "capscale.cli", "solve", "--Ca", "1",
                        "--from", str(bad)], capture_output=True, text=True)
    assert p.returncode == 2 and "not a capscale state" in p.stderr


def test_book_check_counts_images_per_section(tmp_path):
    """dev/check_book.py (run by `make book`) fails on a page whose figure
    cells have no output, as when the figures' backend was forced to Agg."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "check_book", Path(__file__).resolve().parents[2] / "dev" / "check_book.py")
    cb = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cb)
    html = ('<section id="figure-1-x"><img src="a.png"></section>'
            '<section id="figure-2-y"><p>no output</p></section>')
    assert cb.images_by_section(html) == {"figure-1-x": 1, "figure-2-y": 0}
    (tmp_path / "results.html").write_text(html)
    (tmp_path / "scaling.html").write_text(html)
    assert cb.main([str(tmp_path)]) == 1


def test_branch_writes_table_folds_and_points(tmp_path, capsys):
    """A short branch at order 4 (no fold): the table, the (empty) fold list
    and one state file per point; an output path that is a file is refused."""
    import pandas as pd

    import capscale

    st, out = tmp_path / "st.npz", tmp_path / "br"
    assert main(["solve", "--law", "nh", "--Ca", "0.2", "--resolution", "4",
                 "--out", str(st)]) == 0
    capsys.readouterr()
    assert main(["branch", str(st), "--out", str(out), "--max-points", "3", "--ds", "0.05",
                 "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["points"] == 3 and s["folds"] == [] and s["stopped"] == "3 points"
    df = pd.read_parquet(out / "branch.parquet")
    assert list(df.point) == [0, 1, 2] and df.Ca.is_monotonic_increasing
    assert json.loads((out / "folds.json").read_text()) == []
    p2 = capscale.load(out / "points" / "point_002.npz")
    assert p2.converged and p2.Ca == pytest.approx(df.Ca.iloc[2])
    (tmp_path / "file").write_text("x")
    p = subprocess.run([sys.executable, "-m", "capscale.cli", "branch", str(st), "--out",
                        str(tmp_path / "file")], capture_output=True, text=True)
    assert p.returncode != 0 and "not a folder" in p.stderr
