"""capscale: steady shapes of elastic capsules in planar extensional flow.

Commands: solve (one steady state), measure (a state file), demo (a small
default case), sweep (branches of steady states, parallel and resumable),
table (measure a sweep into parquet), figures (the paper's figures from the
dataset), identify (membrane moduli from measured lengths).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from . import __version__
from .solver.numerics import NUMERICS

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_NOT_IDENTIFIABLE = 0, 1, 2, 3
EPILOG = """exit codes: 0 ok; 1 a solve failed (no steady state found); 2 bad input
(arguments, files, specifications); 3 identify: the data cannot separate C from Gs,
or the model does not fit them."""
VTK_SUFFIXES = (".vtu", ".vtk")


class CLIError(Exception):
    """A user-facing error: printed as one line, exit code 2."""


def _json(obj) -> str:
    """Strict JSON: non-finite numbers (a failed solve's residual) become null."""
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(w) for k, w in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(w) for w in v]
        return v
    return json.dumps(clean(obj), allow_nan=False)


def _number(name, low=-math.inf, low_open=False):
    """argparse type: a finite float >= low (> low with ``low_open``)."""
    def conv(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        if v < low or (low_open and v == low):
            rel = ">" if low_open else ">="
            raise argparse.ArgumentTypeError(f"{name} must be {rel} {low:g}, got {text!r}")
        return v
    return conv


def _positive_float(name):
    return _number(name, 0.0, low_open=True)


def check_output(path, what="output", suffixes=None) -> Path | None:
    """Fail before any work if ``path`` cannot be written: a missing or
    read-only folder, an existing non-regular file, an unknown suffix."""
    if path is None or path == "":
        return None
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise CLIError(f"{what} {path}: unknown extension {path.suffix!r}; use one of "
                       f"{', '.join(suffixes)}")
    if path.exists() and not path.is_file():
        raise CLIError(f"{what} {path}: exists and is not a regular file")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise CLIError(f"{what} {path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise CLIError(f"{what} {path}: not writable")
    return path


def _cmd_solve(args) -> int:
    from .solver.state import State
    from .solver.steady import solve

    out = check_output(args.out, "--out")
    out_failed = check_output(args.out_failed, "--out-failed")
    vtk = check_output(args.vtk, "--vtk", VTK_SUFFIXES)
    initial = State.load(args.from_state) if args.from_state else None
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    if args.continuation == "arclength" and initial is None:
        raise CLIError("--continuation arclength follows the branch from a state: give --from")
    # options not given keep the numerics set's defaults ($CAPSCALE_NUMERICS)
    given = {k: getattr(args, k) for k in ("slow_newton", "precond_extension")
             if getattr(args, k) is not None}
    st = solve(args.law, args.C, args.Ca, resolution=args.resolution, initial=initial,
               tol=args.tol, verbose=args.verbose, progress=progress,
               continuation=args.continuation, **given)
    if st.converged:
        if out:
            st.save(out)
        if vtk:
            st.to_vtk(vtk)
    elif out_failed:
        st.save(out_failed)
    if args.json:
        print(_json(st.summary()))
    else:
        print(st.summary_line())
    if not st.converged:
        kept = f" (nothing written to {out})" if out else ""
        saved = f"; failed state -> {out_failed}" if out_failed else ""
        print(f"capscale: error: solve failed: {st.reason}{kept}{saved}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _cmd_evolve(args) -> int:
    from .solver.dynamics import evolve
    from .solver.state import State

    out = check_output(args.out, "--out", (".parquet",))
    final = check_output(args.final, "--final", (".npz",))
    if args.vtk_dir is not None:
        d = Path(args.vtk_dir)
        if d.exists() and not d.is_dir():
            raise CLIError(f"--vtk-dir {d}: exists and is not a folder")
    initial = State.load(args.from_state) if args.from_state else None
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    tr = evolve(args.law, args.C, args.Ca, t_end=args.t_end, resolution=args.resolution,
                initial=initial, n_out=args.n_out, method=args.method, rtol=args.rtol,
                steady_tol=args.steady_tol, progress=progress)
    if out:
        tr.to_parquet(out)
    if args.vtk_dir is not None:
        tr.to_vtk(args.vtk_dir, every=args.vtk_every)
    if final:
        tr.frame_state(-1).save(final)
    row = tr.table.iloc[-1]
    unit = "1/G" if args.Ca > 0 else "mu a/Gs"
    summary = dict(status=tr.stats["status"], t=float(row["Gt"] if args.Ca > 0 else row["t"]),
                   unit=unit, Lc=float(row["Lc"]), Sc=float(row["Sc"]), Wc=float(row["Wc"]),
                   D=float(row["D"]), residual=float(row["residual"]),
                   volume_ratio=float(row["volume_ratio"]), **{
                       k: tr.stats[k] for k in ("steps", "nfev", "njev", "refinements")},
                   wall_time=round(float(tr.stats["wall_time"]), 2), method=tr.method)
    if args.json:
        print(_json(summary))
    else:
        print(f"evolved: {args.law} C={tr.C:g} Ca={tr.Ca:g} to t={summary['t']:.4g} {unit} "
              f"({summary['status']}) Lc={summary['Lc']:.6f} Sc={summary['Sc']:.6f} "
              f"Wc={summary['Wc']:.6f} D={summary['D']:.5f} max|dx/dt|={summary['residual']:.2e} "
              f"V/V0={summary['volume_ratio']:.7f} steps={summary['steps']} "
              f"rates={summary['nfev']} jacobians={summary['njev']} "
              f"time={summary['wall_time']:.1f}s")
    failed = tr.stats["status"].startswith(("integrator failed", "inadmissible", "non-finite"))
    if failed:
        print(f"capscale: error: evolve stopped: {tr.stats['status']}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _cmd_stability(args) -> int:
    from .solver.stability import leading_modes
    from .solver.state import State
    from .stability_table import mode_on_rings, on_the_rings

    if Path(args.state).is_dir():
        return _stability_table(args)
    for opt in ("out", "every", "branch", "vtk_dir", "jobs"):
        if getattr(args, opt) not in (None, 1):
            raise CLIError(f"--{opt.replace('_', '-')} is for a sweep folder; "
                           f"{args.state} is a state file")
    if args.whole_surface and args.vtk:
        raise CLIError("--vtk writes octant modes; it cannot be combined with --whole-surface")
    vtk = check_output(args.vtk, "--vtk", VTK_SUFFIXES)
    st = State.load(args.state)
    if not st.converged:
        raise CLIError(f"{args.state}: the state did not converge ({st.reason}); "
                       "linear stability needs a steady state")
    if args.whole_surface:
        return _whole_surface_stability(st, args)
    from tqdm.auto import tqdm

    progress = sys.stderr.isatty() if args.progress is None else args.progress
    with tqdm(desc="J v products", unit="product", disable=not progress) as bar:
        r = leading_modes(st, k=args.k, sigma=args.sigma, method=args.method,
                          progress=bar.update)
    if vtk:
        st.to_vtk(vtk, fields={f"mode_{i}": r.modes[i].real for i in range(len(r.eigenvalues))})
    out = dict(law=st.law, C=st.C, Ca=st.Ca, resolution=list(st.resolution.as_tuple()),
               eigenvalues_re=[float(v.real) for v in r.eigenvalues],
               eigenvalues_im=[float(v.imag) for v in r.eigenvalues],
               growth_rate_G=r.growth_rate_G, stable=r.stable,
               eigen_residuals=[float(v) for v in r.residuals], products=r.matvecs,
               seed_products=r.seed_products, method=args.method,
               mode_on_rings=mode_on_rings(st.mesh, r.modes[0]))
    if args.json:
        print(_json(out))
    else:
        print(f"{st.law} C={st.C:g} Ca={st.Ca:g}: {'stable' if r.stable else 'UNSTABLE'}; "
              f"rightmost {r.rightmost.real:+.5g}{r.rightmost.imag:+.3g}i Gs/(mu a) "
              f"= {r.growth_rate_G:+.5g} G")
        for v, e in zip(r.eigenvalues, r.residuals, strict=True):
            print(f"  {v.real:+.6g} {v.imag:+.3g}i   (|J v - lambda v|/|lambda| = {e:.1e})")
    if on_the_rings(r.stable, out["mode_on_rings"]):
        _warn_ring_modes([(args.state, out["mode_on_rings"])])
    return EXIT_OK


def _whole_surface_stability(st, args) -> int:
    from .solver.stability import whole_surface_modes
    from .solver.symmetry import class_label, rigid_kind

    r, classes, departures = whole_surface_modes(st, k=args.k, sigma=args.sigma,
                                                 method=args.method)
    Ca = max(st.Ca, 1e-300)
    rigid = [rigid_kind(c, v.real / Ca) for c, v in zip(classes, r.eigenvalues, strict=True)]
    shape = [v.real for v, kind in zip(r.eigenvalues, rigid, strict=True) if not kind]
    out = dict(law=st.law, C=st.C, Ca=st.Ca, resolution=list(st.resolution.as_tuple()),
               whole_surface=True,
               eigenvalues_re=[float(v.real) for v in r.eigenvalues],
               eigenvalues_im=[float(v.imag) for v in r.eigenvalues],
               classes=[list(c) for c in classes], class_departures=departures.tolist(),
               rigid=rigid, eigen_residuals=[float(v) for v in r.residuals],
               shape_growth_rate_G=float(max(shape) / Ca) if shape else None,
               products=r.matvecs, method=args.method)
    if args.json:
        print(_json(out))
        return EXIT_OK
    print(f"{st.law} C={st.C:g} Ca={st.Ca:g}, closed surface ({r.modes.shape[1]} nodes), "
          "rates in G:")
    for v, c, d, kind in zip(r.eigenvalues, classes, departures, rigid, strict=True):
        print(f"  {v.real / Ca:+.6g} {v.imag / Ca:+.3g}i  class {class_label(c)}"
              f"{f'  ({kind})' if kind else ''}{'  (mixed classes)' if d > 1e-3 else ''}")
    return EXIT_OK


def _warn_ring_modes(states) -> None:
    """Say on stderr which growing modes live on the tip rings (``states``:
    (file, share on the rings) pairs)."""
    from .stability_table import RING_MODE_SHARE

    if len(states):
        where = ", ".join(f"{f} ({share:.2f})" for f, share in states)
        print(f"capscale: warning: the growing mode of {len(states)} state(s) has more than "
              f"{RING_MODE_SHARE:.0%} of its norm on the tip rings: {where}. On a hard capsule "
              "it may be the rings' own mode (book/dynamics.md, make ring-mode), on a slack tip "
              "the bending-free model's; check the state on a mesh without the rings",
              file=sys.stderr)


def _stability_table(args) -> int:
    from .stability_table import ring_flagged, stability_table

    if args.out is None:
        raise CLIError(f"{args.state} is a sweep folder: give --out TABLE.parquet")
    out = check_output(args.out, "--out", (".parquet",))
    if args.vtk is not None:
        raise CLIError("--vtk is for one state file; with a sweep folder use --vtk-dir "
                       "(the modes of every state)")
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    errors = []
    try:
        df = stability_table(args.state, out, k=args.k, branches=args.branch,
                             every=args.every, vtk_dir=args.vtk_dir, jobs=args.jobs,
                             progress=progress, errors=errors, sigma=args.sigma,
                             method=args.method, Ca=args.Ca)
    except (ValueError, FileNotFoundError) as exc:
        raise CLIError(str(exc)) from exc
    for f, why in errors:
        print(f"capscale: {f}: {why}", file=sys.stderr)
    unstable = int((~df["stable"].astype(bool)).sum()) if len(df) else 0
    print(f"{len(df)} states -> {out}: {unstable} with a growing octant mode"
          + (f"; {len(errors)} failed" if errors else ""))
    flagged = ring_flagged(df)
    _warn_ring_modes(list(zip(flagged["file"], flagged["mode_on_rings"], strict=True)))
    return EXIT_OK if not errors else 1


def _cmd_branch(args) -> int:
    from .solver.arclength import trace_branch
    from .solver.state import State

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CLIError(f"--out {out}: exists and is not a folder")
    st = State.load(args.state)
    if not st.converged:
        raise CLIError(f"{args.state}: the state did not converge ({st.reason}); "
                       "a branch starts from a steady state")
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    br = trace_branch(st, Ca_min=args.Ca_min, Ca_max=args.Ca_max,
                      direction=-1.0 if args.down else 1.0, ds=args.ds,
                      ds_min=min(args.ds_min, args.ds), ds_max=max(args.ds_max, args.ds),
                      max_points=args.max_points, max_folds=args.folds,
                      after_fold=args.after_fold, locate=not args.no_locate,
                      options=None if args.tol is None else _options(tol=args.tol),
                      verbose=args.verbose, progress=progress, witness=args.witness,
                      tangents=args.tangents)
    table = br.save(out, vtk=args.vtk)
    summary = dict(law=br.law, C=br.C, resolution=list(br.resolution.as_tuple()),
                   points=len(br.points), Ca_range=[float(table.Ca.min()), float(table.Ca.max())],
                   Lc_range=[float(table.Lc.min()), float(table.Lc.max())], stopped=br.reason,
                   folds=table.attrs["folds"], out=str(out))
    if args.json:
        print(_json(summary))
    else:
        print(f"branch {br.law} C={br.C:g}: {len(br.points)} points, Ca "
              f"{summary['Ca_range'][0]:.6g}..{summary['Ca_range'][1]:.6g}, Lc "
              f"{summary['Lc_range'][0]:.5g}..{summary['Lc_range'][1]:.5g}; stopped: "
              f"{br.reason}; -> {out}")
        for f in table.attrs["folds"]:
            print(f"  fold ({f['kind']} of Ca): Ca* = {f['Ca']:.7g} +- {f['Ca_error']:.1e}, "
                  f"nearest point Ca = {f['Ca_point']:.7g}, Lc = {f['Lc']:.5g}, "
                  f"C_xy = {f['C_xy']:.4g}")
    return EXIT_OK


def _options(**kw):
    from .solver.newton import SolverOptions
    return SolverOptions.from_mapping(kw)


def _cmd_measure(args) -> int:
    from .analysis.measure import measure

    m = measure(args.state)
    d = m.to_dict()
    if args.json:
        print(_json(d))
    else:
        for k, v in d.items():
            print(f"{k:>18s}: {v}")
    return 0


def _cmd_demo(args) -> int:
    print("capscale demo: Skalak C = 1 capsule, Ca = 0.5, resolution "
          f"{args.resolution} ('auto' or order[,nsub[,tip[,grade[,layers,ratio[,rim,"
          "rim_ratio]]]]])")
    argv = ["solve", "--law", "skalak", "--C", "1", "--Ca", "0.5",
            "--resolution", str(args.resolution)] + (["--out", args.out] if args.out else [])
    return _cmd_solve(build_parser().parse_args(argv))


def _cmd_sweep(args) -> int:
    from .sweep import read_spec, run_sweep, summary_of

    branches = read_spec(args.spec, resolution=args.resolution)
    if args.only:
        keep = set(args.only)
        branches = [b for b in branches if b.name in keep]
        if not branches:
            raise CLIError(f"--only matches no branch of {args.spec}")
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    results = run_sweep(branches, args.out, jobs=args.jobs, scheduler=args.scheduler,
                        retry_failed=args.retry_failed, progress=progress)
    for r in results:
        print(summary_of(r))
    return 0


def _cmd_table(args) -> int:
    from pathlib import Path

    from .sweep import collect

    if args.stability and not Path(args.stability).is_file():
        raise CLIError(f"--stability {args.stability}: no such table (make it with "
                       "`capscale stability STATES --out TABLE`)")
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    skipped = []
    data, fails = collect(args.states, progress=progress, skip_bad=args.skip_bad,
                          skipped=skipped)
    for f, why in skipped:
        print(f"capscale: skipped {f}: {why}", file=sys.stderr)
    if data.empty:
        raise CLIError(f"{args.states}: no steady states found")
    if args.stability:
        from .stability_table import merge_stability
        data = merge_stability(data, args.stability, args.states)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    data.to_parquet(out, index=False)
    if args.failures:
        fails.to_csv(args.failures, index=False)
    print(f"{len(data)} steady states in {data['branch'].nunique()} branches -> {out}"
          + (f"; {len(fails)} failures -> {args.failures}" if args.failures else ""))
    return 0


def _cmd_figures(args) -> int:
    from .figures import FIGURES, make_all

    if args.only:
        bad = [f for f in args.only if f not in FIGURES]
        if bad:
            raise CLIError(f"unknown figure(s) {bad}; choose from {list(FIGURES)}")
    paths = make_all(args.out, data=args.data, only=args.only)
    print(f"{len(paths)} files -> {args.out}")
    return 0


def _cmd_identify(args) -> int:
    from .analysis.identify import (ShapeModel, identify_best, plot_identification,
                                    read_experiment)
    from .dataset import load_table

    check_output(args.plot, "--plot")
    exp = read_experiment(args.csv, mu=args.mu, a=args.a, scaled=args.scaled,
                          rel_sigma=args.sigma)
    models = ShapeModel.panels(load_table(args.data))
    res = identify_best(exp, models)
    model = next(m for m in models if m.name == res.model) if res.model else models[0]
    if args.json:
        print(_json(res.to_dict()))
    else:
        print(res.summary())
    if args.plot:
        plot_identification(exp, model, res, args.plot)
        if not args.json:
            print(f"plot -> {args.plot}")
    return 0 if res.identifiable else 3


def _add_capsule(p, ca_help: str):
    """--law, --C and --Ca, shared by the commands that set up a capsule."""
    p.add_argument("--law", default="skalak", help="skalak or neo-hookean (nh)")
    p.add_argument("--C", type=_number("C", -0.5), default=1.0,
                   help="Skalak hardness C >= -0.5 (ignored for neo-Hookean)")
    p.add_argument("--Ca", type=_number("Ca", 0.0), required=True, help=ca_help)


def _add_progress(p, help_text: str | None = None):
    """--progress / --no-progress (default None: on a terminal)."""
    p.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help=help_text)
    p.add_argument("--no-progress", dest="progress", action="store_false")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="capscale", description=__doc__, epilog=EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version",
                   version=f"capscale {__version__} (numerics {NUMERICS})")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("solve", help="find a steady state")
    _add_capsule(s, "capillary number mu G a / Gs")
    s.add_argument("--resolution", default=None,
                   help="'auto' (the default: tip layers chosen from the tip curvature; "
                        "'auto:order[,resolve[,q]]' tunes it, field=value entries too, "
                        "e.g. 'auto:10,rim=2' for strips graded towards the rim of a flat "
                        "capsule), or a fixed mesh: polynomial order, or "
                        "'order,nsub[,tip[,grade[,layers,ratio[,rim,rim_ratio]]]]' "
                        "(e.g. 14,1,8; tip layers 10,1,4,1,4,0.2; and rim strips "
                        "10,1,4,1,4,0.2,2,0.25)")
    s.add_argument("--from", dest="from_state", default=None,
                   help="start from this state file (continuation)")
    s.add_argument("--tol", type=_positive_float("tol"), default=1e-6,
                   help="max |u| / (G a) at convergence (1e-13 .. 1e-2)")
    s.add_argument("--slow-newton", type=_number("slow-newton", 0.0), default=None,
                   help="once a full Newton step reduces max |u| by less than this factor, "
                        "take the Jacobian's shape derivative with the residual's quadrature "
                        "(0.5 rescues solves that stagnate at pointed ends; default: the "
                        "numerics set's, 0 = off on 0.2, 0.5 on 0.3)")
    s.add_argument("--precond-extension", type=_number("precond-extension", 0.0), default=None,
                   help="weight of the Ca E term in the Newton preconditioner (1: the elastic "
                        "Jacobian; 0 is much better for hard membranes, C >~ 100; default: "
                        "the numerics set's, 1 on 0.2, 0 on 0.3)")
    s.add_argument("--continuation", choices=("natural", "arclength"), default="natural",
                   help="how the solve follows the branch from --from: steps in Ca "
                        "(natural, the default) or pseudo-arclength steps, which pass "
                        "turning points and report a fold before the target Ca")
    s.add_argument("--out", default=None,
                   help="write the converged state (npz); a failed solve writes nothing")
    s.add_argument("--out-failed", default=None,
                   help="write the state of a failed solve here (npz), for inspection")
    s.add_argument("--vtk", default=None,
                   help="write the converged surface for ParaView (.vtu/.vtk)")
    s.add_argument("--json", action="store_true", help="print the summary as JSON")
    s.add_argument("-v", "--verbose", action="store_true", help="print Newton progress")
    _add_progress(s, "show a progress bar of the continuation (default: on a terminal)")
    s.set_defaults(func=_cmd_solve)

    e = sub.add_parser("evolve", help="time evolution dx/dt = u(x): start-up or relaxation")
    _add_capsule(e, "capillary number mu G a / Gs; 0: the flow is off (relaxation)")
    e.add_argument("--t-end", type=_positive_float("t-end"), required=True,
                   help="final time, in units 1/G (Ca > 0) or mu a/Gs (Ca = 0)")
    e.add_argument("--from", dest="from_state", default=None,
                   help="start from this state file (default: the rest sphere)")
    e.add_argument("--resolution", default=None,
                   help="as for solve; 'auto' (the default) refines the tip rings when "
                        "the tip sharpens")
    e.add_argument("--n-out", type=int, default=50, help="equally spaced outputs (50)")
    e.add_argument("--method", default="BDF",
                   help="scipy.integrate method: BDF (default), Radau, LSODA (implicit) "
                        "or RK45, RK23, DOP853 (explicit)")
    e.add_argument("--rtol", type=_positive_float("rtol"), default=1e-5,
                   help="relative tolerance of the integrator (1e-5)")
    e.add_argument("--steady-tol", type=_positive_float("steady-tol"), default=None,
                   help="stop once max|dx/dt| <= this (units G a): the time to steady state")
    e.add_argument("--out", default=None, help="time series (parquet)")
    e.add_argument("--final", default=None, help="write the last frame as a state file (npz)")
    e.add_argument("--vtk-dir", default=None,
                   help="write the frames as VTK (.vtu) with a ParaView collection frames.pvd")
    e.add_argument("--vtk-every", type=int, default=1, help="every n-th frame to VTK")
    e.add_argument("--json", action="store_true", help="print the summary as JSON")
    _add_progress(e, "show a progress bar (default: on a terminal)")
    e.set_defaults(func=_cmd_evolve)

    b = sub.add_parser("stability", help="leading eigenvalues of a steady state (octant modes)")
    b.add_argument("state", help="steady state file (npz), or a sweep folder (then --out: "
                   "one row per state)")
    b.add_argument("--k", type=int, default=6, help="eigenvalues to compute (6)")
    b.add_argument("--sigma", type=_number("sigma"), default=None,
                   help="the eigenvalues nearest this value (units Gs/(mu a)) instead of "
                        "the rightmost")
    b.add_argument("--vtk", default=None, help="write the state with its modes as point "
                   "data (mode_0 the least stable) for ParaView (.vtu/.vtk)")
    b.add_argument("--method", choices=("davidson", "arnoldi"), default="davidson",
                   help="eigen solver: Davidson preconditioned by the dense approximate "
                        "Jacobian (the default; one product per search direction) or ARPACK "
                        "(regular mode, then shift-invert with inner GMRES solves)")
    b.add_argument("--whole-surface", action="store_true",
                   help="the check without symmetry: eigenvalues on the closed surface "
                        "(eight times the unknowns: low orders), each with its symmetry "
                        "class (p_x, p_y, p_z) and rigid motions marked")
    b.add_argument("--json", action="store_true")
    b.add_argument("--out", default=None, help="with a sweep folder: the table (.parquet), "
                   "resumed if it exists")
    b.add_argument("--every", type=int, default=1, help="with a sweep folder: every n-th "
                   "state of each branch (and its last)")
    b.add_argument("--branch", nargs="+", default=None,
                   help="with a sweep folder: only these branch folders")
    b.add_argument("--Ca", nargs="+", type=_number("Ca"), default=None,
                   help="with a sweep folder: only the states at these Ca (instead of "
                        "--every)")
    b.add_argument("--vtk-dir", default=None, help="with a sweep folder: write each state "
                   "with its modes (VTK_DIR/<branch>/Ca_*.vtu)")
    b.add_argument("--jobs", type=int, default=1, help="with a sweep folder: states at once")
    _add_progress(b)
    b.set_defaults(func=_cmd_stability)

    a = sub.add_parser("branch", help="trace a branch through folds (pseudo-arclength)")
    a.add_argument("state", help="steady state to start from (npz); its mesh is kept")
    a.add_argument("--out", required=True,
                   help="folder for branch.parquet, folds.json and the points' states")
    a.add_argument("--down", action="store_true", help="start towards decreasing Ca")
    a.add_argument("--Ca-min", type=_number("Ca-min", 0.0), default=0.0,
                   help="stop below this Ca (0)")
    a.add_argument("--Ca-max", type=_positive_float("Ca-max"), default=math.inf,
                   help="stop above this Ca (none)")
    a.add_argument("--ds", type=_positive_float("ds"), default=0.05,
                   help="first step: rms change of the shape (units a) plus change of Ca")
    a.add_argument("--ds-min", type=_positive_float("ds-min"), default=1e-4,
                   help="give up when the step falls below this")
    a.add_argument("--ds-max", type=_positive_float("ds-max"), default=0.5)
    a.add_argument("--max-points", type=int, default=40, help="points of the branch (40)")
    a.add_argument("--folds", type=int, default=1, help="stop after this many folds (1)")
    a.add_argument("--after-fold", type=int, default=3,
                   help="points taken past the last fold (3)")
    a.add_argument("--no-locate", action="store_true",
                   help="do not locate folds (report the bracketing points only)")
    a.add_argument("--tol", type=_positive_float("tol"), default=None,
                   help="max |u| / (G a) of each point (1e-6)")
    a.add_argument("--witness", choices=("dense", "eigen"), default=None,
                   help="at each fold, also measure how nearly singular the Jacobian is "
                        "(dense: smallest singular value, low orders only; eigen: "
                        "|eigenvalue nearest 0|)")
    a.add_argument("--tangents", choices=("secant", "exact"), default="secant",
                   help="step directions: chords between points, folds located by "
                        "maximising Ca (secant, the default), or tangents solved with the "
                        "residual's rule, folds by the sign of dCa/ds (exact; one accurate "
                        "linear solve per point)")
    a.add_argument("--vtk", action="store_true", help="also write each point as VTK")
    a.add_argument("--json", action="store_true", help="print the summary as JSON")
    a.add_argument("-v", "--verbose", action="store_true", help="print each step")
    _add_progress(a, "show a progress bar (default: on a terminal)")
    a.set_defaults(func=_cmd_branch)

    m = sub.add_parser("measure", help="measure a steady state file")
    m.add_argument("state", help="state file (npz) written by `capscale solve --out`")
    m.add_argument("--json", action="store_true", help="print the record as JSON")
    m.set_defaults(func=_cmd_measure)

    d = sub.add_parser("demo", help="solve a small default case and print it")
    d.add_argument("--resolution", default="auto",
                   help="resolution of the demo (default auto, the solver's default)")
    d.add_argument("--out", default=None, help="write the state (npz)")
    d.set_defaults(func=_cmd_demo)

    w = sub.add_parser("sweep", help="solve branches of steady states (parallel, resumable)")
    w.add_argument("spec", help="sweep description (TOML), e.g. data/sweep.toml")
    w.add_argument("--out", required=True, help="folder for the states (one subfolder per branch)")
    w.add_argument("--jobs", type=int, default=None,
                   help="local worker processes (default: min(branches, cores))")
    w.add_argument("--scheduler", default=None,
                   help="dask.distributed scheduler address: run the branches there")
    w.add_argument("--resolution", default=None, help="override the file's resolution")
    w.add_argument("--only", nargs="+", default=None, help="run only these branch names")
    w.add_argument("--retry-failed", action="store_true",
                   help="retry Ca values recorded as failures")
    _add_progress(w)
    w.set_defaults(func=_cmd_sweep)

    t = sub.add_parser("table", help="measure the states of a sweep into one parquet table")
    t.add_argument("states", help="sweep output folder")
    t.add_argument("--out", required=True, help="parquet file to write")
    t.add_argument("--failures", default=None, help="also write the failures (CSV)")
    t.add_argument("--skip-bad", action="store_true",
                   help="leave out (and list) states that cannot be measured, instead of "
                   "stopping at the first")
    t.add_argument("--stability", default=None,
                   help="merge the growth rates of this stability table (capscale stability "
                   "STATES --out ...) by state file")
    _add_progress(t)
    t.set_defaults(func=_cmd_table)

    f = sub.add_parser("figures", help="draw the paper's figures from the dataset")
    f.add_argument("--out", default="figures", help="output folder (PNG and PDF)")
    f.add_argument("--data", default=None, help="dataset folder (default: the repository's data/)")
    f.add_argument("--only", nargs="+", default=None, help="e.g. figure1 figure9")
    f.set_defaults(func=_cmd_figures)

    i = sub.add_parser("identify", help="membrane moduli C, Gs from measured (G, Lc, Sc)")
    i.add_argument("csv", help="CSV with columns G, Lc, Sc [, sigma_Lc, sigma_Sc]; units in "
                   "the header, e.g. 'G [1/s]', 'Lc [um]' or 'Lc [a]'")
    i.add_argument("--mu", type=_positive_float("mu"), required=True,
                   help="viscosity of the suspending fluid [Pa s]")
    i.add_argument("--a", type=_positive_float("a"), required=True,
                   help="rest radius of the capsule [m]")
    i.add_argument("--scaled", action="store_true",
                   help="lengths without a unit are already divided by a")
    i.add_argument("--sigma", type=_positive_float("sigma"), default=0.01,
                   help="relative uncertainty of lengths without sigma columns (0.01)")
    i.add_argument("--plot", default=None, help="write a plot of the fit to this file (PNG/PDF)")
    i.add_argument("--data", default=None, help="dataset folder")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=_cmd_identify)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (CLIError, ValueError, OSError) as exc:  # incl. StateFileError, SweepError
        print(f"capscale: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
