"""Does a rebuilt runs table repeat the committed one? Run by run.

    python -m postprocess.reproduce COMMITTED REBUILT [--rtol 1e-9]

    make paper-check    # docs/figures/<BLOCK>/loci_runs.csv against results/figures/<BLOCK>/ (make paper)

Both are loci runs tables (``loci_runs.csv``, :data:`postprocess.contract.tables.LOCI_RUNS`). A
run is known by its key, sweep point and seed (:func:`postprocess.loci.run_key`), not by its
file. Every column of a run in both tables but its ``path`` is compared: numbers to the relative
tolerance ``rtol`` (NaN equals NaN), words exactly. The default, :data:`RTOL`, passes the rounding
of one run's analysis on another machine (numpy's vector loops: 1e-15) and no change of the run
itself (a trajectory that moved moves its numbers by 1e-6 and more). Prints how many committed
runs the rebuild repeats, each run it does not with the columns that moved, and the runs that
only one table has. The exit status is 0 only if every committed run is rebuilt and repeats.
"""
from __future__ import annotations

import argparse
import math
import sys

from postprocess.loci import read_runs_table, run_key

#: columns that name where a run was, not what it measured
WHERE = ("path",)
#: the default relative tolerance of a number (the module docstring)
RTOL = 1e-9
#: how many of the runs only the rebuild has are named
SHOWN = 3


def moved(a, b, rtol=RTOL):
    """``{column: (committed, rebuilt)}`` of the columns in which rows ``a`` and ``b`` differ."""
    out = {}
    for k, x in a.items():
        if k in WHERE:
            continue
        y = b.get(k)
        if isinstance(x, float) and isinstance(y, float):
            same = (math.isnan(x) and math.isnan(y)) or x == y or abs(x - y) <= rtol * max(abs(x), abs(y))
        else:
            same = x == y
        if not same:
            out[k] = (x, y)
    return out


def compare(committed, rebuilt, rtol=RTOL):
    """Compare two runs tables' rows (lists of dicts) by run key.

    Returns
    -------
    dict
        ``same``: keys of the runs that repeat; ``moved``: ``{key: moved columns}``;
        ``lost``: keys of committed runs the rebuild lacks; ``new``: keys only the rebuild has;
        ``rows``: every key's row (the committed one where both tables have it).
    """
    old = {run_key(r): r for r in committed}
    new = {run_key(r): r for r in rebuilt}
    out = {"same": [], "moved": {}, "lost": [k for k in old if k not in new], "new": [k for k in new if k not in old],
           "rows": {**new, **old}}
    for k, r in old.items():
        if k in new:
            d = moved(r, new[k], rtol)
            if d:
                out["moved"][k] = d
            else:
                out["same"].append(k)
    return out


def _name(key, row):
    return f"{row['packing']} {row['compaction_end']} {row['model']} N={row['N']} P={row['P_Pa'] / 1e3:g} kPa seed {row['seed']}"


def report(res):
    """The comparison ``res`` (:func:`compare`) in words, one line per run that does not repeat."""
    rows = res["rows"]
    n = len(res["same"]) + len(res["moved"]) + len(res["lost"])
    lines = [f"{len(res['same'])} of {n} committed runs repeat"]
    for k, d in res["moved"].items():
        cols = ", ".join(f"{c} {x!r} -> {y!r}" for c, (x, y) in list(d.items())[:3])
        lines.append(f"  moved: {_name(k, rows[k])}: {len(d)} column(s): {cols}")
    lines += [f"  not rebuilt: {_name(k, rows[k])}" for k in res["lost"]]
    if res["new"]:      # not a failure: the committed table may hold a part of the campaign
        shown = ", ".join(_name(k, rows[k]) for k in res["new"][:SHOWN])
        more = f" and {len(res['new']) - SHOWN} more" if len(res["new"]) > SHOWN else ""
        lines.append(f"  {len(res['new'])} run(s) only rebuilt: {shown}{more}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.reproduce", description=__doc__.splitlines()[0])
    ap.add_argument("committed", help="the committed runs table (loci_runs.csv)")
    ap.add_argument("rebuilt", help="the runs table rebuilt from the runs (loci_runs.csv)")
    ap.add_argument("--rtol", type=float, default=RTOL, help=f"relative tolerance of a number (default {RTOL:g}; 0: the same float)")
    a = ap.parse_args(argv)
    if not a.rtol >= 0.0:
        ap.error(f"--rtol {a.rtol}: must be >= 0")
    try:
        old, new = read_runs_table(a.committed), read_runs_table(a.rebuilt)
    except (OSError, ValueError) as e:
        print(f"reproduce: {e}", file=sys.stderr)
        return 2
    res = compare(old, new, a.rtol)
    print(f"{a.rebuilt} against {a.committed}: " + report(res))
    return 0 if not (res["moved"] or res["lost"]) else 1


if __name__ == "__main__":
    sys.exit(main())
