"""Fig. 8: DEM yield loci of both packings, q against p, with the power-law fits and their b.

"Numerical results for the anisotropic sample (square) and isotropic one (diamond).
Both q and p are in kPa." This figure draws the strength campaign (its tables in docs/figures;
the paper's conditions are fig_corners'): the top panels show its yield measures (docs/loci.md, "The strength campaign"): the
peak of the paper's q (the strength; filled markers, solid fit) and q at a fixed deviatoric
strain ε_q = 0.03 (open markers, dashed fit), each point the seed mean (p, q) of the runs
table's columns for that measure (:mod:`postprocess.loci_measures`, the same points and fits as
``loci_measures.csv``) with its 95 % interval (the seed scatter). Lines: q = q_ref (p/p_ref)^b
(:mod:`postprocess.locus_stats`), b with its 95 % interval in the legend. Panels, one linear p
axis in kPa: (a) q against p, the paper's form; (b) q/p of the same points and fits, where a
bent locus shows as a sloping q/p; (c) the paper's own measure, q/p at the onset of the q_T
plateau, with its Mohr–Coulomb slope M (q = M p) and its power law, labelled ill-conditioned:
its onset follows the detector's choice while q/p still rises, so its points scatter widely
and its b follows the detection (docs/loci.md). A table without the peak or fixed-strain
columns draws the plateau measure on top, labelled so. The title line states N, seeds per
point and the contact law; a caption under the figure defines every symbol.

    python -m postprocess.figures.fig8 [--loci results/loci.h5] [--out figures/fig8]
    python -m postprocess.figures.fig8 --tables docs/figures    # from loci_{runs,points,fits,curvature}.csv
"""
from __future__ import annotations

import os
import sys

import numpy as np
from matplotlib.legend_handler import HandlerTuple
from scipy import stats

from postprocess import loci, loci_measures

from postprocess import loci_io
from postprocess.contract import tables as TBL
from postprocess.figures import style
from postprocess.figures.cli import LOCI_FILE, MissingInput, parser, run_main
from postprocess.yieldpoint.plateau import FIXED_STRAIN

#: markers of the paper: anisotropic squares, isotropic diamonds
MARKERS = {"aniso": "s", "iso": "D"}
#: preparations only the paper's conditions have (their tables are fig_corners')
CORNER_ONLY = ("aniso-dense", "iso-loose")
#: a legend entry of a fit line with its marker on it
HM = {tuple: HandlerTuple(ndivide=1)}
#: contact laws as a reader knows them
CONTACT_LAWS = {"hertz": "Hertz–Mindlin", "linear": "linear spring"}   # no dashpot: the damping is the integrator's


#: the keys of a locus beyond (packing, model, N, I, compaction_end), with the value that goes unsaid
_MORE_KEYS = (("preparation", "settle+compress"), ("packing_id", ""), ("rotations", "free"), ("boundary", "walls"),
              ("consolidation", "ramp"))


def _key(table, i):
    """``(packing, model, N, I, compaction_end, preparation, packing_id, rotations, boundary, consolidation)`` of row
    ``i`` of a points, fits or curvature table (a key the table lacks takes its default)."""
    ends = table.get("compaction_end")   # absent in tables written before it existed
    return (str(table["packing"][i]), str(table["model"][i]), int(table["N"][i]),
            float(table["inertial_number"][i]), "walls" if ends is None else str(ends[i])) + tuple(
        str(table[k][i]) if k in table else d for k, d in _MORE_KEYS)


def key_extras(key):
    """The non-default keys beyond compaction_end, e.g. ``["periodic"]``."""
    return [v for v, (_, d) in zip(key[5:], _MORE_KEYS) if v != d]


def groups(points):
    """``{_key: row indices}`` of the points table, sorted."""
    out = {}
    for i in range(len(points["packing"])):
        out.setdefault(_key(points, i), []).append(i)
    return dict(sorted(out.items()))


def key_name(key, multi):
    packing, model, N, I, end = key[:5]
    base = style.packing_style(packing)["label"]
    tail = ("" if end in ("walls", "handover") else f", {end}") + "".join(f", {v}" for v in key_extras(key))
    return f"{base} ({model}, N={N}, I={I:g}{tail})" if multi else base


def fit_row(fits, key, kind=None):
    """The row of ``fits`` (fits or curvature table) of group ``key`` (and fit ``kind``), or None."""
    if fits is None:
        return None
    for j in range(len(fits["packing"])):
        if _key(fits, j) == key and (kind is None or fits["fit"][j] == kind):
            return {k: fits[k][j] for k in fits}
    return None


def _signed(v, fmt="{:.0f}"):
    """`` + 8`` / `` − 3`` (a typographic minus, never "+ -3")."""
    return (" + " if v >= 0 else " − ") + fmt.format(abs(v))


def fit_label(kind, f, name):
    """Legend text of one fit (row of the fits or curvature table), values with 95 % half-widths."""
    if kind == "origin":
        hw = 0.5 * (f["M_hi"] - f["M_lo"])
        return f"{name}: q = ({f['M']:.3f} ± {hw:.3f}) p, φ = {f['phi_deg']:.1f}°"
    if kind == "intercept":
        c, hw = style.kpa(f["c_Pa"]), style.kpa(0.5 * (f["c_hi_Pa"] - f["c_lo_Pa"]))
        return f"{name}: q = {f['M']:.3f} p{_signed(c)} ± {hw:.0f} kPa"
    return (rf"{name}: $q \propto p^{{{f['b']:.3f}}}$, b ∈ [{f['b_lo']:.3f}, {f['b_hi']:.3f}]")


def interval_columns(pts):
    """``(p half-width, q half-width, q/p half-width)`` columns [Pa, Pa, 1] of the points table:
    the 95 % intervals, or for a table without them the standard errors (the caller says so)."""
    if "q_ci95_Pa" in pts:
        return pts["p_ci95_Pa"], pts["q_ci95_Pa"], pts["q_over_p_ci95"], True
    return pts["p_err_Pa"], pts["q_err_Pa"], pts["q_over_p_err"], False


def caption_line(pts, idx_all):
    """The text line: N, seeds per point, contact law, what the error bars are."""
    Ns = sorted({int(pts["N"][i]) for i in idx_all})
    seeds = sorted({int(pts["n_seeds"][i]) for i in idx_all})
    laws = sorted({CONTACT_LAWS.get(str(pts["model"][i]), str(pts["model"][i])) for i in idx_all})
    s = f"{seeds[0]}" if len(seeds) == 1 else f"{seeds[0]}–{seeds[-1]}"
    n_txt = "N = " + ", ".join(str(n) for n in Ns)
    one = "ci_source" in pts and any(str(pts["ci_source"][i]) == "within-run" for i in idx_all)
    bars = ("95 % intervals (seed scatter)" if not one else
            "95 % intervals (one seed: within-run error only)")
    if "q_ci95_Pa" not in pts:
        bars = "standard errors (table without intervals)"
    return f"{n_txt}, {s} seed{'s' if seeds[-1] > 1 else ''} per point, {', '.join(laws)}\nbars: {bars}"


def peak_points(pts, idx):
    """Seed-mean peak q/p of points ``idx`` and its 95 % half-width (Student's t on the seed SE;
    no interval for one seed), or None if the table has no peak column."""
    if "peak_q_over_p" not in pts:
        return None
    v = np.asarray(pts["peak_q_over_p"][idx], float)
    se = np.asarray(pts.get("peak_q_over_p_err", np.full(v.shape, np.nan))[idx], float)
    n = np.asarray(pts["n_seeds"][idx], float)
    hw = np.where(n >= 2, stats.t.ppf(0.975, np.maximum(n - 1, 1)) * se, np.nan)
    return (v, hw) if np.isfinite(v).any() else None


#: the strength campaign's yield measures, drawn on top (docs/loci.md, "The strength campaign")
HEADLINE = ("peak", "fixed")
#: how each measure is named, and drawn: marker filled?, fit line style
MEASURE_NAME = {"peak": "peak of q", "fixed": r"q at $\varepsilon_q$ = 0.03", "plateau": r"$q_T$-plateau onset"}
MEASURE_STYLE = {"peak": (True, "-"), "fixed": (False, "--"), "plateau": (False, ":")}
#: what the plateau measure is called wherever it is shown
ILL = "ill-conditioned"


def runs_rows(runs):
    """The LOCI_RUNS columns as row dicts (what :mod:`postprocess.loci_measures` takes)."""
    return loci_io.rows(runs)


def measure_tables(tables, measure):
    """``(points, fits, curvature)`` column tables of one yield measure, or None if no run has it.

    ``plateau``: the loci tables themselves; ``peak``, ``fixed``: the runs table's (p, q) of that
    measure through :func:`postprocess.loci_measures.measure_loci`, as ``loci_measures.csv`` is
    made (its b's).
    """
    if measure == "plateau":
        return tables["points"], tables["fits"], tables.get("curvature")
    runs = tables.get("runs")
    if runs is None or not len(runs.get("packing", ())):
        return None
    cols = loci_measures.MEASURES[measure][:2]
    if any(c not in runs or not np.isfinite(np.asarray(runs[c], float)).any() for c in cols):
        return None
    got = loci_measures.measure_loci(runs_rows(runs), measure)
    if got is None:
        return None
    pts, fits, cur = got
    return (loci.table_columns(pts, TBL.LOCI_POINTS), loci.table_columns(fits, TBL.LOCI_FITS),
            loci.table_columns(cur, TBL.LOCI_CURVATURE))


def _suffix(key, multi):
    return key[0] if not multi else (f"{key[0]}/{key[1]}/N{key[2]}/I{key[3]:g}"
                                     + ("" if key[4] == "walls" else f"/{key[4]}")
                                     + "".join(f"/{v}" for v in key_extras(key)))


def interval_text(f, name="b"):
    """``value [lo, hi]`` of column ``name`` of a fits or curvature row, three decimals."""
    return f"{f[name]:.3f} [{f[name + '_lo']:.3f}, {f[name + '_hi']:.3f}]"


def power_law(f):
    """q(p) [Pa] of a curvature row's fit q = q_ref (p/p_ref)^b."""
    return lambda x: f["q_ref_Pa"] * (x / f["p_ref_Pa"]) ** f["b"]


def make_figure(tables, measures=HEADLINE):
    """Panels (a) q(p) and (b) q/p(p) of the headline yield ``measures`` and (c) the q_T-plateau
    measure, from loci tables (``postprocess.loci_io.read_hdf5`` / ``read_csv``).

    Line gids (stresses in kPa), ``<m>`` a measure (``peak``, ``fixed``; ``plateau`` when the
    table has no other): (a) ``<m>:<packing>`` (markers), ``fit_<m>:<packing>`` (power law),
    error bars ``<m>bar:<packing>``; (b) ``qp_<m>:<packing>``, ``qp_fit_<m>:<packing>``;
    (c) ``qp:<packing>`` (plateau q/p), ``qp_fit_origin:<packing>`` (M), ``qp_fit_power:<packing>``,
    error bars ``qpbar:<packing>``. With several models/N/I the suffix is
    ``<packing>/<model>/N<N>/I<I>`` (``/<compaction_end>`` appended unless walls, then every other
    key that is not its default, e.g. ``/periodic``).
    """
    pts = tables["points"]
    gr = groups(pts)
    if not gr:
        raise MissingInput("the loci table has no point (no run reached the q_T plateau)")
    if any(str(e) in CORNER_ONLY for e in pts.get("compaction_end", ())):
        raise MissingInput("the tables hold the corner states of the paper's conditions, which fig_corners "
                           "draws; fig8 draws the strength campaign")
    heads = [(m, t) for m in measures for t in [measure_tables(tables, m)] if t is not None]
    plateau_below = bool(heads)
    if not heads:                              # an older table: the plateau measure on top, said so
        heads = [("plateau", measure_tables(tables, "plateau"))]
    multi = len({k[1:] for g in [groups(t[0]) for _, t in heads] + [gr] for k in g}) > 1
    fig, axes = _layout(3 if plateau_below else 2)
    ax, axq = axes[0], axes[1]
    axp = axes[2] if plateau_below else None
    every = [t[0] for _, t in heads] + [pts]
    pmax = max(float(np.nanmax(t["p_Pa"] + np.nan_to_num(interval_columns(t)[0]))) for t in every) * 1.05
    pp = np.linspace(pmax / 60.0, pmax, 120)
    top_h, top_l = [], []
    for m, (mp, _, mcur) in heads:
        filled, ls = MEASURE_STYLE[m]
        p_hw, q_hw, qp_hw, _ = interval_columns(mp)
        seen = {}
        for key, idx in groups(mp).items():
            packing, suffix, name = key[0], _suffix(key, multi), key_name(key, multi)
            again = seen.get(packing, 0) % 2 == 1
            seen[packing] = seen.get(packing, 0) + 1
            st = style.packing_style(packing)
            mk = dict(ls="none", marker=MARKERS.get(packing, "o"), color=st["color"], ms=3.2,
                      mfc=st["color"] if filled else "white", capsize=1.5, elinewidth=0.6, zorder=3)
            p, q = style.kpa(mp["p_Pa"][idx]), style.kpa(mp["q_Pa"][idx])
            cont = ax.errorbar(p, q, xerr=style.kpa(p_hw[idx]), yerr=style.kpa(q_hw[idx]), **mk)
            cont.lines[0].set_gid(f"{m}:{suffix}")
            cont.lines[2][-1].set_gid(f"{m}bar:{suffix}")
            cq = axq.errorbar(p, mp["q_over_p"][idx], yerr=qp_hw[idx], **mk)
            cq.lines[0].set_gid(f"qp_{m}:{suffix}")
            label = f"{name}, {MEASURE_NAME[m]}"
            f = fit_row(mcur, key)
            handle = cont.lines[0]
            if f is not None and np.isfinite(f["b"]):
                (ln,) = ax.plot(style.kpa(pp), style.kpa(power_law(f)(pp)), ls=ls, lw=0.8, color=st["color"],
                                alpha=0.55 if again else 1.0, gid=f"fit_{m}:{suffix}", zorder=2)
                axq.plot(style.kpa(pp), power_law(f)(pp) / pp, ls=ls, lw=0.8, color=st["color"],
                         alpha=0.55 if again else 1.0, gid=f"qp_fit_{m}:{suffix}", zorder=2)
                handle = (ln, cont.lines[0])
                label += f": b = {interval_text(f)}"
                if m == "plateau":
                    label += f" ({ILL})"
            top_h.append(handle)
            top_l.append(label)
    ax.set_xlim(0, style.kpa(pmax))
    ax.set_ylim(bottom=0)
    ax.set_ylabel(style.Q_LABEL)
    ax.set_title(caption_line(pts, [i for idx in gr.values() for i in idx]), fontsize=6)
    axq.set_ylabel(style.Q_OVER_P_LABEL + ", the points of (a)")
    # in the band kept for it between (a) and (b): the loci fill (a)'s diagonal
    style.place_legend(ax, top_h, top_l, fontsize=6, handlelength=2.4, handler_map=HM, inside=())
    axes[-1].set_xlabel(style.P_LABEL)
    if axp is not None:
        _plateau_panel(axp, tables, gr, multi, pp, pts)
    for a, letter in zip(axes, "abc"):
        a.set_title(f"({letter})", loc="left", fontsize=7, pad=2)
    style.add_note(fig, caption(tables, pts, [m for m, _ in heads], plateau_below))
    return fig


def _layout(n):
    """The ``n`` (2 or 3) panels of fig8 on one p axis [in]: a band under (a) for its legend."""
    return style.stacked((1.85, 1.25, 1.25)[:n], (0.78, 0.3)[:n - 1], sharex=True)


def _plateau_panel(axp, tables, gr, multi, pp, pts):
    """Panel (c): q/p at the q_T-plateau onset, its M and its power law, labelled ill-conditioned."""
    fits, cur = tables["fits"], tables.get("curvature")
    p_hw, q_hw, qp_hw, _ = interval_columns(pts)
    handles, labels = [], []
    seen = {}
    for key, idx in gr.items():
        packing, suffix, name = key[0], _suffix(key, multi), key_name(key, multi)
        again = seen.get(packing, 0) % 2 == 1
        seen[packing] = seen.get(packing, 0) + 1
        st = style.packing_style(packing)
        mk = dict(ls="none", marker=MARKERS.get(packing, "o"), color=st["color"], ms=3.2, mfc="white",
                  capsize=1.5, elinewidth=0.6, zorder=3)
        cq = axp.errorbar(style.kpa(pts["p_Pa"][idx]), pts["q_over_p"][idx], yerr=qp_hw[idx], **mk)
        cq.lines[0].set_gid(f"qp:{suffix}")
        cq.lines[2][-1].set_gid(f"qpbar:{suffix}")
        o, f = fit_row(fits, key, "origin"), fit_row(cur, key)
        if o is not None and np.isfinite(o["M"]):
            (ln,) = axp.plot(style.kpa(pp), np.full(pp.shape, o["M"]), "-", lw=0.8, color=st["color"],
                             alpha=0.55 if again else 1.0, gid=f"qp_fit_origin:{suffix}")
            handles.append((ln, cq.lines[0]))
            labels.append(rf"{name}: $q = M\,p$, M = {interval_text(o, 'M')}")
        if f is not None and np.isfinite(f["b"]):
            (ln,) = axp.plot(style.kpa(pp), power_law(f)(pp) / pp, ":", lw=0.9, color=st["color"],
                             alpha=0.55 if again else 1.0, gid=f"qp_fit_power:{suffix}")
            handles.append(ln)
            labels.append(rf"{name}: $q \propto p^b$, b = {interval_text(f)}")
    axp.set_ylabel(style.Q_OVER_P_LABEL + " at the\n" + r"$q_T$-plateau onset")
    axp.set_title(r"the paper's measure, the $q_T$-plateau onset: " + ILL, fontsize=6, pad=2)
    style.place_legend(axp, handles, labels, fontsize=6, handlelength=2.4, inside=(),
                       handler_map=HM)


def caption(tables, pts, measures, plateau_below):
    """The caption under the figure: what the markers, bars, lines and symbols are."""
    named = {"peak": "the peak of $q$ over the test (the strength; filled markers, solid lines)",
             "fixed": rf"$q$ at the deviatoric strain $\varepsilon_q$ = {FIXED_STRAIN:g} (open markers, dashed lines)",
             "plateau": r"$q$ at the onset of the $q_T$ plateau"}
    out = ("Points: seed means of " + " and of ".join(named[m] for m in measures)
           + "; squares anisotropic, diamonds isotropic; bars: 95 % intervals. Lines: the power law "
           r"$q = q_\mathrm{ref}\,(p/p_\mathrm{ref})^b$ fitted to the points, $b$ with its 95 % interval "
           r"($b$ = 1: Mohr–Coulomb, a straight locus through the origin). (b): the same as $q/p$, where a "
           "bent locus shows as a slope.")
    if plateau_below:
        runs = tables.get("runs")
        spread = ""
        if runs is not None and "eps_q_yield" in runs:
            ok = np.asarray(runs["status"]) == "ok"
            e = np.asarray(runs["eps_q_yield"], float)[ok]
            e = e[np.isfinite(e)]
            if e.size:
                spread = rf" (here from $\varepsilon_q$ = {e.min():.4f} to {e.max():.3f})"
        rel = np.asarray(interval_columns(pts)[2], float) / np.abs(np.asarray(pts["q_over_p"], float))
        rel = rel[np.isfinite(rel)]
        width = f" (95 % intervals ±{100 * rel.min():.0f} to ±{100 * rel.max():.0f} %)" if rel.size else ""
        out += (r" (c): the paper's measure, $q/p$ where $q_T$ (the part of $q$ carried by the tangential "
                r"contact forces) becomes constant; $M$: the slope of the Mohr–Coulomb fit $q = M\,p$. "
                "It is " + ILL + " on these samples: the detected onset" + spread + " follows the detector's "
                r"choice while $q/p$ still rises, so the points scatter" + width + " and $b$ follows the "
                "detection (docs/loci.md).")
    else:
        out += (r" The points are the paper's measure, the onset of the $q_T$ plateau, " + ILL
                + " (docs/loci.md): the table has no peak or fixed-strain column.")
    return out


#: the stem of the loci tables in a tables folder (``<stem>_points.csv``, ...)
TABLE_STEM = "loci"


def load(path):
    if not os.path.exists(path):
        raise MissingInput(f"no loci table {path} (run `make loci`)")
    return loci_io.read_hdf5(path)[0]


def load_tables(folder):
    """The loci tables of a tables folder (``loci_*.csv``, written by ``make loci``)."""
    stem = os.path.join(folder, TABLE_STEM)
    if not os.path.exists(stem + "_points.csv"):
        raise MissingInput(f"no loci tables {stem}_*.csv (run `make loci` to write them from the runs)")
    return loci_io.read_csv(stem)


def loci_main(name, doc, build, argv=None):
    """The command line of a figure drawn from the loci tables: ``--loci`` (the HDF5 table) or
    ``--tables`` (a folder of ``loci_*.csv``), ``--out``; ``build(tables) -> fig``."""
    ap = parser(f"python -m postprocess.figures.{name}", doc.splitlines()[0], name)
    ap.add_argument("--loci", default=LOCI_FILE, help=f"loci table (default {LOCI_FILE})")
    ap.add_argument("--tables", help=f"draw from TABLES/{TABLE_STEM}_*.csv instead (make figures)")
    ns = ap.parse_args(argv)
    return run_main(name, lambda ns: build(load_tables(ns.tables) if ns.tables else load(ns.loci)), ns)


def main(argv=None):
    return loci_main("fig8", __doc__, make_figure, argv)


if __name__ == "__main__":
    sys.exit(main())
