"""Resolution convergence of a steady state and of its measurements.

    NUMBA_NUM_THREADS=1 python benchmarks/convergence_study.py --C 1 --Ca 0.5 1 2 3 \
        --resolutions 14,1,8 18,1,8

Each Ca is solved at the first resolution (by continuation along the list of
Ca), then re-solved at each further resolution from the previous one; prints
one line of measurements per (Ca, resolution).
"""
import argparse
import time

import capscale
from capscale.analysis.measure import measure

KEYS = ("Lc", "Sc", "Wc", "area_ratio", "volume_ratio", "C_xy", "C_xz", "tau_L_y", "tau_W_y",
        "tau_L_z", "tau_max")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--law", default="skalak")
    ap.add_argument("--C", type=float, default=1.0)
    ap.add_argument("--Ca", type=float, nargs="+", default=[0.5, 1.0, 2.0, 3.0])
    ap.add_argument("--resolutions", nargs="+", default=["14,1,8", "18,1,8"])
    a = ap.parse_args()
    print("Ca resolution seconds residual multiplier " + " ".join(KEYS))
    branch = None
    for Ca in a.Ca:
        t = time.perf_counter()
        branch = capscale.solve(a.law, a.C, Ca, resolution=a.resolutions[0], initial=branch)
        st = branch
        for i, res in enumerate(a.resolutions):
            if i:
                t = time.perf_counter()
                st = capscale.solve(a.law, a.C, Ca, resolution=res, initial=st)
            if not st.converged:
                print(Ca, res, "FAILED:", st.reason, flush=True)
                break
            m = measure(st)
            vals = " ".join(f"{getattr(m, k):.9g}" for k in KEYS)
            print(f"{Ca:g} {res} {time.perf_counter() - t:.1f} {st.residual:.1e} "
                  f"{st.multiplier:.1e} {vals}", flush=True)
        if not branch.converged:
            break


if __name__ == "__main__":
    main()
