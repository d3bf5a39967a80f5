"""The Stokeslet S_ij(r) = delta_ij / |r| + r_i r_j / |r|^3 (the free-space
Green's function without 1/(8 pi mu)) at one quadrature point, for the
single-layer kernels (kernels.py, subdivided.py)."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _stokeslet_add(r0, r1, r2, w, out):
    """out[3x3] += w * S(r) (matrix assembly).  The applied form is
    :func:`_stokeslet_dot`; the polar ray loop (:func:`_ray_block`) forms the
    six components itself, in an order of operations that is part of the
    assembled operator (unifying it would change A in the last bit)."""
    r2s = r0 * r0 + r1 * r1 + r2 * r2
    ir = 1.0 / np.sqrt(r2s)
    ir3 = ir * ir * ir * w
    wi = w * ir
    out[0, 0] += wi + r0 * r0 * ir3
    out[1, 1] += wi + r1 * r1 * ir3
    out[2, 2] += wi + r2 * r2 * ir3
    a = r0 * r1 * ir3
    b = r0 * r2 * ir3
    c = r1 * r2 * ir3
    out[0, 1] += a
    out[1, 0] += a
    out[0, 2] += b
    out[2, 0] += b
    out[1, 2] += c
    out[2, 1] += c


@njit(cache=True, inline="always")
def _stokeslet_dot(r0, r1, r2, w, f0, f1, f2):
    """w * S(r) . f, the three components."""
    ir = 1.0 / np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    wi = w * ir
    rf = (r0 * f0 + r1 * f1 + r2 * f2) * wi * ir * ir
    return wi * f0 + r0 * rf, wi * f1 + r1 * rf, wi * f2 + r2 * rf
