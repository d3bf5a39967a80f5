"""Accuracy of the single-layer quadrature on the dataset's most deformed states.

    NUMBA_NUM_THREADS=2 python studies/quadrature_study.py [--states ...] \
        [--orders 19 24 32 40] [--reference 48] [--resolve 40] [--json out.json]

For each state (default: the ends of the paper's branches) the membrane
velocity's single-layer part A[x] f[x] / 8 pi is evaluated with the rule the
state was solved with ("default"; on two or more tip layers the tip policy's
raised polar order) and with polar rules of higher order q (radial and angular), all
against a reference of order --reference (upsampled rule 48, polar band 0.4,
near band 1.0 element diameters).  Reported per rule: the largest, 90th
percentile and median nodal error over G a, and where the largest sits.

With --resolve Q each state is re-solved (from itself, on its own mesh) with a
residual rule of polar order Q, and the change of every measurement is printed: the effect of
the quadrature error on what the dataset reports.
"""
from __future__ import annotations

import argparse
import json

import numpy as np

import capscale
from capscale.analysis.measure import measure
from capscale.dataset import data_dir
from capscale.solver.steady import Problem
from capscale.solver.stokes import plan_single_layer, single_layer_apply

ENDS = ["skalak_C1/Ca_3.00000.npz", "skalak_C1/Ca_6.00000.npz", "skalak_C0.5/Ca_5.00000.npz",
        "skalak_C0.1/Ca_2.87500.npz", "skalak_C5/Ca_6.00000.npz",
        "neo-hookean/Ca_0.40000.npz", "skalak_C1/Ca_1.00000.npz"]
KEYS = ("Lc", "Sc", "Wc", "area_ratio", "C_xy", "C_xz", "tau_L_y", "tau_W_y", "tau_L_z",
        "tau_max")


def velocity_errors(st, orders, reference):
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
    x, f = st.x, prob.traction(st.x)
    ref_plan = plan_single_layer(prob.mesh, x, near=1.0, polar=0.4, q=reference, q_up=48)
    u_ref = single_layer_apply(prob.mesh, x, f, ref_plan) / (8 * np.pi)
    out = {}
    for q in [None, *orders]:
        plan = prob.plan(x) if q is None else plan_single_layer(prob.mesh, x, prob.rule, q=q)
        u = single_layer_apply(prob.mesh, x, f, plan) / (8 * np.pi)
        e = np.abs(u - u_ref).max(axis=1) / st.Ca
        i = int(e.argmax())
        out["default" if q is None else f"q={q}"] = dict(
            max=float(e.max()), p90=float(np.percentile(e, 90)), median=float(np.median(e)),
            at=[round(float(c), 4) for c in x[i]])
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--states", nargs="+", default=ENDS,
                    help="state files, relative to data/states or absolute")
    ap.add_argument("--orders", nargs="+", type=int, default=[24, 32, 40])
    ap.add_argument("--reference", type=int, default=48)
    ap.add_argument("--resolve", type=int, default=None,
                    help="re-solve each state with this polar order and compare measurements")
    ap.add_argument("--resolve-states", nargs="+", default=None,
                    help="re-solve only these of --states (default: all of them)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    results = {}
    for name in a.states:
        path = data_dir() / "states" / name
        st = capscale.load(path if path.is_file() else name)
        r = dict(law=st.law, C=st.C, Ca=st.Ca, errors=velocity_errors(st, a.orders, a.reference))
        print(f"{name}: " + " | ".join(f"{k}: max {v['max']:.1e} p90 {v['p90']:.1e} "
                                       f"med {v['median']:.1e}" for k, v in r["errors"].items()),
              flush=True)
        if a.resolve and (a.resolve_states is None or name in a.resolve_states):
            fine = capscale.solve(st.law, st.C, st.Ca, resolution=st.resolution, initial=st,
                                  quadrature=dict(q=a.resolve, q_up=max(40, a.resolve)))
            m0, m1 = measure(st), measure(fine)
            r["resolve"] = dict(converged=fine.converged, seconds=fine.wall_time, change={
                k: float(abs(getattr(m1, k) - getattr(m0, k)) / abs(getattr(m0, k)))
                for k in KEYS})
            print("   re-solved with q=%d: " % a.resolve + " ".join(
                f"{k} {v:.1e}" for k, v in r["resolve"]["change"].items()), flush=True)
        results[name] = r
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
