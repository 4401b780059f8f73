"""yade-batch tables: the row checks every runner makes, and the one-job-at-a-time front.

Usage::

    python -m yade_scripts.batch TABLE [--lines 3,5-7] [--dry-run] [--make make]
    python -m yade_scripts.batch --yade-batch-logs runs/batch/*.log

``python -m yade_scripts.batch TABLE`` is the campaign runner (:mod:`yade_scripts.runner`,
``make batch``) with ``JOBS=1``: the same dependency graph (:mod:`yade_scripts.campaign`),
each prepared state built once, finished products skipped, a failed build failing only the
lines that need it, and the final table of every line's state.

A table (see :mod:`yade_scripts.table`) has the columns ``P`` [Pa], ``I``, ``packing``,
``N``, ``seed``, ``model`` and optionally ``boundary``, ``prep``, ``preparation`` (the
Makefile's BOUNDARY, PREP, PREPARATION), ``description`` and ``!NAME`` environment columns;
a ``*`` cell or a missing column takes the Makefile's default. Before any job runs,
:func:`check_rows` checks every cell against :mod:`yade_scripts.params` and the layout's
choices, so a bad table costs nothing and its error names file:line, the column and the
allowed values. :func:`job_row` does the same for one ``YADE_BATCH=table:line`` job.

``--yade-batch-logs LOG...`` reads the job logs of a ``yade-batch`` run instead: yade-batch
itself always exits 0 (it ends with ``Omega().exitNoBacktrace()``), but each job log ends
with ``status  : <exit status> (OK|FAILED)``; this exits 1 if any job failed or has no
status (killed), so a script can tell.
"""
from __future__ import annotations

import argparse
import re
import sys

from . import layout
from . import params as PRM
from . import table as T

#: table column → parameter of :mod:`yade_scripts.params` (P in Pa, as in the table)
PARAMETERS = {"P": "P", "I": "inertial_number", "N": "N", "seed": "seed", "model": "model",
              "packing": "packing"}
#: table columns that take one of a few words (the Makefile's BOUNDARY, PREP, PREPARATION)
CHOICES = {"boundary": layout.BOUNDARIES, "prep": layout.PREPS, "preparation": layout.PREPARATIONS}


def check_rows(reader, lines):
    """Check every row of ``lines`` before any work: columns, values and ranges.

    Raises
    ------
    TableError
        Listing every bad cell as ``file:line: column C: value, allowed range`` (the
        values are those of :mod:`yade_scripts.params`, P in Pa as in the table).
    """
    bad = []
    for ln in lines:
        row = reader.parsed[ln]
        where = f"{reader.file}:{ln}"
        unknown = [c for c in row if c not in PARAMETERS and c not in CHOICES and c != "description"
                   and not c.startswith("!")]
        if unknown:
            bad.append(f"{where}: columns {unknown} are not parameters of make triaxial "
                       f"(known: {', '.join([*PARAMETERS, *CHOICES])})")
        for col, name in PARAMETERS.items():
            if col not in row or row[col] == "*":
                continue
            try:
                PRM.validate_parameter(name, row[col], label=col)
            except PRM.ParameterError as e:
                bad.append(f"{where}: column {col}: {e}")
        for col, allowed in CHOICES.items():
            if col not in row or row[col] == "*":
                continue
            try:
                PRM.validate_choice(col, T.parse_value(row[col]), allowed)
            except (PRM.ParameterError, T.TableError) as e:
                bad.append(f"{where}: column {col}: {e}")
    if bad:
        raise T.TableError("\n".join(bad))


def job_row(table, line, defaults):
    """The values of one ``YADE_BATCH=table:line`` job, the whole table checked first.

    Parameters
    ----------
    table : str
    line : int
        File line number.
    defaults : dict
        The script's defaults (Python values) for ``*`` cells and absent columns.

    Raises
    ------
    TableError
        A bad cell anywhere in the table, a bad value in any row, or ``line`` not a
        parameter line (the message lists the parameter lines).
    """
    reader = T.TableParamReader(table)
    if line not in reader.lines:
        raise T.TableError(f"YADE_BATCH={table}:{line}: line {line} is not a parameter line; its parameter "
                           f"lines are {T.line_ranges(reader.lines)} (file line numbers)")
    check_rows(reader, reader.lines)
    return T.evaluate(reader.paramDict()[line], defaults=defaults, unknown_ok=True)


def main(argv=None):
    """The runner with one job at a time (or ``--yade-batch-logs``); the runner's exit status."""
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.batch", description=__doc__.splitlines()[0])
    ap.add_argument("table", nargs="?", help="yade-batch table (e.g. yade_scripts/tables/fig8.table)")
    ap.add_argument("--lines", help="file lines to run, yade-batch syntax: 3,5-7 (default all)")
    ap.add_argument("--dry-run", action="store_true", help="print the builds without running them")
    ap.add_argument("--make", help="make program (default $MAKE or make)")
    ap.add_argument("--yade-batch-logs", nargs="+", metavar="LOG",
                    help="instead of running: the job logs of a yade-batch run; exit 1 if a job failed")
    a = ap.parse_args(argv)
    if a.yade_batch_logs:
        return report_yade_batch_logs(a.yade_batch_logs)
    if not a.table:
        ap.error("TABLE is required")
    from . import runner
    return runner.main([a.table, "--jobs", "1"] + (["--lines", a.lines] if a.lines else [])
                       + (["--dry-run"] if a.dry_run else []) + (["--make", a.make] if a.make else []))


def yade_batch_status(log):
    """``(exit status, "OK"|"FAILED")`` from a yade-batch job log, or None if it has none.

    yade-batch appends a JOB SUMMARY with ``status  : <os.system status> (OK|FAILED)`` to
    each job's log when the job ends; a job killed with yade-batch has none.
    """
    status = None
    with open(log, errors="replace") as fh:
        for line in fh:
            m = re.match(r"status\s*:\s*(-?\d+)\s*\((OK|FAILED)\)", line)
            if m:
                status = (int(m.group(1)), m.group(2))
    return status


def report_yade_batch_logs(logs, out=print):
    """Print each yade-batch job log's status; 0 if all OK, 1 otherwise."""
    bad = 0
    for log in logs:
        try:
            st = yade_batch_status(log)
        except OSError as e:
            out(f"  {log}: unreadable ({e})")
            bad += 1
            continue
        if st is None:
            out(f"  {log}: no job summary (still running, or killed)")
            bad += 1
        else:
            code, word = st
            # os.system status: exit code in the high byte
            out(f"  {log}: {word} (exit {code >> 8 if code > 255 else code})")
            bad += word != "OK"
    out(f"batch: {len(logs) - bad} of {len(logs)} yade-batch job(s) OK")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
