"""Could a subdivided Gauss rule replace the polar rule on the near-polar pairs?

    NUMBA_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python experiments/near_field_subdivided.py \\
        data/states/skalak_C5/Ca_4.75000.npz [--pairs 400] [--eta 1.0 0.7] [--g 6 8]

The polar rule (kernels._polar_rule) is the floor of the long-end steps (README,
"The near field is the floor of the C = 5 step"): most of its pairs are targets
0.02-0.2 element diameters from an element.  This experiment integrates a sample
of those pairs (tier 1 of the state's own plan, the membrane load of the state as
the density) three ways, all against the polar rule with its orders raised by 15:

* the polar rule as the solver has it;
* the subdivided Gauss rule of solver/subdivided.py with eta (``--eta``) and
  g x g points a piece (``--g``).

It prints, per rule, the largest and median error relative to the largest
|u| of a pair, the quadrature points per pair, and the seconds of the sample
(same process, one run: read the ratio).  Nothing here is used by the solver.
"""
import argparse
import time

import numpy as np

import capscale
from capscale.solver import stokes
from capscale.solver.kernels import polar_element_apply
from capscale.solver.quadrature import (COL_DIST, COL_ELEMENT, COL_ETA, COL_IMAGE, COL_TARGET,
                                        COL_TIER, COL_XI, TIER_POLAR)
from capscale.solver.spectral import gauss
from capscale.solver.steady import Problem
from capscale.solver.subdivided import MAX_PIECES, subdivided_element_apply


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("state")
    ap.add_argument("--pairs", type=int, default=400)
    ap.add_argument("--eta", type=float, nargs="+", default=[1.0, 0.7])
    ap.add_argument("--g", type=int, nargs="+", default=[6, 8])
    args = ap.parse_args()
    st = capscale.load(args.state)
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
    mesh, x, rule = prob.mesh, np.ascontiguousarray(st.x), prob.rule
    f = prob.traction(x)
    plan = stokes.plan_single_layer(mesh, x, rule)
    rows = plan.rows[plan.rows[:, COL_TIER] == TIER_POLAR]
    rng = np.random.default_rng(0)
    rows = rows[rng.choice(len(rows), size=min(args.pairs, len(rows)), replace=False)]
    xe, t1, t2, _ = stokes._element_fields(mesh, x)
    fe = np.ascontiguousarray(mesh.gather(f))
    F = np.ascontiguousarray(np.concatenate([xe, t1, t2, fe], axis=-1))
    FT = np.ascontiguousarray(F.transpose(0, 2, 1, 3))
    q = plan.q

    def polar(qq):
        gr, wr = (np.asarray(a) for a in gauss(qq))
        out = np.zeros((len(rows), 3))
        t = time.perf_counter()
        for i, r in enumerate(rows):
            p = mesh.images[int(r[COL_IMAGE])] * x[int(r[COL_TARGET])]
            e = int(r[COL_ELEMENT])
            polar_element_apply(F[e], FT[e], mesh.xi, mesh.bw, r[COL_XI], r[COL_ETA],
                                r[COL_DIST], p, gr, wr, gr, wr, out[i], float(rule.aniso))
        return out, time.perf_counter() - t

    def subdivided(eta, g):
        gx, gw = (np.asarray(a) for a in gauss(g))
        out = np.zeros((len(rows), 3))
        pts = np.zeros(len(rows))
        pieces = np.empty((MAX_PIECES, 4))
        t = time.perf_counter()
        for i, r in enumerate(rows):
            p = mesh.images[int(r[COL_IMAGE])] * x[int(r[COL_TARGET])]
            pts[i] = subdivided_element_apply(F[int(r[COL_ELEMENT])], mesh.xi, mesh.bw, p,
                                              eta, gx, gw, out[i], pieces)
        return out, time.perf_counter() - t, pts

    polar(q)
    subdivided(1.0, 4)   # compile
    ref, _ = polar(q + 15)
    scale = np.abs(ref).max(axis=1).max()
    u0, t0 = polar(q)
    e0 = np.abs(u0 - ref).max(axis=1) / scale
    print(f"{args.state}: {mesh.n_nodes} nodes, {len(plan.rows)} special pairs, "
          f"{np.count_nonzero(plan.rows[:, COL_TIER] == TIER_POLAR)} near-polar; "
          f"sample {len(rows)}, distance median (a) {np.median(rows[:, COL_DIST]):.3g}")
    print(f"  polar q={q}: error max {e0.max():.2e} median {np.median(e0):.2e}, "
          f">= {8 * q * q} points a pair (4 sides, two triangles each), {t0:.2f} s")
    for eta in args.eta:
        for g in args.g:
            u, t, pts = subdivided(eta, g)
            e = np.abs(u - ref).max(axis=1) / scale
            print(f"  subdivided eta={eta:g} g={g}: error max {e.max():.2e} median "
                  f"{np.median(e):.2e}, points median {np.median(pts):.0f} max {pts.max():.0f}, "
                  f"{t:.2f} s ({t / t0:.2f} of polar)", flush=True)


if __name__ == "__main__":
    main()
