"""Does the quadrature plan find the closest point of each near element?
(Measurement behind QuadratureRule.projection; not in the package.)

    NUMBA_NUM_THREADS=1 python experiments/closest_point.py \\
        data/states/skalak_C1/Ca_6.00000.npz [more states] [--pairs 400] [--velocity]

For each state, ``--pairs`` (target, image, element) pairs are drawn at random
from the near band (a node of the element within 0.6 element diameters h of
the imaged target, the target not a node of the element).  Each pair's
closest point is found by the three routines of solver/projection.py and by a
reference: a 41 x 41 grid search on the element polished by L-BFGS-B (the
best of the three is the reference distance).  Printed: how many pairs each
routine leaves farther than the reference by more than 1e-6 h and by more
than 1e-3 h, and the worst excess (in h); then the plan's build time and its
tiers with each routine (median of 3 runs, other jobs may share the machine: a
ratio, not a benchmark).

With --velocity, the nodal single-layer velocity of the state's own traction
(over G a) is computed with the state's own rule under both routines and
compared with the quadrature study's reference rule (studies/
quadrature_study.py) under the active-set routine: the effect of the apex on
what the solver computes.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

import capscale
from capscale.solver.interpolation import packed_fields
from capscale.solver.kernels import element_sizes
from capscale.solver.projection import (_interp_fields, closest_point, project_to_element,
                                        second_derivative_fields)
from capscale.solver.problem import Problem
from capscale.solver.quadrature import PROJECTIONS, QuadratureRule
from capscale.solver.stokes import plan_single_layer

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
from quadrature_study import REFERENCE, shape_velocity_errors  # noqa: E402

GRID = np.linspace(-1.0, 1.0, 41)


def near_pairs(mesh, x, F, h, near=0.6):
    """Every (target, image, element) with a node of the element within
    ``near`` h of the imaged target, the target not one of its nodes."""
    out = []
    nodes_of = [set(mesh.conn[e].ravel()) for e in range(mesh.n_elements)]
    for tgt in range(x.shape[0]):
        for img, R in enumerate(mesh.images):
            p = R * x[tgt]
            d = np.linalg.norm(F[:, :, :, :3] - p, axis=-1).min(axis=(1, 2))
            for e in np.flatnonzero(d < near * h):
                if tgt not in nodes_of[e]:
                    out.append((tgt, img, int(e)))
    return out


def reference_distance(mesh, Fe, p):
    """Grid search on the element, polished by L-BFGS-B."""
    n = mesh.n
    lx, ly, v = np.empty(n), np.empty(n), np.empty(9)

    def dist2(z):
        s, t = np.clip(z, -1.0, 1.0)
        _interp_fields(Fe, mesh.xi, mesh.bw, s, t, lx, ly, v)
        return float(np.sum((v[:3] - p) ** 2))

    D = np.array([[dist2((a, b)) for b in GRID] for a in GRID])
    k, l = np.unravel_index(D.argmin(), D.shape)
    r = minimize(dist2, [GRID[k], GRID[l]], method="L-BFGS-B", bounds=[(-1, 1), (-1, 1)],
                 options=dict(ftol=1e-15, gtol=1e-12))
    return np.sqrt(min(r.fun, D.min()))


def pair_check(st, n_pairs, seed=0):
    mesh, x = st.mesh, st.x
    F = packed_fields(mesh, x)
    F2 = second_derivative_fields(mesh.D, F)
    h = element_sizes(F)
    pairs = near_pairs(mesh, x, F, h)
    rng = np.random.default_rng(seed)
    sel = rng.choice(len(pairs), size=min(n_pairs, len(pairs)), replace=False)
    excess = {name: [] for name in PROJECTIONS}
    for i in sel:
        tgt, img, e = pairs[i]
        p = mesh.images[img] * x[tgt]
        dn = np.linalg.norm(F[e, :, :, :3] - p, axis=-1)
        k, l = np.unravel_index(dn.argmin(), dn.shape)
        d_gn = project_to_element(F[e], mesh.xi, mesh.bw, p, mesh.xi[k], mesh.xi[l])[2]
        d_as = closest_point(F[e], mesh.xi, mesh.bw, p)[2]
        d_nt = closest_point(F2[e], mesh.xi, mesh.bw, p, True)[2]
        ref = min(reference_distance(mesh, F[e], p), d_gn, d_as, d_nt)
        excess["gauss-newton"].append((d_gn - ref) / h[e])
        excess["active-set"].append((d_as - ref) / h[e])
        excess["newton"].append((d_nt - ref) / h[e])
    return len(pairs), len(sel), {k: np.array(v) for k, v in excess.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("states", nargs="+")
    ap.add_argument("--pairs", type=int, default=400)
    ap.add_argument("--velocity", action="store_true")
    args = ap.parse_args(argv)
    for path in args.states:
        st = capscale.load(path)
        print(f"\n{path}: {st.law} C = {st.C:g}, Ca = {st.Ca:g}, {st.resolution}")
        n_all, n, ex = pair_check(st, args.pairs)
        print(f"  {n} of {n_all} near pairs sampled")
        for name, e in ex.items():
            print(f"  {name:13s} farther than the reference by > 1e-6 h: {np.sum(e > 1e-6):4d}, "
                  f"> 1e-3 h: {np.sum(e > 1e-3):4d}; worst {e.max():.3g} h")
        own = dict(st.quadrature or {})
        for name in PROJECTIONS:
            rule = QuadratureRule.from_dict({**own, "projection": name})
            plan_single_layer(st.mesh, st.x, rule)              # compiled
            times = []
            for _ in range(3):
                t = time.perf_counter()
                plan = plan_single_layer(st.mesh, st.x, rule)
                times.append(time.perf_counter() - t)
            dt = float(np.median(times))
            tiers = np.bincount(plan.tiers, minlength=3)
            print(f"  plan with {name:13s}: {dt:.3f} s (median of 3), {plan.n_special} special "
                  f"pairs (singular, polar, upsampled: {tiers[0]}, {tiers[1]}, {tiers[2]})")
        if args.velocity:
            prob = Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
            rules = {name: {**own, "projection": name} for name in PROJECTIONS}
            rules["reference, gauss-newton"] = {**REFERENCE, "projection": "gauss-newton"}
            err = shape_velocity_errors(prob, st.x, rules,
                                        reference={**REFERENCE, "projection": "active-set"},
                                        check=None, worst_pair=False)
            for name, r in err.items():
                print(f"  velocity, {name:24s} against the reference (active-set): "
                      f"max {r['max']:.2e}, p90 {r['p90']:.2e}, median {r['median']:.2e} G a")


if __name__ == "__main__":
    main()
