"""The branch-end runs whose states are kept (data/branch_end_states, from
``make branch-end-c05``, with data/branch_ends.parquet; data/slack_onset_states,
from ``make slack-onset``, with data/slack_onset.parquet): every state row of a
table is a saved state's measurement, and the saved states are steady,
recomputed here with the solver's velocity independently of the driver."""
import numpy as np
import pandas as pd
import pytest

import capscale
from capscale.analysis.measure import measure
from capscale.dataset import data_dir

# each folder of kept states with the table of its runs
KEPT = {"branch_end_states": "branch_ends.parquet", "slack_onset_states": "slack_onset.parquet"}
MEASURED = ("Lc", "Sc", "Wc", "area_ratio", "C_xy", "C_xz", "tau_W_y", "tau_W_x")


def runs():
    """(table file, branch, resolution, folder) of every kept run."""
    out = []
    for folder, name in KEPT.items():
        states = data_dir() / folder
        if states.is_dir():
            out += [(name, b.name, r.name, r) for b in sorted(states.iterdir()) if b.is_dir()
                    for r in sorted(r for r in b.iterdir() if r.is_dir())]
    return out


IDS = [f"{t.split('.')[0]}-{b}-{r}" for t, b, r, _ in runs()]


@pytest.fixture(scope="module")
def table():
    return pd.read_parquet(data_dir() / "branch_ends.parquet")


def rows_of(table, branch, folder_name):
    """The table's state rows of a run (its folder name is the resolution with
    ':' replaced by '_')."""
    t = table[(table.branch == branch) & (table.kind == "state")]
    return t[t.resolution.str.replace(":", "_") == folder_name].sort_values("Ca")


@pytest.mark.parametrize("name,branch,res,folder", runs(), ids=IDS)
def test_each_row_is_a_saved_state(name, branch, res, folder):
    rows = rows_of(pd.read_parquet(data_dir() / name), branch, res)
    files = sorted(folder.glob("Ca_*.npz"))
    assert len(rows) >= 1 and len(files) >= 1
    saved = {round(capscale.load(f).Ca, 9): f for f in files}
    for r in rows.itertuples():
        assert round(r.Ca, 9) in saved, f"{branch} {res}: no saved state at Ca = {r.Ca}"
    for f in files:
        st = capscale.load(f)
        assert st.converged and st.residual <= 1e-6, (f.name, st.residual)
        m = measure(st)
        r = rows[np.isclose(rows.Ca, st.Ca, rtol=0, atol=1e-9)]
        assert len(r) == 1, f.name
        for k in MEASURED:
            assert getattr(m, k) == pytest.approx(r[k].iloc[0], rel=1e-9, abs=1e-12), (f.name, k)
    # one branch: the length grows with Ca along the run
    assert (np.diff(rows.Lc.to_numpy()) > 0).all()


@pytest.mark.parametrize("name,branch,res,folder", runs(), ids=IDS)
def test_last_saved_state_is_at_rest(name, branch, res, folder):
    """The last state of the run, its velocity recomputed on its own mesh and
    quadrature rule: at rest to the solver's tolerance, max|u/Ca + m n| <= 1e-6
    (m the volume multiplier)."""
    st = max((capscale.load(f) for f in folder.glob("Ca_*.npz")), key=lambda s: s.Ca)
    assert capscale.steady_residual(st) <= 1e-6


def test_c05_branch_has_no_fold_where_its_tip_goes_slack(table):
    """C = 0.5 past Ca = 6, the dataset's states and the end run's: at a fold
    dLc/dCa would diverge; here it keeps falling slowly (0.49 at Ca = 6 to
    0.44 at 9), through the Ca where the tip goes slack (tau_W_x < 0 from
    8.75).  So where the continuation stalls it is not at a turning point."""
    from capscale.dataset import load_table, select_branch

    d = select_branch(load_table(), "skalak", 0.5)
    d = d[d.Ca >= 6.0][["Ca", "Lc", "tau_W_x"]]
    e = table[(table.branch == "skalak_C0.5") & (table.kind == "state")
              & table.resolution.str.startswith("auto:curvature=fit")][["Ca", "Lc", "tau_W_x"]]
    r = pd.concat([d, e[e.Ca > d.Ca.max() + 1e-9]]).sort_values("Ca")
    assert (r.tau_W_x.iloc[-1] < 0) and (r.tau_W_x.iloc[0] > 0)
    slope = np.diff(r.Lc.to_numpy()) / np.diff(r.Ca.to_numpy())
    assert (slope > 0).all()
    assert slope[-1] <= slope[0] and slope[-1] <= 1.05 * np.median(slope), slope


def test_a_resumed_run_takes_its_saved_seed_without_solving_it_again(monkeypatch):
    """studies/branch_end.py --resume: a saved state of the run that is at rest
    is the seed as it is (the first solve is the step's); a seed moved off
    rest is solved again first."""
    import dataclasses

    from tests.helpers import import_study

    branch_end = import_study("branch_end")
    seed = capscale.solve("skalak", 1.0, 0.5, resolution=6)
    calls = []
    solve = capscale.solve

    def counted(law, C, Ca, **kw):
        calls.append(Ca)
        return solve(law, C, Ca, **kw)

    monkeypatch.setattr(capscale, "solve", counted)
    quiet = lambda s: None  # noqa: E731
    for st, first in [(seed, 0.55), (dataclasses.replace(seed, x=seed.x * 1.001), 0.5)]:
        calls.clear()
        d = branch_end.run("skalak", 1.0, st, 6, 0.05, 0.01, 0.55, 5, quiet, seed_solved=True)
        assert calls[0] == pytest.approx(first)
        assert d[d.kind == "state"].Ca.max() == pytest.approx(0.55)


def slack_onset(rows):
    """The Ca where tau_W^x of a run crosses zero: linear between the last
    tensed state and the first slack one."""
    r = rows.sort_values("Ca")
    slack = np.flatnonzero(r.tau_W_x.to_numpy() < 0)
    assert len(slack) and slack[0] > 0, "the run does not cross tau_W^x = 0"
    (c0, c1), (t0, t1) = (r.Ca.to_numpy()[slack[0] - 1:slack[0] + 1],
                          r.tau_W_x.to_numpy()[slack[0] - 1:slack[0] + 1])
    return c0 + (c1 - c0) * t0 / (t0 - t1)


def test_the_c05_tip_goes_slack_at_the_same_ca_on_two_resolutions():
    """Issue 10's criterion for where a branch changes its nature: C = 0.5 on the
    sweep's four rings and on the convergence study's finer discretisation
    (order 12, tip elements half as large, polar order 30, rim strips), each from
    Ca = 8.5 by continuation (make slack-onset, slack-onset-fine).  The tip tension
    tau_W^x crosses zero at the same Ca to 1 % (measured 8.71739 and 8.71695), and
    at each Ca both runs have it within 1e-4 (measured 5e-6 ... 4.5e-5), two
    orders below its own change over the runs (0.021 -> -0.0002)."""
    t = pd.read_parquet(data_dir() / "slack_onset.parquet")
    t = t[(t.branch == "skalak_C0.5") & (t.kind == "state")]
    runs_ = {res: g for res, g in t.groupby("resolution")}
    assert len(runs_) >= 2, sorted(runs_)
    onsets = {res: slack_onset(g) for res, g in runs_.items()}
    print(onsets)
    lo, hi = min(onsets.values()), max(onsets.values())
    assert hi / lo - 1 <= 0.01
    (a, ra), (b, rb) = list(runs_.items())[:2]
    both = ra.merge(rb, on="Ca", suffixes=("_a", "_b"))
    assert len(both) >= 3
    assert (abs(both.tau_W_x_a - both.tau_W_x_b) <= 1e-4).all(), both[["Ca", "tau_W_x_a",
                                                                      "tau_W_x_b"]]
