"""Single-threaded solver benchmarks (run with NUMBA_NUM_THREADS=1; `make bench`).

Reports medians over repeats of:
* one operator assembly and one matrix-free velocity evaluation, and the
  pair-interaction rate, with the assembly time split by quadrature tier (GLL far
  field, singular, near polar, upsampled Gauss),
* the elastic Jacobian A K of the Newton preconditioner, on that state and
  on any --states (state files, e.g. a high-Ca one with many tip rings),
* one continuation step Ca 1 -> 1.25 (Skalak C = 1) from the converged Ca = 1
  state, with the secant predictor through Ca = 0.75 as in a sweep,
* optionally (--branch) the Ca = 0.25 solve from the sphere, and the C = 1 branch
  Ca = 0.5 ... 3 by continuation from it (as `capscale sweep` does).

The starting states are the dataset's (data/states/skalak_C1) when their
resolution matches, otherwise they are solved first (not timed).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from functools import partial

import numpy as np

import capscale
from capscale.dataset import data_dir
from capscale.solver.newton import elastic_jacobian
from capscale.solver.quadrature import TIER_NAMES
from capscale.solver.steady import Problem
from capscale.solver.stokes import single_layer_apply, single_layer_matrix


def median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def start_state(Ca, res):
    """The dataset's state on ``res`` (a mesh or the tip policy): re-solved
    from the dataset's own (immediate when it is already on it)."""
    f = data_dir() / "states" / "skalak_C1" / f"Ca_{Ca:.5f}.npz"
    return capscale.solve("skalak", 1.0, Ca, resolution=res,
                          initial=capscale.load(f) if f.is_file() else None)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", default="auto",
                    help="a mesh, or the tip policy (default 'auto', the solver's default)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--branch", action="store_true", help="also time the C=1 branch to Ca=3")
    ap.add_argument("--states", nargs="*", default=[],
                    help="state files on which the elastic Jacobian is also timed")
    ap.add_argument("--json", default=None, help="write results to this file")
    a = ap.parse_args()
    res = a.resolution
    base, prev = start_state(1.0, res), start_state(0.75, res)
    out = {"resolution": res, "mesh": base.resolution.as_tuple(),
           "numba_threads": os.environ.get("NUMBA_NUM_THREADS")}
    prob = Problem.make("skalak", 1.0, 1.0, base.resolution, base.quadrature)
    x = base.x
    plan = prob.plan(x)
    single_layer_matrix(prob.mesh, x, plan)  # warm-up / compile
    t_asm = median_time(lambda: single_layer_matrix(prob.mesh, x, plan), a.repeats)
    t_vel = median_time(lambda: prob.velocity(x, plan), a.repeats)
    nn = prob.mesh.n_nodes
    n2 = prob.mesh.n**2
    far_pairs = int(nn * 8 * prob.mesh.n_elements * n2 - plan.excl.sum() * n2)
    split = {}
    for t, name in TIER_NAMES.items():
        sub = plan.only_tiers([t])
        split[name] = dict(pairs=int(sub.n_special),
                           seconds=median_time(partial(single_layer_matrix, prob.mesh, x, sub),
                                               a.repeats))
    # the GLL far field alone (no special pairs): the raw pair-interaction rate
    empty = plan.only_tiers([])
    f = prob.traction(x)
    t_far = median_time(lambda: single_layer_matrix(prob.mesh, x, empty), a.repeats)
    t_far_apply = median_time(lambda: single_layer_apply(prob.mesh, x, f, empty), a.repeats)
    out.update(nodes_octant=nn, unknowns=int(prob.mesh.free.sum()) + 1,
               special_pairs=int(plan.n_special), assembly_s=t_asm,
               velocity_matrix_free_s=t_vel, far_pairs=far_pairs, far_field_matrix_s=t_far,
               far_field_apply_s=t_far_apply,
               far_pair_interactions_per_s_matrix=far_pairs / t_far,
               far_pair_interactions_per_s_apply=far_pairs / t_far_apply,
               assembly_by_tier_incl_far_field=split)
    A = single_layer_matrix(prob.mesh, x, plan)
    out["elastic_jacobian_s"] = {"start state": dict(
        nodes=nn, seconds=median_time(partial(elastic_jacobian, prob, x, A), a.repeats))}
    for path in a.states:
        st = capscale.load(path)
        pr = Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
        As = single_layer_matrix(pr.mesh, st.x, pr.plan(st.x))
        out["elastic_jacobian_s"][path] = dict(
            nodes=pr.mesh.n_nodes,
            seconds=median_time(partial(elastic_jacobian, pr, st.x, As), a.repeats))
    steps = []
    for _ in range(a.repeats):
        st = capscale.solve("skalak", 1.0, 1.25, resolution=res, initial=base, previous=prev)
        assert st.converged, st.reason
        steps.append(st.wall_time)
    out["continuation_step_s"] = statistics.median(steps)
    out["continuation_step_newton_gmres"] = [st.iterations, st.linear_iterations]
    if a.branch:
        t = time.perf_counter()
        st0 = capscale.solve("skalak", 1.0, 0.25, resolution=res)
        out["from_sphere_Ca0.25_s"] = time.perf_counter() - t
        t_sphere = time.perf_counter() - t
        t = time.perf_counter()
        st, p = st0, None   # the branch continues from the state just solved from the sphere
        branch = [st]
        for Ca in np.arange(0.5, 3.0001, 0.25):
            st, p = capscale.solve("skalak", 1.0, float(Ca), resolution=res, initial=st,
                                   previous=p), st
            branch.append(st)
            if not st.converged:
                break
        out["branch_0.25_to_3_s"] = time.perf_counter() - t
        out["branch_0.25_to_3_incl_sphere_s"] = out["branch_0.25_to_3_s"] + t_sphere
        out["branch"] = [(s.Ca, s.extents()[0], s.residual, s.converged, round(s.wall_time, 1))
                         for s in branch]
        out["from_sphere_Lc"] = st0.extents()[0]
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
