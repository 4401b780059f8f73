"""Sliding and mobilised friction of the contacts during the isotropic confinement, against p.

Left: the sliding fraction (|f_t| = μ f_n) along each recorded confinement from the compressed
state (lines), and at the end of every triaxial product's confinement (markers, the shear's
first record: every seed and pressure). Right: the mean mobilised friction m = |f_t|/(μ f_n)
(solid) and the fraction of contacts with m ≥ 0.9 (dashed) along the recorded paths. Beside
them the EMT's consolidation at the packings' ε (dotted: the affine solver's values, the same
at every p; its first-sliding pressure p₁ is ∞ below ε* = 0.371, docs/emt.md §4).

    python -m postprocess.figures.fig_sliding [--table docs/figures/fig_sliding.csv]
    python -m postprocess.figures.fig_sliding RUN.h5 ... --export docs/figures/fig_sliding.csv

The table (:data:`postprocess.contract.tables.SLIDING_TABLE`) is :func:`postprocess.mobilisation.table`'s.
"""
from __future__ import annotations

import os
import sys

import numpy as np
from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

from postprocess import mobilisation as MOB
from postprocess.figures import style
from postprocess.figures.cli import MissingInput, parser, run_main

TABLE = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                     "docs", "figures", "fig_sliding.csv")


def make_figure(rows):
    """The two panels from the table's rows (gids: ``path-<packing>-s<seed>-P<kPa>``,
    ``confined-<packing>``, ``emt-<packing>``, ``mob-…``, ``above090-…``).

    Colour is the packing (blue anisotropic, red isotropic, named by the end-of-confinement
    markers' entries); line width the confinement path (thin: a step to P, thick: a slow ramp);
    in the right panel line style the quantity. Each legend has ≤ 6 entries, drawn in grey where
    it names a style shared by both packings.
    """
    if not rows:
        raise MissingInput("empty sliding table")
    fig, (ax, axm) = style.figure(width=style.DOUBLE_WIDTH, aspect=0.4, ncols=2)
    h_left, h_right = draw_paths(ax, axm, rows)
    draw_ends_and_emt(ax, axm, rows, h_left, h_right)
    finish(fig, ax, axm, h_left, h_right)
    return fig


def draw_paths(ax, axm, rows):
    """The recorded confinement paths (sliding fraction left, mobilisation right) and their
    legend entries; returns the entries ``(left, right)``."""
    paths = {}
    for r in rows:
        if r["source"] == "confinement":
            paths.setdefault((r["packing"], r["seed"], r["P_Pa"], r["confine_ramp_steps"]), []).append(r)
    ramps = sorted({k[3] for k in paths if k[3] > 0})
    seeds = sorted({k[1] for k in paths})
    how = {0: "a step to P"} | {rp: f"a ramp over {rp} steps" for rp in ramps}
    # the slow ramps (a quasi-static path in p) drawn over the steps to P (p jumps, the packing settles)
    for (pk, seed, P, ramp), rr in sorted(paths.items(), key=lambda kv: (kv[0][3] > 0, kv[0])):
        st = style.packing_style(pk)
        p = style.kpa([x["p_Pa"] for x in rr])
        lw, alpha = (1.4, 1.0) if ramp else (0.5, 0.45)
        tag = f"{pk}-s{seed}-P{P / 1e3:g}" + (f"-r{ramp}" if ramp else "")
        ax.plot(p, [x["sliding_fraction"] for x in rr], "-", color=st["color"], lw=lw, alpha=alpha, gid=f"path-{tag}")
        if not ramp and ramps:
            continue      # the mobilisation of a step to P is a transient at p ≈ P: the ramps show the path
        axm.plot(p, [x["mobilisation_mean"] for x in rr], "-", color=st["color"], lw=lw, alpha=alpha, gid=f"mob-{tag}")
        axm.plot(p, [x["mobilisation_above_090"] for x in rr], "--", color=st["color"], lw=lw, alpha=alpha,
                 gid=f"above090-{tag}")
    h_left, h_right = [], []
    for ramp in sorted({k[3] for k in paths}):
        lw, alpha = (1.4, 1.0) if ramp else (0.5, 0.45)
        h_left.append(ax.plot([], [], "-", color="0.35", lw=lw, alpha=alpha,
                              label=f"confinement path, {how[ramp]} (seed{'s' if len(seeds) > 1 else ''} "
                                    f"{', '.join(map(str, seeds))})")[0])
    mob_how = how[ramps[-1]] if ramps else how[0]
    h_right.append(axm.plot([], [], "-", color="0.35", lw=1.4, label=f"mean m, {mob_how}")[0])
    h_right.append(axm.plot([], [], "--", color="0.35", lw=1.4, label=f"fraction of contacts with m ≥ 0.9, {mob_how}")[0])
    return h_left, h_right


def draw_ends_and_emt(ax, axm, rows, h_left, h_right):
    """The ends of the triaxial products' confinements (markers) and the EMT's levels (dotted),
    their legend entries appended to ``h_left`` and ``h_right``."""
    emt_l, emt_m, emt_txt, emt_mtxt = [], [], [], []
    ps = style.kpa([r["p_Pa"] for r in rows if r["source"] != "emt"])
    p_span = [float(np.min(ps)), float(np.max(ps))]
    for pk in sorted({r["packing"] for r in rows}):
        st = style.packing_style(pk)
        end = [r for r in rows if r["source"] == "confined" and r["packing"] == pk and r["confine_ramp_steps"] == 0]
        if end:
            ss = sorted({r["seed"] for r in end})
            h_left.append(ax.plot(style.kpa([r["p_Pa"] for r in end]), [r["sliding_fraction"] for r in end],
                                  st["marker"], ls="none", mfc="none", color=st["color"], ms=3.5, gid=f"confined-{pk}",
                                  label=f"{st['label']}: end of the confinement, seeds {', '.join(map(str, ss))}")[0])
        for r in rows:
            if r["source"] == "emt" and r["packing"] == pk:
                # the same at every p: a level across the recorded pressures
                emt_l.append(ax.plot(p_span, [r["sliding_fraction"]] * 2, color=st["color"], ls=":", lw=0.8,
                                     gid=f"emt-{pk}")[0])
                emt_m.append(axm.plot(p_span, [r["mobilisation_mean"]] * 2, color=st["color"], ls=":", lw=0.8,
                                      gid=f"emt-mob-{pk}")[0])
                e = f"{r['fabric_eps']:.3f}".replace("-", "−")
                emt_txt.append(f"{r['sliding_fraction']:.2f} at ε = {e}")
                emt_mtxt.append(f"{r['mobilisation_mean']:.3f} at ε = {e}")
    if emt_l:
        h_left.append(ax.plot([], [], ":", color="0.35", lw=0.8,
                              label="EMT at each packing's ε: " + ", ".join(emt_txt) + " (p₁ = ∞)")[0])
        h_right.append(axm.plot([], [], ":", color="0.35", lw=0.8,
                                label="EMT mean m: " + ", ".join(emt_mtxt))[0])


def finish(fig, ax, axm, h_left, h_right):
    """Log p axes, limits, labels, titles, the legends (``h_left``, ``h_right``) and the note."""
    for a in (ax, axm):
        a.set_xscale("log")
        a.set_xlabel(style.P_LABEL)
        a.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        a.xaxis.set_major_formatter(ScalarFormatter())
        a.xaxis.set_minor_formatter(NullFormatter())
    top = max(max(ln.get_ydata(), default=0.0) for ln in ax.get_lines() if len(ln.get_ydata()))
    ax.set_ylim(-0.01, 1.06 * top)
    top_m = max(max(ln.get_ydata(), default=0.0) for ln in axm.get_lines() if len(ln.get_ydata()))
    axm.set_ylim(-0.01, 1.06 * top_m)
    ax.set_ylabel(r"sliding fraction ($|f_t| = \mu f_n$)")
    axm.set_ylabel(r"mobilised friction $m = |f_t|/(\mu f_n)$")
    ax.set_title("contacts at the Coulomb limit, isotropic confinement", fontsize=7)
    axm.set_title("mobilisation along the confinement", fontsize=7)
    fig.tight_layout()
    for a, h in ((ax, h_left), (axm, h_right)):
        style.place_legend(a, h, fontsize=6, handlelength=2.0)
    style.add_note(fig, r"$f_n$, $f_t$: the normal and tangential contact forces, μ = 0.2; P: the confining "
                        r"pressure. EMT: the affine "
                        r"consolidation at the packings' ε (the same at every p; its first-sliding pressure "
                        r"$p_1$ is ∞ below ε* = 0.371, docs/emt.md §4). Blue: anisotropic, red: isotropic.",
                   fontsize=6)


def main(argv=None):
    ap = parser("python -m postprocess.figures.fig_sliding", __doc__.splitlines()[0], "fig_sliding")
    ap.add_argument("products", nargs="*", help="triaxial products (.h5)")
    ap.add_argument("--table", default=TABLE, help=f"the CSV table drawn when no product is given (default {TABLE})")
    ap.add_argument("--export", metavar="CSV", help="write the products' table there, then draw")
    ap.add_argument("--max-records", type=int, default=60, help="records kept per confinement path (default %(default)s)")
    ap.add_argument("--summary", action="store_true", help="also print the sliding statistics of each path")
    ns = ap.parse_args(argv)

    def build(ns):
        if ns.products:
            rows = MOB.table(ns.products, max_records=ns.max_records)
            if ns.export:
                MOB.write_csv(rows, ns.export)
                print(f"fig_sliding: wrote {ns.export}")
        else:
            if ns.export:
                raise MissingInput("--export needs triaxial products")
            if not os.path.exists(ns.table):
                raise MissingInput(f"no table {ns.table}")
            rows = MOB.read_csv(ns.table)
        if ns.summary:
            print("\n".join(MOB.summary_lines(rows)))
        return make_figure(rows)

    return run_main("fig_sliding", build, ns)


if __name__ == "__main__":
    sys.exit(main())
