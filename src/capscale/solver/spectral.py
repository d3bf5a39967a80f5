"""One-dimensional spectral building blocks on [-1, 1].

Gauss-Lobatto-Legendre (GLL) nodes carry the unknowns of every element (they
include the element corners, where the capsule's tip, top and front points
sit); Gauss-Legendre rules drive the singular and near-singular quadratures.
Lagrange interpolation uses the barycentric formula (Berrut & Trefethen 2004),
which is stable for any polynomial degree used here.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit
from numpy.polynomial import legendre as npleg


@lru_cache(maxsize=None)
def gll(order: int) -> tuple[np.ndarray, np.ndarray]:
    """GLL nodes and weights for polynomial degree ``order`` (order+1 points)."""
    if order < 2:
        raise ValueError("GLL order must be >= 2")
    n = order
    # interior nodes are the roots of P_n'
    cn = np.zeros(n + 1)
    cn[-1] = 1.0
    inner = npleg.legroots(npleg.legder(cn))
    x = np.concatenate(([-1.0], np.sort(inner.real), [1.0]))
    pn = npleg.legval(x, cn)
    w = 2.0 / (n * (n + 1) * pn**2)
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


@lru_cache(maxsize=None)
def gauss(q: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights with ``q`` points."""
    x, w = npleg.leggauss(q)
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


def barycentric_weights(x: np.ndarray) -> np.ndarray:
    """Barycentric weights w_j = 1 / prod_{k != j} (x_j - x_k), normalised."""
    diff = x[:, None] - x[None, :]
    np.fill_diagonal(diff, 1.0)
    w = 1.0 / diff.prod(axis=1)
    return w / np.abs(w).max()


@lru_cache(maxsize=None)
def differentiation_matrix(order: int) -> np.ndarray:
    """Spectral differentiation matrix on the GLL nodes: (D f)_i = f'(x_i)."""
    x, _ = gll(order)
    w = barycentric_weights(x)
    diff = x[:, None] - x[None, :]
    np.fill_diagonal(diff, 1.0)
    d = (w[None, :] / w[:, None]) / diff
    np.fill_diagonal(d, 0.0)
    np.fill_diagonal(d, -d.sum(axis=1))
    d.setflags(write=False)
    return d


@njit(cache=True)
def lagrange_weights(xn, bw, t, out):
    """Values at ``t`` of the Lagrange basis on nodes ``xn`` (barycentric)."""
    n = xn.shape[0]
    for j in range(n):
        if t == xn[j]:
            for k in range(n):
                out[k] = 0.0
            out[j] = 1.0
            return
    s = 0.0
    for j in range(n):
        out[j] = bw[j] / (t - xn[j])
        s += out[j]
    s = 1.0 / s
    for j in range(n):
        out[j] *= s


def lagrange_matrix(xn: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Matrix L[i, j] = l_j(t_i) of Lagrange basis values (numpy helper)."""
    bw = barycentric_weights(xn)
    out = np.empty((len(t), len(xn)))
    for i, ti in enumerate(np.asarray(t, dtype=float)):
        lagrange_weights(xn, bw, float(ti), out[i])
    return out
