"""The quadrature plan's cost with each closest-point routine
(solver/projection.py): one plan of the single-layer operator per state and
routine, timed ``--repeat`` times, interleaved (so that a noisy machine slows
all routines alike); medians, ratios to the 0.2 routine, and near pairs
projected per second.

Run single-threaded: ``NUMBA_NUM_THREADS=1 python benchmarks/bench_plan.py [states]``
(default: the dataset's pointed ends C = 1 and 5 at Ca = 6, and C = 1 at Ca = 1).
"""
from __future__ import annotations

import argparse
import statistics
import time

import capscale
from _report import report   # benchmarks/ is on the path as a script
from capscale.dataset import data_dir
from capscale.solver.quadrature import PROJECTIONS, QuadratureRule
from capscale.solver.stokes import plan_single_layer

DEFAULT = ["skalak_C1/Ca_6.00000.npz", "skalak_C5/Ca_6.00000.npz", "skalak_C1/Ca_1.00000.npz"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("states", nargs="*", default=None)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    paths = a.states or [str(data_dir() / "states" / p) for p in DEFAULT]
    out = {}
    for path in paths:
        st = capscale.load(path)
        rules = {name: QuadratureRule.from_dict({**(st.quadrature or {}), "projection": name})
                 for name in PROJECTIONS}
        times = {name: [] for name in PROJECTIONS}
        pairs = {}
        for name, rule in rules.items():          # compile, not timed
            pairs[name] = plan_single_layer(st.mesh, st.x, rule).n_special
        for _ in range(a.repeat):
            for name, rule in rules.items():
                t = time.perf_counter()
                plan_single_layer(st.mesh, st.x, rule)
                times[name].append(time.perf_counter() - t)
        tag = f"C{st.C:g}_Ca{st.Ca:g}"
        out[f"{tag}_nodes"] = int(st.mesh.n_nodes)
        base = statistics.median(times[PROJECTIONS[0]])
        for name in PROJECTIONS:
            med = statistics.median(times[name])
            out[f"{tag}_{name}_s"] = med
            out[f"{tag}_{name}_ratio"] = med / base
            out[f"{tag}_{name}_pairs_per_s"] = pairs[name] / med
    report(out, a.json, digits=4, width=40)


if __name__ == "__main__":
    main()
