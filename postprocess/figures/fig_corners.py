"""Fig. 8 at the paper's conditions: the elastic-limit loci of the four corner states.

The corner states (docs/preparations.md) are the anisotropic and isotropic packings, each loose
and dense; the paper's Fig. 8 sets the dense pair against each other ("the anisotropic sample
(square) and isotropic one (diamond). Both q and p are in kPa"). Panels:

(a) the paper's form: q against p [kPa] of the dense pair at the elastic limit
    (:mod:`postprocess.yieldpoint.elastic`, docs/yield.md), squares anisotropic, diamonds
    isotropic, with the power law q = q_ref (p/p_ref)^b fitted to the points
    (:mod:`postprocess.locus_stats`) and b with its 95 % interval in the legend;
(b) q/p against p (log axis) of all four corners at the elastic limit, where a bent locus shows
    as a sloping q/p: filled markers dense, open loose;
(c) the same at the peak of q over the test (the strength).

Each point is the seed mean of the runs table's (p, q) under that measure
(:func:`postprocess.loci_measures.measure_loci`, the points and fits of ``loci_measures.csv``)
with its 95 % interval. The corners are drawn at the setting (law, N, I, consolidation) that has
the most of their points; the title line says which.

    python -m postprocess.figures.fig_corners --tables docs/figures/paper [--out figures/fig_corners]
"""
from __future__ import annotations

import sys

import numpy as np

from postprocess import loci_measures as LM
from postprocess.figures import fig8, style
from postprocess.figures.cli import MissingInput

#: the corner states in the order of docs/preparations.md, and the paper's pair
CORNERS = ("aniso-loose", "aniso-dense", "iso-loose", "iso-dense")
DENSE_PAIR = ("aniso-dense", "iso-dense")
#: the measures of panels (b) and (c)
PANEL_MEASURES = ("elastic", "peak")
MEASURE_NAME = {"elastic": "elastic limit", "peak": "peak (strength)"}


def corner_groups(points):
    """``{corner: (key, row indices)}`` of a points table: the corner states at the setting (law,
    N, I, ... beyond the state) with the most corner points.

    Raises
    ------
    MissingInput
        If the table holds no corner state.
    """
    by = {}
    for key, idx in fig8.groups(points).items():
        name = LM.state_name(key[0], key[4])
        if name in CORNERS:
            by.setdefault(key[1:4] + key[5:], {})[name] = (key, idx)
    if not by:
        raise MissingInput("the loci tables hold no corner state (aniso-loose, aniso-dense, iso-loose, iso-dense)")
    setting = max(by, key=lambda s: (len(by[s]), sum(len(v[1]) for v in by[s].values())))
    return dict(sorted(by[setting].items(), key=lambda kv: CORNERS.index(kv[0])))


def corner_style(name):
    """Errorbar kwargs of a corner: its packing's colour and the paper's marker, filled when dense."""
    packing = name.split("-")[0]
    color = style.packing_style(packing)["color"]
    return dict(ls="none", marker=fig8.MARKERS[packing], color=color, ms=3.4,
                mfc=color if name.endswith("dense") else "white", capsize=1.5, elinewidth=0.6, zorder=3)


def state_text(pts, idx):
    """``ε = …, φ_bulk = …`` of a state: the means over its points."""
    eps = np.nanmean(np.asarray(pts["fabric_eps0"], float)[idx])
    phi = np.nanmean(np.asarray(pts.get("phi_bulk_state", np.full(len(pts["packing"]), np.nan)), float)[idx])
    return (rf"$\varepsilon$ = {eps:.3f}".replace("-", "−")
            + ("" if not np.isfinite(phi) else rf", $\phi$ = {phi:.3f}"))


def measured(tables, measure):
    """``(points, curvature, corners)`` of one measure, or None if no run has it."""
    got = fig8.measure_tables(tables, measure)
    if got is None:
        return None
    pts, _, cur = got
    return pts, cur, corner_groups(pts)


def _draw(ax, pts, cur, key, idx, name, pp, gids, ratio=False):
    """One state's points and power law on ``ax`` (q, or q/p with ``ratio``), gids ``gids`` =
    (points, fit) with ``:<name>`` appended; returns (legend handle, b in words)."""
    p_hw, q_hw, qp_hw, _ = fig8.interval_columns(pts)
    p = style.kpa(pts["p_Pa"][idx])
    y, yerr = ((pts["q_over_p"][idx], qp_hw[idx]) if ratio else (style.kpa(pts["q_Pa"][idx]), style.kpa(q_hw[idx])))
    c = ax.errorbar(p, y, xerr=None if ratio else style.kpa(p_hw[idx]), yerr=yerr, **corner_style(name))
    c.lines[0].set_gid(f"{gids[0]}:{name}")
    f = fig8.fit_row(cur, key)
    if f is None or not np.isfinite(f["b"]):
        return c.lines[0], "b not fitted"
    law = fig8.power_law(f)(pp)
    (ln,) = ax.plot(style.kpa(pp), law / pp if ratio else style.kpa(law), "-" if name.endswith("dense") else "--",
                    lw=0.8, color=c.lines[0].get_color(), gid=f"{gids[1]}:{name}", zorder=2)
    return (ln, c.lines[0]), f"b = {fig8.interval_text(f)}"


def _pair_panel(ax, data, pp):
    """(a): q against p of the dense pair at the elastic limit, the paper's Fig. 8."""
    pts, cur, corners = data
    handles, labels = [], []
    for name in DENSE_PAIR:
        if name in corners:
            key, idx = corners[name]
            h, b = _draw(ax, pts, cur, key, idx, name, pp, ("elastic", "fit_elastic"))
            handles.append(h)
            labels.append(f"{name} ({state_text(pts, idx)}): {b}")
    ax.set_xlim(0, style.kpa(pp[-1]))
    ax.set_ylim(bottom=0)
    ax.set_ylabel(style.Q_LABEL)
    ax.set_xlabel(style.P_LABEL)
    style.place_legend(ax, handles, labels, fontsize=5.5, handlelength=2.4, handler_map=fig8.HM)


def _ratio_panel(ax, data, measure, pp):
    """(b), (c): q/p against p of the four corners under ``measure``."""
    pts, cur, corners = data
    handles, labels = [], []
    for name, (key, idx) in corners.items():
        h, b = _draw(ax, pts, cur, key, idx, name, pp, (f"qp_{measure}", f"qp_fit_{measure}"), ratio=True)
        handles.append(h)
        labels.append(f"{name}: {b}")
    ax.set_xscale("log")
    ax.set_ylabel(f"{style.Q_OVER_P_LABEL}, {MEASURE_NAME[measure]}")     # (a) defines q
    # in the band under the panel: four q/p curves leave no free corner
    style.place_legend(ax, handles, labels, fontsize=5.5, handlelength=2.4, handler_map=fig8.HM, inside=())


def make_figure(tables):
    """Panels (a)–(c) from loci tables (:func:`postprocess.figures.fig8.load_tables`).

    Line gids, ``<c>`` a corner name: (a) ``elastic:<c>``, ``fit_elastic:<c>`` [kPa];
    (b), (c) ``qp_<m>:<c>``, ``qp_fit_<m>:<c>`` with ``<m>`` ``elastic``, ``peak`` (p in kPa).
    """
    data = {m: d for m in PANEL_MEASURES for d in [measured(tables, m)] if d is not None}
    if "elastic" not in data:
        raise MissingInput("the runs table has no elastic limit (products made before the fine records)")
    pts, _, corners = data["elastic"]
    pmax = 1.05 * max(float(np.nanmax(d[0]["p_Pa"])) for d in data.values())
    pp = np.geomspace(pmax / 60.0, pmax, 120)
    fig, axes = style.stacked((1.7,) + (1.25,) * len(data), (0.95,) + (0.75,) * (len(data) - 1))
    for ax in axes[1:-1]:
        ax.tick_params(labelbottom=False)
    axes[-1].set_xlabel(style.P_LABEL + " (log)")    # before the legends, which go under it
    _pair_panel(axes[0], data["elastic"], pp)
    for ax, m in zip(axes[1:], data):
        _ratio_panel(ax, data[m], m, pp)
    idx_all = [i for _, idx in corners.values() for i in idx]
    axes[0].set_title(fig8.caption_line(pts, idx_all), fontsize=6)
    for ax, letter in zip(axes, "abc"):
        ax.set_title(f"({letter})", loc="left", fontsize=7, pad=2)
    style.add_note(fig, CAPTION)
    return fig


CAPTION = (r"Points: seed means with 95 % intervals. (a) the paper's Fig. 8: $q$ against $p$ at the elastic "
           r"limit (where the frictional dissipation beyond the confined creep reaches $10^{-4}\,pV$, docs/yield.md) "
           r"of the dense pair, squares anisotropic, diamonds isotropic. Lines: $q = q_\mathrm{ref}\,"
           r"(p/p_\mathrm{ref})^b$ fitted to the points, $b$ with its 95 % interval ($b$ = 1: a straight "
           r"Mohr–Coulomb locus). (b) $q/p$ of all four corner states at the elastic limit, (c) at the peak of $q$; "
           r"filled and solid: dense, open and dashed: loose; $\varepsilon$: the fabric anisotropy, $\phi$: the "
           r"bulk solid fraction, at the start of the tests.")


def main(argv=None):
    return fig8.loci_main("fig_corners", __doc__, make_figure, argv)


if __name__ == "__main__":
    sys.exit(main())
