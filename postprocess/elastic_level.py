"""The elastic-limit loci's sensitivity to the irreversibility level W* of the measure.

The elastic limit is where the excess frictional dissipation over p V reaches W* = 1e-4
(:mod:`postprocess.yieldpoint.elastic`, docs/yield.md): a stated choice, like metals' 0.2 %
offset. A locus's exponent b, and the difference of two states' b's, may depend on it. This
module measures every run of a loci runs table again at other levels, on the product's fine
records (the same crossing, bootstrap and confined-creep term), and fits the loci of each level
as ``make loci`` does (:func:`postprocess.loci_measures.measure_loci`,
:func:`postprocess.loci_measures.claim`): the spread over levels is the measure's own systematic
uncertainty, beside the statistical intervals.

    python -m postprocess.elastic_level docs/figures/paper/loci_runs.csv [--levels 3e-5 1e-4 3e-4] [--out ...]

The runs table's ``path`` column names the products; a run whose product is not there, or has
no fine records, is left out of every level, unless ``--keep`` names an earlier ``--runs-out``
table that holds it (a campaign's tables grown part by part: :mod:`postprocess.carried`).

    python -m postprocess.elastic_level RUNS_CSV --out LEVEL_CSV --runs-out LEVEL_RUNS_CSV [--keep LEVEL_RUNS_CSV]
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from postprocess import loci, loci_io
from postprocess.carried import carry
from postprocess import loci_measures as LM
from postprocess.contract import tables as TBL
from postprocess.contract.h5md import Product
from postprocess.runs import elastic_summary, fine_records

#: the levels measured by default: a factor of about 3 either side of the default
LEVELS = (3e-5, 1e-4, 3e-4)


def limits(path, levels):
    """``{level: (elastic-limit /summary entries, rms p deviation)}`` of the product at ``path``,
    measured again on its fine records (:func:`postprocess.runs.elastic_summary`), or None without
    fine records."""
    with Product(path) as pr:
        fine, summary = fine_records(pr), dict(pr.summary)
    if fine is None or np.any(np.isfinite(fine["sliding_interior"])):
        return None                      # a crystal's limit is its first sliding, no level
    return {level: (elastic_summary(fine, summary, level), float(summary.get("p_dev_rms", 0.0))) for level in levels}


def level_rows(runs, levels, log=print):
    """``{level: LOCI_RUNS rows with their elastic columns measured at that level}`` of the runs
    table's rows whose product has fine records, except those it left out (a duplicate, one
    outside the tested ranges: :data:`postprocess.loci.LEFT_OUT`); a run whose q_T plateau was not
    reached has an elastic limit all the same."""
    out = {level: [] for level in levels}
    for r in runs:
        if r["status"] in loci.LEFT_OUT:
            continue
        try:
            got = limits(r["path"], levels)
        except OSError as e:
            log(f"elastic_level: {r['path']}: left out ({e})")
            continue
        for level, (entries, rms) in (got or {}).items():
            out[level].append({**r, **loci.elastic_columns(entries, rms)})
    return out


def carried_levels(path, by_level):
    """``by_level`` with the rows of an earlier ``--runs-out`` table ``path`` carried into each of
    its levels where their run is not measured at that level already (:mod:`postprocess.carried`)."""
    kept = loci_io.read_rows(path, TBL.ELASTIC_LEVEL_RUNS)
    out = {}
    for level, rows in by_level.items():
        at = [{k: v for k, v in r.items() if k != "level"} for r in kept if np.isclose(r["level"], level, rtol=1e-9)]
        out[level] = carry(rows, at, loci.run_key)
    return out


def runs_columns(by_level):
    """The ELASTIC_LEVEL_RUNS columns of ``{level: rows}``."""
    return loci.table_columns([{"level": level, **r} for level, rows in by_level.items() for r in rows],
                              TBL.ELASTIC_LEVEL_RUNS)


def table(by_level):
    """ELASTIC_LEVEL rows: per level, every state's b, every corner comparison's Δb and the
    fabric series' slope db/dε (:func:`postprocess.loci_measures.fabric_series_trend`)."""
    out = []
    for level, rows in by_level.items():
        fitted = LM.fit_measures(rows, measures=("elastic",))
        got = fitted["elastic"]
        for c in (got[2] if got else []):
            out.append(dict(level=level, row="state", name=LM.state_name(c["packing"], c["compaction_end"]),
                            model=c["model"], N=c["N"], n_points=c["n_points"], b=c["b"], b_lo=c["b_lo"],
                            b_hi=c["b_hi"], pvalue=c["b_pvalue"]))
        for comp, states in LM.COMPARISONS.items():
            for d in LM.claim(rows, 0.0, states, fitted):
                out.append(dict(level=level, row=comp, name=f"{d['state_a']} − {d['state_b']}", model=d["model"],
                                N=d["N"], n_points=d["n_points_a"], b=d["delta_b"], b_lo=d["delta_b_lo"],
                                b_hi=d["delta_b_hi"], pvalue=d["pvalue"]))
        out += [_fabric_row(level, t) for t in LM.fabric_series_trend(rows) if t["measure"] == "elastic"]
    return out


def _fabric_row(level, t):
    """The ELASTIC_LEVEL row of a fabric-series trend ``t``: db/dε over its seed loci."""
    return dict(level=level, row=LM.FABRIC_SERIES, name="db/dε", model=t["model"], N=t["N"],
                n_points=t["n_seed_loci"], b=t["slope"], b_lo=t["slope_lo"], b_hi=t["slope_hi"],
                pvalue=t["slope_pvalue"])


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.elastic_level", description=__doc__.splitlines()[0])
    ap.add_argument("runs", help="a loci runs table (loci_runs.csv of make loci)")
    ap.add_argument("--levels", type=float, nargs="+", default=list(LEVELS), help="W* values (default 3e-5 1e-4 3e-4)")
    ap.add_argument("--out", help="CSV to write (ELASTIC_LEVEL columns)")
    ap.add_argument("--runs-out", help="CSV of the runs measured at each level (ELASTIC_LEVEL_RUNS columns)")
    ap.add_argument("--keep", metavar="LEVEL_RUNS_CSV",
                    help="an earlier --runs-out table: its rows of the runs whose product is not here are kept")
    a = ap.parse_args(argv)
    bad = [v for v in a.levels if not (np.isfinite(v) and 0 < v < 0.1)]
    if bad:
        ap.error(f"--levels {bad[0]:g}: allowed 0 < W* < 0.1 (a work over p V)")
    if a.keep and not os.path.isfile(a.keep):
        ap.error(f"--keep {a.keep}: no such table (an earlier --runs-out of this command)")
    by_level = level_rows(loci.read_runs_table(a.runs), a.levels)
    if a.keep:
        by_level = carried_levels(a.keep, by_level)
    rows = table(by_level)
    for r in rows:
        print(f"W* {r['level']:<7g} {r['row']:<14} {r['name']:<28} {r['model']:<7} N={r['N']:<5} "
              f"{r['b']:.3f} [{r['b_lo']:.3f}, {r['b_hi']:.3f}]")
    if a.out:
        loci_io.write_csv_table(loci.table_columns(rows, TBL.ELASTIC_LEVEL), TBL.ELASTIC_LEVEL, a.out)
    if a.runs_out:
        loci_io.write_csv_table(runs_columns(by_level), TBL.ELASTIC_LEVEL_RUNS, a.runs_out)
    return 0 if rows else 1


if __name__ == "__main__":
    sys.exit(main())
