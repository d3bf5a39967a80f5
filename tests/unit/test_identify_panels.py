"""The identification's models over the hardness range (analysis/identify.py):
the scaled model for hard capsules, the panels, and what is reported when the
data fix only Ga = Gs (1 + 2C).  On analytic shape families, not the dataset."""
import numpy as np
import pandas as pd
import pytest

from capscale.analysis.identify import Experiment, ShapeModel, identify, identify_best

HARD = (10.0, 30.0, 100.0, 300.0, 1000.0)
MU, A = 1.0, 1e-3


def family(memory: float):
    """Branches C = 10 ... 1000 on Ca/K in (0, 0.05]: Lc = 1 + 4x + 20x^2 with
    x = Ca/K, and Sc = Lc^-(1/2 + memory/C).  With memory = 0 the shape depends
    on Ca/K alone; otherwise Sc at a given Lc tells C (as fig. 2a does)."""
    rows = []
    for C in HARD:
        K = 1 + 2 * C
        for x in np.linspace(0.005, 0.05, 10):
            L = 1 + 4 * x + 20 * x**2
            rows.append(dict(law="skalak", C=C, Ca=x * K, Lc=L, Sc=L ** -(0.5 + memory / C)))
    return pd.DataFrame(rows)


def experiment(table_model, C, Gs, x):
    K = 1 + 2 * C
    G = x * K * Gs / (MU * A)
    L, S = table_model(x * K, C)
    return Experiment(G=G, L=L, S=S, sL=1e-3 * L, sS=1e-3 * S, mu=MU, a=A)


def test_scaled_model_reproduces_its_branches_in_ca_over_K():
    t = family(memory=30.0)
    m = ShapeModel(t, C_min=9.0, C_max=np.inf, scaled=True)
    assert m.scaled and m.x_max == pytest.approx(0.05)
    r = t[t.C == 300.0]
    L, S = m(r.Ca.to_numpy(), 300.0)
    assert np.max(np.abs(L - r.Lc)) < 1e-6 and np.max(np.abs(S - r.Sc)) < 1e-6
    assert m.ca_range(300.0) == pytest.approx((0.0, 0.05 * 601))


def test_hard_capsule_with_a_memory_of_C_is_identified():
    m = ShapeModel(family(memory=30.0), C_min=9.0, C_max=np.inf, scaled=True)
    exp = experiment(m, C=300.0, Gs=0.05, x=np.linspace(0.01, 0.045, 6))
    res = identify(exp, m)
    assert res.identifiable, res.message
    assert res.C == pytest.approx(300.0, rel=1e-3) and res.Gs == pytest.approx(0.05, rel=1e-3)


def test_shape_of_ca_over_K_alone_gives_Ga_but_not_C():
    """Lc, Sc functions of Ca/K = mu G a / Ga only: Ga is determined, C is not."""
    m = ShapeModel(family(memory=0.0), C_min=9.0, C_max=np.inf, scaled=True)
    exp = experiment(m, C=300.0, Gs=0.05, x=np.linspace(0.01, 0.045, 6))
    res = identify(exp, m)
    assert not res.identifiable
    assert np.isnan(res.C) and np.isnan(res.Gs)
    assert "Ga = Gs(1 + 2C)" in res.message
    assert res.Ga_ci95[0] <= 0.05 * 601 <= res.Ga_ci95[1]
    assert res.Ga_ci95[1] / res.Ga_ci95[0] < 1.05   # about +-0.5 % at 0.1 % errors


def test_best_panel_is_the_one_that_fits():
    soft = []
    for C in (0.1, 0.5, 1.0, 2.0, 5.0, 10.0):
        for Ca in np.linspace(0.25, 3.0, 12):
            L = 1 + Ca / (1 + 0.3 * C)
            soft.append(dict(law="skalak", C=C, Ca=Ca, Lc=L, Sc=L**(-0.5 - 0.05 * C)))
    t = pd.concat([pd.DataFrame(soft), family(memory=30.0)], ignore_index=True)
    models = ShapeModel.panels(t)
    assert [m.scaled for m in models] == [False, True]
    hard = models[1]
    res = identify_best(experiment(hard, C=300.0, Gs=0.05, x=np.linspace(0.01, 0.045, 6)),
                        models)
    assert res.identifiable and res.model == hard.name
    assert res.C == pytest.approx(300.0, rel=1e-3)
