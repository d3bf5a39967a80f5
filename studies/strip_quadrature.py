"""Polar order against anisotropic angular pieces on the rim strips.

    NUMBA_NUM_THREADS=1 python studies/strip_quadrature.py \\
        data/states/skalak_C0.1/Ca_1.50000.npz data/states/skalak_C0/Ca_0.75000.npz

Each dataset state is solved on two rim strips (``auto:10,rim=2``, whose
policy rule is polar order 25 with anisotropic pieces: ``q_rim``,
``aniso_rim``), then the
single-layer velocity of its membrane load is evaluated with several rules
and compared with the reference rule of studies/quadrature_study.py.  Prints,
per rule, the largest and the median nodal error over G a and one assembly's
time.  The thin strips are stretched elements: ``aniso`` (angular pieces that
follow the apex metric, solver/quadrature.py) does what a higher order does,
at less cost.
"""
import argparse

import capscale
from quadrature_study import velocity_errors   # studies/ is on the path as a script

RULES = {"q=25": dict(q=25), "q=40": dict(q=40), "q=20, aniso": dict(q=20, aniso=4.0),
         "q=25, aniso": dict(q=25, aniso=4.0), "q=30, aniso": dict(q=30, aniso=4.0)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("states", nargs="+")
    ap.add_argument("--resolution", default="auto:10,rim=2")
    a = ap.parse_args()
    for path in a.states:
        st0 = capscale.load(path)
        st = capscale.solve(st0.law, st0.C, st0.Ca, resolution=a.resolution, initial=st0)
        print(f"{path}: {st.resolution.as_tuple()}, {st.mesh.n_nodes} nodes", flush=True)
        for name, e in velocity_errors(st, RULES, check=None, worst_pair=False).items():
            print(f"  {name}: max {e['max']:.1e}, median {e['median']:.1e}, "
                  f"assembly {e['assembly_s']:.2f} s", flush=True)


if __name__ == "__main__":
    main()
