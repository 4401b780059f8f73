"""Speed against accuracy: the convergence study of the DEM yield point (``make study``).

Each triaxial product of a study is one setting of the numerical knobs around a
baseline: the target inertial number ``I``, the scene size ``N``, the time-step
safety factor ``dt_safety``, the recording interval ``record_strain`` and the
contact ``model``. For each product the yield point q/p (paper's q at the q_T
plateau, :func:`postprocess.loci.run_row`) and its cost (wall-clock seconds of the
shear stage, and particle-steps) are tabulated; for each knob the deviation from
the converged value (the most accurate setting of that knob, all else at the
baseline) is given with an error bar, and the settings that no other beats in both
cost and accuracy form the Pareto front.

Usage::

    python -m postprocess.study [--runs runs/study] [--out docs/study] [--tol 0.02]
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from postprocess.contract.atomic import atomic_write
from postprocess.contract.h5md import Product
from postprocess.contract.units import kPa
from postprocess.loci import run_row
from postprocess.runs import find_triaxial, load_triaxial

#: study products (named apart from triax_P*.h5 so that make loci leaves them out)
STUDY_GLOB = "**/study_P*.h5"
#: knobs of the study and which end of each is the accurate one
KNOBS = {
    "inertial_number": "min",   # slower is more quasi-static
    "N": "max",                 # more spheres, fewer wall effects
    "dt_safety": "min",         # smaller steps integrate better
    "record_strain": "min",     # denser records locate the plateau better
    "model": None,              # no order: compared, not converged
    "compaction_end": None,     # how the compression ended (walls at rest | stress servo)
}
#: extra contexts in which a knob is compared: the linear model does not survive the
#: fixed-wall end of the compaction (docs/compress.md), so Hertz and linear are also compared
#: after a servo-controlled end
CONTEXTS = {"model": ({"compaction_end": "servo"},)}
#: the baseline of the study: the defaults of ``make triaxial`` (Makefile N, I; triaxial.py dt, interval)
BASELINE = {"packing": "aniso", "N": 2000, "seed": 1, "model": "hertz", "inertial_number": 1e-3,
            "dt_safety": 0.5, "record_strain": 1e-3, "compaction_end": "walls"}
#: the value of a setting key in products made before the key existed
DEFAULTS = {"compaction_end": "walls"}
#: the keys that define one setting (plus P, packing and seed)
SETTING_KEYS = ("P", "packing", "seed") + tuple(KNOBS)


def _num(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return v


def collect(paths, log=None):
    """One record per triaxial product: its setting, yield q/p with standard error and cost.

    Returns
    -------
    list of dict
        Keys: the :data:`SETTING_KEYS`, ``q_over_p``, ``q_over_p_err``, ``status``,
        ``wall_s`` (shear-stage wall time [s], NaN if not recorded), ``steps``
        (shear-stage time steps), ``particle_steps``, ``path``.
    """
    out = []
    for path in paths:
        try:
            c = load_triaxial(path)
        except Exception as e:  # noqa: BLE001 - one unreadable run must not stop the study
            if log:
                log(f"study: skipping {path}: {e}")
            continue
        row = run_row(c)
        prm, summ = c.parameters, _summary(path)
        rec = {k: _num(prm.get(k, DEFAULTS.get(k))) for k in SETTING_KEYS}
        rec["path"] = path
        rec["status"] = row["status"]
        qp = row["q_Pa"] / row["p_Pa"] if row["p_Pa"] else np.nan
        rel = np.hypot(row["q_err_Pa"] / row["q_Pa"], row["p_err_Pa"] / row["p_Pa"]) if row["p_Pa"] else np.nan
        rec["q_over_p"], rec["q_over_p_err"] = float(qp), float(abs(qp) * rel)
        # the triaxial stage times its shear phase (a resumed run: its last segment only)
        rec["wall_s"] = float(summ.get("shear_seconds_last_run") or np.nan)
        rec["total_wall_s"] = float(summ.get("wall_seconds_last_run") or np.nan)
        steps = summ.get("shear_steps_last_run") or (c.step[-1] - c.step[0] if len(c.step) else np.nan)
        rec["steps"] = float(steps)
        rec["particle_steps"] = float(steps) * float(rec["N"]) if rec["N"] == rec["N"] else np.nan
        out.append(rec)
    return out


def _summary(path):
    with Product(path) as run:
        return run.summary


def convergence(records, knob, baseline, tol=0.02, extra_err=0.0):
    """Deviation of q/p from the converged value as one knob varies, others at baseline.

    Parameters
    ----------
    records : list of dict
        From :func:`collect`.
    knob : str
        A key of :data:`KNOBS`.
    baseline : dict
        The baseline values of the other knobs (and ``P``, ``packing``).
    tol : float
        Accuracy target (relative) used to mark the settings within it.
    extra_err : float
        Added in quadrature to the error of single-seed values (the seed scatter, when
        the knob changes the packing).

    Returns
    -------
    list of dict
        Per value of the knob (sorted, accurate end last for ordered knobs): ``value``,
        ``q_over_p`` (seed mean), ``err`` (SD/√n over seeds, or the run's own standard
        error for one seed), ``n``, ``wall_s`` (mean), ``deviation`` (relative to the
        reference), ``deviation_err``, ``within_tol``, ``reference`` (bool).
    """
    if knob not in KNOBS:
        raise ValueError(f"knob={knob!r} unknown; allowed: {sorted(KNOBS)}")
    fixed = {k: v for k, v in baseline.items() if k != knob}
    sel = [r for r in records if r["status"] == "ok"
           and all(_same(r.get(k, DEFAULTS.get(k)), v) for k, v in fixed.items())]
    groups = {}
    for r in sel:
        groups.setdefault(r.get(knob, DEFAULTS.get(knob)), []).append(r)
    if not groups:
        return []
    rows = []
    for value, g in groups.items():
        v = np.array([r["q_over_p"] for r in g])
        err = (float(v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1
               else float(np.hypot(g[0]["q_over_p_err"], extra_err)))
        rows.append({"value": value, "q_over_p": float(v.mean()), "err": err, "n": len(v),
                     "wall_s": float(np.nanmean([r["wall_s"] for r in g])),
                     "particle_steps": float(np.nanmean([r["particle_steps"] for r in g]))})
    order = KNOBS[knob]
    if order is None:
        rows.sort(key=lambda r: str(r["value"]))
        ref = next((r for r in rows if _same(r["value"], baseline.get(knob))), rows[0])
    else:
        rows.sort(key=lambda r: r["value"], reverse=(order == "min"))
        ref = rows[-1]  # the accurate end
    for r in rows:
        r["reference"] = r is ref
        r["deviation"] = (r["q_over_p"] - ref["q_over_p"]) / ref["q_over_p"]
        r["deviation_err"] = (0.0 if r is ref else
                              float(np.hypot(r["err"], ref["err"]) / abs(ref["q_over_p"])))
        r["within_tol"] = bool(abs(r["deviation"]) <= tol)
    return rows


def _same(a, b):
    if isinstance(a, float) and isinstance(b, (int, float)):
        return np.isclose(a, float(b), rtol=1e-9)
    return a == b


def pareto_front(points):
    """Indices of the points not beaten in both cost and error.

    Parameters
    ----------
    points : sequence of (cost, error)
        Lower is better for both.

    Returns
    -------
    list of int
        Indices on the front, sorted by cost.
    """
    pts = [(float(c), float(e), i) for i, (c, e) in enumerate(points)
           if np.isfinite(c) and np.isfinite(e)]
    pts.sort()
    front, best = [], np.inf
    for c, e, i in pts:
        if e < best:
            front.append(i)
            best = e
    return front


def cheapest_within(rows, tol):
    """The cheapest row (fewest particle-steps) of :func:`convergence` whose |deviation| + error ≤ tol."""
    ok = [r for r in rows if abs(r["deviation"]) + r["deviation_err"] <= tol]
    # cost in particle-steps: wall time on a shared core varies by 2x between runs
    return min(ok, key=lambda r: r["particle_steps"] if np.isfinite(r["particle_steps"]) else r["wall_s"],
               default=None)


def seed_scatter(records, baseline):
    """SD of q/p over the seeds at the baseline (packing-to-packing scatter), NaN if < 2 seeds."""
    fixed = {k: v for k, v in baseline.items() if k != "seed"}
    v = [r["q_over_p"] for r in records if r["status"] == "ok"
         and all(_same(r.get(k, DEFAULTS.get(k)), x) for k, x in fixed.items())]
    return float(np.std(v, ddof=1)) if len(v) > 1 else float("nan")


def analyse(records, baseline=None, tol=0.02):
    """Convergence tables of every knob at every pressure, the seed scatter and the Pareto front.

    A knob's settings share the packing of the baseline seed (paired comparison), so
    their error bars are the runs' own standard errors; changing N changes the packing,
    so each N row averages all the seeds run at that N (error SD/√n), and a single-seed
    N row gets the baseline seed scatter added in quadrature.

    Returns
    -------
    dict
        ``{P: {"seed_sd": float, "knobs": {knob: rows}, "front": [(knob, value)]}}``.
    """
    baseline = dict(BASELINE if baseline is None else baseline)
    out = {}
    for P in sorted({r["P"] for r in records if r["P"] == r["P"]}):
        b = dict(baseline, P=P)
        sd = seed_scatter(records, b)
        knobs = {}
        for knob in KNOBS:
            extra = sd if knob == "N" and np.isfinite(sd) else 0.0
            # N changes the packing anyway: its rows average every seed run at that N
            bk = {k: v for k, v in b.items() if k != "seed"} if knob == "N" else b
            for ctx in ({},) + CONTEXTS.get(knob, ()):
                rows = convergence(records, knob, dict(bk, **ctx), tol=tol, extra_err=extra)
                if len(rows) < 2:
                    continue
                knobs[knob_key(knob, ctx)] = rows
        pts, names = [], []
        for knob, rows in knobs.items():
            if KNOBS.get(knob) is None:   # unordered, or a knob in another context
                continue
            for r in rows:
                pts.append((r["particle_steps"], abs(r["deviation"]) + r["deviation_err"]))
                names.append((knob, r["value"]))
        nr = sorted(os.path.relpath(os.path.dirname(r["path"]), "runs/study") for r in records
                    if r["P"] == P and r["status"] != "ok")
        out[P] = {"seed_sd": sd, "knobs": knobs, "front": [names[i] for i in pareto_front(pts)],
                  "not_reached": nr}
    return out


def knob_key(knob, ctx):
    """Name of a knob's table: the knob, or ``"model (compaction_end=servo)"`` in a context."""
    return knob if not ctx else f"{knob} (" + ", ".join(f"{k}={v}" for k, v in ctx.items()) + ")"


def format_report(result, tol):
    lines = []
    for P, res in result.items():
        lines.append(f"\n=== P = {kPa(P):g} kPa   (seed-to-seed SD of q/p at the baseline: "
                     f"{res['seed_sd']:.4f})")
        for knob, rows in res["knobs"].items():
            lines.append(f"{knob}   (reference: {'baseline' if KNOBS.get(knob) is None else 'the most accurate value'})")
            lines.append(f"{'value':>10} {'n':>2} {'q/p':>8} {'±':>7} {'dev %':>7} {'±':>6} {'shear s':>8} "
                         f"{'p-steps':>9}")
            for r in rows:
                lines.append(f"{str(r['value']):>10} {r['n']:>2} {r['q_over_p']:8.4f} {r['err']:7.4f} "
                             f"{100 * r['deviation']:7.2f} {100 * r['deviation_err']:6.2f} {r['wall_s']:8.1f} "
                             f"{r['particle_steps']:9.2e}" + ("  ref" if r["reference"] else ""))
            best = cheapest_within(rows, tol)
            if best is not None and KNOBS.get(knob) is not None:
                lines.append(f"  cheapest within {100 * tol:g} % (deviation + error bar): {knob} = {best['value']}")
        bad = [r for r in res.get("not_reached", [])]
        if bad:
            lines.append("no q_T plateau within the strain limit (left out): " + ", ".join(bad))
        lines.append("Pareto front (cost vs |deviation| + error): "
                     + ", ".join(f"{k}={v}" for k, v in res["front"]))
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.study", description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", default=os.path.join("runs", "study"), help="directory of study products")
    ap.add_argument("--out", default=os.path.join("docs", "study"), help="output directory")
    ap.add_argument("--tol", type=float, default=0.02, help="relative accuracy target (default 0.02)")
    a = ap.parse_args(argv)
    if not 0 < a.tol < 1:
        ap.error(f"--tol={a.tol}: allowed 0 < tol < 1")
    paths = find_triaxial(a.runs, pattern=STUDY_GLOB)
    if not paths:
        print(f"study: no study products ({STUDY_GLOB}) under {a.runs}; run `make study` first",
              file=sys.stderr)
        return 1
    recs = collect(paths, log=lambda m: print(m, file=sys.stderr))
    result = analyse(recs, tol=a.tol)
    print(format_report(result, a.tol))

    def dump(tmp):
        with open(tmp, "w") as fh:
            json.dump({"tol": a.tol, "baseline": BASELINE, "records": recs,
                       "analysis": {f"{P:g}": r for P, r in result.items()}}, fh, indent=1, default=str)
    atomic_write(os.path.join(a.out, "study.json"), dump)
    return 0


if __name__ == "__main__":
    sys.exit(main())
