"""The rightmost eigenvalues of the kinematic Jacobian at steady states whose
tip is in tension and at states whose tip has gone slack (book/limits.md,
issue 15 item 2), in three stages of accuracy, one table row per state.

    NUMBA_NUM_THREADS=1 python studies/tip_spectrum.py --parquet data/tip_spectrum.parquet \\
        data/states/skalak_C0.5/Ca_8.50000.npz data/states/skalak_C0.5/Ca_8.75000.npz

For each state (on its own mesh and quadrature rule, solver/stability.py):
1. P, the dense approximation of J without the shape derivative of the Stokes
   operator (the Davidson preconditioner): its ``--k`` rightmost eigenvalues,
   where its rightmost mode lives (the node of largest displacement, the share
   of its norm within 0.05 a of the +x tip) and the smallest node spacing;
2. the seed operator (that shape derivative on the Newton Jacobian's cheap
   rule): the ``--modes`` rightmost by the Davidson iteration to
   stability.SEED_TOL or ``--max-products``;
3. the exact central-difference products, from stage 2's Ritz vectors: the
   ``--modes`` rightmost to the relative residual ``--tol`` (against the
   largest |eigenvalue|, the iteration's own test) or ``--max-products``,
   each correction from the Jacobi-Davidson equation on the seed operator
   (``inner_products`` seed products in all; ``--plain-corrections``: from P
   alone, the earlier rows' way).
Stages 2 and 3 follow only the rightmost mode or two: the smooth modes that
come next are clustered (e.g. -5.5, -7.1, -7.6 at C = 0.5, Ca = 8.75), and
converging them costs hundreds of products that the verdict does not need.
Each stage is printed as it ends (units Gs/(mu a); divide by Ca for G) and the
state's row is rewritten after it, so a stopped run keeps its stages.  A state
whose row has the same content hash, version and settings with all the stages
asked for is skipped.  ``--until P`` stops after stage 1 (minutes a state),
``--until seed`` after stage 2 (the exact products cost 10-40 s each on four
tip rings, the seed's about 3 s).
``--vtk-dir`` writes each state with P's rightmost mode as point data.
"""
import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
from convergence_study import write   # studies/ is on the path as a script

import capscale
from capscale.analysis.measure import measure
from capscale.solver import stability as sb
from capscale.solver.laws import get_law
from capscale.solver.stokes import single_layer_matrix
from capscale.stability_table import file_hash

STAGES = ("P", "seed", "exact")
# the share of the rightmost mode's norm within this distance (units a) of the +x tip
TIP_RADIUS = 0.05


def spectrum(st, k, modes, tol, max_products, until="exact", monitor=None, inner=True):
    """Yield (stage, values so far) for the stages of the module docstring;
    ``monitor(stage, products, values, residuals)`` after each Davidson step."""
    def watch(stage):
        return None if monitor is None else (lambda n, v, r: monitor(stage, n, v, r))

    prob = sb.Problem.make(st.law, st.C, st.Ca, st.resolution, st.quadrature)
    x = np.asarray(st.x, dtype=float)
    J, kin = sb.jacobian_operator(prob, x)
    t0 = time.perf_counter()
    A = single_layer_matrix(prob.mesh, x, kin.plan)
    P = sb.DenseSpectrum.of(sb.approximate_jacobian(prob, x, kin, A))
    order = np.argsort(-P.lam.real)[:k]
    mode = np.zeros(prob.mesh.n_nodes * 3, dtype=complex)
    mode[kin.free] = P.S[:, order[0]]
    mode = mode.reshape(-1, 3) / np.abs(mode).max()
    amp = np.linalg.norm(mode, axis=1)
    near_tip = np.linalg.norm(x - [x[:, 0].max(), 0.0, 0.0], axis=1) < TIP_RADIUS
    out = dict(P=P.lam[order], P_seconds=time.perf_counter() - t0,
               P_mode_peak=x[np.argmax(amp)],
               P_mode_share_near_tip=float(np.sum(amp[near_tip] ** 2) / np.sum(amp ** 2)),
               node_spacing=float(sb.node_spacing(prob.mesh, x)), P_mode=mode)
    yield "P", out
    if until == "P":
        return
    t0 = time.perf_counter()
    seed = sb.seed_operator(prob, x, kin, A)
    vs, V0, ns, rs = sb.davidson_eigenpairs(seed.matvec, P, modes, None, sb.SEED_TOL,
                                            start=2 * modes + 4, max_products=max_products,
                                            monitor=watch("seed"))
    out.update(seed=vs, seed_products=ns, seed_residual=float(rs.max()),
               seed_seconds=time.perf_counter() - t0)
    yield "seed", out
    if until == "seed":
        return
    t0 = time.perf_counter()
    cheap = [0]
    seed_product = sb._counted(seed, lambda: cheap.__setitem__(0, cheap[0] + 1)).matvec
    v, _, n, r = sb.davidson_eigenpairs(J.matvec, P, modes, None, tol, start=2 * modes,
                                        V0=V0, max_products=max_products,
                                        monitor=watch("exact"),
                                        inner=seed_product if inner else None)
    out.update(exact=v, exact_products=n, exact_residuals=r, inner_products=cheap[0],
               exact_seconds=time.perf_counter() - t0)
    yield "exact", out


def row_of(rel, h, st, m, out, stage, settings) -> dict:
    """The table row of a state after ``stage``."""
    law = get_law(st.law)
    row = dict(file=rel, hash=h, branch=law.branch_name(st.C), law=st.law, C=float(st.C),
               Ca=float(st.Ca), resolution=st.resolution.key,
               nodes=int(st.x.shape[0]), node_spacing=out["node_spacing"],
               tau_W_x=float(m.tau_W_x), tau_min=float(m.tau_min), Lc=float(m.Lc),
               C_xy=float(m.C_xy), stage=stage, version=capscale.__version__, **settings,
               P_mode_share_near_tip=out["P_mode_share_near_tip"],
               P_mode_peak_x=float(out["P_mode_peak"][0]),
               P_mode_peak_y=float(out["P_mode_peak"][1]),
               P_mode_peak_z=float(out["P_mode_peak"][2]), P_seconds=out["P_seconds"])
    for name in STAGES[:STAGES.index(stage) + 1]:
        vals = out[name]
        row[f"{name}_re"] = [float(z.real) for z in vals]
        row[f"{name}_im"] = [float(z.imag) for z in vals]
    if "seed" in out:
        row.update(seed_products=int(out["seed_products"]), seed_residual=out["seed_residual"],
                   seed_seconds=out["seed_seconds"])
    if "exact" in out:
        row.update(exact_products=int(out["exact_products"]),
                   inner_products=int(out["inner_products"]),
                   exact_residual=float(np.max(out["exact_residuals"])),
                   exact_seconds=out["exact_seconds"])
    # the best estimate of the rightmost eigenvalue so far, and its growth rate in G
    best = np.asarray(out[stage])
    top = best[np.argmax(best.real)]
    row.update(rightmost_re=float(top.real), rightmost_im=float(top.imag),
               growth_rate_G=float(top.real / st.Ca), stable=bool(top.real < 0.0))
    return row


def show(values):
    return " ".join(f"{z.real:+.5f}{z.imag:+.4f}i" for z in values)


def done(old, rel, h, settings, stage):
    """Whether the table already has this state's row with ``stage`` done."""
    if old is None or "file" not in old:
        return False
    r = old[(old.file == rel) & (old.hash == h) & (old.version == capscale.__version__)]
    for key, val in settings.items():
        r = r[r[key] == val]
    return bool(len(r)) and STAGES.index(r.stage.iloc[0]) >= STAGES.index(stage)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("states", nargs="+", help="steady state files")
    ap.add_argument("--k", type=int, default=4, help="eigenvalues of stage 1")
    ap.add_argument("--modes", type=int, default=1, help="eigenvalues of stages 2 and 3")
    ap.add_argument("--tol", type=float, default=1e-4, help="stage 3's relative residual")
    ap.add_argument("--max-products", type=int, default=300)
    ap.add_argument("--parquet", default=None, help="the table (rows merged by file)")
    ap.add_argument("--until", choices=STAGES, default="exact", help="the last stage")
    ap.add_argument("--verbose", action="store_true",
                    help="print every Davidson step of stages 2 and 3")
    ap.add_argument("--plain-corrections", action="store_true",
                    help="stage 3's corrections from P alone (no inner solves on the seed)")
    ap.add_argument("--vtk-dir", default=None,
                    help="write each state with P's rightmost mode (P_mode_re, P_mode_im)")
    a = ap.parse_args()
    if not 1 <= a.modes <= a.k:
        ap.error("--modes must be between 1 and --k")
    settings = dict(k=a.k, modes=a.modes, tol=a.tol, max_products=a.max_products)
    out_path = Path(a.parquet) if a.parquet else None
    for f in a.states:
        path = Path(f)
        rel, h = str(path), file_hash(path)
        old = pd.read_parquet(out_path) if out_path and out_path.is_file() else None
        if done(old, rel, h, settings, a.until):
            print(f"{f}: in the table", flush=True)
            continue
        st = capscale.load(path)
        m = measure(st)
        print(f"{f}: C = {st.C:g}, Ca = {st.Ca:g}, tau_W_x = {m.tau_W_x:+.4f}, "
              f"{st.x.shape[0]} nodes", flush=True)
        def step(stage, n, values, residuals):
            print(f"    {stage} {n:4d} products: {show(values)}, residuals "
                  f"{' '.join(f'{e:.1e}' for e in residuals)}", flush=True)

        for stage, out in spectrum(st, a.k, a.modes, a.tol, a.max_products, a.until,
                                   monitor=step if a.verbose else None,
                                   inner=not a.plain_corrections):
            if stage == "P":
                print(f"  P      ({out['P_seconds']:.0f} s): {show(out['P'])}; rightmost mode "
                      f"peaks at x = {np.round(out['P_mode_peak'], 5).tolist()}, "
                      f"{out['P_mode_share_near_tip']:.3f} of it within {TIP_RADIUS} a of "
                      f"the tip; node spacing {out['node_spacing']:.2e}", flush=True)
                if a.vtk_dir:
                    vtk = Path(a.vtk_dir) / get_law(st.law).branch_name(st.C) / (path.stem + ".vtu")
                    vtk.parent.mkdir(parents=True, exist_ok=True)
                    st.to_vtk(vtk, fields=dict(P_mode_re=out["P_mode"].real,
                                               P_mode_im=out["P_mode"].imag))
            elif stage == "seed":
                print(f"  seed   ({out['seed_products']} products, {out['seed_seconds']:.0f} s, "
                      f"residual <= {out['seed_residual']:.1e}): {show(out['seed'])}",
                      flush=True)
            else:
                print(f"  exact  ({out['exact_products']} products, "
                      f"{out['inner_products']} seed products in corrections, "
                      f"{out['exact_seconds']:.0f} s, residuals "
                      f"{' '.join(f'{e:.1e}' for e in out['exact_residuals'])}): "
                      f"{show(out['exact'])}", flush=True)
            if out_path:
                write([row_of(rel, h, st, m, out, stage, settings)], out_path, append=True,
                      key=("file",))


if __name__ == "__main__":
    main()
