"""Natural-parameter continuation of steady states in one scalar parameter
(Ca, the hardness C, or the homotopy pre-stretch), with a secant predictor
and an adaptive step."""
from __future__ import annotations

import math

import numpy as np

from .newton import Newton, SolveResult, SolverOptions
from .problem import V0
from .surface import area_volume

# hard cap on the Newton solves of one continuation, on top of the step bound:
# no input (NaN included) can make it loop for ever
MAX_SOLVES = 10_000


def _require_finite(label, **values):
    for name, v in values.items():
        if not np.isfinite(v):
            raise ValueError(f"continuation in {label}: {name.replace('_', ' ')} must be "
                             f"finite, got {v}")


def march(make, x_start, p_start, p_target, first_step, max_step, options: SolverOptions,
          verbose=False, label="Ca", progress=False, x_prev=None, p_prev=None,
          min_step_fraction=1.0 / 64.0, final=True) -> SolveResult:
    """Continue from the steady state ``x_start`` at ``p_start`` to
    ``p_target``, ``make(p)`` giving the Problem at p.

    Secant predictor (through ``x_prev`` at ``p_prev`` for the first step, if
    given), rescaled to the rest volume; the step doubles after a success (up
    to ``max_step``) and the step taken is halved after a failure, down to
    ``min_step_fraction`` of the first, where the continuation gives up (at
    once when there is no distance to continue over: start = target).
    Waypoints (every step short of p_target, and p_target itself when
    ``final`` is False) are converged only to WAYPOINT_TOL: they are starting
    points, not results.  The returned result counts the work of every solve.
    """
    _require_finite(label, start=p_start, target=p_target, first_step=first_step,
                    largest_step=max_step, smallest_step_fraction=min_step_fraction)
    x, par = x_start, p_start
    xp, parp = x_prev, p_prev
    step = min(first_step, abs(p_target - p_start)) or 1.0
    min_step = step * min_step_fraction
    direction = np.sign(p_target - p_start) or 1.0
    # doubling steps reach max_step in a few solves; halvings are bounded by
    # min_step_fraction: a generous bound on the solves a finite march needs
    budget = min(MAX_SOLVES, 4 * math.ceil(abs(p_target - p_start) / max(min_step, 1e-300))
                 + 64) if min_step > 0 else MAX_SOLVES
    total = SolveResult(x_start, 0.0, False, "not started")
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=abs(p_target - p_start), desc=f"{label} -> {p_target:g}",
                   unit=label, leave=False, bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} "
                   "[{elapsed}<{remaining}]")
    try:
        for _ in range(budget):
            p_k = par + direction * step
            if direction * (p_k - p_target) > -1e-12 * max(1.0, abs(p_target)):
                p_k = p_target
            prob_k = make(p_k)
            guess = x
            if xp is not None and parp is not None and par != parp:
                guess = x + (x - xp) * (p_k - par) / (par - parp)
                # the secant does not conserve volume: rescale the guess to V0
                vol = area_volume(prob_k.mesh, guess)[1]
                if np.isfinite(vol) and vol > 0:
                    guess = guess * (V0 / vol) ** (1.0 / 3.0)
            if verbose:
                print(f" {label} = {p_k:.6g} (step {step:.3g})")
            loose = not (final and p_k == p_target)
            res = Newton(prob_k, guess, options.loosened() if loose else options,
                         verbose).run()
            total = res.after(total)
            if res.converged:
                if bar is not None:
                    bar.update(abs(p_k - par))
                xp, parp = x, par
                x, par = res.x, p_k
                if p_k == p_target:
                    return total
                step = min(2.0 * step, max_step)
            else:
                taken = abs(p_k - par)
                if taken == 0.0:
                    # no distance to continue over (a re-solve at the start's own
                    # parameter, on another mesh or rule): a retry would repeat it
                    total.reason = f"{res.reason} (re-solve at {label} = {par:.6g})"
                    return total
                # halve the step actually taken (it may have been cut at the
                # target: halving the nominal step would repeat the same solve)
                step = 0.5 * min(step, taken)
                if step < min_step:
                    total.reason = (f"{res.reason} (continuation in {label} stalled at "
                                    f"{par:.6g}; no steady state found at {p_k:.6g})")
                    return total
        total.converged = False
        total.reason = f"continuation in {label} exceeded {budget} solves (stalled at {par:.6g})"
        return total
    finally:
        if bar is not None:
            bar.close()
