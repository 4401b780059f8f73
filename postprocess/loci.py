"""Yield-locus tables from the triaxial products: ``make loci``.

For each triaxial product (``runs/**/triax_P*.h5``) the yield point is where q_T
becomes constant (:func:`postprocess.yieldpoint.plateau.detect_plateau`), with (p, q) there; the
peak of q and the strain at which a stated fraction of contacts slides are recorded
as alternative yield points. Runs at the same sweep point (packing, P, model, N, I)
but different seeds are averaged into one locus point with error bars and a 95 %
interval. Per packing (and model, N, I) two Mohr–Coulomb-like lines are fitted to the
points, ``q = M p`` (through the origin) and ``q = M p + c``, and a power law
``q = q_ref (p/p_ref)^b`` whose b − 1 is the curvature, all weighted by the 95 % intervals;
the curvature is then regressed on the packings' ε (:mod:`postprocess.locus_stats` holds
the statistics, docs/loci.md the method).
With the paper's q = (σ_1 − σ_3)/2 in triaxial compression, Mohr–Coulomb
``(σ_1 − σ_3)/2 = ((σ_1 + σ_3)/2) sin φ`` reads ``q = M p`` with
``M = 3 sin φ / (3 − sin φ)``, i.e. ``sin φ = 3M / (3 + M)``.

The table layout (columns, units) is :data:`postprocess.contract.tables.LOCI_TABLES`; SI inside
the files, kPa only in the printed table.

Usage::

    python -m postprocess.loci [--runs runs] [--out results/loci] [--method mser] [--sliding 0.1]
"""
from __future__ import annotations

import argparse
import functools
import os
import sys

import numpy as np

from postprocess import locus_stats as LS
from postprocess.yieldpoint import peak as PK
from postprocess.contract import schema
from postprocess.contract import tables as TBL
from postprocess.contract.h5md import Product, SchemaError
from postprocess.yieldpoint.plateau import (DEFAULT_METHOD, FIXED_STRAIN, METHODS, PlateauNotReached, detect_plateau, peak_yield,
                      sliding_yield, strain_yield)
from postprocess.runs import RUNS_DIR, TRIAXIAL_GLOB, duplicate_runs, elastic_summary, find_triaxial, load_triaxial
from postprocess.contract.units import kPa
from postprocess.carried import carry
from postprocess.loci_io import read_rows, write_csv, write_hdf5

DEFAULT_OUT = os.path.join("results", "loci")
DEFAULT_SLIDING = 0.1
FIT_KEYS = ("packing", "model", "N", "inertial_number", "compaction_end", "preparation", "packing_id",
            "rotations", "boundary", "consolidation")
#: what makes a sweep point: the runs averaged over seeds share all of these (a packing tested as it
#: is never with a prepared one, two user packings never with each other)
POINT_KEYS = ("packing", "P_Pa", "model", "N", "inertial_number", "compaction_end", "preparation",
              "packing_id", "rotations", "boundary", "consolidation")
#: the preparation of products that do not record one (made before packings could be tested as they are)
PREPARATION_DEFAULT = "settle+compress"
#: generated packings: their seeds are averaged, so the seed, not the content, is their identity
GENERATED_PACKINGS = ("aniso", "iso")


# ------------------------------------------------------------------------------------------
# one run
# ------------------------------------------------------------------------------------------
def _blank(columns):
    return {c.name: (np.nan if c.dtype == "f" else (-1 if c.dtype == "i" else "")) for c in columns}


def _sweep_values(prm):
    packing = prm.get("packing", "")
    return {"packing": str(packing), "P_Pa": float(prm.get("P", np.nan)),
            "model": str(prm.get("model", "")), "N": int(prm.get("N", -1)),
            "inertial_number": float(prm.get("inertial_number", np.nan)),
            # products made before the servo end existed ended with the walls at rest
            "compaction_end": str(prm.get("compaction_end", "walls")),
            "preparation": str(prm.get("preparation", PREPARATION_DEFAULT)),
            "packing_id": packing_id(prm),
            "rotations": str(prm.get("rotations", "free")),
            # products made before the periodic cell existed are walled
            "boundary": str(prm.get("boundary", "walls")),
            # products made before the ramped consolidation were confined by a step
            "consolidation": str(prm.get("consolidation", "step"))}


def packing_id(prm):
    """Identity of a run's packing: empty for a generated one (seeds are averaged), else the
    packing file's content hash (``packing_hash``), or for older products its path."""
    packing = str(prm.get("packing", ""))
    if packing in GENERATED_PACKINGS:
        return ""
    return str(prm.get("packing_hash") or prm.get("packing_file") or packing)


def run_row(curves, method=DEFAULT_METHOD, sliding_threshold=DEFAULT_SLIDING):
    """The LOCI_RUNS row of one run (:class:`postprocess.runs.TriaxialCurves`).

    A run whose q_T never becomes constant gets ``status = "not_reached"`` with the
    partial estimate (onset guess, p and q there) and the reason.
    """
    row = _blank(TBL.LOCI_RUNS)
    prm = curves.parameters
    row.update(_sweep_values(prm))
    row["seed"] = int(prm.get("seed", -1))
    row["path"] = curves.path
    row["criterion"] = f"plateau:{method}"
    row["sliding_threshold"] = float(sliding_threshold)
    eps = curves.series.get("fabric_eps")
    if eps is not None and len(eps):
        row["fabric_eps0"] = float(eps[0])  # the ε the test starts from (the theory's input)
    row["phi_bulk_state"] = state_phi_bulk(curves.path, prm)
    if curves.q_T is None:
        row.update(status="error", reason="no stress_tangential: q_T unavailable")
    else:
        try:
            r = detect_plateau(curves.eps_q, curves.q_T, p=curves.p, q=curves.q, method=method)
            row["status"] = "ok"
        except PlateauNotReached as e:
            r = e.partial
            row.update(status="not_reached", reason=e.reason)
        if r is not None:
            row.update(eps_q_yield=r.strain, p_Pa=r.p, p_err_Pa=r.p_stderr, q_Pa=r.q,
                       q_err_Pa=r.q_stderr, qT_plateau_Pa=r.value, qT_plateau_err_Pa=r.stderr, g=r.g)
    s = curves.summary
    if np.isfinite(float(s.get("peak_q_over_p", np.nan))):
        # every control tick of the shear (postprocess/yieldpoint/peak.py): the peak between the records too
        row.update(peak_source="ticks", peak_q_over_p=s["peak_q_over_p"], peak_stress_ratio=s["peak_stress_ratio"],
                   eps_q_peak=s["eps_q_peak"], p_peak_Pa=s["peak_p"], q_peak_Pa=s["peak_q"])
    else:
        try:
            pk = peak_yield(curves.eps_q, curves.q, p=curves.p)
            qp = pk.q / pk.p
            row.update(peak_source="records", peak_q_over_p=qp, peak_stress_ratio=float(PK.ratio_of_q_over_p(qp)),
                       eps_q_peak=pk.strain, p_peak_Pa=pk.p, q_peak_Pa=pk.q)
        except PlateauNotReached:
            pass  # no peak within the record: the NaNs say so
    if curves.sliding_fraction is not None:
        try:
            sl = sliding_yield(curves.eps_q, curves.sliding_fraction, sliding_threshold,
                               p=curves.p, q=curves.q)
            row.update(eps_q_sliding=sl.strain, p_sliding_Pa=sl.p, q_sliding_Pa=sl.q)
        except PlateauNotReached:
            pass
    try:
        fx = strain_yield(curves.eps_q, curves.q, curves.p)
        row.update(eps_q_fixed=FIXED_STRAIN, p_fixed_Pa=fx.p, q_fixed_Pa=fx.q)
    except PlateauNotReached:
        row["eps_q_fixed"] = FIXED_STRAIN   # the record ends before it: NaN (p, q)
    row.update(elastic_columns(elastic_summary(curves.fine, s), s.get("p_dev_rms", 0.0)))
    return row


def state_phi_bulk(path, prm):
    """The bulk solid fraction of the prepared state a triaxial product at ``path`` started from:
    ``phi_bulk_final`` of the compressed product beside its input checkpoint (``input_file``,
    relative to the product's folder: ``compressed-aniso-dense.yade.gz`` → ``.h5``); NaN if
    that product is not there or records none."""
    name = str(prm.get("input_file", ""))
    if not name.endswith(".yade.gz"):
        return np.nan
    upstream = os.path.join(os.path.dirname(os.path.abspath(path)), name[: -len(".yade.gz")] + ".h5")
    try:
        return _phi_bulk_final(upstream, os.stat(upstream).st_mtime_ns)
    except (OSError, SchemaError, ValueError, KeyError):
        return np.nan


@functools.lru_cache(maxsize=256)
def _phi_bulk_final(path, mtime_ns):
    """``phi_bulk_final`` of the compressed product ``path`` as it was at ``mtime_ns`` (a state's
    seven pressures read it once)."""
    with Product(path) as pr:
        return float(pr.summary.get("phi_bulk_final", np.nan))


def mark_duplicates(rows, inputs, log=None):
    """Mark each run that repeats another by content (its sweep point and seed; a copy under
    another file name, or the same seed run twice) ``status = "duplicate"``, with the reason
    and a warning: the point counts it once (:func:`postprocess.runs.duplicate_runs`)."""
    use = [i for i, r in enumerate(rows) if r["status"] not in ("error", "untested")]
    keys = [tuple(rows[i][k] for k in POINT_KEYS) + (rows[i]["seed"],) for i in use]
    found = duplicate_runs(keys, [inputs[i] for i in use], [rows[i]["path"] for i in use])
    for k, why in found.items():
        rows[use[k]].update(status="duplicate", reason=why)
        if log:
            log(f"loci: WARNING: {rows[use[k]]['path']}: {why}")


def read_runs_table(path):
    """The rows of a runs table at ``path`` (LOCI_RUNS columns, ``loci_runs.csv``) as dicts of
    Python scalars, in file order."""
    return read_rows(path, TBL.LOCI_RUNS)


def run_key(row):
    """A run's identity in a runs table: its sweep point and seed."""
    return tuple(row[k] for k in POINT_KEYS) + (row["seed"],)


def carried_runs(path, rows, method=DEFAULT_METHOD, sliding_threshold=DEFAULT_SLIDING):
    """``rows`` and the rows of the committed runs table ``path`` whose run is not among them
    (:mod:`postprocess.carried`): every row but the unreadable products' (``error``, no key).

    Raises
    ------
    ValueError
        If the committed rows were measured with another plateau detector or sliding threshold
        than this build's: a table of one criterion, or none.
    """
    kept = [r for r in read_runs_table(path) if r["status"] != "error"]
    want = (f"plateau:{method}", float(sliding_threshold))
    other = sorted({(r["criterion"], r["sliding_threshold"]) for r in kept} - {want})
    if other:
        raise ValueError(f"--keep {path}: its rows were measured with (criterion, sliding threshold) {other}, "
                         f"this build with {want}: rebuild that table from its runs, or keep none")
    return carry(rows, kept, run_key)


def elastic_columns(s, p_dev_rms=0.0):
    """The runs table's elastic-limit columns from the elastic limit's ``/summary`` entries ``s``
    (:func:`postprocess.runs.elastic_summary`; NaN if there is none); the p error is the shear's
    rms p deviation; every column but the method NaN if there is no limit."""
    if not np.isfinite(float(s.get("elastic_limit_q_over_p", np.nan))):
        return {"elastic_method": str(s.get("elastic_limit_method", "")), "eps_q_elastic": np.nan,
                "p_elastic_Pa": np.nan, "p_elastic_err_Pa": np.nan, "q_elastic_Pa": np.nan, "q_elastic_err_Pa": np.nan}
    p, r = float(s["elastic_limit_p"]), float(s["elastic_limit_q_over_p"])
    return {"elastic_method": str(s["elastic_limit_method"]), "eps_q_elastic": float(s["elastic_limit_eps_q"]),
            "p_elastic_Pa": p, "p_elastic_err_Pa": p * float(p_dev_rms), "q_elastic_Pa": r * p,
            "q_elastic_err_Pa": p * float(s["elastic_limit_q_over_p_stderr"])}


# ------------------------------------------------------------------------------------------
# seeds → points, points → fits
# ------------------------------------------------------------------------------------------
def aggregate(rows):
    """Average the ``ok`` runs of each sweep point over seeds (LOCI_POINTS rows, no residuals).

    The error bar is SD/sqrt(n) over seeds for n ≥ 2 (it contains the within-run noise
    and the packing-to-packing scatter), and the run's own standard error for n = 1.
    """
    groups = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        key = tuple(r[k] for k in POINT_KEYS)
        groups.setdefault(key, []).append(r)
    points = []
    for key in sorted(groups, key=lambda k: (k[:1] + k[2:], k[1])):   # P last
        g = groups[key]
        pt = _blank(TBL.LOCI_POINTS)
        pt.update(dict(zip(POINT_KEYS, key)))
        n = len(g)
        pt["n_seeds"] = n
        pt["seeds"] = ";".join(str(r["seed"]) for r in sorted(g, key=lambda r: r["seed"]))
        for col in ("p_Pa", "q_Pa", "eps_q_yield"):
            v = np.array([r[col] for r in g], float)
            pt[col] = float(v.mean())
            if n >= 2:
                err = float(v.std(ddof=1) / np.sqrt(n))
            elif col == "eps_q_yield":
                err = 0.0
            else:
                err = float(g[0][col.replace("_Pa", "_err_Pa")])
            pt[col.replace("_Pa", "_err_Pa") if col != "eps_q_yield" else "eps_q_yield_err"] = err
        for col in ("peak_q_over_p", "peak_stress_ratio"):
            v = np.array([r[col] for r in g], float)
            pt[col] = float(v.mean())
            pt[col + "_err"] = float(v.std(ddof=1) / np.sqrt(n)) if n >= 2 else 0.0
        pt["q_over_p"] = pt["q_Pa"] / pt["p_Pa"]
        pt["q_over_p_err"] = abs(pt["q_over_p"]) * float(np.hypot(pt["q_err_Pa"] / pt["q_Pa"],
                                                                   pt["p_err_Pa"] / pt["p_Pa"]))
        _intervals(pt, g)
        points.append(pt)
    return points


def _intervals(pt, g):
    """The 95 % interval columns of point ``pt`` from its ``ok`` runs ``g`` (postprocess.locus_stats)."""
    col = {c: np.array([r[c] for r in g], float) for c in ("p_Pa", "p_err_Pa", "q_Pa", "q_err_Pa")}
    qp = col["q_Pa"] / col["p_Pa"]
    qp_err = np.abs(qp) * np.hypot(col["q_err_Pa"] / col["q_Pa"], col["p_err_Pa"] / col["p_Pa"])
    ip = LS.point_interval(col["p_Pa"], col["p_err_Pa"])
    iq = LS.point_interval(col["q_Pa"], col["q_err_Pa"])
    pt.update(ci_source=iq["source"], ci_dof=float(iq["dof"]), p_ci95_Pa=ip["half_width"],
              q_ci95_Pa=iq["half_width"], q_over_p_ci95=LS.point_interval(qp, qp_err)["half_width"])
    for col in ("fabric_eps0", "phi_bulk_state"):
        v = np.array([r.get(col, np.nan) for r in g], float)   # a table of an older version has no phi_bulk_state
        v = v[np.isfinite(v)]
        if v.size:
            pt[col] = float(v.mean())
            pt[col + "_err"] = float(v.std(ddof=1) / np.sqrt(v.size)) if v.size >= 2 else 0.0


def seed_loci(rows):
    """``{fit key: [(p, q, p_err, q_err) of one seed's ok runs], ...}`` for the per-seed curvature."""
    by = {}
    for r in rows:
        if r["status"] != "ok":
            continue
        key = tuple(r[k] for k in FIT_KEYS)
        by.setdefault(key, {}).setdefault(r["seed"], []).append(r)
    return {key: [tuple(np.array([r[c] for r in g], float) for c in ("p_Pa", "q_Pa", "p_err_Pa", "q_err_Pa"))
                  for _, g in sorted(seeds.items())] for key, seeds in by.items()}


def fit_points(points, rows=None):
    """Mohr–Coulomb and power-law fits per (packing, model, N, I, ...); fills the residual
    columns of ``points``. Weighted by the points' 95 % intervals (:func:`postprocess.locus_stats.fit_locus`).

    Returns
    -------
    (list of dict, list of dict)
        LOCI_FITS rows (two per group: ``origin`` and ``intercept``) and LOCI_CURVATURE rows
        (one per group: the power law and its test of b = 1; with ``rows``, the runs table's
        rows, also the per-seed b's, :func:`postprocess.locus_stats.curvature_over_seeds`).
    """
    per_seed = seed_loci(rows) if rows is not None else {}
    groups = {}
    for i, pt in enumerate(points):
        groups.setdefault(tuple(pt[k] for k in FIT_KEYS), []).append(i)
    fits, curvature = [], []
    z = LS.normal_quantile()
    fit_cols = {c.name for c in TBL.LOCI_FITS}
    for key in sorted(groups, key=str):
        # a point whose interval is not finite and positive (cannot happen for an ok run) is not fitted
        idx = [i for i in groups[key] if np.isfinite(points[i]["q_ci95_Pa"]) and points[i]["q_ci95_Pa"] > 0
               and np.isfinite(points[i]["p_ci95_Pa"])]
        p = np.array([points[i]["p_Pa"] for i in idx])
        q = np.array([points[i]["q_Pa"] for i in idx])
        # weights: the σ a normal variable with the point's 95 % interval would have
        sp = np.array([points[i]["p_ci95_Pa"] for i in idx]) / z
        sq = np.array([points[i]["q_ci95_Pa"] for i in idx]) / z
        f3 = LS.fit_locus(p, q, sp, sq)
        for name in ("origin", "intercept"):
            f = f3[name]
            for j, i in enumerate(idx):
                points[i]["resid_" + name + "_Pa"] = float(f["residuals"][j])
            row = _blank(TBL.LOCI_FITS)
            row.update(dict(zip(FIT_KEYS, key)))
            row.update({k: v for k, v in f.items() if k in fit_cols and k not in FIT_KEYS})
            row["phi_deg"] = LS.friction_angle_deg(row["M"])
            fits.append(row)
        pw = f3["power"]
        row = _blank(TBL.LOCI_CURVATURE)
        row.update(dict(zip(FIT_KEYS, key)))
        row.update({c.name: pw[c.name] for c in TBL.LOCI_CURVATURE if c.name in pw and c.name not in FIT_KEYS})
        w = np.array([points[i]["n_seeds"] for i in idx], float)
        for col in ("fabric_eps0", "phi_bulk_state"):
            v = np.array([points[i].get(col, np.nan) for i in idx], float)
            ok = np.isfinite(v)
            row[col] = float(np.average(v[ok], weights=w[ok])) if ok.any() else np.nan
        row["curved"] = -1 if not np.isfinite(pw["b"]) else int(pw["b_pvalue"] < 1 - LS.CONFIDENCE)
        sl = [lc for lc in per_seed.get(key, []) if np.all(lc[3] > 0) and np.all(np.isfinite(lc[2]))]
        bs = LS.curvature_over_seeds(sl)
        row.update(n_seed_loci=bs["n"], b_seeds=bs["mean"], b_seeds_ci95=bs["half_width"] if bs["n"] >= 2 else np.nan)
        curvature.append(row)
    return fits, curvature


_TREND_KEYS = TBL.TREND_KEYS


def trend_rows(curvature):
    """LOCI_TREND rows: the curvature b regressed on ε across the packings of each
    (model, N, I, rotations, boundary) (:func:`postprocess.locus_stats.curvature_trend`)."""
    groups = {}
    for r in curvature:
        groups.setdefault(tuple(r[k] for k in _TREND_KEYS), []).append(r)
    out = []
    for key in sorted(groups, key=str):
        g = groups[key]
        t = LS.curvature_trend([r["fabric_eps0"] for r in g], [r["b"] for r in g], [r["b_err"] for r in g])
        row = _blank(TBL.LOCI_TREND)
        row.update(dict(zip(_TREND_KEYS, key)))
        row.update({c.name: t[c.name] for c in TBL.LOCI_TREND if c.name in t})
        used = [r for r in g if np.isfinite(r["fabric_eps0"]) and np.isfinite(r["b"])]
        row["packings"] = ";".join(f"{r['packing']}[{r['compaction_end']}]" for r in used)
        out.append(row)
    return out


# ------------------------------------------------------------------------------------------
# tables: build, write, read
# ------------------------------------------------------------------------------------------
def table_columns(rows, spec):
    """List of row dicts → {column: ndarray} in schema order and dtype."""
    out = {}
    for c in spec:
        vals = [r.get(c.name) for r in rows]
        if c.dtype == "f":
            out[c.name] = np.array([np.nan if v is None else float(v) for v in vals], dtype=float)
        elif c.dtype == "i":
            out[c.name] = np.array([-1 if v is None else int(v) for v in vals], dtype=np.int64)
        else:
            out[c.name] = np.array(["" if v is None else str(v) for v in vals], dtype=object)
    return out


#: statuses of runs no yield measure counts (the runs table keeps them, with the reason)
LEFT_OUT = ("error", "duplicate", "untested")


def leave_out_untested(row, summary, log=None):
    """Mark a run made outside the tested ranges (its ``/summary``
    :data:`~postprocess.contract.schema.OUTSIDE_TESTED`) ``status = "untested"``, the reasons as
    its reason, and say so in one line: a run, not yet physics, is no point of a fitted locus."""
    reasons = schema.untested_reasons(summary)
    if not reasons or row["status"] == "error":
        return
    why = "outside the tested range: " + schema.TESTED_SEPARATOR.join(reasons)
    row.update(status="untested", reason=why)
    if log:
        log(f"loci: {row['path']}: left out of the fits, {schema.untested_tag(summary)} "
            f"(--include-untested, make loci INCLUDE_UNTESTED=1, puts it back)")


def build(paths, method=DEFAULT_METHOD, sliding_threshold=DEFAULT_SLIDING, log=None, include_untested=False,
          keep=None):
    """Loci tables from triaxial product paths.

    A run made outside the tested ranges is left out of the points and fits (``status =
    "untested"``, one line each in ``log``) unless ``include_untested``. With ``keep``, a
    committed runs table, its rows of the runs not among ``paths`` join them
    (:func:`carried_runs`).

    Returns
    -------
    dict
        ``{"runs": {col: array}, "points": {...}, "fits": {...}}`` (schema LOCI_TABLES).
    """
    rows, inputs = [], []
    for path in paths:
        inputs.append(None)
        try:
            curves = load_triaxial(path)
        except Exception as e:  # one unreadable product must not sink the table
            row = _blank(TBL.LOCI_RUNS)
            row.update(path=str(path), status="error", reason=f"{type(e).__name__}: {e}",
                       criterion=f"plateau:{method}", sliding_threshold=sliding_threshold)
            rows.append(row)
            if log:
                log(f"loci: {path}: unreadable ({e})")
            continue
        row = run_row(curves, method, sliding_threshold)
        inputs[-1] = curves.parameters.get("input_sha256")
        if log and row["status"] != "ok":
            log(f"loci: {path}: {row['status']}: {row['reason']}")
        if not include_untested:
            leave_out_untested(row, curves.summary, log)
        rows.append(row)
    if keep:
        n = len(rows)
        rows = carried_runs(keep, rows, method, sliding_threshold)
        inputs += [None] * (len(rows) - n)
        if log:
            log(f"loci: {len(rows) - n} run(s) carried from {keep}")
    mark_duplicates(rows, inputs, log)
    points = aggregate(rows)
    fits, curvature = fit_points(points, rows)
    return {"runs": table_columns(rows, TBL.LOCI_RUNS), "points": table_columns(points, TBL.LOCI_POINTS),
            "fits": table_columns(fits, TBL.LOCI_FITS), "curvature": table_columns(curvature, TBL.LOCI_CURVATURE),
            "trend": table_columns(trend_rows(curvature), TBL.LOCI_TREND)}





def printed_rows(rows, line, fitted, verdict, indent="  "):
    """The printed lines of result ``rows``: each distinct line once (sets of rows that came out the
    same, e.g. with and without a pressure cut above every pressure, are one), the rows not fitted
    left out and counted in one line that says why (their verdicts).

    Parameters
    ----------
    rows : list of dict
    line : callable
        The line of a row (without ``indent``).
    fitted : callable
        Whether a row was fitted.
    verdict : callable
        Why a row was not fitted (``"not fitted: 2 points (...)"``).
    """
    shown = list(dict.fromkeys(line(r) for r in rows if fitted(r)))
    not_fitted = {line(r): verdict(r) for r in rows if not fitted(r)}
    out = [indent + ln for ln in shown]
    if not_fitted:
        why = {}
        for v in not_fitted.values():
            v = str(v).split(": ", 1)[1] if str(v).startswith(("not fitted: ", "no trend fitted: ")) else str(v)
            why[v] = why.get(v, 0) + 1
        out.append(f"{indent}{len(not_fitted)} not fitted, not listed: "
                   + "; ".join(f"{n} × {v}" if n > 1 else v for v, n in sorted(why.items(), key=lambda kv: -kv[1])))
    return out


def format_table(tables):
    """Human-readable points and fits, stresses in kPa."""
    pts, fits = tables["points"], tables["fits"]
    lines = [f"{'packing':<8} {'model':<6} {'N':>6} {'I':>7} {'P kPa':>7} {'n':>2} "
             f"{'p kPa':>16} {'q kPa':>16} {'q/p':>13} {'ε_q':>7} {'peak q/p':>8} {'preparation':<15}"]
    for i in range(len(pts["packing"])):
        lines.append(
            f"{pts['packing'][i]:<8} {pts['model'][i]:<6} {pts['N'][i]:>6} {pts['inertial_number'][i]:>7.0e} "
            f"{kPa(pts['P_Pa'][i]):>7g} {pts['n_seeds'][i]:>2} "
            f"{kPa(pts['p_Pa'][i]):>9.1f} ± {kPa(pts['p_err_Pa'][i]):<5.1f}"
            f"{kPa(pts['q_Pa'][i]):>9.1f} ± {kPa(pts['q_err_Pa'][i]):<5.1f}"
            f"{pts['q_over_p'][i]:>6.3f} ± {pts['q_over_p_err'][i]:<5.3f}{pts['eps_q_yield'][i]:>7.4f} "
            f"{pts['peak_q_over_p'][i]:>8.4f} {pts['preparation'][i]:<15}")
    lines.append("")
    lines.append(f"{'packing':<8} {'model':<6} {'N':>6} {'fit':<9} {'n':>2} {'M':>15} {'c kPa':>15} "
                 f"{'φ deg':>6} {'rms kPa':>8} {'χ²_red':>7}")
    for i in range(len(fits["fit"])):
        lines.append(
            f"{fits['packing'][i]:<8} {fits['model'][i]:<6} {fits['N'][i]:>6} {fits['fit'][i]:<9} "
            f"{fits['n_points'][i]:>2} {fits['M'][i]:>7.4f} ± {fits['M_err'][i]:<6.4f}"
            f"{kPa(fits['c_Pa'][i]):>7.1f} ± {kPa(fits['c_err_Pa'][i]):<6.1f}"
            f"{fits['phi_deg'][i]:>6.1f} {kPa(fits['rms_resid_Pa'][i]):>8.2f} {fits['chi2_red'][i]:>7.2f}")
    cur, tr = tables.get("curvature"), tables.get("trend")
    if cur is not None and len(cur["packing"]):
        lines.append("")
        lines.append("curvature (q = q_ref (p/p_ref)^b; 95 % intervals):")
        for i in range(len(cur["packing"])):
            lines.append(f"  {cur['packing'][i]} [{cur['compaction_end'][i]}] {cur['model'][i]} N={cur['N'][i]} "
                         f"ε={cur['fabric_eps0'][i]:.4f}: {cur['verdict'][i]}"
                         + (f"; per-seed loci: b = {cur['b_seeds'][i]:.3f} ± {cur['b_seeds_ci95'][i]:.3f} "
                            f"({cur['n_seed_loci'][i]} seeds)" if np.isfinite(cur['b_seeds_ci95'][i]) else ""))
    if tr is not None and len(tr["model"]):
        lines.append("curvature against ε across packings:")
        lines += printed_rows(range(len(tr["model"])),
                              lambda i: f"{tr['model'][i]} N={tr['N'][i]} I={tr['inertial_number'][i]:g}: {tr['verdict'][i]}",
                              lambda i: np.isfinite(tr["slope"][i]), lambda i: tr["verdict"][i])
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.loci", description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="*", help="triaxial products (default: RUNS/**/triax_P*.h5)")
    ap.add_argument("--runs", default=RUNS_DIR, help="directory searched for products (default runs)")
    ap.add_argument("--out", default=DEFAULT_OUT,
                    help="output stem: STEM.h5 and STEM_{runs,points,fits}.csv (default results/loci)")
    ap.add_argument("--method", default=DEFAULT_METHOD, choices=METHODS, help="plateau detector")
    ap.add_argument("--sliding", type=float, default=DEFAULT_SLIDING,
                    help="fraction of sliding contacts for the alternative yield point (default 0.1)")
    ap.add_argument("--include-untested", action="store_true",
                    help="fit the runs made outside the tested ranges too (their /summary outside_tested_range; "
                         "default: left out, one line each)")
    ap.add_argument("--keep", metavar="RUNS_CSV",
                    help="a committed runs table (loci_runs.csv) whose rows of the runs not found here are kept: "
                         "a campaign's tables grown part by part (postprocess/carried.py)")
    a = ap.parse_args(argv)
    if a.keep:          # refused before any product is read
        if not os.path.isfile(a.keep):
            ap.error(f"--keep {a.keep}: no such runs table (a loci_runs.csv of make loci)")
        try:
            carried_runs(a.keep, [], a.method, a.sliding)
        except ValueError as e:
            ap.error(str(e))
    paths = a.paths or find_triaxial(a.runs, TRIAXIAL_GLOB)
    if not paths and not a.keep:
        print(f"loci: no triaxial products under {a.runs}/{TRIAXIAL_GLOB}; run `make batch` or "
              f"`make triaxial` first", file=sys.stderr)
        return 1
    tables = build(paths, a.method, a.sliding, log=lambda m: print(m, file=sys.stderr),
                   include_untested=a.include_untested, keep=a.keep)
    h5 = write_hdf5(tables, a.out + ".h5", meta={"criterion": f"plateau:{a.method}",
                                                  "sources": list(map(str, paths)) + ([a.keep] if a.keep else [])})
    csvs = write_csv(tables, a.out)
    print(format_table(tables))
    n_ok = int(np.sum(tables["runs"]["status"] == "ok"))
    n_out = int(np.sum(tables["runs"]["status"] == "untested"))
    print(f"\nloci: {n_ok}/{len(tables['runs']['status'])} runs reached the q_T plateau"
          + (f" and are fitted ({n_out} outside the tested range left out)" if n_out else "")
          + f"; wrote {h5}, " + ", ".join(csvs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
