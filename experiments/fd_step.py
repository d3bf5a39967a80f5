"""The finite-difference step of the Newton Jacobian products at a sharp tip.

    NUMBA_NUM_THREADS=1 python experiments/fd_step.py \\
        data/states/skalak_C5/Ca_10.00000.npz

J v (solver/newton.py, jacobian_action) differentiates the membrane traction
(and the single layer) one-sidedly with the step eps = FD_EPS (1 + |z|) / |v|,
relative to the whole shape.  This prints the traction's difference quotient
along three directions (random, smooth, concentrated at the tip) for FD_EPS =
1e-7 (the solver's) down to 1e-11, each against FD_EPS = 1e-10: the
truncation error of the solver's step, which grows with the tip's sharpness
because the step does not scale with the smallest element.
"""
import sys

import numpy as np

import capscale
from capscale.solver.steady import Problem

STEPS = (1e-7, 1e-8, 1e-9, 1e-10, 1e-11)
REFERENCE = 1e-10


def directions(mesh, x):
    """Three displacement fields, zero normal to the symmetry planes."""
    tip = np.argmax(x[:, 0])
    r2 = (x[:, 0] - x[tip, 0]) ** 2 + x[:, 1] ** 2 + x[:, 2] ** 2
    X = mesh.X
    vs = {"random": np.random.default_rng(0).standard_normal(x.shape),
          "smooth": np.stack([np.sin(3 * X[:, 1]), np.cos(2 * X[:, 0]), X[:, 2]], axis=1),
          "tip-local": np.exp(-r2 / 1e-8)[:, None] * np.array([1.0, 0.3, 0.2])}
    for v in vs.values():
        v[np.abs(X) < 1e-14] = 0.0
    return vs


def main(path):
    st = capscale.load(path)
    prob = Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
    x = st.x.copy()
    f0 = prob.traction(x)
    zn = np.linalg.norm(x)
    print(f"{path}: {prob.mesh.n_nodes} nodes, {st.resolution.layers} tip rings")
    for name, v in directions(prob.mesh, x).items():
        nv = np.linalg.norm(v)
        dq = {}
        for fd in STEPS:
            eps = fd * (1 + zn) / nv
            dq[fd] = ((prob.traction(x + eps * v) - f0) / eps, eps * np.abs(v).max())
        ref = dq[REFERENCE][0]
        for fd, (d, move) in dq.items():
            err = np.abs(d - ref).max() / np.abs(ref).max()
            print(f"{name:9s} FD_EPS {fd:.0e}: largest node move {move:.2e}, "
                  f"change against {REFERENCE:.0e}: {err:.2e}")


if __name__ == "__main__":
    main(sys.argv[1])
