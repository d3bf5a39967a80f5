"""Polar order against anisotropic angular pieces on the rim strips.

    NUMBA_NUM_THREADS=1 python studies/strip_quadrature.py \\
        data/states/skalak_C0.1/Ca_1.50000.npz data/states/skalak_C0/Ca_0.75000.npz

Each dataset state is solved on two rim strips (``auto:10,rim=2``, polar order
40 by the policy), then the single-layer velocity of its membrane load is
evaluated with several rules and compared with a far finer one (polar order
60, anisotropic pieces, wider near zones, upsampled order 48).  Prints, per
rule, the largest and the median nodal error over G a and one assembly's
time.  The thin strips are stretched elements: ``aniso`` (angular pieces that
follow the apex metric, solver/quadrature.py) may do what a higher order does,
at less cost.
"""
import argparse
import time

import numpy as np

import capscale
from capscale.solver.steady import Problem
from capscale.solver.stokes import plan_single_layer, single_layer_apply, single_layer_matrix

RULES = [dict(q=25), dict(q=40), dict(q=20, aniso=4.0), dict(q=25, aniso=4.0),
         dict(q=30, aniso=4.0)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("states", nargs="+")
    ap.add_argument("--resolution", default="auto:10,rim=2")
    a = ap.parse_args()
    for path in a.states:
        st0 = capscale.load(path)
        st = capscale.solve(st0.law, st0.C, st0.Ca, resolution=a.resolution, initial=st0)
        prob = Problem.make(st.law, st.C, st.Ca, st.resolution)
        x, f = st.x, prob.traction(st.x)
        ref = plan_single_layer(prob.mesh, x, near=1.0, polar=0.4, q=60, q_up=48, aniso=4.0)
        u_ref = single_layer_apply(prob.mesh, x, f, ref) / (8 * np.pi)
        print(f"{path}: {st.resolution.as_tuple()}, {prob.mesh.n_nodes} nodes", flush=True)
        for kw in RULES:
            plan = plan_single_layer(prob.mesh, x, **kw)
            e = np.abs(single_layer_apply(prob.mesh, x, f, plan) / (8 * np.pi) - u_ref)
            e = e.max(axis=1) / st.Ca
            single_layer_matrix(prob.mesh, x, plan)   # compiled and warm
            t = time.perf_counter()
            single_layer_matrix(prob.mesh, x, plan)
            print(f"  {kw}: max {e.max():.1e}, median {np.median(e):.1e}, "
                  f"assembly {time.perf_counter() - t:.2f} s", flush=True)


if __name__ == "__main__":
    main()
