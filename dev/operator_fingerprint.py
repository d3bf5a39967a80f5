"""Bit-for-bit fingerprint of the discrete operators on committed states.

A refactor that must not change the numerics is checked by saving the
fingerprint before and comparing after::

    python dev/operator_fingerprint.py --save /tmp/before.npz
    ... change the code ...
    python dev/operator_fingerprint.py --compare /tmp/before.npz

It evaluates, on each state: the quadrature plan, the single-layer matrix A
(residual rule and Jacobian rule), the matrix-free product A f, the membrane
traction f, the exact stiffness K and the residual velocity u.  ``--compare``
exits 1 unless every array is identical to the last bit (np.array_equal).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STATES = ("data/states/skalak_C1/Ca_1.00000.npz", "data/states/skalak_C5/Ca_5.25000.npz",
          "data/states/neo-hookean/Ca_0.40000.npz", "data/states/skalak_C5/Ca_5.00000.npz",
          "data/states/skalak_C0.1/Ca_2.00000.npz")


def fingerprint(path) -> dict:
    from capscale.solver.state import State
    from capscale.solver.steady import Problem
    from capscale.solver.stokes import plan_single_layer, single_layer_apply, single_layer_matrix
    from capscale.solver.surface import membrane_stiffness

    st = State.load(path)
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
    x = st.x
    plan = prob.plan(x)
    try:
        from capscale.solver.quadrature import JACOBIAN_RULE
        cheap = plan_single_layer(prob.mesh, x, JACOBIAN_RULE)
    except ImportError:  # before the quadrature-rule type existed
        from capscale.solver.steady import JACOBIAN_QUADRATURE
        cheap = plan_single_layer(prob.mesh, x, **JACOBIAN_QUADRATURE)
    A = single_layer_matrix(prob.mesh, x, plan)
    f = prob.traction(x)
    return dict(rows=np.asarray(plan.rows), excl=np.asarray(plan.excl), A=A,
                A_jacobian=single_layer_matrix(prob.mesh, x, cheap),
                Af=single_layer_apply(prob.mesh, x, f, plan), f=f,
                K=membrane_stiffness(prob.mesh, prob.ref, x, prob.law, prob.C).toarray(),
                u=prob.velocity(x, plan=plan))


def solves() -> dict:
    """Two small solves (order 6): from the sphere, then one continuation step
    with a change of hardness: the Newton, line-search and continuation logic."""
    import capscale

    a = capscale.solve("skalak", 1.0, 0.4, resolution=6)
    b = capscale.solve("skalak", 2.0, 0.6, resolution=6, initial=a)
    c = capscale.solve("skalak", 1.0, 0.7, resolution=6, initial=a, previous=None)
    return {f"solve/{k}/{f}": np.asarray(getattr(st, f), dtype=float)
            for k, st in (("sphere", a), ("inC", b), ("inCa", c))
            for f in ("x", "history", "residual", "iterations", "linear_iterations")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--save", help="write the fingerprint (npz)")
    g.add_argument("--compare", help="compare with a saved fingerprint")
    ap.add_argument("--states", nargs="+",
                    default=list(STATES))
    ap.add_argument("--no-solves", action="store_true", help="operators only")
    args = ap.parse_args(argv)
    out = {} if args.no_solves else solves()
    for s in args.states:
        for k, v in fingerprint(ROOT / s).items():
            out[f"{Path(s).with_suffix('').as_posix()}/{k}"] = v
    if args.save:
        np.savez_compressed(args.save, **out)
        print(f"{len(out)} arrays -> {args.save}")
        return 0
    ref = np.load(args.compare)
    bad = []
    for k in sorted(ref.files):
        same = k in out and out[k].shape == ref[k].shape and np.array_equal(out[k], ref[k])
        diff = "" if same or k not in out or out[k].shape != ref[k].shape else \
            f" max|diff| = {np.abs(out[k] - ref[k]).max():.3e}"
        print(f"{'identical' if same else 'DIFFERENT'}  {k}{diff}")
        bad += [] if same else [k]
    print(f"{len(ref.files) - len(bad)}/{len(ref.files)} arrays bit-identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
