"""One table, one job at a time: the front of the table runner (:mod:`yade_scripts.orchestration.runner`).

Usage::

    python -m yade_scripts.batch TABLE [--lines 3,5-7] [--dry-run]     # every line, JOBS=1
    YADE_BATCH=TABLE:LINE python -m yade_scripts.batch [--redo]        # one line (and its state)
    PYTHONPATH=$PWD yade-batch TABLE yade_scripts/batch.py             # each job: one line, as above
    python -m yade_scripts.batch --yade-batch-logs runs/batch/*.log    # the jobs' exit statuses

``TABLE`` runs like ``make batch`` with ``JOBS=1``: each prepared state built once, finished
products skipped, a failed build failing only the lines that need it, and the final table of
every line's state. With ``YADE_BATCH=table:line`` set (what ``yade-batch`` sets for each job)
it builds that one line as a SLURM task does: its prepared state first, then the line. A line
already finished is not run again (it says so, exit status 0); ``--redo`` runs it again, its
product, JSON and PNG made anew.

``--yade-batch-logs LOG...`` reads the job logs of a ``yade-batch`` run instead: yade-batch
itself always exits 0 (it ends with ``Omega().exitNoBacktrace()``), but each job log ends with
``status  : <exit status> (OK|FAILED)``; this exits 1 if any job failed or has no status
(killed), so a script can tell.
"""
from __future__ import annotations

import argparse
import os
import re
import sys

from yade_scripts.orchestration import runner


def main(argv=None):
    """The table runner with one job at a time, one ``YADE_BATCH`` line, or ``--yade-batch-logs``."""
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.batch", description=__doc__.splitlines()[0])
    ap.add_argument("table", nargs="?", help="yade-batch table (e.g. yade_scripts/tables/fig8.table)")
    ap.add_argument("--lines", help="file lines to run, yade-batch syntax: 3,5-7 (default all)")
    ap.add_argument("--dry-run", action="store_true", help="print the builds without running them")
    ap.add_argument("--redo", action="store_true",
                    help="with YADE_BATCH: run the line again even if it is finished (its product, JSON and PNG anew)")
    ap.add_argument("--make", default=os.environ.get("MAKE", "make"), help="make program (default $MAKE or make)")
    ap.add_argument("--yade-batch-logs", nargs="+", metavar="LOG",
                    help="instead of running: the job logs of a yade-batch run; exit 1 if a job failed")
    a = ap.parse_args(argv)
    if a.yade_batch_logs:
        return report_yade_batch_logs(a.yade_batch_logs)
    if a.redo and (a.table or not os.environ.get("YADE_BATCH")):
        ap.error("--redo is for one line: YADE_BATCH=TABLE:LINE python -m yade_scripts.batch --redo")
    if a.table:
        return runner.run_table(a.table, "1", a.lines, a.dry_run, a.make)
    if os.environ.get("YADE_BATCH"):
        return runner.run_one("line", make=a.make, redo=a.redo)
    ap.error("TABLE is required (or YADE_BATCH=TABLE:LINE for one line)")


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
