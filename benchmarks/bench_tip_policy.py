"""The speed cases of the tip-discretisation issue, on the pre-0.2 default
fixed mesh (14,1,8) and on the tip-layer policy ('auto', the default since
0.2.0), one thread:

    NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_tip_policy.py

* step: Skalak C = 1, Ca 1 -> 1.25 from the Ca = 1 state alone (no secant
  predictor: what `capscale solve --from <state>` does);
* sphere: C = 1, Ca = 1 from the sphere;
* end: C = 5, Ca 4.75 -> 5 by continuation (the start solved first, untimed),
  from the Ca = 4.75 state alone and (end_secant) with the secant predictor
  through Ca = 4.5, as a sweep takes it;
* flat: C = 0.1, Ca 1.5 -> 1.625 from the Ca = 1.5 state alone (a lamellar
  capsule with a sharp rim: the case the rim strips are for).

``--resolutions auto:subdivide_layered=1.5`` takes the subdivided rule for the
near-polar pairs on two or more rings (solver/subdivided.py).
``--options slow_newton=0.5 precond_extension=0`` passes solver options to
every timed solve (the candidate default of numerics 0.3 is
``--resolutions auto:10,rim=2,rim_resolve=8,aniso_layered=2,near_layered=1,projection=newton``
with those options).  Medians over --repeats; every case prints wall time, Newton and GMRES
iterations, the mesh it ended on, and one operator assembly's GLL pair
interactions per second on that mesh.
"""
from __future__ import annotations

import argparse
import json
import statistics
import time

import capscale
from capscale.dataset import data_dir
from capscale.solver.newton import SolverOptions
from capscale.solver.steady import Problem
from capscale.solver.stokes import plan_single_layer, single_layer_matrix

STATES = data_dir() / "states"


OPTIONS: dict = {}   # SolverOptions fields for every timed solve (--options)


def timed(repeats, *args, **kw):
    """capscale.solve(*args, **kw), timed ``repeats`` times."""
    kw = {**OPTIONS, **kw}
    runs = []
    for _ in range(repeats):
        t = time.perf_counter()
        st = capscale.solve(*args, **kw)
        runs.append((time.perf_counter() - t, st))
    assert all(st.converged for _, st in runs), [st.reason for _, st in runs]
    sec = statistics.median(t for t, _ in runs)
    st = runs[0][1]
    return dict(seconds=round(sec, 2), newton=st.iterations, gmres=st.linear_iterations,
                mesh=list(st.resolution.as_tuple()), nodes=st.mesh.n_nodes)


def pair_rate(st):
    """GLL far-field pair interactions per second of one assembly on the state's
    own rule (the special pairs excluded from the count, not from the time)."""
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
    plan = plan_single_layer(prob.mesh, st.x, prob.rule)
    single_layer_matrix(prob.mesh, st.x, plan)
    t = time.perf_counter()
    single_layer_matrix(prob.mesh, st.x, plan)
    dt = time.perf_counter() - t
    n2 = prob.mesh.n ** 2
    far = prob.mesh.n_nodes * 8 * prob.mesh.n_elements * n2 - int(plan.excl.sum()) * n2
    return dict(assembly_s=round(dt, 2), special_pairs=int(plan.n_special),
                far_pairs_per_s=round(far / dt))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--resolutions", nargs="+", default=["14,1,8", "auto"])
    ap.add_argument("--cases", nargs="+", default=["step", "sphere", "end", "flat"])
    ap.add_argument("--options", nargs="*", default=[], metavar="KEY=VALUE",
                    help="SolverOptions fields for the timed solves (slow_newton=0.5 ...)")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    OPTIONS.update(SolverOptions.parse_item(item) for item in a.options)
    SolverOptions.from_mapping(OPTIONS)   # a bad key or value fails now, not after the first runs
    out = {}
    c1 = capscale.load(STATES / "skalak_C1" / "Ca_1.00000.npz")
    c5 = capscale.load(STATES / "skalak_C5" / "Ca_4.75000.npz")
    for res in a.resolutions:
        r = out.setdefault(res, {})
        # the starting states on this resolution (untimed; immediate where the
        # dataset's state is already on it)
        base = capscale.solve("skalak", 1.0, 1.0, resolution=res, initial=c1)
        if "step" in a.cases:
            r["step"] = timed(a.repeats, "skalak", 1.0, 1.25, resolution=res, initial=base)
            r["step"].update(pair_rate(base))
        if "sphere" in a.cases:
            r["sphere"] = timed(1, "skalak", 1.0, 1.0, resolution=res)
        if "end" in a.cases:
            start = capscale.solve("skalak", 5.0, 4.75, resolution=res, initial=c5)
            r["end"] = timed(1, "skalak", 5.0, 5.0, resolution=res, initial=start)
            # the same step as a sweep takes it: secant predictor through Ca = 4.5
            before = capscale.solve("skalak", 5.0, 4.5, resolution=res,
                                    initial=capscale.load(STATES / "skalak_C5" / "Ca_4.50000.npz"))
            r["end_secant"] = timed(1, "skalak", 5.0, 5.0, resolution=res, initial=start,
                                    previous=before)
            r["end"].update(pair_rate(start))
        if "flat" in a.cases:
            c01 = capscale.load(STATES / "skalak_C0.1" / "Ca_1.50000.npz")
            flat = capscale.solve("skalak", 0.1, 1.5, resolution=res, initial=c01)
            r["flat"] = timed(a.repeats, "skalak", 0.1, 1.625, resolution=res, initial=flat)
            r["flat"].update(pair_rate(flat))
        print(res, json.dumps(r), flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
