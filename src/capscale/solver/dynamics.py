"""Time evolution of the capsule: dx/dt = u(x) (eq. 2.2 at lambda = 1).

With equal viscosities the membrane moves with the fluid velocity of the
boundary integral equation (eq. 2.1), so the node positions (material
points) obey the ordinary differential system

    dx/dt = u(x) + m(x) n(x),

where the uniform normal velocity m = -(dV/dx . u + k (V - V0))/(dV/dx . n)
only removes the discrete volume leak and the integrator's volume drift (it is
zero in the continuum, where V stays V0; it is recorded).
Time is measured in the elastic unit mu a / Gs; with the flow on, G t = Ca t.

The system is stiff: the membrane's shortest modes relax at a rate of order
Gs/(mu h), h the smallest element size.  The default integrator is the
implicit :class:`scipy.integrate.BDF` with the Jacobian
Ca E - A K / 8pi (the Newton preconditioner of the steady solver: exact but for
the shape derivative of the Stokes operator), which BDF refreshes on its own
when its Newton iteration slows down; any other method of scipy.integrate can be
chosen instead (``method="RK45"``), for the comparison in
benchmarks/bench_evolve.py.

The integration runs in segments between output times.  At each output the
shape is measured, and with a tip policy the mesh is refined (the nodes
resampled exactly onto more rings or strips) when the sharpening tip asks for
it, as :func:`~capscale.solver.adaptive.solve_adaptive` does for steady states.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np
from scipy import integrate

from .._version import __version__
from .newton import PLAN_RENEWAL_MOVE, elastic_jacobian
from .numerics import NUMERICS
from .problem import V0, Problem
from .surface import area_volume, element_geometry, nodal_normals, volume_gradient

# the volume multiplier also pulls the integrator's drift back to V0 at this
# rate (units Gs/(mu a)): dV/dt = -VOLUME_RELAXATION (V - V0) exactly
VOLUME_RELAXATION = 1.0
METHODS = ("BDF", "Radau", "LSODA", "RK45", "RK23", "DOP853")
# at a steady stop the quadrature plan must have been made at the shape itself
# (within this move, units a): the plan is otherwise held while the shape moves
# by up to PLAN_RENEWAL_MOVE, and the steady state of the discrete operator
# moves with the plan (measured: neo-Hookean, Ca = 0.4, order 6: the evolved
# end was 2.0e-4 off the Newton state in Lc on a stale plan).  A stop on an
# older plan renews it and goes on integrating, at most STEADY_REPLANS times.
STEADY_PLAN_MOVE = 1e-6
STEADY_REPLANS = 4
IMPLICIT = ("BDF", "Radau", "LSODA")


@dataclass
class Kinematics:
    """The right-hand side dx/dt of one mesh and law, with its quadrature plan
    renewed after the shape moved by more than PLAN_RENEWAL_MOVE.  Counts the
    velocity and Jacobian evaluations."""

    prob: Problem
    plan_x: np.ndarray | None = None
    plan: object = None
    volume_relaxation: float = VOLUME_RELAXATION
    freeze_plan: bool = False       # keep the first plan (linearisation about a state)
    n_rate: int = 0
    n_jacobian: int = 0
    last_multiplier: float = 0.0

    @property
    def free(self) -> np.ndarray:
        return self.prob.mesh.free.ravel()

    def positions(self, y: np.ndarray, template: np.ndarray) -> np.ndarray:
        """Node positions from the free coordinates y (fixed ones from template)."""
        x = template.ravel().copy()
        x[self.free] = y
        return x.reshape(-1, 3)

    def _plan_for(self, x):
        if self.plan is None or (not self.freeze_plan
                                 and np.abs(x - self.plan_x).max() > PLAN_RENEWAL_MOVE):
            self.plan, self.plan_x = self.prob.plan(x), x.copy()
        return self.plan

    def rate(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        """(dx/dt at every node, the volume multiplier m) at the shape x."""
        return self.closed(x, self.prob.velocity(x, plan=self._plan_for(x)))

    def closed(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, float]:
        """(u + m n, m): the membrane velocity u at the shape x with the
        uniform normal velocity m that holds the volume (relaxed to V0 at the
        rate ``volume_relaxation``)."""
        _, _, _, nrm, _ = element_geometry(self.prob.mesh, x)
        nu = nodal_normals(self.prob.mesh, nrm)
        g = volume_gradient(self.prob.mesh, x).ravel()
        _, vol = area_volume(self.prob.mesh, x)
        m = -(float(g @ u.ravel()) + self.volume_relaxation * (vol - V0)) / float(g @ nu.ravel())
        self.n_rate += 1
        self.last_multiplier = m
        return u + m * nu, m

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """d(dx/dt)/dx on the free coordinates, without the shape derivative
        of the Stokes operator (see the module docstring)."""
        from .stokes import single_layer_matrix

        A = single_layer_matrix(self.prob.mesh, x, self._plan_for(x))
        self.n_jacobian += 1
        return elastic_jacobian(self.prob, x, A)


@dataclass
class Trajectory:
    """A computed time evolution: the frames at the output times and what was
    measured on each (``table``, one row per output), with its provenance."""

    law: str
    C: float
    Ca: float
    method: str
    rtol: float
    table: "pandas.DataFrame"  # noqa: F821
    frames: list = field(default_factory=list)   # (t, resolution, x) at each output
    stats: dict = field(default_factory=dict)
    version: str = __version__
    numerics: str = NUMERICS

    def frame_state(self, i: int):
        """Frame i as a :class:`~capscale.solver.state.State` (for VTK export,
        or as a start for ``solve``).  It counts as converged when it meets the
        steady solver's default tolerances (max|dx/dt| and |V/V0 - 1| <= 1e-6),
        as a Newton state would."""
        from .newton import SolverOptions
        from .state import State

        t, res, x = self.frames[i]
        row = self.table.iloc[i]
        opt = SolverOptions()
        verr = float(abs(row["volume_ratio"] - 1.0))
        steady = bool(row["residual"] <= opt.tol and verr <= opt.vol_tol)
        return State(self.law, self.C, self.Ca, res, x, converged=steady,
                     reason=f"evolved to t = {t:g} mu a/Gs"
                            + ("; max|dx/dt| within the steady tolerance" if steady else ""),
                     residual=float(row["residual"]), volume_error=verr, iterations=0,
                     linear_iterations=0, wall_time=0.0, version=self.version,
                     numerics=self.numerics)

    def provenance(self) -> dict:
        return dict(law=self.law, C=self.C, Ca=self.Ca, method=self.method, rtol=self.rtol,
                    version=self.version, **{k: v for k, v in self.stats.items()})

    def to_parquet(self, path):
        """The time series with its provenance as columns and file metadata."""
        import json

        import pyarrow as pa
        import pyarrow.parquet as pq

        df = self.table.copy()
        for k in ("law", "C", "Ca", "method", "rtol", "version"):
            df[k] = getattr(self, k)
        tab = pa.Table.from_pandas(df, preserve_index=False)
        meta = dict(tab.schema.metadata or {})
        meta[b"capscale"] = json.dumps(self.provenance(), default=str).encode()
        pq.write_table(tab.replace_schema_metadata(meta), path)
        return path

    def to_vtk(self, folder, every: int = 1) -> list:
        """Every ``every``-th frame as folder/frame_NNNN.vtu (with a ParaView
        .pvd collection giving the times)."""
        from pathlib import Path

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        written = []
        for i in range(0, len(self.frames), every):
            written.append((self.frames[i][0], self.frame_state(i).to_vtk(
                folder / f"frame_{i:04d}.vtu")))
        lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1">',
                 "<Collection>"]
        lines += [f'<DataSet timestep="{t:.9g}" file="{Path(f).name}"/>' for t, f in written]
        lines += ["</Collection>", "</VTKFile>"]
        (folder / "frames.pvd").write_text("\n".join(lines) + "\n")
        return [f for _, f in written]


def _measure_frame(kin: Kinematics, x: np.ndarray, t: float, Ca: float) -> dict:
    from ..analysis.measure import measure_shape

    rate, m = kin.rate(x)
    vals = measure_shape(kin.prob.mesh, x, kin.prob.law, kin.prob.C, kin.prob.ref)
    scale = max(Ca, 1e-300)
    area, vol = area_volume(kin.prob.mesh, x)
    r = kin.prob.mesh.resolution
    return dict(t=t, Gt=Ca * t, Lc=vals["Lc"], Sc=vals["Sc"], Wc=vals["Wc"], D=vals["D"],
                area_ratio=area / (4 * np.pi), volume_ratio=vol / V0,
                tau_max=vals["tau_max"], tau_min=vals["tau_min"], C_xy=vals["C_xy"],
                C_xz=vals["C_xz"],
                # max |dx/dt| in units G a (flow on) or Gs a/mu (relaxation)
                residual=float(np.abs(rate).max()) / (scale if Ca > 0 else 1.0),
                multiplier=m / (scale if Ca > 0 else 1.0),
                order=r.order, layers=r.layers, rim=r.rim)


def _check(method, t_end, rtol, n_out, steady_tol):
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    for name, v in (("t_end", t_end), ("rtol", rtol)):
        if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    if not (isinstance(n_out, (int, np.integer)) and 1 <= n_out <= 100_000):
        raise ValueError(f"n_out must be an integer in [1, 100000], got {n_out!r}")
    if steady_tol is not None and not (np.isfinite(steady_tol) and steady_tol > 0):
        raise ValueError(f"steady_tol must be finite and > 0, got {steady_tol!r}")


def _starting_shape(initial, resolution):
    """(tip policy or None, mesh, node positions) to start from: the given
    mesh, or the policy's for the initial shape (none: the sphere, no rings);
    a state on another mesh is resampled onto it."""
    from .adaptive import TipPolicy, is_policy, rim_curvature
    from .geometry import Resolution, build_mesh
    from .interpolation import project_onto

    spec = "auto" if resolution is None else resolution
    policy = TipPolicy.parse(spec) if is_policy(spec) else None
    if initial is not None and resolution is None:
        res = initial.resolution
    elif policy is None:
        res = Resolution.parse(spec)
    elif initial is None:
        res = policy.resolution(0, policy.strips_for(0.0))
    else:
        m0 = initial.mesh
        res = policy.resolution(policy.layers_for(policy.tip_curvature(m0, initial.x)),
                                policy.strips_for(rim_curvature(m0, initial.x)))
    mesh = build_mesh(res)
    if initial is None:
        return policy, mesh, mesh.X.copy()
    if initial.resolution == mesh.resolution:
        return policy, mesh, np.array(initial.x, dtype=float)
    return policy, mesh, project_onto(initial.mesh, initial.x, mesh)


class _Run:
    """The integration loop of :func:`evolve`: steps of a scipy OdeSolver,
    outputs by its dense output, a restart on a finer mesh when the policy
    asks for one."""

    def __init__(self, law, C, Ca, policy, mesh, x, quadrature, method, rtol, atol, t_final):
        self.law, self.C, self.Ca = law, C, Ca
        self.policy, self.quadrature = policy, quadrature
        self.method, self.rtol, self.atol, self.t_final = method, rtol, atol, t_final
        self.stats = dict(nfev=0, njev=0, steps=0, refinements=0, replans=0,
                          status="t_end reached")
        self._use(mesh, x, 0.0)

    def _use(self, mesh, x, t):
        q = self.quadrature
        if self.policy is not None:
            q = self.policy.quadrature(mesh.resolution.layers, q, mesh.resolution.rim)
        if getattr(self, "kin", None) is not None:
            self.stats["nfev"] += self.kin.n_rate
            self.stats["njev"] += self.kin.n_jacobian
        self.mesh = mesh
        self.prob = Problem.make(self.law, self.C, self.Ca, mesh.resolution, q)
        kin = self.kin = Kinematics(self.prob)
        template = self.template = x.copy()

        def fun(_t, y):
            return kin.rate(kin.positions(y, template))[0].ravel()[kin.free]

        kw = {}
        if self.method in IMPLICIT:
            kw["jac"] = lambda _t, y: kin.jacobian(kin.positions(y, template))
        self.ode = getattr(integrate, self.method)(fun, t, x.ravel()[kin.free], self.t_final,
                                                   rtol=self.rtol, atol=self.atol, **kw)

    def finer(self, x):
        """The policy's mesh for the shape x if it needs more rings or strips, else None."""
        from .adaptive import rim_curvature

        if self.policy is None:
            return None
        r = self.mesh.resolution
        need = max(self.policy.layers_for(self.policy.tip_curvature(self.mesh, x)), r.layers)
        strips = max(self.policy.strips_for(rim_curvature(self.mesh, x)), r.rim)
        return None if (need, strips) == (r.layers, r.rim) else self.policy.resolution(need, strips)

    def renew_plan(self, x) -> bool:
        """Renew the plan at the shape x when it was made farther than
        STEADY_PLAN_MOVE from it (at most STEADY_REPLANS times); True if renewed."""
        kin = self.kin
        if (kin.freeze_plan or kin.plan_x is None or self.stats["replans"] >= STEADY_REPLANS
                or np.abs(x - kin.plan_x).max() <= STEADY_PLAN_MOVE):
            return False
        kin.plan, kin.plan_x = kin.prob.plan(x), x.copy()
        self.stats["replans"] += 1
        return True

    def step(self) -> bool:
        """One integrator step; False (with the reason in stats) when it failed."""
        if self.ode.status != "running":
            return False
        msg = self.ode.step()
        self.stats["steps"] += 1
        if self.ode.status == "failed":
            self.stats["status"] = f"integrator failed at t = {self.ode.t:.4g}: {msg}"
        elif not np.all(np.isfinite(self.ode.y)):
            self.stats["status"] = f"non-finite shape at t = {self.ode.t:.4g}"
        else:
            return True
        return False

    def close(self):
        self.stats["nfev"] += self.kin.n_rate
        self.stats["njev"] += self.kin.n_jacobian
        self.kin = None


def evolve(law: str = "skalak", C: float = 1.0, Ca: float = 1.0, t_end: float = 10.0,
           resolution=None, initial=None, n_out: int = 50, method: str = "BDF",
           rtol: float = 1e-5, atol: float | None = None, steady_tol: float | None = None,
           progress: bool = False, quadrature: dict | None = None) -> Trajectory:
    """Integrate dx/dt = u(x) from ``initial`` (a State or its file; default
    the rest sphere) at capillary number ``Ca`` (0: the flow is off, the
    membrane relaxes) up to ``t_end``.

    ``t_end`` is in units 1/G when Ca > 0 (start-up) and mu a/Gs when Ca = 0
    (relaxation).  ``n_out`` equally spaced outputs (plus t = 0) are measured
    and kept; ``steady_tol`` stops at the first output with max|dx/dt| <=
    steady_tol G a (Gs a/mu when Ca = 0) on a quadrature plan made at that
    shape (``stats["replans"]`` counts the renewals this took).  ``resolution``:
    a fixed mesh, or a tip policy ('auto', the default; from a state, its own mesh), which
    refines the mesh at outputs when the tip sharpens.  ``rtol``/``atol`` are
    those of scipy.integrate (atol default rtol/100, in units a)."""
    import pandas as pd

    from .geometry import build_mesh
    from .interpolation import project_onto
    from .laws import check_law
    from .state import State

    _check(method, t_end, rtol, n_out, steady_tol)
    law, C = check_law(law, C)
    if initial is not None and not isinstance(initial, State):
        initial = State.load(initial)
    policy, mesh, x = _starting_shape(initial, resolution)
    t_final = t_end / Ca if Ca > 0 else t_end          # in mu a / Gs
    outs = np.linspace(0.0, t_final, n_out + 1)
    run = _Run(law, C, float(Ca), policy, mesh, x, quadrature, method, rtol,
               rtol * 1e-2 if atol is None else atol, t_final)
    rows = [_measure_frame(run.kin, x, 0.0, Ca)]
    frames = [(0.0, mesh.resolution, x.copy())]
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=float(t_end), desc="evolve", unit="1/G" if Ca > 0 else "mu a/Gs",
                   bar_format="{l_bar}{bar}| {n:.3g}/{total:.3g} [{elapsed}<{remaining}]")
    t0 = _time.perf_counter()
    k, done = 1, False
    try:
        while not done and k < outs.size and run.step():
            if outs[k] > run.ode.t and run.ode.status == "running":
                continue
            dense, refine = run.ode.dense_output(), None
            while k < outs.size and outs[k] <= run.ode.t * (1 + 1e-12):
                x = run.kin.positions(dense(outs[k]), run.template)
                bad = run.prob.inadmissible(x)
                if bad:
                    run.stats["status"] = f"inadmissible shape at t = {outs[k]:.4g}: {bad}"
                    done = True
                    break
                rows.append(_measure_frame(run.kin, x, outs[k], Ca))
                frames.append((outs[k], run.mesh.resolution, x.copy()))
                if bar is not None:
                    bar.update(float((outs[k] - outs[k - 1]) * (Ca if Ca > 0 else 1.0)))
                k += 1
                if steady_tol is not None and rows[-1]["residual"] <= steady_tol:
                    if run.renew_plan(x):       # measured again on a plan made at x
                        rows[-1] = _measure_frame(run.kin, x, outs[k - 1], Ca)
                    if rows[-1]["residual"] <= steady_tol:
                        run.stats["status"] = (f"steady: max|dx/dt| <= {steady_tol:g} at "
                                               f"t = {outs[k - 1]:.4g} mu a/Gs")
                        done = True
                        break
                refine = run.finer(x)
                if refine is not None:
                    break
            if refine is not None and not done and k < outs.size:
                new = build_mesh(refine)     # restart from the last output, resampled
                run._use(new, project_onto(run.mesh, x, new), frames[-1][0])
                run.stats["refinements"] += 1
    finally:
        if bar is not None:
            bar.close()
        run.close()
    run.stats["wall_time"] = _time.perf_counter() - t0
    return Trajectory(law, C, float(Ca), method, float(rtol), pd.DataFrame(rows), frames,
                      run.stats)
