"""Shared test helpers (imported by tests; fixtures live in conftest.py)."""
from __future__ import annotations

import numpy as np


def ellipsoid(mesh, a, b, c):
    """Homogeneous stretch of the reference sphere: x -> (a x, b y, c z)."""
    return mesh.X * np.array([a, b, c])


def convergence_rate(params, errors, kind: str = "exponential", name: str = "error"):
    """Fit the observed order of convergence and print the table.

    ``kind="exponential"``: error ~ exp(rate * p) for orders p (spectral
    convergence), the rate is d ln(error)/dp.  ``kind="algebraic"``: error ~
    p^rate for sizes p (h-refinement), the rate is d ln(error)/d ln p.
    Each row shows the local rate between neighbours, the last row the
    least-squares rate over all of them.  Returns the least-squares rate.
    """
    p = np.asarray(params, dtype=float)
    e = np.asarray(errors, dtype=float)
    if p.shape != e.shape or p.size < 2:
        raise ValueError("need two or more (parameter, error) pairs of the same length")
    if np.any(e <= 0) or not np.all(np.isfinite(e)):
        raise ValueError(f"{name}: errors must be positive and finite, got {e}")
    xs = p if kind == "exponential" else np.log(p)
    if kind not in ("exponential", "algebraic"):
        raise ValueError(f"unknown kind {kind!r}")
    local = np.diff(np.log(e)) / np.diff(xs)
    rate = float(np.polyfit(xs, np.log(e), 1)[0])
    unit = "d ln e / dp" if kind == "exponential" else "d ln e / d ln p"
    print(f"\n{name}: convergence ({unit})")
    print(f"{'p':>8s} {'error':>12s} {'local rate':>11s}")
    for i in range(p.size):
        lr = f"{local[i - 1]:11.3f}" if i else " " * 11
        print(f"{p[i]:8.3g} {e[i]:12.3e} {lr}")
    print(f"{'fit':>8s} {'':>12s} {rate:11.3f}")
    return rate


def assert_convergence(params, errors, rate, kind: str = "exponential", name: str = "error",
                       floor: float = 0.0):
    """Assert the observed convergence rate is at least as steep as ``rate``
    (a negative number), ignoring errors at or below the round-off ``floor``
    once two points are above it."""
    p = np.asarray(params, dtype=float)
    e = np.asarray(errors, dtype=float)
    keep = e > floor
    if keep.sum() >= 2:
        p, e = p[keep], e[keep]
    observed = convergence_rate(p, e, kind, name)
    assert observed <= rate, f"{name}: observed rate {observed:.3f} is not <= {rate}"
    return observed


def skip_unless_default_numerics(f):
    """Skip a test that re-solves with the default numerics, or compares with the dataset,
    when the table ``f`` it checks is one kept from an older numerics set
    (capscale.dataset.data_file): the two would differ by the change of numerics, not by
    an error. The table's own bounds are still checked by the other tests."""
    import pytest

    from capscale.dataset import file_numerics
    from capscale.solver.numerics import NUMERICS

    made_on = file_numerics(f)
    if made_on != NUMERICS:
        pytest.skip(f"{f} was made on numerics {made_on}, the process runs {NUMERICS}: "
                    f"regenerate it with its make target")


def import_study(name: str):
    """The module of the script studies/<name>.py (studies/ is not a package:
    its scripts import each other as scripts, so the folder goes on the path
    for the import only)."""
    import importlib
    import sys
    from pathlib import Path

    studies = str(Path(__file__).resolve().parents[1] / "studies")
    sys.path.insert(0, studies)
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(studies)
