"""The curvature test of the yield loci under every yield measure a run records.

The paper's yield point is where q_T (the tangential part of the paper's q) becomes constant
(Sec. IV); :mod:`postprocess.loci` builds its loci. A run also records other measures of
the same locus, and a conclusion about curvature is only as good as its agreement across
them:

``plateau``
    (p, q) at the onset of the q_T plateau (the paper's measure, the default detector of
    :mod:`postprocess.yieldpoint.plateau`), with the detector's within-run errors (onset share included).
``peak``
    (p, q) at the peak of the paper's q over every control tick (:mod:`postprocess.yieldpoint.peak`): the
    strength, not the initial yield, but defined without a detector's choice of onset.
``fixed``
    (p, q) at a fixed deviatoric strain, ε_q = 0.03 (:func:`postprocess.yieldpoint.plateau.strain_yield`):
    reached by every record, so comparable between runs whatever stopped them.
``elastic``
    (p, q) at the elastic limit the product's summary reports (:mod:`postprocess.yieldpoint.elastic`:
    the excess frictional dissipation reaching 1e-4 p V over the confined creep; docs/yield.md),
    with its bootstrap error; products made before the fine records have none.

The runs table's third measure, (p, q) where the sliding fraction first reaches a fixed
threshold (:func:`postprocess.yieldpoint.plateau.sliding_yield`, 0.1), is not used: after the default
preparation the fraction at the start of the shear is itself 0.23 at 200 kPa, 0.06 at 800 kPa,
0.02 at 3000 kPa (falling as the confinement loads the contacts normally), so a fixed threshold
is crossed at the first record at low P and measures the start state, not a yield.

For each measure the runs table's (p, q) columns are replaced by that measure's and the
points, fits and curvature tests of :mod:`postprocess.loci` are run unchanged (seed means,
95 % intervals, weighted power law q = q_ref (p/p_ref)^b and its test of b = 1, the per-seed
b's). The peak and fixed measures carry no within-run error: their points' intervals come
from the seed scatter alone, and a per-seed fit weights its points equally, its errors scaled
by the residual scatter (:func:`postprocess.locus_stats.fit_power`, the χ² rule).

``--min-P-kPa`` drops the points below a pressure: the default preparation ends at 200 kPa
(docs/compress.md), so a test at 100 kPa starts from an unloaded (overconsolidated, OCR 2) state,
which can raise its yield ratio and fake a curvature.

The fabric trend (:func:`seed_trend`): the exponent of every seed's own locus regressed on
that seed's ε, over the seeds of all packings of one model, N, I and boundary.

The fabric series (:func:`fabric_series_trend`): the same regression over the seeds of every
preparation of the series at φ_bulk 0.636 (``series-r*`` and ``aniso-dense``), pooled as one
row whose ``compaction_end`` is ``fabric-series``: the fabric effect at fixed density.

The paper's claim (:func:`claim`): under each measure, the exponent of the anisotropic dense
state's locus against the isotropic dense state's, at one model, N and I
(:func:`postprocess.locus_stats.curvature_difference`): Δb with its interval and p-value.

Output: one LOCI_MEASURES row per (packing …, measure) in ``STEM_measures.csv``
(:data:`postprocess.contract.tables.LOCI_MEASURES`), one LOCI_MEASURES_TREND row per measure in
``STEM_measures_trend.csv``, one LOCI_CLAIM row per measure and (model, N, I) that has both
states in ``STEM_measures_claim.csv``, and the verdicts in words.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np


from postprocess.contract import tables as TBL
from postprocess import locus_stats as LS
from postprocess import loci
from postprocess import loci_io

#: measure → (p column, q column, p error column or None, q error column or None, description)
MEASURES = {
    "plateau": ("p_Pa", "q_Pa", "p_err_Pa", "q_err_Pa", "onset of the q_T plateau (the paper's yield)"),
    "peak": ("p_peak_Pa", "q_peak_Pa", None, None, "peak of the paper's q (strength)"),
    "fixed": ("p_fixed_Pa", "q_fixed_Pa", None, None, "q/p at a fixed deviatoric strain (0.03)"),
    "elastic": ("p_elastic_Pa", "q_elastic_Pa", "p_elastic_err_Pa", "q_elastic_err_Pa",
                "elastic limit: excess frictional dissipation 1e-4 p V (docs/yield.md)"),
}
#: relative within-run error given to a measure that has none: a floor far below the seed
#: scatter, so that the seed SD and the fit residuals make the intervals (see module docstring)
NO_ERROR_FLOOR = 1e-4


def measure_rows(rows, measure, min_P_Pa=0.0):
    """Copies of the LOCI_RUNS ``rows`` with (p, q) and their errors taken from ``measure``.

    A run is ``ok`` for the measure if its (p, q) for it are finite and its P ≥ ``min_P_Pa``;
    the plateau measure keeps the plateau's status (a not-reached plateau is not a point), and a
    run the runs table left out (:data:`postprocess.loci.LEFT_OUT`) is no point of any measure.
    """
    if measure not in MEASURES:
        raise ValueError(f"measure={measure!r}: allowed {', '.join(MEASURES)}")
    pc, qc, pe, qe, _ = MEASURES[measure]
    out = []
    for r in rows:
        m = dict(r)
        p, q = float(r[pc]), float(r[qc])
        # a run left out (a duplicate, one outside the tested ranges) is no point of any measure
        ok = (r["status"] == "ok" or (measure != "plateau" and r["status"] not in loci.LEFT_OUT)) \
            and np.isfinite(p) and np.isfinite(q) and q > 0
        ok = ok and float(r["P_Pa"]) >= min_P_Pa
        m["status"] = "ok" if ok else "not_used"
        m["p_Pa"], m["q_Pa"] = p, q
        m["p_err_Pa"] = float(r[pe]) if pe else NO_ERROR_FLOOR * abs(p)
        m["q_err_Pa"] = float(r[qe]) if qe else NO_ERROR_FLOOR * abs(q)
        m["criterion"] = measure
        out.append(m)
    return out


def measure_loci(rows, measure, min_P_Pa=0.0):
    """``(points, fits, curvature)`` rows of one measure's loci (:func:`measure_rows`, then
    :func:`postprocess.loci.aggregate` and :func:`postprocess.loci.fit_points`), or None if no
    run has a point for it."""
    mr = measure_rows(rows, measure, min_P_Pa)
    points = loci.aggregate(mr)
    if not points:
        return None
    return (points, *loci.fit_points(points, mr))


def fit_measures(rows, min_P_Pa=0.0, measures=tuple(MEASURES)):
    """``{measure: measure_loci(rows, measure, min_P_Pa)}``: every measure's loci, fitted once for
    the tables that read them (:func:`summarise`, :func:`claim`, :func:`setting_effects`)."""
    return {m: measure_loci(rows, m, min_P_Pa) for m in measures}


def summarise(rows, min_P_Pa=0.0, fitted=None):
    """LOCI_MEASURES rows: per (packing …) and measure, the locus's curvature and slope.

    Parameters
    ----------
    rows : list of dict
        LOCI_RUNS rows (:func:`postprocess.loci_io.read_csv` ``["runs"]`` as row dicts, or
        :func:`postprocess.loci.run_row`).
    min_P_Pa : float
        Points below this confining pressure are left out [Pa].
    fitted : dict, optional
        :func:`fit_measures` of ``rows`` and ``min_P_Pa``, when the caller has it.
    """
    out = []
    for measure, got in (fitted if fitted is not None else fit_measures(rows, min_P_Pa)).items():
        if got is None:
            continue
        desc = MEASURES[measure][4]
        points, fits, curvature = got
        origin = {tuple(f[k] for k in loci.FIT_KEYS): f for f in fits if f["fit"] == "origin"}
        for c in curvature:
            key = tuple(c[k] for k in loci.FIT_KEYS)
            pts = sorted((pt for pt in points if tuple(pt[k] for k in loci.FIT_KEYS) == key),
                         key=lambda pt: pt["P_Pa"])
            row = {c2.name: np.nan for c2 in TBL.LOCI_MEASURES}
            row.update({k: c[k] for k in loci.FIT_KEYS})
            row.update(measure=measure, description=desc, n_points=len(pts),
                       P_min_Pa=pts[0]["P_Pa"], P_max_Pa=pts[-1]["P_Pa"],
                       seeds_min=min(pt["n_seeds"] for pt in pts), seeds_max=max(pt["n_seeds"] for pt in pts),
                       q_over_p_low=pts[0]["q_Pa"] / pts[0]["p_Pa"], q_over_p_high=pts[-1]["q_Pa"] / pts[-1]["p_Pa"],
                       fabric_eps0=c["fabric_eps0"], b=c["b"], b_lo=c["b_lo"], b_hi=c["b_hi"],
                       b_pvalue=c["b_pvalue"], b_seeds=c["b_seeds"], b_seeds_ci95=c["b_seeds_ci95"],
                       n_seed_loci=c["n_seed_loci"], curved=c["curved"], verdict=c["verdict"])
            o = origin.get(key)
            if o is not None:
                row.update(M=o["M"], M_lo=o["M_lo"], M_hi=o["M_hi"])
            out.append(row)
    return out


#: the two states of the paper's claim, as (packing, compaction_end): the anisotropic dense corner
#: and the isotropic dense one (PREPARATION=iso-dense is the iso hand-over; docs/preparations.md)
CLAIM_STATES = (("aniso", "aniso-dense"), ("iso", "handover"))
#: the corner states' ``PREPARATION=`` names by (packing, compaction_end): the hand-over is the
#: anisotropic loose corner on the Powell packing and the isotropic dense one on the Jodrey–Tory
CORNER_NAMES = {("aniso", "handover"): "aniso-loose", ("aniso", "aniso-dense"): "aniso-dense",
                ("iso", "iso-loose"): "iso-loose", ("iso", "handover"): "iso-dense"}
#: the comparisons of two corner states, (packing, compaction_end) each, in the claim table: the
#: paper's claim (fabric at the dense state's density), density at fixed fabric, fabric when loose
COMPARISONS = {"claim": CLAIM_STATES,
               "density-aniso": (("aniso", "aniso-dense"), ("aniso", "handover")),
               "density-iso": (("iso", "handover"), ("iso", "iso-loose")),
               "fabric-loose": (("aniso", "handover"), ("iso", "iso-loose"))}
#: the name of the fabric series pooled as one preparation in the trend table
FABRIC_SERIES = "fabric-series"


def state_name(packing, compaction_end):
    """The ``PREPARATION=`` name of a loci row's state: a corner's (``aniso-loose``, ...), else its
    ``compaction_end`` (``series-r0``, ``dense``), prefixed by the packing where that is not said."""
    name = CORNER_NAMES.get((str(packing), str(compaction_end)))
    if name is not None:
        return name
    end = str(compaction_end)
    return end if end.startswith(str(packing)) or end.startswith("series-") else f"{packing}/{end}"


def in_fabric_series(packing, compaction_end):
    """Whether a state belongs to the fabric series at φ_bulk 0.636: the ``series-r*`` preparations
    and the anisotropic dense corner, which is the series at r = −0.4 (docs/preparations.md)."""
    end = str(compaction_end)
    return str(packing) == "aniso" and (end == "aniso-dense" or end.startswith("series-"))


def fabric_series_trend(rows, min_P_Pa=0.0):
    """LOCI_MEASURES_TREND rows of the fabric series pooled: b of every seed's own locus regressed
    on its ε over all the series' preparations (``compaction_end`` = :data:`FABRIC_SERIES`).

    Each seed locus is fitted at the pressures every pooled preparation has (the series runs
    100, 400, 1600 and 5000 kPa, the corner all seven): a power law fitted over other pressures
    would set a locus whose b changes with p against the others at a different mean p.
    """
    series = fabric_series_rows(rows)
    return seed_trend(series, min_P_Pa, pooled=FABRIC_SERIES) if series else []


def fabric_series_rows(rows):
    """The LOCI_RUNS ``rows`` of the fabric series' states at the pressures all of them have;
    [] if the rows hold fewer than two of its preparations."""
    src = [r for r in rows if in_fabric_series(r["packing"], r["compaction_end"])]
    pressures = {}
    for r in src:
        pressures.setdefault(r["compaction_end"], set()).add(float(r["P_Pa"]))
    if len(pressures) < 2:
        return []
    common = set.intersection(*pressures.values())
    return [r for r in src if float(r["P_Pa"]) in common]


#: the keys within which the two states are compared
CLAIM_KEYS = ("model", "N", "inertial_number", "rotations", "boundary", "consolidation")


def claim(rows, min_P_Pa=0.0, states=CLAIM_STATES, fitted=None):
    """LOCI_CLAIM rows: under each measure, Δb = b(state a) − b(state b) of the two states' loci
    at one model, N, I, rotation setting and boundary (generated packings only).

    Parameters
    ----------
    rows : list of dict
        LOCI_RUNS rows.
    min_P_Pa : float
        Points below this confining pressure are left out [Pa].
    states : pair of (packing, compaction_end)
        The two states (default :data:`CLAIM_STATES`).
    fitted : dict, optional
        :func:`fit_measures` of ``rows`` and ``min_P_Pa`` (only its measures are compared).
    """
    out = []
    for measure, got in (fitted if fitted is not None else fit_measures(rows, min_P_Pa)).items():
        if got is None:
            continue
        curvature = got[2]
        by_state = {}
        for c in curvature:
            if (c["packing"], c["compaction_end"]) in states and not c["packing_id"]:
                by_state[(c["packing"], c["compaction_end"]) + tuple(c[k] for k in CLAIM_KEYS)] = c
        for key in sorted({k[2:] for k in by_state}):
            a, b = (by_state.get(tuple(st) + key) for st in states)
            if a is None or b is None:
                continue
            out.append(difference_row(a, b, state_name(*states[0]), state_name(*states[1]), measure=measure,
                                      P_min_Pa=min_P_Pa))
    return out


def difference_row(a, b, state_a, state_b, **more):
    """A LOCI_CLAIM row: Δb of curvature rows ``a`` and ``b`` (:func:`postprocess.locus_stats.curvature_difference`),
    their states' names, ε, φ_bulk and points, ``a``'s CLAIM_KEYS, and ``more`` columns."""
    row = {k: a[k] for k in CLAIM_KEYS}
    row.update(state_a=state_a, state_b=state_b, fabric_eps_a=a["fabric_eps0"], fabric_eps_b=b["fabric_eps0"],
               phi_bulk_a=a["phi_bulk_state"], phi_bulk_b=b["phi_bulk_state"], n_points_a=a["n_points"],
               n_points_b=b["n_points"], b_a=a["b"], b_b=b["b"], **more, **LS.curvature_difference(a, b))
    return row


#: the effects of a setting on one state's curvature: (comparison, the key it varies, its reference)
SETTING_EFFECTS = (("law", "model", "hertz"), ("size", "N", 2000))


def setting_effects(rows, min_P_Pa=0.0, states=CLAIM_STATES, fitted=None):
    """LOCI_CLAIM rows of the contact-law and size effects: under each measure, Δb = b(a) − b(b)
    of one of ``states`` at another model (N) and at the reference one (:data:`SETTING_EFFECTS`),
    all else equal; ``state_a``/``state_b`` name the state and the setting (``aniso-dense, linear``);
    ``fitted`` as :func:`claim`'s."""
    out = []
    for measure, got in (fitted if fitted is not None else fit_measures(rows, min_P_Pa)).items():
        cur = [c for c in (got[2] if got else []) if (c["packing"], c["compaction_end"]) in states and not c["packing_id"]]
        for name, key, ref in SETTING_EFFECTS:
            others = [k for k in ("packing", "compaction_end") + CLAIM_KEYS if k != key]
            base = {tuple(c[k] for k in others): c for c in cur if c[key] == ref}
            for a in (c for c in cur if c[key] != ref):
                b = base.get(tuple(a[k] for k in others))
                if b is None:
                    continue
                st = state_name(a["packing"], a["compaction_end"])
                out.append(difference_row(a, b, f"{st}, {key} {a[key]}", f"{st}, {key} {ref}", comparison=name,
                                          measure=measure, P_min_Pa=min_P_Pa))
    return out


def claim_line(r):
    """One LOCI_CLAIM row in words."""
    return (f"  {r.get('comparison', 'claim'):<13} {r['measure']:<8} {r['model']} N={r['N']} "
            f"I={r['inertial_number']:g}, P ≥ {r['P_min_Pa'] / 1e3:g} kPa: "
            f"{r['state_a']} (ε {r['fabric_eps_a']:.3f}, φ_bulk {r['phi_bulk_a']:.4f}) against {r['state_b']} "
            f"(ε {r['fabric_eps_b']:.3f}, φ_bulk {r['phi_bulk_b']:.4f}): {r['verdict']}")


#: fewest seed loci the fabric trend is fitted to
MIN_SEED_LOCI = 3
#: the keys within which seeds of different packings are pooled for the fabric trend: one
#: preparation (its ``compaction_end``: a dense and a hand-over state differ in density)
TREND_KEYS = ("model", "N", "inertial_number", "compaction_end", "rotations", "boundary", "consolidation")


def seed_trend(rows, min_P_Pa=0.0, per_packing=False, pooled=None):
    """LOCI_MEASURES_TREND rows: per measure, the exponent b of every seed's own locus
    regressed on that seed's ε (:func:`postprocess.locus_stats.curvature_trend`).

    The packings' seeds differ in the fabric their preparation left (the hand-over keeps
    0.0–0.05 on the Powell packing, ≈ 0 on the isotropic one), so the seeds of all packings
    of one model, N, I, preparation, rotation setting and boundary form a fabric series at
    nearly one density; a seed's own b cancels the factor its packing shares across pressures. ε of a
    seed is the mean ``fabric_eps0`` (the start of its triaxial tests) over its runs. Pooled
    packings can differ in density too (the isotropic one is denser in the bulk): with
    ``per_packing`` the seeds of each packing are regressed apart, at one density. With ``pooled``
    (a name) the preparations of ``rows`` form one group named so (its ``compaction_end``), each
    seed locus still its own preparation's.
    """
    out = []
    if per_packing:
        for pk in sorted({r["packing"] for r in rows}):
            for t in seed_trend([r for r in rows if r["packing"] == pk], min_P_Pa):
                t["packings"] = pk
                out.append(t)
        return out
    for measure in MEASURES:
        for key, g in seed_exponents(rows, measure, min_P_Pa, pooled).items():
            names, eps, b, b_err = (list(v) for v in zip(*g["seeds"])) if g["seeds"] else ([], [], [], [])
            # two seeds fix a line exactly (no residual): a trend over seeds needs three or more
            t = (LS.curvature_trend(eps, b, b_err) if len(b) >= MIN_SEED_LOCI else
                 {"verdict": f"not fitted: {len(b)} seed loci (a trend over seeds needs {MIN_SEED_LOCI} or more)"})
            row = {c.name: np.nan for c in TBL.LOCI_MEASURES_TREND}
            row.update(dict(zip(TREND_KEYS, key)))
            row.update({c.name: t[c.name] for c in TBL.LOCI_MEASURES_TREND if c.name in t})
            row.update(packings=";".join(g["packings"]), measure=measure, P_min_Pa=g["P_min_Pa"], n_seed_loci=len(b),
                       seed_loci=";".join(names), eps_min=min(eps) if eps else np.nan,
                       eps_max=max(eps) if eps else np.nan,
                       verdict=t["verdict"].replace("packings)", "seed loci)"))
            out.append(row)
    return out


def seed_exponents(rows, measure, min_P_Pa=0.0, pooled=None):
    """The exponent b of every seed's own locus under ``measure``, grouped as :func:`seed_trend` groups them.

    Returns
    -------
    dict
        ``{TREND_KEYS values: {"seeds": [(name, ε, b, b_err)], "packings": sorted names,
        "P_min_Pa": lowest P}}``; ``name`` is ``packing:seed`` (``state:seed`` when ``pooled``),
        ε the mean ``fabric_eps0`` of the seed's runs; a seed without a fitted b or a measured ε
        is not in ``seeds``.
    """
    groups = {}
    for r in measure_rows(rows, measure, min_P_Pa):
        if r["status"] != "ok":
            continue
        key = tuple(pooled if (pooled and k == "compaction_end") else r[k] for k in TREND_KEYS)
        seed = tuple(r[k] for k in loci.FIT_KEYS) + (r["seed"],)
        groups.setdefault(key, {}).setdefault(seed, []).append(r)
    out = {}
    for key, seeds in sorted(groups.items(), key=lambda kv: str(kv[0])):
        fitted = []
        for seed, g in sorted(seeds.items(), key=lambda kv: str(kv[0])):
            col = {c: np.array([r[c] for r in g], float) for c in ("p_Pa", "q_Pa", "p_err_Pa", "q_err_Pa", "fabric_eps0")}
            f = LS.fit_power(col["p_Pa"], col["q_Pa"], col["p_err_Pa"], col["q_err_Pa"])
            e = col["fabric_eps0"][np.isfinite(col["fabric_eps0"])]
            if np.isfinite(f["b"]) and e.size:
                name = state_name(seed[0], seed[4]) if pooled else seed[0]
                fitted.append((f"{name}:{seed[-1]}", float(e.mean()), f["b"], f["b_err"]))
        out[key] = {"seeds": fitted, "packings": sorted({seed[0] for seed in seeds}),
                    "P_min_Pa": min(float(r["P_Pa"]) for g in seeds.values() for r in g)}
    return out


def row_line(r):
    """The verdict of one LOCI_MEASURES row in words."""
    seeds = (f"{r['seeds_min']}" if r["seeds_min"] == r["seeds_max"] else f"{r['seeds_min']}–{r['seeds_max']}")
    bs = ("" if not np.isfinite(r["b_seeds"]) else
          f"; per-seed b = {r['b_seeds']:.3f} ± {r['b_seeds_ci95']:.3f} ({r['n_seed_loci']} seeds)")
    return (f"{r['packing']} [{r['compaction_end']}] {r['model']} N={r['N']} {r['boundary']}, "
            f"{r['measure']}: {r['n_points']} pressures {r['P_min_Pa'] / 1e3:g}–{r['P_max_Pa'] / 1e3:g} kPa, "
            f"{seeds} seed(s), ε = {r['fabric_eps0']:.3f}; q/p {r['q_over_p_low']:.3f} → "
            f"{r['q_over_p_high']:.3f}; M = {r['M']:.4f} [{r['M_lo']:.4f}, {r['M_hi']:.4f}]; "
            f"{r['verdict']}{bs}")


def trend_line(r):
    """The verdict of one LOCI_MEASURES_TREND row in words."""
    return (f"{r['packings']} [{r['compaction_end']}] {r['model']} N={r['N']} {r['boundary']}, {r['measure']}, "
            f"P ≥ {r['P_min_Pa'] / 1e3:g} kPa, ε {r['eps_min']:.3f}…{r['eps_max']:.3f}: {r['verdict']}")


def format_rows(rows):
    """The verdicts in words, one line per packing and measure: a line that several rows share
    (the pressure cuts left the same points) once, the rows not fitted counted in one line."""
    return "\n".join(loci.printed_rows(rows, row_line, lambda r: np.isfinite(r["b"]), lambda r: r["verdict"]))


def format_trend(rows):
    """The fabric trend's verdicts in words: each distinct line once (one packing pooled is that
    packing apart), the rows not fitted counted in one line."""
    return "\n".join(loci.printed_rows(rows, trend_line, lambda r: np.isfinite(r["slope"]), lambda r: r["verdict"]))


def write_csv(rows, path):
    """Write LOCI_MEASURES ``rows`` to ``path``, whole or not at all."""
    return loci_io.write_csv_table(loci.table_columns(rows, TBL.LOCI_MEASURES), TBL.LOCI_MEASURES, path)


def _runs_rows(stem):
    return loci_io.rows(loci_io.read_csv(stem)["runs"])


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.loci_measures", description=__doc__.splitlines()[0])
    ap.add_argument("--loci", default=loci.DEFAULT_OUT,
                    help="stem of the loci tables made by `make loci` (reads STEM_runs.csv; default results/loci)")
    ap.add_argument("--min-P-kPa", type=float, nargs="+", default=[0.0],
                    help="leave out points below this confining pressure [kPa]; several values: one set "
                         "of rows each, in one table (default 0: none left out)")
    ap.add_argument("--out", default=None, help="CSV to write (default STEM_measures.csv)")
    a = ap.parse_args(argv)
    for v in a.min_P_kPa:
        if not (np.isfinite(v) and v >= 0):
            ap.error(f"--min-P-kPa={v:g}: allowed a pressure >= 0 kPa")
    runs = _runs_rows(a.loci)
    fitted = {v: fit_measures(runs, v * 1e3) for v in a.min_P_kPa}
    rows = [r for v in a.min_P_kPa for r in summarise(runs, v * 1e3, fitted[v])]
    if not rows:
        print(f"loci_measures: no usable run in {a.loci}_runs.csv", file=sys.stderr)
        return 1
    path = write_csv(rows, a.out or a.loci + "_measures.csv")
    trend = [r for v in a.min_P_kPa for per in (False, True) for r in seed_trend(runs, v * 1e3, per)]
    trend += [r for v in a.min_P_kPa for r in fabric_series_trend(runs, v * 1e3)]
    tpath = (a.out or a.loci + "_measures.csv").replace(".csv", "_trend.csv")
    loci_io.write_csv_table(loci.table_columns(trend, TBL.LOCI_MEASURES_TREND), TBL.LOCI_MEASURES_TREND, tpath)
    print("curvature under every yield measure (q = q_ref (p/p_ref)^b, the paper's q = (σ_xx − σ_zz)/2; "
          "95 % intervals; each row's pressures are listed):")
    print(format_rows(rows))
    print("the curvature against ε over the seeds' own loci (packings pooled, then each apart):")
    print(format_trend(trend))
    claims = [dict(r, comparison=name) for name, states in COMPARISONS.items() for v in a.min_P_kPa
              for r in claim(runs, v * 1e3, states, fitted[v])]
    claims += [r for v in a.min_P_kPa for r in setting_effects(runs, v * 1e3, fitted=fitted[v])]
    cpath = (a.out or a.loci + "_measures.csv").replace(".csv", "_claim.csv")
    loci_io.write_csv_table(loci.table_columns(claims, TBL.LOCI_CLAIM), TBL.LOCI_CLAIM, cpath)
    print("the paper's claim (the anisotropic dense locus against the isotropic dense one) and the other "
          "corner comparisons (Δb = b_a − b_b):")
    print("\n".join(claim_line(r) for r in claims) or "  no (model, N, I) has both states")
    print(f"wrote {path}, {tpath}, {cpath}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
