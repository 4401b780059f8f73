"""The fabric effect at fixed density: the elastic-limit locus's exponent b against ε.

The fabric series (docs/preparations.md) holds the density at φ_bulk 0.636 and varies the fabric
anisotropy ε through the lateral strain ratio of the densification; the anisotropic dense
corner is one of its states. Panels:

(a) b of every seed's own elastic-limit locus (q = q_ref (p/p_ref)^b over the pressures all the
    series' states share, :func:`postprocess.loci_measures.seed_exponents`) against that seed's ε,
    small markers; each state's seed mean with its 95 % interval, large markers; the weighted
    regression b = b₀ + (db/dε) ε over the seed loci with its 95 % band
    (:func:`postprocess.loci_measures.fabric_series_trend`), its slope with the 95 % interval in the
    legend; the EMT's line, b = 1: below the
    sliding threshold ε* = 0.371 its consolidation is elastic and its first-yield locus straight
    (docs/emt.md);
(b) q/p at the elastic limit against ε at each of the series' pressures (seed means, 95 %
    intervals), beside the EMT's first-yield ratio ω(ε) (Eq. 19), which no pressure changes.

    python -m postprocess.figures.fig_fabric --tables docs/figures/paper [--out figures/fig_fabric]
"""
from __future__ import annotations

import sys

import numpy as np
from scipy import stats

from postprocess import dem_vs_emt
from postprocess import loci_measures as LM
from postprocess.figures import fig8, style
from postprocess.figures.cli import MissingInput

#: the measure of the figure: the paper's elastic limit
MEASURE = "elastic"


def series_data(tables):
    """``(seed loci, trend row, series runs rows)`` of the fabric series under :data:`MEASURE` at the
    setting (law, N, I, ...) with the most seed loci.

    Raises
    ------
    MissingInput
        If the tables hold fewer than two of the series' states, or no fitted seed locus.
    """
    rows = LM.fabric_series_rows(fig8.runs_rows(tables["runs"])) if tables.get("runs") else []
    if not rows:
        raise MissingInput("the loci tables hold fewer than two states of the fabric series")
    groups = LM.seed_exponents(rows, MEASURE, pooled=LM.FABRIC_SERIES)
    key = max(groups, key=lambda k: len(groups[k]["seeds"]), default=None)
    if key is None or not groups[key]["seeds"]:
        raise MissingInput("no seed locus of the fabric series has a fitted elastic-limit exponent")
    setting = dict(zip(LM.TREND_KEYS, key))
    trend = [t for t in LM.fabric_series_trend(rows) if t["measure"] == MEASURE
             and all(t[k] == v for k, v in setting.items())]
    rows = [r for r in rows if all(r[k] == v for k, v in setting.items() if k != "compaction_end")]
    return groups[key]["seeds"], (trend[0] if trend else None), rows


def state_means(seeds):
    """``{state: (ε mean, ε 95 % half-width, b mean, b 95 % half-width)}`` over a state's seed loci
    (Student's t on the seed scatter; no interval from one seed)."""
    by = {}
    for name, eps, b, _ in seeds:
        by.setdefault(name.rsplit(":", 1)[0], []).append((eps, b))
    out = {}
    for state, v in by.items():
        a = np.asarray(v, float)
        n = len(a)
        t = stats.t.ppf(0.975, n - 1) / np.sqrt(n) if n > 1 else np.nan
        out[state] = (a[:, 0].mean(), t * a[:, 0].std(ddof=1) if n > 1 else np.nan,
                      a[:, 1].mean(), t * a[:, 1].std(ddof=1) if n > 1 else np.nan)
    return dict(sorted(out.items(), key=lambda kv: kv[1][0]))


def _b_panel(ax, seeds, trend):
    """(a): b against ε, seed loci, state means, the trend and the EMT's b = 1; returns the means."""
    e = np.array([s[1] for s in seeds])
    b = np.array([s[2] for s in seeds])
    (sl,) = ax.plot(e, b, "s", ms=2.2, mfc="white", color="0.45", ls="none", gid="seed_b", zorder=2)
    means = state_means(seeds)
    m = np.array(list(means.values()), float)
    c = ax.errorbar(m[:, 0], m[:, 2], xerr=m[:, 1], yerr=m[:, 3], ls="none", marker="s", ms=4, color="C0",
                    capsize=1.5, elinewidth=0.7, zorder=3)
    c.lines[0].set_gid("state_b")
    ee = np.linspace(min(e.min(), 0.0) - 0.01, max(e.max(), 0.0) + 0.01, 50)
    (emt,) = ax.plot(ee, np.ones_like(ee), ":", color="k", lw=0.9, gid="emt_b")
    handles, labels = [sl, c.lines[0], emt], ["seed loci", "state means (95 %)", "EMT: b = 1 (straight, ε < ε*)"]
    if trend is not None and np.isfinite(trend["slope"]):
        (tl,) = ax.plot(ee, trend["b0"] + trend["slope"] * ee, "-", color="C0", lw=0.8, gid="trend_b")
        handles.append(tl)
        labels.append(f"db/dε = {trend['slope']:.2f} [{trend['slope_lo']:.2f}, {trend['slope_hi']:.2f}]")
    style.label_points(ax, m[:, 0], m[:, 2], list(means), fontsize=5.5)
    ax.set_ylabel(r"$b$ of $q \propto p^b$, elastic limit")
    style.place_legend(ax, handles, labels, fontsize=5.5, inside=())
    return means


def _ratio_panel(ax, rows):
    """(b): q/p at the elastic limit against ε per pressure, and ω(ε)."""
    by = {}
    for r in LM.measure_rows(rows, MEASURE):
        if r["status"] == "ok" and np.isfinite(r["q_Pa"]) and np.isfinite(r["fabric_eps0"]):
            by.setdefault(float(r["P_Pa"]), {}).setdefault(r["compaction_end"], []).append(
                (r["fabric_eps0"], r["q_Pa"] / r["p_Pa"]))
    handles, labels = [], []
    for i, (P, states) in enumerate(sorted(by.items())):
        pts = [np.asarray(v, float) for v in states.values()]
        e = np.array([a[:, 0].mean() for a in pts])
        y = np.array([a[:, 1].mean() for a in pts])
        hw = np.array([stats.t.ppf(0.975, len(a) - 1) * a[:, 1].std(ddof=1) / np.sqrt(len(a)) if len(a) > 1
                       else np.nan for a in pts])
        c = ax.errorbar(e, y, yerr=hw, ls="none", marker="s", ms=3, color=f"C{i}", capsize=1.5, elinewidth=0.6)
        c.lines[0].set_gid(f"qp:{P / 1e3:g}")
        handles.append(c.lines[0])
        labels.append(f"{P / 1e3:g} kPa")
    lo, hi = ax.get_xlim()
    ee = np.linspace(lo, hi, 60)
    (om,) = ax.plot(ee, [dem_vs_emt.omega(x) for x in ee], "k:", lw=0.9, gid="emt_omega")
    ax.set_xlim(lo, hi)
    ax.set_ylabel(style.Q_OVER_P_AXIS + "\nat the elastic limit")
    style.place_legend(ax, handles[:5] + [om], labels[:5] + [r"EMT: $\omega(\varepsilon)$"], fontsize=5.5,
                       inside=(), ncol=3)


def make_figure(tables):
    """Panels (a) and (b) from loci tables (:func:`postprocess.figures.fig8.load_tables`).

    Line gids: (a) ``seed_b`` (every seed locus), ``state_b`` (state means), ``trend_b``,
    ``emt_b``; (b) ``qp:<P kPa>``, ``emt_omega``.
    """
    seeds, trend, rows = series_data(tables)
    fig, axes = style.stacked((1.6, 1.4), (0.8,), sharex=True)
    axes[1].set_xlabel(style.FABRIC_EPS_LABEL)
    means = _b_panel(axes[0], seeds, trend)
    _ratio_panel(axes[1], rows)
    r0 = rows[0]
    axes[0].set_title(f"fabric series, N = {r0['N']}, {fig8.CONTACT_LAWS.get(str(r0['model']), r0['model'])}\n"
                      f"{len(means)} states, {len(seeds)} seed loci", fontsize=6)
    for ax, letter in zip(axes, "ab"):
        ax.set_title(f"({letter})", loc="left", fontsize=7, pad=2)
    style.add_note(fig, CAPTION)
    return fig


CAPTION = (r"(a) $b$ of each seed's own elastic-limit locus $q = q_\mathrm{ref}(p/p_\mathrm{ref})^b$ (the paper's "
           r"$q = (\sigma_{xx} - \sigma_{zz})/2$), fitted over the pressures every state of the series has, against "
           r"that seed's fabric anisotropy $\varepsilon$ at the start of its tests; large markers: the state's seed "
           r"mean with 95 % intervals; solid: the weighted regression over the seed loci, its slope with the 95 % "
           r"interval in the legend. "
           r"Dotted: the EMT, whose consolidation below $\varepsilon^*$ = 0.371 slides nowhere, so its first-yield "
           r"locus is straight ($b$ = 1). (b) $q/p$ at the elastic limit, seed means per pressure, and the EMT's "
           r"first-yield ratio $\omega(\varepsilon)$ (Eq. 19), the same at every pressure.")


def main(argv=None):
    return fig8.loci_main("fig_fabric", __doc__, make_figure, argv)


if __name__ == "__main__":
    sys.exit(main())
