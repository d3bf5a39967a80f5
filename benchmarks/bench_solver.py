"""Single-threaded solver benchmarks (run with NUMBA_NUM_THREADS=1; `make bench`).

Reports medians over repeats of:
* one operator assembly (the velocity evaluation) and its pair-interaction rate,
* one continuation step Ca -> Ca + 0.25 (Skalak C = 1) from a converged state,
* optionally (--branch) the whole C = 1 branch Ca = 0.25 ... 3 by continuation.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

import capscale
from capscale.solver.steady import Problem
from capscale.solver.stokes import plan_single_layer, single_layer_matrix


def median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolution", default=None, help="default: the solver's default")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--branch", action="store_true", help="also time the C=1 branch to Ca=3")
    ap.add_argument("--json", default=None, help="write results to this file")
    a = ap.parse_args()
    out = {"resolution": capscale.Resolution.parse(a.resolution).as_tuple(), "numba_threads": os.environ.get("NUMBA_NUM_THREADS")}
    base = capscale.solve("skalak", 1.0, 1.0, resolution=a.resolution)
    assert base.converged, base.reason
    prob = Problem.make("skalak", 1.0, 1.0, a.resolution)
    x = base.x
    plan = plan_single_layer(prob.mesh, x)
    single_layer_matrix(prob.mesh, x, plan)  # warm-up / compile
    t_asm = median_time(lambda: single_layer_matrix(prob.mesh, x, plan), a.repeats)
    t_vel = median_time(lambda: prob.velocity(x, plan), a.repeats)
    nn = prob.mesh.n_nodes
    # pair interactions of the GLL far field + the quadrature points of special pairs
    far_pairs = int(nn * 8 * prob.mesh.n_elements * prob.mesh.n**2 - plan.excl.sum() * prob.mesh.n**2)
    out.update(nodes_octant=nn, unknowns=int(prob.mesh.free.sum()) + 1,
               special_pairs=int(plan.n_special), assembly_s=t_asm, velocity_s=t_vel,
               far_pair_interactions_per_s=far_pairs / t_asm)
    steps = []
    for _ in range(a.repeats):
        st = capscale.solve("skalak", 1.0, 1.25, initial=base)
        assert st.converged, st.reason
        steps.append(st.wall_time)
    out["continuation_step_s"] = statistics.median(steps)
    out["continuation_step_newton_gmres"] = [st.iterations, st.linear_iterations]
    if a.branch:
        t = time.perf_counter()
        st = capscale.solve("skalak", 1.0, 0.25, resolution=a.resolution)
        branch = [st]
        for Ca in np.arange(0.5, 3.0001, 0.25):
            st = capscale.solve("skalak", 1.0, float(Ca), initial=st)
            branch.append(st)
            if not st.converged:
                break
        out["branch_s"] = time.perf_counter() - t
        out["branch"] = [(s.Ca, s.extents()[0], s.residual, s.converged) for s in branch]
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
