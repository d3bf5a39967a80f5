"""Identification of (C, Gs) from (G, Lc, Sc): input checking, recovery of a
synthetic experiment made by the solver at C = 2.5 (off the dataset's grid),
the non-identifiable small-Ca case, and the interpolant itself."""
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from capscale.analysis.identify import (IdentificationError, ShapeModel, identify,
                                        read_experiment)
from capscale.dataset import data_dir, load_table, select_branch

MU, A, GS = 1.0, 1e-3, 0.05  # Pa s, m, N/m


@pytest.fixture(scope="module")
def model():
    return ShapeModel(load_table())


def synthetic_csv(path, ca_min=0.5, ca_max=10.0, noise=0.01, seed=7, units=True,
                  table="synthetic.parquet", C=2.5):
    syn = pd.read_parquet(data_dir() / table).sort_values("Ca")
    syn = select_branch(syn, "skalak", C)
    syn = syn[(syn.Ca >= ca_min) & (syn.Ca <= ca_max)]
    rng = np.random.default_rng(seed)
    L = syn.Lc.to_numpy() * (1 + noise * rng.standard_normal(len(syn)))
    S = syn.Sc.to_numpy() * (1 + noise * rng.standard_normal(len(syn)))
    G = syn.Ca.to_numpy() * GS / (MU * A)
    if units:
        df = pd.DataFrame({"G [1/s]": G, "Lc [um]": L * A * 1e6, "Sc [um]": S * A * 1e6})
    else:
        df = pd.DataFrame({"G": G, "Lc": L * A, "Sc": S * A})
    df.to_csv(path, index=False)
    return syn


def test_synthetic_experiment_is_recovered(tmp_path, model):
    syn = synthetic_csv(tmp_path / "e.csv")
    assert len(syn) == 5 and np.allclose(syn.C, 2.5)
    assert not np.any(np.isclose(model.C_values, 2.5))  # off the dataset's grid
    res = identify(read_experiment(tmp_path / "e.csv", mu=MU, a=A), model)
    assert res.identifiable, res.message
    assert res.C_ci95[0] <= 2.5 <= res.C_ci95[1], res.summary()
    assert res.Gs_ci95[0] <= GS <= res.Gs_ci95[1], res.summary()
    assert res.Ga_ci95[0] <= GS * 6 <= res.Ga_ci95[1], res.summary()
    assert res.C_ci95[1] - res.C_ci95[0] < 5.0  # an informative interval
    # metres without units in the header give the same answer
    synthetic_csv(tmp_path / "m.csv", units=False)
    res2 = identify(read_experiment(tmp_path / "m.csv", mu=MU, a=A), model)
    assert np.isclose(res2.C, res.C, rtol=1e-6) and np.isclose(res2.Gs, res.Gs, rtol=1e-6)


def test_small_ca_only_is_not_identifiable(tmp_path, model):
    # the solver's C = 2.5 states at Ca = 0.005 ... 0.02 (D < 0.1): only the
    # first-order D slope, i.e. (3 + 1/K)/Gs, is measured
    syn = synthetic_csv(tmp_path / "s.csv", ca_min=0.0, ca_max=0.05,
                        table="small_deformation.parquet")
    assert len(syn) == 4 and syn.D.max() < 0.1
    res = identify(read_experiment(tmp_path / "s.csv", mu=MU, a=A), model)
    assert not res.identifiable
    assert np.isnan(res.C) and np.isnan(res.Gs)
    assert "separate" in res.message or "singular" in res.message


def test_interpolant_predicts_a_left_out_branch():
    T = load_table()
    sk = T[T.law == "skalak"]
    held = 1.0
    m = ShapeModel(sk[~np.isclose(sk.C, held)])
    r = sk[np.isclose(sk.C, held) & (sk.Ca >= m.ca_min) & (sk.Ca <= m.ca_max)]
    L, S = m(r.Ca.to_numpy(), held)
    assert np.max(np.abs(L / r.Lc - 1)) < 0.01
    assert np.max(np.abs(S / r.Sc - 1)) < 0.02


@pytest.mark.parametrize("text,match", [
    ("G,Lc\n1,2\n", "missing column"),
    ("G,Lc,Sc\n-1,2e-3,1e-3\n", "must be > 0"),
    ("G [furlongs],Lc,Sc\n1,2e-3,1e-3\n", "unknown strain-rate unit"),
    ("G,Lc [parsec],Sc\n1,2e-3,1e-3\n", "unknown length unit"),
    ("G,Lc,Sc\n1,abc,1e-3\n", "non-numeric"),
    ("G,Lc,Sc\n", "no data rows"),
])
def test_bad_csv_clear_errors(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(IdentificationError, match=match):
        read_experiment(f, mu=MU, a=A)


def test_bad_parameters(tmp_path):
    with pytest.raises(IdentificationError, match="no such file"):
        read_experiment(tmp_path / "none.csv", mu=MU, a=A)
    f = tmp_path / "ok.csv"
    f.write_text("G,Lc,Sc\n1,2e-3,1e-3\n")
    with pytest.raises(IdentificationError, match="mu"):
        read_experiment(f, mu=0.0, a=A)


def test_cli_identify(tmp_path):
    synthetic_csv(tmp_path / "e.csv")
    png = tmp_path / "id.png"
    p = subprocess.run([sys.executable, "-m", "capscale.cli", "identify", str(tmp_path / "e.csv"),
                        "--mu", "1.0", "--a", "1e-3", "--plot", str(png)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "C  =" in p.stdout and png.stat().st_size > 0
    (tmp_path / "bad.csv").write_text("G,Lc\n1,2\n")
    p = subprocess.run([sys.executable, "-m", "capscale.cli", "identify",
                        str(tmp_path / "bad.csv"), "--mu", "1", "--a", "1e-3"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr and "missing column" in p.stderr


HARD_C = 300.0   # data/synthetic.toml: five Ca off the C = 300 branch's grid


@pytest.mark.parametrize("noise", [0.01, 0.001])
def test_a_hard_experiment_gives_its_area_modulus_from_the_other_branches(tmp_path, noise):
    """The synthetic C = 300 experiment against models built without the
    C = 300 branch (the hard panel interpolates C = 10 ... 1000 in Ca/K): the
    area modulus Ga = Gs(1 + 2C) is recovered within its 95 % interval, to
    better than +-25 %; C itself only loosely (measured: 139, interval 45-429
    at 1 % noise; 165, 48-564 at 0.1 %), and never with an interval that
    misses it."""
    from capscale.analysis.identify import identify_best

    T = load_table()
    models = ShapeModel.panels(T[~((T.law == "skalak") & np.isclose(T.C, HARD_C))])
    syn = synthetic_csv(tmp_path / "h.csv", ca_min=0.0, ca_max=100.0, noise=noise, C=HARD_C)
    assert len(syn) == 5
    res = identify_best(read_experiment(tmp_path / "h.csv", mu=MU, a=A), models)
    assert res.model == "C >= 10, in Ca/K", res.message
    Ga = GS * (1 + 2 * HARD_C)
    assert res.Ga_ci95[0] <= Ga <= res.Ga_ci95[1], res.summary()
    assert 0.75 * Ga < res.Ga_ci95[0] and res.Ga_ci95[1] < 1.25 * Ga, res.Ga_ci95
    if res.identifiable:
        assert res.C_ci95[0] <= HARD_C <= res.C_ci95[1], res.summary()
    else:
        assert "Ga = Gs(1 + 2C)" in res.message


def test_cli_says_when_only_the_area_modulus_of_a_hard_capsule_is_determined(tmp_path):
    """With the whole dataset (the C = 300 branch included) the same experiment
    does not separate C from Gs (its interval of C leaves the model's range):
    exit code 3, and the message gives the interval of Ga, which holds the truth."""
    synthetic_csv(tmp_path / "h.csv", ca_min=0.0, ca_max=100.0, noise=0.01, C=HARD_C)
    p = subprocess.run([sys.executable, "-m", "capscale.cli", "identify", str(tmp_path / "h.csv"),
                        "--mu", "1.0", "--a", "1e-3"], capture_output=True, text=True)
    assert p.returncode == 3, (p.stdout, p.stderr)
    assert "do not separate C from Gs" in p.stdout and "Ga = Gs(1 + 2C)" in p.stdout
    lo, hi = (float(v) for v in p.stdout.split("95 % within ")[1].split(" N/m")[0].split(" .. "))
    assert lo <= GS * (1 + 2 * HARD_C) <= hi
