"""Named sets of numerical defaults ("numerics"), chosen by ``$CAPSCALE_NUMERICS``.

A numerics set fixes the defaults that decide the discretisation and the
Newton path: fields of the tip policy (:class:`~capscale.solver.adaptive.TipPolicy`,
what ``resolution="auto"`` means) and of the solver options
(:class:`~capscale.solver.newton.SolverOptions`).  Everything stated
explicitly (``"auto:10,rim=0"``, ``solve(..., slow_newton=0)``, a sweep
file's keys) wins over the set.

* ``"0.3"``: the package default since 0.3.0, the numerics of the committed
  dataset (issue 10): rim strips chosen from
  the rim curvature (up to two, ``rim_resolve`` 8), the layered rule on two
  or more tip rings (anisotropic angular pieces 2, near band 1 element
  diameter), the Newton closest point, the exact shape derivative once Newton
  slows (``slow_newton`` 0.5, which also recomputes a cheap direction that
  finds no descent), that switched shape derivative with a cheaper rule
  than the residual's (``switch_rule`` 1), and the same switch once a step
  had to be cut below max|u| = 1e-3 (``cut_switch``), the preconditioner without its
  Ca E term (``precond_extension`` 0) and the secant predictor across meshes
  (``mesh_secant`` 1); and the edge curvatures measured by an even fit of
  the section over a quarter radius instead of at the element corner
  (``edge_curvature = "fit"``, analysis/measure.py).  What each buys is measured in
  ``data/quadrature.json``, ``data/numerics-0.2/mesh_options.parquet`` and README.
* ``"0.2"``: the default of 0.2.x (the tip policy alone, curvatures at the element
  corner). The tables not yet regenerated on 0.3 are kept on it in
  ``data/numerics-0.2/``; ``CAPSCALE_NUMERICS=0.2`` reproduces them.

The variable is read once, when capscale is imported (a sweep's worker
processes inherit it); an unknown name is an error at import.
"""
from __future__ import annotations

import os

PRESETS = {
    "0.2": dict(policy={}, options={}, measure={}),
    "0.3": dict(policy=dict(rim=2, rim_resolve=8.0, aniso_layered=2.0, near_layered=1.0,
                            projection="newton"),
                options=dict(slow_newton=0.5, precond_extension=0.0, mesh_secant=1,
                             switch_rule=1, cut_switch=1e-3),
                measure=dict(edge_curvature="fit")),
}
DEFAULT_NUMERICS = "0.3"
ENV = "CAPSCALE_NUMERICS"


class NumericsError(ValueError):
    """An unknown numerics name."""


def selected(environ=None) -> str:
    """The numerics set named by ``$CAPSCALE_NUMERICS`` (default
    :data:`DEFAULT_NUMERICS`)."""
    env = os.environ if environ is None else environ
    name = env.get(ENV, "").strip() or DEFAULT_NUMERICS
    if name not in PRESETS:
        raise NumericsError(f"{ENV}={name!r} is not a numerics set; one of "
                            f"{', '.join(PRESETS)}")
    return name


NUMERICS = selected()


def policy_default(field: str, value):
    """The tip policy's default of ``field`` under the selected set (``value``
    when the set does not change it)."""
    return PRESETS[NUMERICS]["policy"].get(field, value)


def option_default(field: str, value):
    """The solver options' default of ``field`` under the selected set."""
    return PRESETS[NUMERICS]["options"].get(field, value)


def measure_default(field: str, value, numerics: str | None = None):
    """The measurements' default of ``field`` (the estimator of the edge
    curvatures, analysis/measure.py) under the set ``numerics`` (a state's
    recorded set), or under the selected set when that is None, empty or
    unknown (a state file that does not record its set)."""
    name = numerics if numerics in PRESETS else NUMERICS
    return PRESETS[name]["measure"].get(field, value)
