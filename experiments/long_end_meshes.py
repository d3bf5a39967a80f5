"""Do elements of better shape cure the quadrature error at the long ends?
(Exploration for the tip-graded discretisation; not in the package.)

    NUMBA_NUM_THREADS=1 python experiments/long_end_meshes.py \\
        data/states/skalak_C1/Ca_6.00000.npz

At the pointed ends of the long capsules the outer tip ring and the +-y, +-z
faces are elements 1.8-4.2 long in x and 0.1-0.5 across (studies/
quadrature_study.py).  Two prototype meshes are built here by replacing the
mesh generator in this process only: more outer rings on the +x face (square
sides 1, 0.6, 0.35, 0.2 and then the policy's ratio 0.2), and the +y and +z
faces cut along x (at a = 0.5, 0.8 or 1/3, 2/3; conforming, the +x face is not
touched).  The state is resampled onto each by projection, and the nodal
single-layer velocity error of the cheap rules against the reference rule of
the quadrature study is printed.

Measured on C = 1, Ca = 6 (largest error over G a at q = 25): the dataset's
mesh 6.4e-4; cut along x 6.4e-4; two more outer rings 2.9e-4; both 2.9e-4.
"""
import argparse

import numpy as np

import capscale
import capscale.solver.geometry as geometry
from capscale.solver.geometry import Resolution
from capscale.solver.interpolation import project_onto
from capscale.solver.steady import Problem

RINGS = [1.0, 0.2, 0.04, 0.008, 0.0016]               # the policy's 4 rings at ratio 0.2
MORE_RINGS = [1.0, 0.6, 0.35, 0.2, 0.04, 0.008, 0.0016]
CASES = [("dataset mesh", RINGS, None), ("cut along x at 0.5, 0.8", RINGS, [0, 0.5, 0.8, 1]),
         ("two more outer rings", MORE_RINGS, None),
         ("both", MORE_RINGS, [0, 0.5, 0.8, 1]), ("both, cuts at 1/3, 2/3", MORE_RINGS,
                                                  [0, 1 / 3, 2 / 3, 1])]
RULES = [dict(q=25), dict(q=25, aniso=4.0)]


def prototype_elements(sides, cuts):
    """An element generator (geometry._element_parameters' interface): rings
    between squares of the given sides round the tip corner of the +x face,
    the +y and +z faces cut along a (x) at ``cuts``."""
    def rings():
        quads = []
        for o, i in zip(sides[:-1], sides[1:], strict=True):
            quads.append(((i, 0.0), (o, 0.0), (o, o), (i, i)))
            quads.append(((0.0, i), (i, i), (o, o), (0.0, o)))
        t = sides[-1]
        return quads + [((0.0, 0.0), (t, 0.0), (t, t), (0.0, t))]

    def elements(res, t):
        for corners in rings():
            yield (0, *geometry._bilinear(corners, t))
        c = cuts or [0.0, 1.0]
        for face in (1, 2):
            for a0, a1 in zip(c[:-1], c[1:], strict=True):
                yield (face, *geometry._bilinear(((a0, 0.0), (a1, 0.0), (a1, 1.0), (a0, 1.0)),
                                                 t))
    return elements


def main():
    import sys
    sys.path.insert(0, "studies")
    from quadrature_study import shape_velocity_errors

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("state")
    a = ap.parse_args()
    st = capscale.load(a.state)
    old = st.mesh
    original = geometry._element_parameters
    try:
        for name, sides, cuts in CASES:
            geometry._element_parameters = prototype_elements(sides, cuts)
            res = Resolution(10, 1, 4.0, 1.0, len(sides) - 1, 0.2)
            prob = Problem.make(st.law, st.C, st.Ca, res)
            mesh = prob.mesh
            x = project_onto(old, st.x, mesh)
            xe = mesh.gather(x)
            longest = max(np.ptp(xe[e, ..., 0]) for e in range(mesh.n_elements))
            print(f"{name}: {mesh.n_elements} elements, {mesh.n_nodes} nodes, longest element "
                  f"{longest:.2f} in x", flush=True)
            errors = shape_velocity_errors(prob, x, {str(r): r for r in RULES}, check=None,
                                           worst_pair=False)
            for rule, e in errors.items():
                print(f"  {rule}: max {e['max']:.1e} at {e['at']}, median {e['median']:.1e}, "
                      f"assembly {e['assembly_s']:.1f} s", flush=True)
    finally:
        geometry._element_parameters = original


if __name__ == "__main__":
    main()
