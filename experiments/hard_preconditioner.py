"""How the Newton preconditioner's Ca E term treats hard membranes.
(Measurement behind SolverOptions.precond_extension; not in the package.)

    NUMBA_NUM_THREADS=1 python experiments/hard_preconditioner.py \\
        data/states/skalak_C1000/Ca_45.00000.npz [more states] [--step 1.05]

For each state, the first Newton system of a continuation step to ``step`` x
Ca (from the state itself) is solved by the solver's own right-preconditioned
GMRES cycle (tolerance ``gmres_tol`` = 1e-3, the solver's), with the Ca E term
of the preconditioner P = w Ca E - A K / 8 pi weighted by w = 1, 1/2 and 0.
Printed: the GMRES iterations for each w.  Why it matters: at a steady state
the fluid inside the membrane is at rest, so moving a collocation point
through the disturbance flow -Ca E x is part of the shape derivative that P
leaves out, and it cancels the imposed flow's Ca E in the full Jacobian.  For
Ca ~ C (hard membranes) keeping Ca E in P alone spoils it.
"""
from __future__ import annotations

import argparse

import capscale
from capscale.solver.newton import Newton, SolverOptions
from capscale.solver.problem import Problem

WEIGHTS = (1.0, 0.5, 0.0)


def first_gmres(st, step: float, weight: float) -> int:
    """GMRES iterations of the first Newton system of the step st.Ca -> step st.Ca."""
    prob = Problem.make(st.law, st.C, st.Ca * step, st.resolution, st.quadrature)
    n = Newton(prob, st.x, SolverOptions(precond_extension=weight))
    z = n.pack(st.x, st.multiplier * st.Ca)
    R, info = n.residual(z, prob.plan(st.x))
    lu = n.preconditioner(z, info)
    n.krylov_step(n.jacobian_action(z, info, n.shape_plan(st.x)), lu, R)
    return n._last_gmres


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("states", nargs="+")
    ap.add_argument("--step", type=float, default=1.05)
    a = ap.parse_args(argv)
    print("state | " + " | ".join(f"w = {w:g}" for w in WEIGHTS))
    for path in a.states:
        st = capscale.load(path)
        its = [first_gmres(st, a.step, w) for w in WEIGHTS]
        print(f"{st.law} C = {st.C:g}, Ca = {st.Ca:g} | " + " | ".join(map(str, its)),
              flush=True)


if __name__ == "__main__":
    main()
