"""The paper's figures 1-11, and figures 12-22 beyond the paper, from capscale's own dataset.

One function per figure (``figure1`` ... ``figure11``), each taking the
steady-state table (and, for the shape figures, the dataset folder) and
returning a matplotlib Figure.  ``make_all`` writes PNG and PDF of every figure
into one folder (``make figures``); it only reads the dataset.  The only
numbers not computed by capscale are the paper's published values, drawn as
labelled reference marks (``analysis.paper``).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from .analysis import predictions as pred
from .analysis.fits import FitError, column, fit_branch
from .analysis.paper import (FIGURE3_CA, PAPER_AREA_MARKS, PAPER_FITS,
                             PAPER_MAX_CA, PAPER_TENSION_RATIO)
from .dataset import (FIGURE_BRANCHES, SOFT_BRANCHES, DatasetError, label, load_folds,
                      load_startup, load_table, select_branch, state_of)

STYLE = {("skalak", 0.1): dict(color="tab:red", marker="o"),
         ("skalak", 0.5): dict(color="tab:orange", marker="s"),
         ("skalak", 1.0): dict(color="tab:green", marker="^"),
         ("skalak", 5.0): dict(color="tab:blue", marker="D"),
         ("neo-hookean", 0.0): dict(color="k", marker="v"),
         # beyond the paper (C <= 0): open markers
         ("skalak", 0.0): dict(color="tab:purple", marker="P", mfc="none", ms=4),
         ("skalak", -0.25): dict(color="tab:brown", marker="X", mfc="none", ms=4)}
SKALAK = [b for b in FIGURE_BRANCHES if b[0] == "skalak"]




def plot_branches(ax, table, x, y, branches=FIGURE_BRANCHES, ls="-", legend=True, **kw):
    """One curve per branch (the paper's, then the C <= 0 ones, marked
    'beyond the paper' in the legend); branches missing from the table are
    skipped."""
    for law, C in branches:
        r = select_branch(table, law, C)
        if r.empty:
            continue
        st = STYLE[(law, C)]
        text = label(law, C) + (" (beyond the paper)" if (law, C) in SOFT_BRANCHES else "")
        ax.plot(column(r, x), column(r, y), ls=ls, color=st["color"], marker=st["marker"],
                mfc=st.get("mfc", st["color"]), ms=st.get("ms", 3.5), lw=1.2,
                label=text if legend else None, **kw)


def _reference_line(ax, table, law, C, quantity, exponent, lc_min, text, ca_max=np.inf,
                    **kw):
    """A heavy line y = k Lc^exponent through the branch's fit-range data
    (Lc >= lc_min, Ca <= ca_max), drawn over that range only."""
    r = select_branch(table, law, C)
    r = r[(r["Lc"] >= lc_min) & (r["Ca"] <= ca_max + 1e-12)]
    if len(r) < 2:
        return
    L = r["Lc"].to_numpy()
    k = pred.anchor(L, column(r, quantity), L**exponent)
    Lg = np.linspace(L.min(), L.max(), 50)
    ax.plot(Lg, k * Lg**exponent, lw=3.5, alpha=0.45, label=text, **kw)


def _plain_log_ticks(ax, axes="xy"):
    """Log axes labelled 2, 3, 5, 10 ... instead of 2x10^0."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    fmt = FuncFormatter(lambda v, _: f"{v:g}")
    for a in axes:
        axis = ax.xaxis if a == "x" else ax.yaxis
        if (ax.get_xscale() if a == "x" else ax.get_yscale()) != "log":
            continue
        lo, hi = ax.get_xlim() if a == "x" else ax.get_ylim()
        # a narrow range (less than a decade) gets more labelled ticks, a wide one
        # (more than three decades) only the powers of ten, so labels do not collide
        span = hi / max(lo, 1e-300)
        subs = ((1.0, 2.0, 3.0, 4.0, 5.0, 7.0) if span < 12 else (1.0, 2.0, 5.0) if span < 2e3
                else (1.0,))
        axis.set_major_locator(LogLocator(base=10, subs=subs))
        axis.set_major_formatter(fmt)
        axis.set_minor_formatter(FuncFormatter(lambda v, _: ""))


def _fit_range(ax, table, law, C, lc_min, ca_max):
    """Shade the Lc range a fit uses (Lc >= lc_min and Ca <= ca_max)."""
    r = select_branch(table, law, C)
    r = r[(r["Lc"] >= lc_min) & (r["Ca"] <= ca_max + 1e-12)]
    if len(r):
        ax.axvspan(r["Lc"].min(), r["Lc"].max(), color="0.93", zorder=0,
                   label=f"fit range ($L_c \\geq$ {lc_min:g}, Ca $\\leq$ {ca_max:g})")


def _save(fig, out: Path, name: str) -> list[Path]:
    paths = []
    for ext in ("png", "pdf"):
        p = out / f"{name}.{ext}"
        fig.savefig(p, dpi=150 if ext == "png" else None, bbox_inches="tight")
        paths.append(p)
    plt.close(fig)
    return paths


# ----------------------------------------------------------------------------
def figure1(table):
    """Fig. 1: Lc, Sc, Wc against Ca for Skalak C = 0.1, 0.5, 1, 5 (and C <= 0)."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for q, ls in (("Lc", "-"), ("Sc", "--"), ("Wc", ":")):
        plot_branches(ax, table, "Ca", q, SKALAK, ls=ls, legend=(q == "Lc"))
    ax.set_xlabel("Ca")
    ax.set_ylabel(r"$L_c$ (—), $S_c$ (- -), $W_c$ (···)")
    ax.set_title("Fig. 1: steady half-lengths")
    ax.legend(frameon=False, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=9)
    return fig


def figure2(table):
    """Fig. 2: (a) Sc, (b) Wc and (c) Sc/Wc against Lc (NH and Skalak)."""
    fig, axs = plt.subplots(1, 3, figsize=(13, 4))
    for ax, q, lab in zip(axs, ("Sc", "Wc", "S_over_W"), ("$S_c$", "$W_c$", "$S_c/W_c$"),
                          strict=True):
        plot_branches(ax, table, "Lc", q)
        ax.set_xlabel("$L_c$")
        ax.set_ylabel(lab)
    for ax, t in zip(axs, "abc", strict=True):
        ax.set_title(f"({t})")
    axs[0].legend(frameon=False)
    fig.suptitle("Fig. 2: lateral dimensions against length")
    return fig


def _draw_shape(ax, state, view=(90, -90), colorbar=None):
    """The closed surface (octant and its 7 images) coloured by the largest
    principal tension."""
    from matplotlib import cm, colors

    from .solver.geometry import IMAGES
    from .solver.surface import Reference, membrane_state

    mesh = state.mesh
    ms = membrane_state(mesh, Reference.of(mesh), state.x, state.law, state.C)
    t1 = ms["tau1"]
    norm = colors.Normalize(vmin=float(t1.min()), vmax=float(t1.max()))
    cmap = plt.get_cmap("viridis")
    for R in IMAGES:
        for e in range(mesh.n_elements):
            c = mesh.conn[e]
            P = state.x[c] * R
            ax.plot_surface(P[..., 0], P[..., 1], P[..., 2], facecolors=cmap(norm(t1[c])),
                            rstride=1, cstride=1, linewidth=0, antialiased=False, shade=False)
    ext = 1.02 * np.abs(state.x).max(axis=0)  # true proportions, tight box
    ax.set_xlim(-ext[0], ext[0])
    ax.set_ylim(-ext[1], ext[1])
    ax.set_zlim(-ext[2], ext[2])
    ax.set_box_aspect(tuple(ext))
    ax.view_init(elev=view[0], azim=view[1])
    ax.set_axis_off()
    return cm.ScalarMappable(norm=norm, cmap=cmap)


def _shape_figure(table, cases, views, title, data=None, row_labels=None):
    fig = plt.figure(figsize=(4.2 * len(cases), 3.6 * len(views)))
    k = 0
    for v in views:
        for law, C, Ca in cases:
            k += 1
            ax = fig.add_subplot(len(views), len(cases), k, projection="3d")
            try:
                st = state_of(table, law, C, Ca, path=data)
            except FileNotFoundError:
                ax.set_axis_off()
                continue
            sm = _draw_shape(ax, st, view=v)
            m = select_branch(table, law, C)
            row = m.iloc[(m["Ca"] - st.Ca).abs().argmin()]
            ax.set_title(f"C = {C:g}, Ca = {st.Ca:g}\n$L_c$ = {row['Lc']:.2f}", fontsize=9)
            fig.colorbar(sm, ax=ax, shrink=0.5, pad=0.0, label=r"$\tau_1$")
    for i, text in enumerate(row_labels or []):
        fig.text(0.01, 1 - (i + 0.5) / len(views) * 0.92 - 0.04, text, fontsize=11,
                 fontweight="bold", va="center")
    fig.suptitle(title)
    return fig


def figure3(table, data=None):
    """Fig. 3: shapes of C = 0.1, 0.5, 5 at Ca = 1, 1.2, 1.5 (Lc ~ 2.5), askew from +z."""
    cases = [("skalak", C, Ca) for C, Ca in FIGURE3_CA.items()]
    return _shape_figure(table, cases, [(60, -80)],
                         "Fig. 3: steady shapes at nearly equal length", data)


def figure4(table, data=None):
    """Fig. 4: C = 0.1, 0.5, 5 at the paper's highest steady Ca (2, 3.5, 5; our
    branches continue further, see the limits page), (a) seen from +z,
    (b) askew."""
    cases = [("skalak", C, Ca) for C, Ca in PAPER_MAX_CA.items()]
    return _shape_figure(table, cases, [(90, -90), (55, -80)],
                         "Fig. 4: steady shapes at the paper's highest Ca", data,
                         row_labels=["(a) from +z", "(b) askew"])


def figure13(table, data=None):
    """Beyond the paper: the C <= 0 capsules at the highest Ca of their
    branches, next to C = 0.1 at the Ca of the C = 0 end, (a) from +z and
    (b) askew (figure 4's views)."""
    last = {(law, C): select_branch(table, law, C)["Ca"].max() for law, C in SOFT_BRANCHES}
    cases = [(law, C, float(ca)) for (law, C), ca in last.items() if np.isfinite(ca)]
    if cases:
        cases.insert(0, ("skalak", 0.1, cases[0][2]))   # at the first soft branch's end
    else:  # no C <= 0 branch in the table: an empty frame that says so
        fig = plt.figure(figsize=(6, 2))
        fig.text(0.5, 0.5, "no C <= 0 states in the dataset", ha="center")
        return fig
    return _shape_figure(table, cases, [(90, -90), (55, -80)],
                         "Beyond the paper: C ≤ 0 capsules at the ends of their branches "
                         f"(left: C = 0.1 at the Ca of the C = {cases[1][1]:g} end)", data,
                         row_labels=["(a) from +z", "(b) askew"])


def figure5(table):
    """Fig. 5: surface area S_B/S_B0 against Lc; the paper's quoted values as marks."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    plot_branches(ax, table, "Lc", "area_ratio")
    for i, (C, L, s) in enumerate(PAPER_AREA_MARKS):
        ax.plot(L, s, "*", ms=14, mfc="none", color=STYLE[("skalak", C)]["color"],
                label="paper (§3, §5)" if i == 0 else None)
    ax.set_xlabel("$L_c$")
    ax.set_ylabel("$S_B/S_B^0$")
    ax.set_title("Fig. 5: surface area")
    ax.legend(frameon=False, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=9)
    return fig


def figure6(table):
    """Fig. 6: maximum principal tension against (a) Ca and (b) Lc."""
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    plot_branches(axs[0], table, "Ca", "tau_max")
    plot_branches(axs[1], table, "Lc", "tau_max")
    axs[0].set_xlabel("Ca")
    axs[1].set_xlabel("$L_c$")
    for ax, t in zip(axs, "ab", strict=True):
        ax.set_ylabel(r"$\tau^P_{max}$")
        ax.set_title(f"({t})")
    axs[0].legend(frameon=False)
    fig.suptitle("Fig. 6: maximum principal tension")
    return fig


def figure7(table, data=None):
    """Fig. 7: edge curvatures (a) C_xy and (b) C_xz at the tip against Lc
    (NH omitted in (b), as in the paper).  Each point carries its measured
    discretisation error (data/convergence.parquet: the dataset's state
    against a finer one, |dataset - fine|) as an error bar; errors above 1 %
    are ringed.  Points of the tip-layer runs beyond the dataset's grid
    (data/convergence_tip.parquet, policy 'auto') are drawn as stars."""
    import pandas as pd

    from .analysis.convergence import load_changes
    from .dataset import data_dir

    errs = load_changes(("C_xy", "C_xz"), data)
    tipf = data_dir(data) / "convergence_tip.parquet"
    tip = pd.read_parquet(tipf) if tipf.is_file() else pd.DataFrame()
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.6))
    plot_branches(axs[0], table, "Lc", "C_xy")
    plot_branches(axs[1], table, "Lc", "C_xz", SKALAK, legend=False)
    ringed = starred = False
    for ax, q in zip(axs, ("C_xy", "C_xz"), strict=True):
        for law, C in (FIGURE_BRANCHES if q == "C_xy" else SKALAK):
            r = select_branch(table, law, C)
            if r.empty:
                continue
            col = STYLE[(law, C)]["color"]
            if not errs.empty:
                e = errs[(errs["law"] == law) & np.isclose(errs["C"], C)]
                m = r.merge(e, on="Ca", suffixes=("", "_e"))
                if len(m):
                    ax.errorbar(m["Lc"], m[q], yerr=m[f"{q}_err"], fmt="none", ecolor=col,
                                elinewidth=1.2, capsize=3, zorder=4)
                    bad = m[m[f"{q}_rel"] > 0.01]
                    if len(bad):
                        ringed = True
                        ax.plot(bad["Lc"], bad[q], "o", ms=10, mfc="none", mec="tab:red",
                                mew=1.2, zorder=5)
            if tip.empty or r.empty:
                continue
            beyond = tip[(tip["resolution"] == "auto") & (tip["law"] == law)
                         & np.isclose(tip["C"], C) & (tip["Ca"] > r["Ca"].max() + 1e-9)]
            if len(beyond):
                starred = True
                ax.plot(beyond["Lc"], beyond[q], "*", ms=9, color=col, mec="k", mew=0.5,
                        zorder=6)
    for ax, t, q in zip(axs, "ab", (r"$\mathcal{C}_{xy}$", r"$\mathcal{C}_{xz}$"),
                        strict=True):
        ax.set_yscale("log")
        _plain_log_ticks(ax, "y")
        ax.set_xlabel("$L_c$")
        ax.set_ylabel(q)
        ax.set_title(f"({t})")
    handles, labels = axs[0].get_legend_handles_labels()
    from matplotlib.lines import Line2D
    if not errs.empty:
        handles.append(Line2D([], [], color="0.3", marker="|", ls="", ms=10))
        labels.append("error bar: |dataset − finer|")
    if ringed:
        handles.append(Line2D([], [], marker="o", ms=10, mfc="none", mec="tab:red", ls=""))
        labels.append("error > 1 %")
    if starred:
        handles.append(Line2D([], [], marker="*", ms=9, color="0.5", mec="k", mew=0.5, ls=""))
        labels.append("beyond the grid (tip-layer run)")
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), frameon=False,
               fontsize=8.5, bbox_to_anchor=(0.5, -0.02))
    fig.suptitle("Fig. 7: edge curvatures at the tip (error bars: data/convergence.parquet"
                 + ("; stars: data/convergence_tip.parquet)" if starred else ")"))
    fig.tight_layout(rect=(0, 0.06, 1, 0.95))
    return fig


def _section(state, plane_axis):
    """Closed outline of the symmetry-plane section x_plane_axis = 0 (nodes on
    that plane, mirrored into the four quadrants), as (u, v) along the other
    two axes."""
    x = state.x
    on = np.abs(x[:, plane_axis]) < 1e-12
    a, b = [k for k in range(3) if k != plane_axis]
    p = x[on][:, [a, b]]
    ang = np.arctan2(p[:, 1], p[:, 0])
    p = p[np.argsort(ang)]
    q = np.concatenate([p, p[::-1] * [-1, 1], p * [-1, -1], p[::-1] * [1, -1], p[:1]])
    return q[:, 0], q[:, 1]


def figure8(table, data=None):
    """Fig. 8: schematic of the elongation and lateral tensions tau_L, tau_W
    at the top point and the restoring normal stress f_m they produce, drawn
    on the sections of a real steady shape (C = 0.5 nearest Ca = 1.2)."""
    st = state_of(table, "skalak", 0.5, 1.2, path=data)
    r = select_branch(table, "skalak", 0.5)
    row = r.iloc[(r["Ca"] - st.Ca).abs().argmin()]
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    L, S, W = row["Lc"], row["Sc"], row["Wc"]
    # (a) seen from +y: the y = 0 section; the top point projects to the origin
    u, v = _section(st, 1)
    axs[0].plot(u, v, "k-", lw=1.5)
    kw = dict(width=0.012 * L, head_width=0.06 * L, length_includes_head=True)
    for sgn in (1, -1):
        axs[0].arrow(0, 0, sgn * 0.45 * L, 0, color="tab:red", **kw)
        axs[0].arrow(0, 0, 0, sgn * 0.75 * W, color="tab:blue", **kw)
    axs[0].text(0.47 * L, 0.05 * W, r"$\tau_L$", color="tab:red", fontsize=14)
    axs[0].text(0.04 * L, 0.8 * W, r"$\tau_W$", color="tab:blue", fontsize=14)
    axs[0].set_xlabel("x")
    axs[0].set_ylabel("z")
    axs[0].set_title("(a) seen from +y: tensions at the top point")
    # (b) the z = 0 section: the tensions along the curved membrane pull
    # the top point inwards (f_m ~ tau_L C_L + tau_W C_W, eq. 4.3)
    u, v = _section(st, 2)
    axs[1].plot(u, v, "k-", lw=1.5)
    for sgn in (1, -1):
        axs[1].arrow(0, S, sgn * 0.45 * L, 0, color="tab:red", **kw)
    axs[1].arrow(0, S + 0.9 * S, 0, -0.8 * S, color="k", **kw)
    axs[1].text(0.04 * L, 1.75 * S, r"$f_m$", fontsize=14)
    axs[1].text(0.47 * L, 1.1 * S, r"$\tau_L$", color="tab:red", fontsize=14)
    axs[1].set_xlabel("x")
    axs[1].set_ylabel("y")
    axs[1].set_title("(b) the z = 0 section: restoring normal stress")
    # frames that hold the outline, the arrows and their labels
    axs[0].set_xlim(-1.08 * L, 1.08 * L)
    axs[0].set_ylim(-1.15 * W, 1.15 * W)
    axs[1].set_xlim(-1.08 * L, 1.08 * L)
    axs[1].set_ylim(-1.3 * S, 2.2 * S)
    for ax in axs:
        ax.set_aspect("equal")
    fig.suptitle(f"Fig. 8: tensions of the scaling argument (shape: C = 0.5, Ca = {st.Ca:g}, "
                 f"$L_c$ = {L:.2f})")
    return fig


def _scaling_panels(table, C, lc_min, tension_lines, ca_lines, title):
    """Two log-log panels of one branch: (a) tau_L^y, tau_L^z and (b)
    tau_L^y/Lc, Ca against Lc, with every state drawn, the fit range shaded
    and the reference lines anchored in it."""
    ca_max = PAPER_MAX_CA.get(C, np.inf)
    fig, axs = plt.subplots(1, 2, figsize=(11.5, 4.6))
    r = select_branch(table, "skalak", C)
    L = r["Lc"].to_numpy()
    axs[0].loglog(L, r["tau_L_y"], "o-", ms=3.5, label=r"$\tau_L^y$")
    axs[0].loglog(L, r["tau_L_z"], "s-", ms=3.5, label=r"$\tau_L^z$")
    for e, text, kw in tension_lines:
        _reference_line(axs[0], table, "skalak", C, "tau_L_y", e, lc_min, text, ca_max, **kw)
    axs[1].loglog(L, column(r, "tau_L_y_over_L"), "o-", ms=3.5, label=r"$\tau_L^y/L_c$")
    axs[1].loglog(L, r["Ca"], "s-", ms=3.5, label="Ca")
    for e, text, kw in ca_lines:
        _reference_line(axs[1], table, "skalak", C, "Ca", e, lc_min, text, ca_max, **kw)
    for ax, t, yl in zip(axs, "ab", (r"tension / $G_s$", r"$\tau_L^y/L_c$ and Ca"),
                         strict=True):
        _fit_range(ax, table, "skalak", C, lc_min, ca_max)
        ax.set_xlabel("$L_c$")
        ax.set_ylabel(yl)
        ax.set_title(f"({t})")
        _plain_log_ticks(ax)
        ax.legend(frameon=False, fontsize=7.5)
    fig.suptitle(title)
    return fig


def _paper_exponent(C, quantity):
    for p in PAPER_FITS:
        if np.isclose(p["C"], C) and p["quantity"] == quantity:
            return p
    raise KeyError((C, quantity))


def _our_fit_text(table, C, quantity, lc_min):
    try:
        f = fit_branch(table, "skalak", C, quantity, lc_min, ca_max=PAPER_MAX_CA.get(C, np.inf))
        return f", ours {f.exponent:.2f} ± {f.stderr:.2f}"
    except FitError:
        return ""


def figure9(table):
    """Fig. 9: C = 0.5, tensions and Ca against Lc (log-log) with L^3.5, L^2.5."""
    C, lc = 0.5, _paper_exponent(0.5, "tau_L_y")["lc_min"]
    return _scaling_panels(
        table, C, lc,
        [(3.5, "$L^{3.5}$ (eq. 4.11)" + _our_fit_text(table, C, "tau_L_y", lc),
          dict(color="k"))],
        [(2.5, "$L^{2.5}$ (eq. 4.11)" + _our_fit_text(table, C, "Ca", lc), dict(color="k"))],
        f"Fig. 9: Skalak C = 0.5; paper $\\tau_L^y/\\tau_L^z \\approx$ "
        f"{PAPER_TENSION_RATIO[0.5]['computed']}")


def figure10(table):
    """Fig. 10: C = 5, with the paper's fitted L^3.1 and L^2.1 and the predicted
    L^3.5, L^2.5."""
    C = 5.0
    pt, pc = _paper_exponent(C, "tau_L_y"), _paper_exponent(C, "Ca")
    lc = pt["lc_min"]
    return _scaling_panels(
        table, C, lc,
        [(pt["exponent"], f"$L^{{{pt['exponent']}}}$ (paper fit 4.12)"
          + _our_fit_text(table, C, "tau_L_y", lc), dict(color="k")),
         (3.5, "$L^{3.5}$ (eq. 4.11)", dict(color="tab:purple"))],
        [(pc["exponent"], f"$L^{{{pc['exponent']}}}$ (paper fit 4.12)"
          + _our_fit_text(table, C, "Ca", lc), dict(color="k")),
         (2.5, "$L^{2.5}$ (eq. 4.11)", dict(color="tab:purple"))],
        f"Fig. 10: Skalak C = 5; paper $\\tau_L^y/\\tau_L^z \\approx$ "
        f"{PAPER_TENSION_RATIO[5.0]['computed']}")


def figure11(table):
    """Fig. 11: lamellar C = 0.1: (a) S/L and W/L^2 with L^-2 and the paper's
    fitted L^-1.85, (b) tau_L^y/L and Ca with L^2.45.  The paper's caption
    says W_c/L_c for panel (a); its fit 4.16 and the line drawn are W_c/L_c^2,
    which is what is plotted here."""
    C = 0.1
    lc = _paper_exponent(C, "Ca")["lc_min"]
    pw = _paper_exponent(C, "W_over_L2")
    ca_max = PAPER_MAX_CA.get(C, np.inf)
    fig, axs = plt.subplots(1, 2, figsize=(11.5, 4.6))
    r = select_branch(table, "skalak", C)
    L = r["Lc"].to_numpy()
    axs[0].loglog(L, column(r, "S_over_L"), "o-", ms=3.5, label="$S_c/L_c$")
    axs[0].loglog(L, column(r, "W_over_L2"), "s-", ms=3.5, label="$W_c/L_c^2$")
    _reference_line(axs[0], table, "skalak", C, "S_over_L", -2.0, lc,
                    "$L^{-2}$ (eq. 4.15)" + _our_fit_text(table, C, "S_over_L", lc), ca_max,
                    color="k")
    _reference_line(axs[0], table, "skalak", C, "W_over_L2", pw["exponent"], lc,
                    f"$L^{{{pw['exponent']}}}$ (paper fit 4.16)"
                    + _our_fit_text(table, C, "W_over_L2", lc), ca_max, color="tab:purple")
    axs[1].loglog(L, column(r, "tau_L_y_over_L"), "o-", ms=3.5, label=r"$\tau_L^y/L_c$")
    axs[1].loglog(L, r["Ca"], "s-", ms=3.5, label="Ca")
    _reference_line(axs[1], table, "skalak", C, "Ca", 2.45, lc,
                    "$L^{2.45}$ (eq. 4.18)" + _our_fit_text(table, C, "Ca", lc), ca_max,
                    color="k")
    for ax, t, yl in zip(axs, "ab", ("$S_c/L_c$ and $W_c/L_c^2$", r"$\tau_L^y/L_c$ and Ca"),
                         strict=True):
        _fit_range(ax, table, "skalak", C, lc, ca_max)
        ax.set_xlabel("$L_c$")
        ax.set_ylabel(yl)
        ax.set_title(f"({t})")
        _plain_log_ticks(ax)
        ax.legend(frameon=False, fontsize=7.5)
    fig.suptitle("Fig. 11: lamellar Skalak C = 0.1 (panel (a): $W_c/L_c^2$, which the "
                 "paper's caption calls $W_c/L_c$)")
    return fig


def figure12(table):
    """Beyond the paper: local exponents d ln y / d ln Lc along the branches
    (spline interpolants in Ca, analysis.local_exponents), with the predicted
    asymptotes (dotted), the local exponents of the exact Skalak expressions
    whose leading terms they are (dashed, spindle C = 0.5 and 5, lamellar
    C = 0.1), and the paper's fitted exponents over their ranges (bars).
    The Skalak branches only: section 4 makes no prediction for neo-Hookean."""
    from .analysis.local_exponents import LOCAL_QUANTITIES, local_exponent

    names = {"tau_L_y": r"$\tau_L^y$", "tau_L_z": r"$\tau_L^z$", "Ca": "Ca",
             "W_over_L2": "$W_c/L_c^2$", "S_over_L": "$S_c/L_c$"}
    fig, axs = plt.subplots(3, 2, figsize=(10.5, 11.5))
    axs = axs.ravel()
    Lg = np.linspace(1.3, 6.0, 300)
    exact = {}
    for C in (0.5, 5.0):
        tL, _, ca = pred.spindle_exact(Lg, C)
        exact[("tau_L_y", C)] = exact[("tau_L_z", C)] = pred.log_slope(Lg, tL)
        exact[("Ca", C)] = pred.log_slope(Lg, ca)
    tL, ca = pred.lamellar_exact(Lg, 0.1)
    exact[("tau_L_y", 0.1)] = exact[("tau_L_z", 0.1)] = pred.log_slope(Lg, tL)
    exact[("Ca", 0.1)] = pred.log_slope(Lg, ca)
    for ax, (q, preds) in zip(axs, LOCAL_QUANTITIES.items(), strict=False):
        for law, C in SKALAK:   # section 4 makes no prediction for neo-Hookean
            r = select_branch(table, law, C)
            try:
                L, k = local_exponent(r, q)
            except FitError:
                continue
            st = STYLE[(law, C)]
            ax.plot(L, k, color=st["color"], lw=1.4, label=label(law, C))
            if (q, C) in exact:
                ax.plot(Lg, exact[(q, C)], "--", color=st["color"], lw=0.9)
        for regime, (e, eq) in preds.items():
            ax.axhline(e, color="0.4", ls=":", lw=1)
            ax.text(1.02, e, f" {e:g} ({regime}, {eq})", fontsize=6.5,
                    va="bottom" if regime == "spindle" else "top", color="0.3",
                    transform=ax.get_yaxis_transform())
        for p in PAPER_FITS:
            if p["quantity"] != q:
                continue
            r = select_branch(table, p["law"], p["C"])
            r = r[(r["Lc"] >= p["lc_min"]) & (r["Ca"] <= PAPER_MAX_CA.get(p["C"], np.inf))]
            if len(r):
                ax.errorbar(r["Lc"].mean(), p["exponent"], yerr=p["stderr"],
                            xerr=[[r["Lc"].mean() - r["Lc"].min()],
                                  [r["Lc"].max() - r["Lc"].mean()]],
                            fmt="D", ms=4, capsize=2, lw=1.6, zorder=5,
                            color=STYLE[(p["law"], p["C"])]["color"], mec="k")
        ax.set_title(names[q], fontsize=10)
        ax.set_xlabel("$L_c$")
        ax.set_ylabel(r"$d\,\ln y / d\,\ln L_c$")
    ax = axs[-1]
    ax.set_axis_off()
    handles, labels = axs[0].get_legend_handles_labels()
    from matplotlib.lines import Line2D
    handles += [Line2D([], [], color="0.3", ls="--"), Line2D([], [], color="0.4", ls=":"),
                Line2D([], [], color="0.3", marker="D", ls="", mec="k")]
    labels += ["exact Skalak expression (eq. 2.4 with 4.6)", "predicted asymptote",
               "paper's fit over its range"]
    ax.legend(handles, labels, loc="center", frameon=False, fontsize=9)
    fig.suptitle("Local exponents along the branches (spline derivatives in Ca)")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return fig


# ----------------------------------------------------------------------------
# Beyond the paper: the whole hardness range (issue 14)
def _hardness_colours(Cs):
    """One colour per hardness, ordered along a colour map by rank of C (the
    hardnesses span -0.25 ... 1000, so neither C nor log C spaces them well)."""
    Cs = sorted(set(float(c) for c in Cs))
    cmap = plt.get_cmap("plasma")
    return {c: cmap(0.9 * i / max(len(Cs) - 1, 1)) for i, c in enumerate(Cs)}


def _skalak_terms(table):
    from .analysis.regimes import stress_terms

    return stress_terms(table[table["law"] == "skalak"]).sort_values(["C", "Ca"])


def figure14(table):
    """Beyond the paper: the regime map, every Skalak state on the (C, Lc)
    plane.  (a) Coloured by the share of the lateral term tau_W^y/W_c in
    eq. 4.5 (open grey marks: top point compressed, tau_W^y <= 0), with the
    measured crossings of share 1/2 (stars), the crossover lengths of eq. 4.9
    with unit prefactors (Lc = C^2) and with the fitted ones (Lc = (b C/a)^2),
    and the paper's edge C = Lc.  (b) Coloured by the tension anisotropy
    tau_W^y/tau_L^y at the top point: 1 is an isotropic, drop-like membrane."""
    from matplotlib import colors

    from .analysis.regimes import collapse_fit, share_crossover

    t = _skalak_terms(table)
    fig, axs = plt.subplots(1, 2, figsize=(14, 5.6), sharey=True)
    tense, comp = t[t["tau_W_y"] > 0], t[t["tau_W_y"] <= 0]
    Cmax = max(1000.0, t["C"].max())
    for ax, z, text in ((axs[0], tense["lateral_share"],
                         r"lateral share $\frac{\tau_W^y/W_c}{\tau_L^y/L_c + \tau_W^y/W_c}$"),
                        (axs[1], tense["tau_W_y"] / tense["tau_L_y"],
                         r"tension anisotropy $\tau_W^y/\tau_L^y$ at the top point")):
        sc = ax.scatter(tense["C"], tense["Lc"], c=z.clip(0, 1), cmap="coolwarm",
                        norm=colors.Normalize(0, 1), s=22, edgecolors="0.3", linewidths=0.3,
                        zorder=3)
        ax.scatter(comp["C"], comp["Lc"], s=22, facecolors="none", edgecolors="0.45",
                   linewidths=0.8, zorder=3, label=r"top compressed ($\tau_W^y \leq 0$)")
        fig.colorbar(sc, ax=ax, label=text, pad=0.02)
        ax.axvspan(-0.3, 0.1, color="tab:red", alpha=0.07, zorder=0)
        ax.axvspan(0.5, 1e4, color="tab:blue", alpha=0.05, zorder=0)
        for xt, lab in ((-0.07, "lamellar\n$C \\lesssim 0.1$"), (2.0, "spindle\n$C \\geq 0.5$"),
                        (200.0, "lateral\n$C \\gg L_c$")):
            ax.text(xt, 0.97, lab, transform=ax.get_xaxis_transform(), ha="center", va="top",
                    fontsize=8.5, color="0.25")
        ax.set_xscale("symlog", linthresh=0.1, linscale=0.6)
        ax.set_yscale("log")
        ax.set_xlim(-0.3, 1.5 * Cmax)
        ax.set_xlabel("C (symmetric log scale: linear below 0.1)")
    ax = axs[0]
    x = share_crossover(table)
    if len(x):
        ax.plot(x["C"], x["Lc"], "*", color="k", ms=11, mfc="gold", zorder=4,
                label="measured share = 1/2")
    Cg = np.geomspace(0.5, Cmax, 200)
    ax.plot(Cg, Cg**2, "k--", lw=1, label=r"$L_c = C^2$ (eq. 4.9, unit prefactors)")
    ax.plot(Cg, Cg, "k:", lw=1, label=r"$L_c = C$ (the paper's $C \gg L_c/a$)")
    try:
        f = collapse_fit(table)
        ax.plot(Cg, (f.b * Cg / f.a) ** 2, "-", color="0.35", lw=1.2,
                label=f"$L_c = (bC/a)^2$, eq. 4.9 fitted (a = {f.a:.3g}, b = {f.b:.3g})")
    except ValueError:
        pass
    ax.set_ylim(0.95, 1.15 * t["Lc"].max())
    ax.set_ylabel("$L_c$")
    _plain_log_ticks(ax, "y")
    ax.legend(fontsize=7.5, frameon=False, loc="upper center", ncol=2,
              bbox_to_anchor=(0.5, -0.12))
    ax.set_title("(a) the two terms of eq. 4.5", fontsize=10)
    axs[1].set_title("(b) how isotropic the tension is", fontsize=10)
    fig.suptitle("Beyond the paper: the regime map")
    return fig


def figure15(table):
    """Beyond the paper: does one formula serve every hardness?  (a) Ca over
    L_c^2.5 + C L_c^2 (eq. 4.9, unit prefactors) and (b) Ca over the fitted
    a L_c^2.5 + b C L_c^2 (two prefactors, least squares over every Skalak
    state with C >= 0.5 and L_c >= 1.5), against L_c, one curve per C."""
    from .analysis.regimes import collapse_fit

    t = _skalak_terms(table)
    cols = _hardness_colours(t["C"])
    try:
        f = collapse_fit(table)
    except ValueError:
        f = None
    fig, axs = plt.subplots(1, 2, figsize=(12, 4.6))
    for C, r in t.groupby("C"):
        L, Ca = r["Lc"].to_numpy(), r["Ca"].to_numpy()
        kw = dict(color=cols[float(C)], marker="o", ms=2.5, lw=1.1, label=f"C = {C:g}")
        axs[0].plot(L, Ca / (L**2.5 + C * L**2), **kw)
        if f is not None:
            axs[1].plot(L, Ca / f.predict(L, C), **kw)
    axs[0].set_ylabel(r"Ca / ($L_c^{2.5} + C L_c^2$)")
    axs[0].set_yscale("log")
    if f is not None:
        axs[1].axhline(1, color="k", lw=0.8)
        axs[1].axhspan(0.9, 1.1, color="0.9", zorder=0, label="±10 %")
        axs[1].axvline(f.min_Lc, color="0.5", ls=":", lw=1)
        axs[1].set_ylabel(r"Ca / ($a L_c^{2.5} + b\,C L_c^2$)")
        axs[1].set_ylim(0, 2)
        axs[1].set_title(f"fitted over C = {f.hardness[0]:g}–{f.hardness[1]:g}, "
                         f"$L_c \\geq$ {f.min_Lc:g}: a = {f.a:.3f} ± {f.a_se:.3f}, "
                         f"b = {f.b:.3f} ± {f.b_se:.3f}; rms {100 * f.rms_relative:.0f} %",
                         fontsize=9)
    for ax in axs:
        ax.set_xlabel("$L_c$")
        ax.set_xscale("log")
        _plain_log_ticks(ax, "x")
    axs[1].legend(fontsize=7, frameon=False, ncol=2)
    axs[0].set_title("(a) eq. 4.9 with unit prefactors", fontsize=9)
    fig.suptitle("Beyond the paper: eq. 4.9 across the hardness range")
    fig.tight_layout()
    return fig


HARD_MIN_C = 10.0   # the branches of the hardness figures 16 and 17


def figure16(table):
    """Beyond the paper: the hard capsules (C >= 10) against eqs. 4.8 and 4.9:
    (a) tau_W^y / C and (b) Ca / C against L_c, with the slopes of the
    leading terms C L_c^1.5 and C L_c^2; (c) their local exponents
    (analysis.local_exponents) with those asymptotes; (d) tau_L^y over both
    terms of eq. 4.7, L_c^3.5 + C L_c^1.5."""
    from .analysis.local_exponents import local_exponent

    t = _skalak_terms(table)
    hard = t[t["C"] >= HARD_MIN_C]
    cols = _hardness_colours(hard["C"])
    fig, axs = plt.subplots(2, 2, figsize=(12, 8.5))
    (a, b), (c, d) = axs
    for C, r in hard.groupby("C"):
        L = r["Lc"].to_numpy()
        kw = dict(color=cols[float(C)], marker="o", ms=3, lw=1.2, label=f"C = {C:g}")
        a.plot(L, r["tau_W_y"] / C, **kw)
        b.plot(L, r["Ca"] / C, **kw)
        d.plot(L, r["tau_L_y"] / (L**3.5 + C * L**1.5), **kw)
        for q, ls in (("tau_W_y", "-"), ("Ca", "--")):
            try:
                Lq, k = local_exponent(r, q)
            except FitError:
                continue
            c.plot(Lq, k, ls=ls, color=cols[float(C)], lw=1.3)
    if len(hard):
        top = hard[hard["Lc"] == hard["Lc"].max()].iloc[0]
        Lg = np.geomspace(hard["Lc"].min(), top["Lc"], 50)
        for ax, q, e, eq in ((a, "tau_W_y", 1.5, "4.8"), (b, "Ca", 2.0, "4.9")):
            k = top[q] / top["C"] / top["Lc"] ** e
            ax.plot(Lg, k * Lg**e, "k:", lw=1.2, label=f"$\\propto L_c^{{{e:g}}}$ (eq. {eq})")
        for e, text in ((1.5, r"$\tau_W^y$: 1.5 (eq. 4.8)"), (2.0, "Ca: 2 (eq. 4.9)")):
            c.axhline(e, color="0.4", ls=":", lw=1)
            c.text(1.01, e, " " + text, transform=c.get_yaxis_transform(), fontsize=7.5,
                   va="center")
        c.set_ylim(0, 8)
    else:
        for ax in axs.ravel():
            ax.text(0.5, 0.5, f"no branch with C >= {HARD_MIN_C:g} in the dataset",
                    transform=ax.transAxes, ha="center")
    a.set_ylabel(r"$\tau_W^y / C$")
    b.set_ylabel("Ca / C")
    c.set_ylabel(r"$d\,\ln y / d\,\ln L_c$ (—: $\tau_W^y$, - -: Ca)")
    d.set_ylabel(r"$\tau_L^y$ / ($L_c^{3.5} + C L_c^{1.5}$)")
    for ax in (a, b, d):
        ax.set_yscale("log")
    for ax, tag in zip(axs.ravel(), "abcd", strict=True):
        ax.set_xscale("log")
        ax.set_xlabel("$L_c$")
        _plain_log_ticks(ax, "x")
        ax.set_title(f"({tag})", fontsize=9, loc="left")
        if tag != "c":
            ax.legend(fontsize=7.5, frameon=False)
    fig.suptitle("Beyond the paper: hard capsules against eqs. 4.7-4.9 "
                 "(asymptotes for $L_c \\gg a$)")
    fig.tight_layout()
    return fig


def figure17(table, data=None):
    """Beyond the paper: the hard capsules (C >= 10) at the highest Ca of
    their branches, (a) from +z and (b) askew (figure 4's views)."""
    hard = table[(table["law"] == "skalak") & (table["C"] >= HARD_MIN_C)]
    cases = [("skalak", float(C), float(r["Ca"].max())) for C, r in hard.groupby("C")]
    if not cases:
        return _no_data(f"no branch with C >= {HARD_MIN_C:g} in the dataset")
    return _shape_figure(table, cases, [(90, -90), (55, -80)],
                         "Beyond the paper: hard capsules at the ends of their branches", data,
                         row_labels=["(a) from +z", "(b) askew"])


def _no_data(text):
    fig = plt.figure(figsize=(6, 2))
    fig.text(0.5, 0.5, text, ha="center", wrap=True)
    return fig


def _startup_cases(data):
    """The start-up study's cases (by branch, then Ca) and series, or None."""
    try:
        cases, series = load_startup(data)
    except DatasetError:
        return None, None
    return cases.sort_values(["law", "C", "Ca"]).reset_index(drop=True), series


def _style(law, C):
    """A branch's colour and marker (grey circles for a branch STYLE lacks)."""
    return STYLE.get((law, float(C)), dict(color="0.3", marker="o"))


def _case_style(cases, i):
    """Colour of the case's branch, and its line style by the rank of its Ca
    on the branch (solid, dashed, dash-dot, dotted)."""
    r = cases.iloc[i]
    st = _style(r["law"], r["C"])
    same = cases[(cases["law"] == r["law"]) & np.isclose(cases["C"], r["C"])]
    rank = int((same["Ca"] < r["Ca"]).sum())
    ls = ["-", "--", "-.", ":"][rank % 4]
    return st, ls


def figure18(table, data=None):
    """Beyond the paper: start-up from rest (studies/startup.py).  (a) The
    deformation D(t) over its steady value; (b) the speed max|dx/dt| of the
    membrane, with the decay exp(Re(lambda) G t) of the rightmost eigenvalue
    of each steady state drawn over its tail (dotted, black)."""
    cases, series = _startup_cases(data)
    if cases is None:
        return _no_data("no start-up study in the dataset (make startup)")
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, r in cases.iterrows():
        s = series[(series["law"] == r["law"]) & np.isclose(series["C"], r["C"])
                   & np.isclose(series["Ca"], r["Ca"])].sort_values("Gt")
        st, ls = _case_style(cases, i)
        text = f"{label(r['law'], r['C'])}, Ca = {r['Ca']:g}"
        gt, res = s["Gt"].to_numpy(), s["residual"].to_numpy()
        a.plot(gt[1:], s["D"].to_numpy()[1:] / r["D"], ls=ls, color=st["color"], lw=1.3,
               label=text)
        b.semilogy(gt[1:], res[1:], ls=ls, color=st["color"], lw=1.3)
        # the eigenvalue's decay over the tail window, anchored at its first point
        win = (res <= r["tail_hi"]) & (res >= r["tail_lo"]) & (gt > 0)
        if win.any():
            j = np.nonzero(win)[0][0]
            g = np.linspace(gt[j], gt[win].max(), 20)
            b.semilogy(g, res[j] * np.exp(r["lambda_re"] * (g - gt[j])), ":", color="k",
                       lw=1.6)
    a.axhline(1.0, color="0.6", lw=0.8)
    a.set_xscale("log")
    a.set_xlabel("$G t$")
    a.set_ylabel("$D(t) / D$ (steady)")
    a.set_title("(a) deformation during start-up")
    a.legend(fontsize=7, ncol=2)
    b.set_xscale("log")
    b.set_xlabel("$G t$")
    b.set_ylabel(r"max$|dx/dt|$ / $(G a)$")
    b.set_title(r"(b) approach; dotted: $e^{\mathrm{Re}\,\lambda\, G t}$ of the steady state")
    for ax in (a, b):
        _plain_log_ticks(ax, "x")
    order = cases["resolution"].iloc[0]
    fig.suptitle(f"Beyond the paper: start-up from the rest sphere (mesh {order}, "
                 r"evolve until max|dx/dt| $\leq$ 1e-7 G a)", fontsize=10)
    fig.tight_layout()
    return fig


def figure19(table, data=None):
    """Beyond the paper: (a) the time a start-up takes to bring D within 1 %
    (filled) and 0.1 % (open) of its steady value, against Ca; (b) the decay
    rate of the last approach (open) and -Re(lambda) of the rightmost
    eigenvalue of the steady state (filled), in units G."""
    cases, _ = _startup_cases(data)
    if cases is None:
        return _no_data("no start-up study in the dataset (make startup)")
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    for (law, C), r in cases.groupby(["law", "C"], sort=False):
        st = _style(law, C)
        kw = dict(color=st["color"], marker=st["marker"])
        a.plot(r["Ca"], r["t_1pct"], ls="-", label=label(law, C), **kw)
        a.plot(r["Ca"], r["t_01pct"], ls=":", mfc="none", **kw)
        b.plot(r["Ca"], -r["lambda_re"], ls="-", label=label(law, C), **kw)
        b.plot(r["Ca"], r["tail_rate"], ls="none", mfc="none", ms=10, **kw)
        open_ = ~r["steady"].astype(bool)
        if open_.any():
            a.plot(r["Ca"][open_], r["Gt_end"][open_], ls="none", marker="^", color="k",
                   mfc="none", ms=9)
    for ax in (a, b):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("Ca")
        _plain_log_ticks(ax)
    a.set_ylabel("$G t$ to within 1 % (filled) and 0.1 % (open) of D")
    a.set_title("(a) time to steady state")
    a.legend(fontsize=8)
    b.set_ylabel("rate / $G$")
    b.set_title(r"(b) $-\mathrm{Re}\,\lambda$ (filled) and decay of the tail (open)")
    fig.suptitle("Beyond the paper: how fast the steady states are reached", fontsize=10)
    fig.tight_layout()
    return fig


FOLD_STYLES = ["-", "--", ":", "-."]


def _traced_branches(ax, folds, points, q, digits=None, lines=False):
    """Each mesh's arclength branch of the fold study (q against Ca, in the
    order traced) with its fold: a ring at (Ca*, q at the point nearest it),
    labelled with Ca* to ``digits`` (no label without), or with ``lines`` a
    vertical line at Ca* (for an inset)."""
    for i, (_, f) in enumerate(folds.iterrows()):
        b = points[points["resolution"] == f["resolution"]].sort_values("s")
        label = (f"arclength, mesh {f['resolution']}: $Ca^*$ = {f['Ca_star']:.{digits}f}"
                 if digits else None)
        ax.plot(b["Ca"], b[q], FOLD_STYLES[i % 4], marker=".", color=f"C{i}",
                lw=1.2 if lines else 1.3, label=label)
        if lines:
            ax.axvline(f["Ca_star"], color=f"C{i}", lw=0.6)
        else:
            ax.plot([f["Ca_star"]], [f[q]], "o", mfc="none", color=f"C{i}", ms=9)


def figure20(table, data=None):
    """Beyond the paper: the neo-Hookean branch through its fold
    (studies/folds.py, pseudo-arclength continuation): (a) L_c and (b) the tip
    curvature C_xy against Ca, the dataset's states (markers) and the traced
    branch on each mesh (lines), its fold Ca* marked."""
    try:
        folds, points = load_folds(data, "neo-hookean")
    except DatasetError:
        return _no_data("no fold study of the neo-Hookean branch in the dataset (make folds)")
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    r = select_branch(table, "neo-hookean", 0.0)
    for ax, q, name in ((axs[0], "Lc", "$L_c$"), (axs[1], "C_xy", r"$\mathcal{C}_{xy}$")):
        ax.plot(r["Ca"], r[q], "v", color="k", ms=5, label="dataset (natural continuation)")
        _traced_branches(ax, folds, points, q, digits=5)
        ax.set_xlabel("Ca")
        ax.set_ylabel(name)
    # the turning point, enlarged
    ins = axs[0].inset_axes([0.1, 0.31, 0.4, 0.3])
    _traced_branches(ins, folds, points, "Lc", lines=True)
    star = folds["Ca_star"].max()
    ins.set_xlim(star - 0.008, star + 0.001)
    ins.set_ylim(3.0, points["Lc"].max() * 1.02)
    ins.tick_params(labelsize=6)
    axs[1].set_yscale("log")
    axs[0].legend(fontsize=7, loc="upper left")
    axs[0].set_title("(a) length: the branch turns back at $Ca^*$")
    axs[1].set_title("(b) tip curvature on both sides of the fold")
    fig.suptitle("Beyond the paper: the neo-Hookean branch through its fold", fontsize=10)
    fig.tight_layout()
    return fig


def figure23(table, data=None):
    """Beyond the paper: where the C = -0.25 branch ends (make folds-soft,
    pseudo-arclength continuation from the dataset's Ca = 0.011 state on three
    meshes): (a) Ca along the arclength s, with where natural continuation
    stopped (data/branch_ends.parquet); (b) L_c against Ca near the fold, with
    the dataset's and the natural continuation's states; (c) the tip curvature
    C_xy along s."""
    import pandas as pd

    from .dataset import data_dir

    try:
        folds, points = load_folds(data, "skalak", -0.25)
    except DatasetError:
        return _no_data("no fold study of C = -0.25 in the dataset (make folds-soft)")
    folds = folds.sort_values("order").reset_index(drop=True)
    ends = data_dir(data) / "branch_ends.parquet"
    E = (pd.read_parquet(ends) if ends.is_file()
         else pd.DataFrame(columns=["branch", "kind", "resolution", "Ca", "Lc"]))
    E = E[E["branch"] == "skalak_C-0.25"]
    r = select_branch(table, "skalak", -0.25)
    star = float(folds["Ca_star"].max())
    fig, axs = plt.subplots(1, 3, figsize=(14, 4.2))
    for i, (_, f) in enumerate(folds.iterrows()):
        b = points[points["resolution"] == f["resolution"]].sort_values("s")
        style = dict(ls=FOLD_STYLES[i % 4], marker=".", color=f"C{i}", lw=1.3)
        axs[0].plot(b["s"], b["Ca"], label=f"order {f['order']}: $Ca^*$ = {f['Ca_star']:.6f}",
                    **style)
        axs[1].plot(b["Ca"], b["Lc"], **style)
        axs[1].plot([f["Ca_star"]], [f["Lc"]], "o", mfc="none", color=f"C{i}", ms=9)
        axs[2].plot(b["s"], b["C_xy"], **style)
    for j, (_, e) in enumerate(E[E["kind"] == "end"].iterrows()):
        axs[0].axhline(e["Ca"], color="0.5", lw=0.8, ls=("--", ":")[j % 2],
                       label=f"natural continuation stopped ({e['resolution']})")
    near = r[r["Ca"] > 0.94 * star]
    axs[1].plot(near["Ca"], near["Lc"], "v", color="k", ms=6, label="dataset")
    for j, (res, g) in enumerate(E[E["kind"] == "state"].groupby("resolution")):
        axs[1].plot(g["Ca"], g["Lc"], "x", color="0.45", ms=6, mew=1.0 + 0.6 * j,
                    label=f"natural continuation, {res}")
    axs[1].set_xlim(0.95 * star, 1.003 * star)
    axs[0].set_ylim(0.96 * star, 1.004 * star)
    axs[2].set_yscale("symlog", linthresh=2)
    axs[0].set_xlabel("arclength s")
    axs[0].set_ylabel("Ca")
    axs[1].set_xlabel("Ca")
    axs[1].set_ylabel("$L_c$")
    axs[2].set_xlabel("arclength s")
    axs[2].set_ylabel(r"$\mathcal{C}_{xy}$ (tip)")
    axs[0].legend(fontsize=7, loc="lower right")
    axs[1].legend(fontsize=7, loc="upper left")
    axs[0].set_title("(a) $Ca$ passes through a maximum")
    axs[1].set_title("(b) length near the fold")
    axs[2].set_title("(c) the tip: mesh-dependent past $Ca^*$")
    fig.suptitle("Beyond the paper: where the C = -0.25 branch ends", fontsize=10)
    fig.tight_layout()
    return fig


def figure21(table, data=None):
    """Beyond the paper: how the edge curvatures are measured.  (a) The line
    curvature along the y = 0 section from the tip of the sharpest C = 0.5
    state in the dataset, element by element, with the node value at the tip
    (the spectral second derivative at the element corner) and the even fit
    over a quarter radius (analysis.measure.edge_curvature).  (b) How much each
    estimator moves when a state is re-solved finer (data/edge_curvature.parquet,
    studies/edge_curvature.py)."""
    import pandas as pd

    from .analysis.measure import EDGE_WINDOW, edge_curvature, section_curvature, section_profile
    from .dataset import data_dir

    fig, axs = plt.subplots(1, 2, figsize=(12, 4.4))
    r = select_branch(table, "skalak", 0.5)
    ax = axs[0]
    if r.empty:
        ax.text(0.5, 0.5, "no C = 0.5 states", ha="center", transform=ax.transAxes)
    else:
        st = state_of(table, "skalak", 0.5, float(r["Ca"].max()), data)
        tip = st.mesh.node_of("tip")
        s, k, ends = section_profile(st.mesh, st.x, tip, 1)
        fit, node = edge_curvature(st.mesh, st.x, tip, 1), section_curvature(st.mesh, st.x, tip, 1)
        first = s[1]
        ax.semilogx(np.maximum(s, first / 3), k, ".-", ms=2.5, lw=0.8, color="0.25",
                    label="curvature of each element's interpolant")
        for e in ends[:-1]:
            ax.axvline(e, color="0.85", lw=0.8, zorder=0)
        ax.plot([first / 3], [node], "v", ms=9, color="tab:red",
                label=f"node value (the tip, s = 0): {node:.4g}")
        ax.hlines(fit, first / 3, EDGE_WINDOW / fit, color="tab:blue", lw=2.5,
                  label=f"even fit over a quarter radius: {fit:.4g}")
        ax.set_xlim(first / 4, ends[min(3, len(ends) - 1)])
        ax.set_xlabel("arc length from the tip along the y = 0 section")
        ax.set_ylabel("line curvature")
        ax.set_title(f"(a) C = 0.5, Ca = {st.Ca:g}: $\\mathcal{{C}}_{{xz}}$ at the tip "
                     "(grey lines: element edges)", fontsize=10)
        ax.legend(frameon=False, fontsize=8.5, loc="lower left")
    ax = axs[1]
    f = data_dir(data) / "edge_curvature.parquet"
    if not f.is_file():
        ax.text(0.5, 0.5, "no estimator study in this dataset\n(make edge-curvature)",
                ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
    else:
        t = pd.read_parquet(f)
        lo = 1e-8
        for q, mk in (("C_xy", "o"), ("C_xz", "s"), ("C_yz", "^")):
            g = t[t["quantity"] == q]
            ax.loglog(g["node_change"].clip(lower=lo), g["fit_change"].clip(lower=lo), mk,
                      ms=4, mfc="none", label=f"{q} ({len(g)} states)")
        ax.plot([lo, 1], [lo, 1], color="0.6", lw=0.8, label="equal change")
        ax.axhline(1e-2, color="0.6", lw=0.8, ls="--")
        ax.axvline(1e-2, color="0.6", lw=0.8, ls="--")
        ax.set_xlabel("node value: |dataset / finer − 1|")
        ax.set_ylabel("even fit: |dataset / finer − 1|")
        ax.set_title("(b) change on re-solving finer (dashed: 1 %)", fontsize=10)
        ax.legend(frameon=False, fontsize=8.5, loc="upper left")
    fig.suptitle("Beyond the paper: the edge curvature at the tip, two estimators")
    fig.tight_layout()
    return fig


def figure22(table, data=None):
    """Beyond the paper: the linear stability of the steady states along each
    branch (data/stability.parquet, `make stability`; octant-symmetric modes
    only): (a) the growth rate of the least stable mode in units of G against
    Ca, (b) its decay rate against L_c on log axes.  Rows made on an older
    numerics set and not yet redone (data/numerics-<set>/stability.parquet)
    are open markers."""
    from .dataset import load_stability
    from .solver.numerics import DEFAULT_NUMERICS

    S = load_stability(data)
    if not len(S):
        return _no_data("no stability table in the dataset (make stability)")
    S = S.assign(older=S["numerics"] != DEFAULT_NUMERICS)
    if table is not None and len(table):
        S = S.merge(table[["law", "C", "Ca", "Lc"]], on=["law", "C", "Ca"], how="left")
    else:
        S = S.assign(Lc=np.nan)
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    # the branches of no figure of the paper (C = 0.25 ... 1000): small markers, coloured by C
    others = sorted(b for b in S.groupby(["law", "C"]).groups if b not in STYLE)
    shades = dict(zip(others, plt.cm.viridis(np.linspace(0.0, 0.9, max(len(others), 1))),
                      strict=False))
    for (law, C), g in S.groupby(["law", "C"], sort=True):
        st = STYLE.get((law, C), dict(color=shades.get((law, C), "0.4"), marker="."))
        g = g.sort_values("Ca")
        for older, h in g.groupby("older"):
            kw = dict(color=st["color"], marker=st["marker"], ms=5,
                      mfc="none" if older else st["color"], ls="-" if not older else ":")
            text = label(law, C) + (" (older numerics)" if older else "")
            axs[0].plot(h["Ca"], h["growth_rate_G"], label=text, **kw)
            decay = h[h["growth_rate_G"] < 0]
            axs[1].plot(decay["Lc"], -decay["growth_rate_G"], **kw)
            grow = h[h["growth_rate_G"] >= 0]
            if len(grow):
                axs[1].plot(grow["Lc"], grow["growth_rate_G"], "x", color="tab:red", ms=8,
                            label="growing (rate shown)")
    axs[0].axhline(0.0, color="0.5", lw=0.8)
    axs[0].set_xscale("log")
    # linear within +-0.1 G, logarithmic beyond: the compressed C <= 0 states grow at ~100 G
    axs[0].set_yscale("symlog", linthresh=0.1)
    axs[0].set_ylim(top=max(1.0, 3 * S["growth_rate_G"].max()))
    axs[0].set_xlabel("Ca")
    axs[0].set_ylabel("growth rate of the least stable mode / G")
    axs[0].set_title("(a) below 0: stable within the octant symmetry", fontsize=10)
    _plain_log_ticks(axs[0], "x")
    axs[0].legend(fontsize=7, frameon=False, ncol=2 if others else 1, loc="center left")
    axs[1].set_xscale("log")
    axs[1].set_yscale("log")
    axs[1].set_xlabel("$L_c$")
    axs[1].set_ylabel("decay rate of the least stable mode / G")
    axs[1].set_title("(b) the relaxation slows as the capsule elongates", fontsize=10)
    _plain_log_ticks(axs[1])
    handles, texts = axs[1].get_legend_handles_labels()
    if handles:     # one entry for the growing states, whichever branch has them
        axs[1].legend(handles[:1], texts[:1], fontsize=7.5, frameon=False)
    fig.suptitle("Beyond the paper: stability of the steady states along the branches",
                 fontsize=10)
    fig.tight_layout()
    return fig


FIGURES = {f"figure{k}": f for k, f in enumerate(
    [figure1, figure2, figure3, figure4, figure5, figure6, figure7, figure8, figure9,
     figure10, figure11, figure12, figure13, figure14, figure15, figure16, figure17,
     figure18, figure19, figure20, figure21, figure22, figure23],
    start=1)}
PAPER_FIGURES = [f"figure{k}" for k in range(1, 12)]   # figures 12-23 are beyond the paper
NEEDS_STATES = {"figure3", "figure4", "figure7", "figure8", "figure13",
                "figure17", "figure18", "figure19", "figure20", "figure21",
                "figure22", "figure23"}   # also read data/


def make_all(out="figures", data=None, only=None) -> list[Path]:
    """Write every figure (PNG and PDF) from the dataset into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = load_table(data)
    paths = []
    for name, fn in FIGURES.items():
        if only and name not in only:
            continue
        fig = fn(table, data=data) if name in NEEDS_STATES else fn(table)
        paths += _save(fig, out, name)
    return paths
