"""The elastic limit's error bar and its rate convergence, from a loci runs table.

    python -m postprocess.elastic_error results/loci_runs.csv [--out docs/figures/elastic_error.csv]

One row per packing, size, model, preparation (compaction_end), pressure and inertial number I
(seeds pooled): the seed mean of the elastic limit's q/p (the default yield point, docs/yield.md),
its seed-to-seed scatter, the runs' own relative standard errors (median and largest: the bootstrap over each record's noise), and the
relative change of the mean from the next larger I, paired by seed. The table's columns are
:data:`postprocess.contract.tables.ELASTIC_ERROR`; ``yade_scripts/tables/elastic.table`` is the
campaign it was made for.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from postprocess import loci_io
from postprocess.contract import tables as TBL
from postprocess.contract.units import kPa


def per_run(runs):
    """``{key: {seed: (q/p, relative standard error, ε_q)}}`` of the runs with an elastic limit, the
    key their values of :data:`~postprocess.contract.tables.ELASTIC_ERROR_KEYS` (I last)."""
    out = {}
    keys = {k: runs[k].tolist() for k in TBL.ELASTIC_ERROR_KEYS}    # Python scalars: hashable, printable
    for i in range(len(runs["seed"])):
        p, q, qe = runs["p_elastic_Pa"][i], runs["q_elastic_Pa"][i], runs["q_elastic_err_Pa"][i]
        if not np.isfinite(q) or not p > 0:
            continue
        key = tuple(keys[k][i] for k in TBL.ELASTIC_ERROR_KEYS)
        out.setdefault(key, {})[int(runs["seed"][i])] = (q / p, (qe / p) / (q / p), float(runs["eps_q_elastic"][i]))
    return out


def paired_change(small, large):
    """Mean and standard error over the shared seeds of ``small[s]/large[s] − 1`` (q/p of two rates)."""
    shared = sorted(set(small) & set(large))
    d = np.array([small[s][0] / large[s][0] - 1.0 for s in shared])
    if d.size == 0:
        return float("nan"), float("nan")
    return float(d.mean()), (float(d.std(ddof=1) / np.sqrt(d.size)) if d.size > 1 else float("nan"))


def table(runs):
    """The :data:`~postprocess.contract.tables.ELASTIC_ERROR` columns from a loci runs table's columns."""
    groups = per_run(runs)
    rows = []
    for key in sorted(groups, key=lambda k: (*k[:5], -k[5])):
        g = groups[key]
        r = np.array([v[0] for v in g.values()])
        rel = np.array([v[1] for v in g.values()])
        larger = [k for k in groups if k[:5] == key[:5] and k[5] > key[5]]
        change = paired_change(g, groups[min(larger, key=lambda k: k[5])]) if larger else (float("nan"),) * 2
        sd = float(r.std(ddof=1)) if r.size > 1 else float("nan")
        rows.append((*key, r.size, " ".join(map(str, sorted(g))), float(r.mean()), sd,
                     sd / np.sqrt(r.size), float(np.median(rel)), float(rel.max()),
                     float(np.mean([v[2] for v in g.values()])), *change))
    names = [c.name for c in TBL.ELASTIC_ERROR]
    return {n: np.array([row[j] for row in rows], dtype=object if c.dtype == "s" else None)
            for j, (n, c) in enumerate(zip(names, TBL.ELASTIC_ERROR))}


def text(t):
    """The table as printed lines (kPa at this edge; per cent for the relative errors)."""
    lines = [f"{'packing':<8}{'N':>6} {'model':<7}{'preparation':<12}{'P kPa':>7}{'I':>9}{'n':>3}  {'q/p mean':>9}{'SD':>8}{'SE':>8}  "
             f"{'run rel SE median, max':>23}  {'ε_q':>9}  {'vs larger I':>15}"]
    for i in range(len(t["packing"])):
        ch = "" if not np.isfinite(t["rate_change"][i]) else \
            f"{100 * t['rate_change'][i]:+.1f} ± {100 * t['rate_change_se'][i]:.1f} %"
        lines.append(f"{t['packing'][i]:<8}{t['N'][i]:>6} {t['model'][i]:<7}{t['compaction_end'][i]:<12}"
                     f"{kPa(t['P_Pa'][i]):>7.0f}{t['inertial_number'][i]:>9.2g}{t['n_seeds'][i]:>3}  "
                     f"{t['q_over_p'][i]:>9.4f}{t['q_over_p_sd'][i]:>8.4f}{t['q_over_p_se'][i]:>8.4f}  "
                     f"{100 * t['rel_se_run_median'][i]:>10.2f} %, {100 * t['rel_se_run_max'][i]:.2f} %  "
                     f"{t['eps_q'][i]:>9.2e}  {ch:>15}")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.elastic_error", description=__doc__.split("\n")[0])
    ap.add_argument("runs", help="a loci runs table (results/loci_runs.csv, written by make loci)")
    ap.add_argument("--out", help="write the table here (CSV, the ELASTIC_ERROR columns)")
    a = ap.parse_args(argv)
    try:
        t = table(loci_io.read_csv_table(a.runs, TBL.LOCI_RUNS))
    except (OSError, ValueError) as e:
        print(f"elastic_error: {e}", file=sys.stderr)
        return 2
    if not len(t["packing"]):
        print(f"elastic_error: no run of {a.runs} has an elastic limit", file=sys.stderr)
        return 1
    print("\n".join(text(t)))
    if a.out:
        loci_io.write_csv_table(t, TBL.ELASTIC_ERROR, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
