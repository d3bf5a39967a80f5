"""Accuracy of the single-layer quadrature on the dataset's most deformed states.

    NUMBA_NUM_THREADS=2 python studies/quadrature_study.py [--states ...] \
        [--resolve q40-aniso-wide] [--resolve-states ...] [--json out.json]

The --json file is written after every state, and a rerun with the same file
resumes: the states already in it are skipped (remove it to start again).

For each state (default: the ends of the paper's branches) the membrane
velocity's single-layer part A[x] f[x] / 8 pi is evaluated with the rule the
state was solved with ("default"; on two or more tip layers the tip policy's
raised polar order) and with the rules of ``RULES``, all against ``REFERENCE``
(polar order 60 with anisotropic angular pieces, polar band 0.6 and near band
1.0 element diameters, upsampled order 48).  Reported per rule: the largest,
90th percentile and median nodal error over G a, where the largest sits, the
quadrature tier of the pair that contributes most to it, and one assembly's
time (seconds, single run: a ratio between rules, not a benchmark).  The
reference itself is compared with a still finer rule (``CHECK``) on every state.

The rules differ in three ways (solver/quadrature.py): the polar order q, the
anisotropic angular pieces ``aniso``, and the bands ``polar`` and ``near`` that
decide which pairs get the polar rule or the upsampled Gauss rule.  Raising q
alone plateaus at the long ends (measured: 6e-4 G a at C = 1, Ca = 6 for q = 25
... 60): the errors there are the target's own stretched element (singular
rule: needs ``aniso``) and its neighbour, integrated by the upsampled rule
though the target is within its width (needs the wider polar band).

With --resolve NAME the states are re-solved (from themselves, on their own mesh)
with that rule of ``RULES`` and the change of every measurement is printed:
the effect of the quadrature error on what the dataset reports.  The re-solves
switch to the exact shape derivative when Newton slows down (``slow_newton``,
solver/newton.py): with the cheap one they stagnate at the pointed ends.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import capscale
from capscale.analysis.measure import measure
from capscale.dataset import data_dir
from capscale.solver.quadrature import (COL_ELEMENT, COL_IMAGE, COL_TARGET, COL_TIER, TIER_NAMES,
                                        SingleLayerPlan, target_offsets)
from capscale.solver.newton import RESCUE_SLOW_NEWTON
from capscale.solver.steady import Problem
from capscale.solver.stokes import plan_single_layer, single_layer_apply, single_layer_matrix

ENDS = ["skalak_C1/Ca_3.00000.npz", "skalak_C1/Ca_6.00000.npz", "skalak_C0.5/Ca_5.00000.npz",
        "skalak_C0.1/Ca_2.87500.npz", "skalak_C5/Ca_6.00000.npz",
        "neo-hookean/Ca_0.40000.npz", "skalak_C1/Ca_1.00000.npz"]
KEYS = ("Lc", "Sc", "Wc", "area_ratio", "C_xy", "C_xz", "tau_L_y", "tau_W_y", "tau_L_z",
        "tau_max")
REFERENCE = dict(q=60, aniso=4.0, polar=0.6, near=1.0, q_up=48)
CHECK = dict(q=80, aniso=4.0, polar=0.8, near=1.5, q_up=64)
# "wide": polar band 0.6 and near band 1.0 element diameters (default 0.2, 0.6)
RULES = {
    "q32": dict(q=32),
    "q40": dict(q=40),
    "q25-aniso": dict(q=25, aniso=4.0),
    "q25-aniso-wide": dict(q=25, aniso=4.0, polar=0.6, near=1.0),
    "q40-aniso-wide": dict(q=40, aniso=4.0, polar=0.6, near=1.0, q_up=48),
}


def _plan(prob, x, rule):
    return prob.plan(x) if rule is None else plan_single_layer(prob.mesh, x, **rule)


def _worst_pair(prob, x, f, plan, ref_plan, node):
    """The quadrature tier (under ``plan``) of the element pair that contributes
    most to the error at ``node``: each listed pair of the reference is
    integrated alone with both rules."""
    mesh = prob.mesh

    def alone(p, img, el):
        sel = ((p.rows[:, COL_TARGET] == node) & (p.rows[:, COL_IMAGE] == img)
               & (p.rows[:, COL_ELEMENT] == el))
        excl = np.ones_like(p.excl)
        rows = np.ascontiguousarray(p.rows[sel])
        if not rows.size:
            excl[node, img, el] = False
        one = SingleLayerPlan(excl, rows, target_offsets(rows, x.shape[0]), p.rule, p.q, p.q_up)
        tier = TIER_NAMES[int(rows[0, COL_TIER])] if rows.size else "far"
        return single_layer_apply(mesh, x, f, one)[node], tier

    best = (-1.0, "")
    for r in ref_plan.rows[ref_plan.rows[:, COL_TARGET] == node]:
        img, el = int(r[COL_IMAGE]), int(r[COL_ELEMENT])
        (u, tier), (u0, _) = alone(plan, img, el), alone(ref_plan, img, el)
        err = float(np.abs(u - u0).max())
        if err > best[0]:
            best = (err, tier)
    return best[1]


def velocity_errors(st, rules: dict, reference: dict = REFERENCE, check: dict | None = CHECK,
                    worst_pair: bool = True) -> dict:
    """Nodal single-layer velocity errors (over G a) of each named rule (a
    dict of QuadratureRule fields; None: the rule the state was solved with)
    against ``reference``, and of ``reference`` against ``check``."""
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
    return shape_velocity_errors(prob, st.x, rules, reference, check, worst_pair)


def shape_velocity_errors(prob, x, rules: dict, reference: dict = REFERENCE,
                          check: dict | None = CHECK, worst_pair: bool = True) -> dict:
    """:func:`velocity_errors` for the shape ``x`` of the problem ``prob``
    (None in ``rules``: the problem's own rule)."""
    f = prob.traction(x)
    ref_plan = plan_single_layer(prob.mesh, x, **reference)
    u_ref = single_layer_apply(prob.mesh, x, f, ref_plan) / (8 * np.pi)
    out = {}
    todo = dict(rules)
    if check is not None:
        todo["reference vs finer"] = check
    for name, rule in todo.items():
        plan = _plan(prob, x, rule)
        e = np.abs(single_layer_apply(prob.mesh, x, f, plan) / (8 * np.pi) - u_ref)
        e = e.max(axis=1) / prob.Ca
        i = int(e.argmax())
        single_layer_matrix(prob.mesh, x, plan)          # compiled, warm
        t = time.perf_counter()
        single_layer_matrix(prob.mesh, x, plan)
        out[name] = dict(max=float(e.max()), p90=float(np.percentile(e, 90)),
                         median=float(np.median(e)), at=[round(float(c), 4) for c in x[i]],
                         assembly_s=time.perf_counter() - t)
        if worst_pair and name != "reference vs finer":
            out[name]["worst_tier"] = _worst_pair(prob, x, f, plan, ref_plan, i)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--states", nargs="+", default=ENDS,
                    help="state files, relative to data/states or absolute")
    ap.add_argument("--resolve", default=None, choices=sorted(RULES),
                    help="re-solve each state with this rule and compare measurements")
    ap.add_argument("--resolve-states", nargs="+", default=None,
                    help="re-solve only these of --states (default: all of them)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    results = {}
    if a.json and Path(a.json).is_file():   # resume: the states already in the file are kept
        results = json.loads(Path(a.json).read_text())
    for name in a.states:
        wants_resolve = a.resolve and (a.resolve_states is None or name in a.resolve_states)
        if name in results and (not wants_resolve or "resolve" in results[name]):
            print(f"{name}: in {a.json} already", flush=True)
            continue
        path = data_dir() / "states" / name
        st = capscale.load(path if path.is_file() else name)
        r = dict(law=st.law, C=st.C, Ca=st.Ca, resolution=list(st.resolution.as_tuple()),
                 reference=REFERENCE,
                 errors=velocity_errors(st, {"default": None, **RULES}))
        print(f"{name}: " + " | ".join(f"{k}: max {v['max']:.1e} ({v.get('worst_tier', '')}) "
                                       f"med {v['median']:.1e} {v['assembly_s']:.1f} s"
                                       for k, v in r["errors"].items()), flush=True)
        if wants_resolve:
            fine = capscale.solve(st.law, st.C, st.Ca, resolution=st.resolution, initial=st,
                                  quadrature=RULES[a.resolve], slow_newton=RESCUE_SLOW_NEWTON)
            r["resolve"] = dict(rule=a.resolve, converged=fine.converged,
                                seconds=fine.wall_time, reason=fine.reason)
            if fine.converged:
                m0, m1 = measure(st), measure(fine)
                r["resolve"]["change"] = {
                    k: float(abs(getattr(m1, k) - getattr(m0, k)) / abs(getattr(m0, k)))
                    for k in KEYS}
                print(f"   re-solved with {a.resolve}: " + " ".join(
                    f"{k} {v:.1e}" for k, v in r["resolve"]["change"].items()), flush=True)
            else:
                print(f"   re-solve with {a.resolve} failed: {fine.reason}", flush=True)
        results[name] = r
        if a.json:   # after every state: an interrupted run keeps what it has
            with open(a.json, "w") as fh:
                json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
