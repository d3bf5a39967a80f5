"""Steady states: the driver that picks the path to a steady state.

A steady shape is one at which every material point of the membrane is at
rest (eq. 2.2 with dx/dt = 0), u(x) = 0 with the volume fixed (problem.py).
One Newton solve (newton.py) converges only from a nearby shape, so
:func:`solve` reaches the requested (law, C, Ca) by continuation
(continuation.py): from a given neighbouring state in C and then Ca, or from
the sphere through a pre-tensed membrane.
"""
from __future__ import annotations

import time
from pathlib import Path

from .. import __version__
from .adaptive import DEFAULT_RESOLUTION, TipPolicy, is_policy, solve_adaptive
from .arclength import continue_to
from .continuation import march
from .geometry import Resolution
from .interpolation import resample
from .laws import get_law
from .newton import SolveResult, SolverOptions
from .numerics import NUMERICS
from .problem import V0, Problem, steady_residual, velocity
from .state import State
from .surface import area_volume

# how a solve from a neighbouring state follows the branch in Ca
CONTINUATIONS = ("natural", "arclength")

__all__ = ["DEFAULT_RESOLUTION", "Problem", "SolverOptions", "resample", "solve",
           "steady_residual", "velocity"]


def _as_state(s, name):
    if s is None or isinstance(s, State):
        return s
    if isinstance(s, (str, Path)):
        return State.load(s)
    raise TypeError(f"{name} must be a capscale State or the path of a state file, "
                    f"got {type(s).__name__}")


def solve(law: str = "skalak", C: float = 1.0, Ca: float = 1.0, resolution=None,
          initial: State | str | Path | None = None, previous: State | str | Path | None = None,
          options: SolverOptions | None = None, verbose: bool = False,
          progress: bool = False, quadrature: dict | None = None,
          continuation: str = "natural", **option_overrides) -> State:
    """Steady state of a capsule (law, C) in planar extension at capillary
    number Ca = mu G a / Gs.

    ``initial``: a neighbouring steady state (a State or its file; other Ca,
    any resolution; with another C of the same law the solve first continues
    in C at the initial Ca, then in Ca) to start from; ``previous``, a second
    state of the same branch (law, C, resolution; with the option
    ``mesh_secant`` any resolution, resampled onto the target mesh), makes
    the first guess the secant extrapolation through the two (a sweep's
    predictor).  Without ``initial`` the solve starts from the sphere and
    climbs in Ca by adaptive continuation (first step 0.02, at most
    ``ca_step``): a Newton step taken
    directly from the unstressed sphere at moderate Ca is dominated by the
    nearly isometric (bending-free) normal modes, whereas every tensed steady
    state on the branch is well conditioned.

    Tolerances and steps are :class:`SolverOptions`, given as ``options`` or
    as its field names (``tol=1e-8``, ...).  ``quadrature`` overrides the
    single-layer rule of the residual (a
    :class:`~capscale.solver.quadrature.QuadratureRule` or its keywords near,
    polar, q, q_up), for quadrature-convergence checks; it is stored with the
    state.  A failed solve is returned with ``converged=False`` and a
    ``reason``.

    ``continuation`` is how a solve from ``initial`` follows the branch in
    Ca: ``"natural"`` (steps in Ca, continuation.py) or ``"arclength"``
    (pseudo-arclength steps in (x, Ca), arclength.py), which detects a fold
    before the target and then fails with its Ca* instead of stalling.

    ``resolution`` is a fixed mesh (a :class:`Resolution` or its string,
    e.g. ``"14,1,8"``) or a tip policy (``"auto"``, ``"auto:order"`` or a
    :class:`~capscale.solver.adaptive.TipPolicy`), which chooses the number of
    tip layers from the tip curvature (solver/adaptive.py).  The default,
    ``None``, is the tip policy ``"auto"`` (DEFAULT_RESOLUTION).
    """
    if resolution is None:
        resolution = DEFAULT_RESOLUTION
    if continuation not in CONTINUATIONS:
        raise ValueError(f"continuation must be one of {', '.join(CONTINUATIONS)}, got "
                         f"{continuation!r}")
    initial = _as_state(initial, "initial")
    previous = _as_state(previous, "previous")
    if is_policy(resolution):
        return solve_adaptive(solve, law, C, Ca, TipPolicy.parse(resolution), initial=initial,
                              previous=previous, options=options, verbose=verbose,
                              progress=progress, quadrature=quadrature,
                              continuation=continuation, **option_overrides)
    t0 = time.perf_counter()
    opt = SolverOptions.from_mapping(option_overrides, base=options)
    res = Resolution.parse(resolution)
    prob = Problem.make(law, C, Ca, res, quadrature)
    if initial is not None and not initial.converged:
        raise ValueError("initial state did not converge: " + initial.reason)
    if initial is not None and initial.law == prob.law and initial.C != prob.C:
        out = _from_other_hardness(prob, initial, res, opt, verbose, progress, continuation)
    elif initial is not None:
        out = _from_neighbour(prob, initial, previous, res, opt, verbose, progress,
                              continuation=continuation)
    elif prob.Ca == 0.0:
        x0 = prob.mesh.X.copy()
        out = SolveResult(x0, 0.0, True, "converged", 0.0,
                          abs(area_volume(prob.mesh, x0)[1] - V0) / V0)
    else:
        out = _from_sphere(prob, opt, verbose, progress)
    return State(law=prob.law, C=prob.C, Ca=prob.Ca, resolution=res, x=out.x,
                 converged=out.converged, reason=out.reason, residual=float(out.residual),
                 volume_error=float(out.volume_error), iterations=out.iterations,
                 linear_iterations=out.linear_iterations,
                 wall_time=time.perf_counter() - t0, version=__version__,
                 multiplier=out.m / max(prob.Ca, 1e-12),
                 history=out.history, quadrature=prob.quadrature, numerics=NUMERICS)


def _from_sphere(prob, opt, verbose, progress) -> SolveResult:
    """From the rest sphere: directly for tiny Ca, else by the homotopy
    through a pre-tensed membrane (Ca = 0 -> Ca, then release the pre-stretch),
    which avoids the compressed (wrinkling-prone) low-Ca states.  The homotopy
    keeps the full step halving (down to 1/64).  A membrane without
    small-strain area modulus (Skalak C = -0.5) fails at once: see
    :func:`no_branch_from_sphere`."""
    x0 = prob.mesh.X.copy()
    why = no_branch_from_sphere(prob)
    if why:
        u = prob.velocity(x0) / prob.Ca
        return SolveResult(x0, 0.0, False, why, float(abs(u).max()),
                           abs(area_volume(prob.mesh, x0)[1] - V0) / V0)
    if prob.Ca <= opt.direct_ca or opt.prestretch <= 1.0:
        return march(lambda c: prob.with_(Ca=c), x0, 0.0, prob.Ca, 0.02, opt.ca_step, opt,
                     verbose, progress=progress, min_step_fraction=opt.min_step_fraction)
    pre = prob.with_(prestretch=opt.prestretch)
    climb = march(lambda c: pre.with_(Ca=c), x0, 0.0, prob.Ca, 0.1, opt.ca_step, opt, verbose,
                  progress=progress, final=False)
    if not climb.converged:
        return climb
    d = opt.prestretch - 1.0
    release = march(lambda a: prob.with_(prestretch=a), climb.x, opt.prestretch, 1.0, d, d,
                    opt, verbose, label="prestretch", progress=progress)
    return release.after(climb)


def no_branch_from_sphere(prob) -> str | None:
    """Why no branch of steady states leaves the sphere for this membrane, or
    None.  With Ga/Gs = 1 + 2C = 0 (Skalak C = -0.5) the first-order slope
    dD/dCa = (5/4)(3 + Gs/Ga) is unbounded, and an isotropic stretch lambda
    is under compression at once, tau/Gs = (lambda^2 - 1)[1 + C lambda^2
    (lambda^2 + 1)] < 0 for lambda > 1 (eq. 2.4): the continuation from the
    sphere stalls at Ca = 0 (measured before this check: 197 s, Ca = 0.002)."""
    law = get_law(prob.law)
    if law.has_hardness and law.area_modulus(prob.C) <= 0.0:
        return (f"no steady state from the sphere: {law.label} C = {prob.C:g} has no "
                "small-strain area-dilatation modulus (Ga/Gs = 1 + 2C = 0), so the "
                "first-order deformation dD/dCa = (5/4)(3 + Gs/Ga) is unbounded and an "
                "area dilation puts the membrane under compression at once")
    return None


def _from_neighbour(prob, initial, previous, res, opt, verbose, progress,
                    x0=None, earlier=None, continuation="natural") -> SolveResult:
    """Continuation in Ca from a neighbouring state of the same hardness (or
    one Newton solve from a state of another law), with the secant through
    ``previous`` when it lies on the same branch and mesh (with
    ``mesh_secant`` on any mesh, resampled onto the target); or by
    pseudo-arclength steps (``continuation="arclength"``)."""
    if x0 is None:
        x0 = initial.x if initial.resolution == res else resample(initial, res)
    start = initial.Ca
    if continuation == "arclength" and initial.law == prob.law and start != prob.Ca:
        out = continue_to(prob, x0, start, prob.Ca, opt, verbose,
                          m0=initial.multiplier * max(start, 1e-12) if earlier is None else 0.0)
        return out if earlier is None else out.after(earlier)
    if initial.law != prob.law:   # a neighbouring law: one Newton solve from that shape
        first = abs(prob.Ca - start) or 1.0
    else:
        first = max(abs(prob.Ca - start), 1e-12)
    kw = dict(progress=progress, min_step_fraction=opt.min_step_fraction)
    if (previous is not None and previous.converged and earlier is None
            and (opt.mesh_secant or previous.resolution == res == initial.resolution)
            and (previous.law, previous.C) == (prob.law, prob.C)
            and (initial.law, initial.C) == (prob.law, prob.C)
            and previous.Ca != initial.Ca):
        # with mesh_secant, the secant on the target mesh: a state of another
        # resolution is resampled onto it like the initial one (measured where
        # a sweep adds tip rings, C = 0.5 at Ca 6.5 -> 7: the first guess had
        # max|u| = 0.41 G a without the secant, 0.025 with it)
        xp = previous.x if previous.resolution == res else resample(previous, res)
        kw.update(x_prev=xp, p_prev=previous.Ca)
    out = march(lambda c: prob.with_(Ca=c), x0, start, prob.Ca, first, opt.ca_step, opt,
                verbose, **kw)
    return out if earlier is None else out.after(earlier)


def _from_other_hardness(prob, initial, res, opt, verbose, progress,
                         continuation="natural") -> SolveResult:
    """Continuation in the hardness C at the initial state's Ca, then in Ca."""
    x0 = initial.x if initial.resolution == res else resample(initial, res)
    at = prob.with_(Ca=initial.Ca)
    dC = abs(prob.C - initial.C)
    inC = march(lambda c: at.with_(C=c), x0, initial.C, prob.C, dC, dC, opt, verbose,
                label="C", final=False, progress=progress,
                min_step_fraction=opt.min_step_fraction)
    if not inC.converged:
        return inC    # failed in C: that is the answer
    return _from_neighbour(prob, initial, None, res, opt, verbose, progress, x0=inC.x,
                           earlier=inC, continuation=continuation)
