"""DEM yield loci beside the EMT at the tested states (a figure the paper does not have).

Drawn from the DEM-vs-EMT table (:mod:`postprocess.dem_vs_emt`: per locus point the DEM's
seed-mean (p, q) at the q_T plateau onset with 95 % intervals, and the measured ε, k, φ at the
start of the triaxial tests). Panel (a), q against p: the DEM points and, per packing, the
EMT's first-yield locus (:func:`emt.locus`, Eqs. 19 and 25, the paper's material
G = 17 GPa, ν = 0.2, μ = 0.2) at the packing's measured k and φ and at three fabric
anisotropies ε, so that a reader sees how far ε moves the theory:

* the tested ε: ``fabric_eps0``, the first record of ``fabric_eps`` of the triaxial runs (solid);
* the settled ε: the settled heap's last ``fabric_eps``, before compression changed it (dashed;
  absent when no settled product was found);
* the paper's ε of Table I (:data:`postprocess.table1.PAPER`) (dotted).

Panel (b), q/p against ε: the EMT's ω(ε) (Eq. 19) and the DEM points at their measured ε, each
joined by a thin line to the ε at which ω equals its q/p (``eps_match``): the ε the theory
would need to give the DEM's initial yield. The paper's Sec. III D compares Figs. 3 and 8 only
qualitatively; this puts them on one plot.

    python -m postprocess.figures.fig_dem_vs_emt --tables docs/figures [--out ...]   # from dem_vs_emt.csv
    python -m postprocess.figures.fig_dem_vs_emt [--loci results/loci.h5] [--out ...]  # from the runs
"""
from __future__ import annotations

import os
import sys

import numpy as np
from matplotlib.legend_handler import HandlerTuple
from matplotlib.ticker import MaxNLocator

import emt
from postprocess import dem_vs_emt
from postprocess.figures import style
from postprocess.figures.cli import LOCI_FILE, MissingInput, parser, run_main
from postprocess.figures.fig8 import MARKERS, key_extras, key_name, caption_line, groups, interval_columns, load

#: line style of each ε the theory is evaluated at
EPS_KINDS = (("tested", "-"), ("settled", "--"), ("paper", ":"))
#: the file of the table in a tables folder
TABLE = "dem_vs_emt.csv"
#: how each ε is named in the legend (its line style: EPS_KINDS)
EPS_WORDS = {"tested": "tested", "settled": "settled", "paper": "Table I"}
#: ε range of the ω(ε) curve of panel (b)
EPS_CURVE = (-0.1, 0.4)


def structure(table):
    """``{locus key: {"eps", "k", "phi", "eps_settled", "eps_paper", "n"}}`` of a DEM-vs-EMT
    table: the means over the key's points, weighted by their seeds."""
    out = {}
    for key, idx in groups(table).items():
        w = np.asarray(table["n_seeds"][idx], float)
        d = {}
        for name, col in (("eps", "fabric_eps0"), ("k", "coordination0"), ("phi", "solid_fraction0"),
                          ("eps_settled", "eps_settled"), ("eps_paper", "eps_paper")):
            v = np.asarray(table[col][idx], float)
            ok = np.isfinite(v)
            d[name] = float(np.average(v[ok], weights=w[ok])) if ok.any() else np.nan
        d["n"] = int(w.sum())
        out[key] = d
    return out


def emt_locus(p_pa, eps, k=np.nan, phi=np.nan):
    """EMT first-yield q(p) [Pa] for a measured structure (the EMT's defaults for NaN k, φ).

    Returns
    -------
    (q [Pa] ndarray, used dict, bent bool ndarray)
    """
    sp = dem_vs_emt.specimen(eps, k, phi)
    res = emt.locus(np.asarray(p_pa, float), sp)
    return np.asarray(res.q, float), {"eps": sp.fabric.eps, "k": sp.fabric.k, "phi": sp.phi}, \
        np.asarray(res.bent, bool)


def _suffix(key, multi):
    return key[0] if not multi else (f"{key[0]}/{key[1]}/N{key[2]}/I{key[3]:g}"
                                     + ("" if key[4] in ("walls", "handover") else f"/{key[4]}")
                                     + "".join(f"/{v}" for v in key_extras(key)))


def make_figure(table, n_curve=60):
    """Panels (a) q(p) and (b) q/p(ε) of a DEM-vs-EMT table (:func:`postprocess.dem_vs_emt.build`).

    Line gids (stresses in kPa): ``dem:<packing>`` (markers of (a)), ``emt:<packing>`` (the tested
    ε), ``emt_settled:<packing>``, ``emt_paper:<packing>``; in (b) ``omega`` (ω(ε)),
    ``dem_qp:<packing>`` (markers) and ``match:<packing>:<i>`` (point i to its eps_match). With
    several models/N/I/preparations the suffix is ``<packing>/<model>/N<N>/I<I>[/<preparation>]``.

    The legend of (a) has one entry per packing for the DEM points and one for its three EMT
    curves (solid, dashed, dotted side by side); panel (b)'s ε range is that of its data (the
    points, their error bars and their match lines), ω drawn over it.
    """
    gr = groups(table)
    if not gr:
        raise MissingInput("the DEM-vs-EMT table has no point")
    intervals = interval_columns(table)[:3]
    st_all = structure(table)
    fig, (ax, axe) = style.stacked((2.0, 1.6), (1.3,))
    pmax = float(np.nanmax(table["p_Pa"] + np.nan_to_num(intervals[0]))) * 1.05
    pp = np.linspace(pmax / n_curve, pmax, n_curve)
    multi = len({k[1:] for k in gr}) > 1
    handles, labels = [], []
    xs = []
    for key, idx in gr.items():
        h, lab, x = draw_group(ax, axe, table, key, idx, multi, pp, intervals, st_all[key])
        handles += h
        labels += lab
        xs += x
    finish(fig, ax, axe, table, gr, pmax, xs, handles, labels)
    return fig


def draw_group(ax, axe, table, key, idx, multi, pp, intervals, s):
    """One locus key's DEM points and EMT curves in (a) (at the pressures ``pp`` [Pa], its
    structure ``s``), its q/p points joined to their ω-match in (b).

    Returns
    -------
    (legend handles, their labels, the ε (b) draws at)
    """
    p_hw, q_hw, qp_hw = intervals
    packing, suffix = key[0], _suffix(key, multi)
    pst = style.packing_style(packing)
    name = key_name(key, multi)
    mk = dict(ls="none", marker=MARKERS.get(packing, "o"), mfc="white", color=pst["color"], ms=3.2,
              capsize=1.5, elinewidth=0.6, zorder=3)
    cont = ax.errorbar(style.kpa(table["p_Pa"][idx]), style.kpa(table["q_Pa"][idx]),
                       xerr=style.kpa(p_hw[idx]), yerr=style.kpa(q_hw[idx]), **mk)
    cont.lines[0].set_gid(f"dem:{suffix}")
    handles, labels = [cont.lines[0]], [f"DEM, {name}"]
    lines, parts, kphi = emt_curves(ax, pp, s, name, suffix, pst["color"])
    if lines:
        handles.append(tuple(lines))
        labels.append(f"EMT, {name}{kphi}:\nε = " + ", ".join(parts))
    # (b): the points at their ε, joined to the ε at which ω matches them
    x, y = np.asarray(table["fabric_eps0"][idx], float), np.asarray(table["q_over_p"][idx], float)
    xe = np.asarray(table["fabric_eps0_err"][idx], float)
    cq = axe.errorbar(x, y, xerr=xe, yerr=qp_hw[idx], **mk)
    cq.lines[0].set_gid(f"dem_qp:{suffix}")
    xs = list(x - np.nan_to_num(xe)) + list(x + np.nan_to_num(xe))
    for j, i in enumerate(idx):
        m = float(table["eps_match"][i])
        if np.isfinite(m):
            (lm,) = axe.plot([x[j], m], [y[j], y[j]], color=pst["color"], lw=0.5, alpha=0.6,
                             gid=f"match:{suffix}:{j}")
            xs.append(m)
    return handles, labels, xs


def emt_curves(ax, pp, s, name, suffix, color):
    """The EMT loci of (a) at each ε of :data:`EPS_KINDS` the structure ``s`` has (an EMT failure
    is said and skipped): (the lines, their ε in words, the tested ε's k and φ in words)."""
    lines, parts, kphi = [], [], ""
    for kind, ls in EPS_KINDS:
        eps = s["eps" if kind == "tested" else f"eps_{kind}"]
        if not np.isfinite(eps):
            print(f"fig_dem_vs_emt: no {kind} ε for {name}: that EMT curve skipped", file=sys.stderr)
            continue
        try:
            q, used, bent = emt_locus(pp, eps, s["k"], s["phi"])
        except Exception as e:  # an EMT domain error must not sink the DEM part of the figure
            print(f"fig_dem_vs_emt: EMT failed for {name} (ε={eps:.3g}): {e}", file=sys.stderr)
            continue
        (ln,) = ax.plot(style.kpa(pp), style.kpa(q), color=color, lw=0.9, ls=ls,
                        gid=("emt:" if kind == "tested" else f"emt_{kind}:") + suffix)
        lines.append(ln)
        parts.append(f"{used['eps']:.3f}".replace("-", "−") + f" {EPS_WORDS[kind]}"
                     + (" (bent)" if bent.any() else ""))
        if kind == "tested":
            kphi = f" (k = {used['k']:.2f}, φ = {used['phi']:.3f})"
    return lines, parts, kphi


def finish(fig, ax, axe, table, gr, pmax, xs, handles, labels):
    """ω(ε) over (b)'s ε range (that of ``xs``), the axes, the legends and the caption."""
    xs = np.asarray(xs, float)
    xs = xs[np.isfinite(xs)]
    lo, hi = (float(xs.min()), float(xs.max())) if xs.size else EPS_CURVE
    pad = 0.04 * (hi - lo or 0.1)
    lo, hi = max(lo - pad, EPS_CURVE[0] - 0.2), hi + pad
    ee = np.linspace(lo, hi, 120)
    (lw,) = axe.plot(ee, [dem_vs_emt.omega(e) for e in ee], color="k", lw=0.9, gid="omega", zorder=1)
    match_h = axe.plot([], [], color="0.4", lw=0.5)[0]
    ax.set_xlim(0, style.kpa(pmax))
    ax.set_ylim(bottom=0)
    ax.set_xlabel(style.P_LABEL)
    ax.set_ylabel(style.Q_LABEL)
    ax.set_title(caption_line(table, [i for idx in gr.values() for i in idx]), fontsize=6)
    axe.set_xlim(lo, hi)
    axe.set_xlabel(style.FABRIC_EPS_LABEL + "\nat the start of the triaxial test")
    axe.xaxis.set_major_locator(MaxNLocator(5))
    axe.set_ylabel(style.Q_OVER_P_AXIS)
    for a, letter in zip((ax, axe), "ab"):
        a.set_title(f"({letter})", loc="left", fontsize=7, pad=2)
    style.place_legend(ax, handles, labels, fontsize=6, handlelength=3.2, inside=(),
                       handler_map={tuple: HandlerTuple(ndivide=None, pad=0.2)})
    style.place_legend(axe, [lw, match_h], [r"EMT $\omega(\varepsilon)$, Eq. (19)",
                                            r"to the $\varepsilon$ at which $\omega$ = the DEM's $q/p$"],
                       fontsize=6, handlelength=2.0)
    style.add_note(fig, CAPTION)


#: the caption under the figure: what the points, curves and symbols are
CAPTION = (r"DEM: $q$ at the onset of the $q_T$ plateau (the paper's yield measure, ill-conditioned on "
           r"these samples: fig8), seed means with 95 % intervals. EMT: the first-yield locus (Eqs. 19, 25; "
           r"G = 17 GPa, ν = 0.2, μ = 0.2) at the packing's measured coordination $k$ and solid fraction φ, "
           r"at three fabric anisotropies ε: the one tested (solid; the start of the triaxial tests), the "
           r"settled heap's (dashed) and the paper's Table I (dotted). (b): $q/p$ against the tested ε, with $\omega(\varepsilon) = q/p$ of the "
           r"EMT's straight locus $q = \omega\,p$.")


def load_table(folder):
    """The DEM-vs-EMT table of a tables folder (written by ``make loci``)."""
    path = os.path.join(folder, TABLE)
    if not os.path.exists(path):
        raise MissingInput(f"no table {path} (run `make loci` to write it from the runs)")
    return dem_vs_emt.read_csv(path)


def main(argv=None):
    ap = parser("python -m postprocess.figures.fig_dem_vs_emt", __doc__.splitlines()[0], "fig_dem_vs_emt")
    ap.add_argument("--loci", default=LOCI_FILE, help=f"loci table (default {LOCI_FILE}); the runs it names "
                    "give ε, k, φ")
    ap.add_argument("--tables", help=f"draw from TABLES/{TABLE} instead (make figures)")
    ns = ap.parse_args(argv)

    def build(ns):
        if ns.tables:
            return make_figure(load_table(ns.tables))
        return make_figure(dem_vs_emt.build(load(ns.loci)))
    return run_main("fig_dem_vs_emt", build, ns)


if __name__ == "__main__":
    sys.exit(main())
