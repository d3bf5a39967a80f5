"""Measures of a start-up from rest (issue 15): how long a capsule takes to
settle, and how fast its last approach decays, from a time series of
``solver.dynamics.evolve`` (columns Gt, D and residual = max|dx/dt|)."""
from __future__ import annotations

import numpy as np


def settling_time(gt, d, d_steady: float, frac: float) -> float:
    """The first output time G t after which the deformation D stays within
    ``frac`` |D_steady| of D_steady at every later output (NaN if the last
    output is still outside)."""
    gt, d = np.asarray(gt, dtype=float), np.asarray(d, dtype=float)
    out = np.abs(d - d_steady) > frac * abs(d_steady)
    if out[-1]:
        return float("nan")
    if not out.any():
        return float(gt[0])
    return float(gt[np.nonzero(out)[0][-1] + 1])


def tail_rate(gt, residual, hi: float = 1e-3, lo: float = 1e-6) -> tuple[float, int]:
    """Decay rate (units G) of the last approach, max|dx/dt| ~ exp(-rate G t):
    least squares on its logarithm from the last output above ``hi`` to the
    first output below ``lo`` after it.  Returns (rate, outputs used); the
    rate is NaN with fewer than 3 outputs in the window.  For a linear
    approach it is -Re(lambda)/G of the slowest mode the start excites."""
    gt, res = np.asarray(gt, dtype=float), np.asarray(residual, dtype=float)
    above = np.nonzero(res > hi)[0]
    start = above[-1] + 1 if above.size else 0
    below = np.nonzero(res[start:] < lo)[0]
    stop = start + below[0] + 1 if below.size else res.size
    if stop - start < 3:
        return float("nan"), int(stop - start)
    slope = np.polyfit(gt[start:stop], np.log(res[start:stop]), 1)[0]
    return float(-slope), int(stop - start)
