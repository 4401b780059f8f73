"""A view of some lines of a campaign: their products linked into a folder of their own.

``make loci`` reads every product under ``RUNS``, while each of a campaign's committed table
folders is made from some of its lines only (``docs/figures/paper`` from block 1 of
``paper.table``, ``docs/figures/law`` from blocks 1 and 2, ...). A view is a new folder holding,
at their paths relative to ``RUNS``, hard links to the products of those lines and of all that
they read (packing, settled heap, prepared state): ``make paper-tables BLOCK=law`` (or
``LINES=...``) makes the tables from the view, so that a table holds its lines' runs and no
other, and nothing is copied.

Usage::

    python -m yade_scripts.orchestration.view TABLE --lines 15-126 --runs RUNS --out DIR

A line whose triaxial product is missing or out of date (its recorded input changed) is left
out and named: a table of a campaign still running holds the lines that finished (``KEEP=1``
keeps the committed rows of the others). The view is written whole: built in ``DIR.part``,
then put in place of the old view. ``DIR`` must be a view already or not exist: a folder
without the view's mark (:data:`MARK`) is never replaced.
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys

from yade_scripts.orchestration import campaign as C
from yade_scripts.orchestration.table import line_ranges

#: the file that marks a folder as a view (and says which lines of which table it holds)
MARK = ".view"


def chain_products(camp, ln):
    """The products line ``ln`` of ``camp`` reads and writes, upstream first (paths under its root)."""
    return [n.product for n in camp.chain(camp.lines[ln].node)]


def build(table, lines, runs, out, log=print):
    """Link the products of ``lines`` of ``table`` under ``runs`` into the view ``out``.

    Parameters
    ----------
    table : str
        yade-batch table (``TABLE``, ``PAPER_TABLE``).
    lines : str or None
        Its file lines, yade-batch syntax (``LINES``; None: every line).
    runs : str
        The campaign's output root (``RUNS``).
    out : str
        The view's folder, replaced whole.

    Returns
    -------
    tuple of (list of int, list of int)
        The lines linked and the lines left out (no finished, current product).

    Raises
    ------
    yade_scripts.orchestration.campaign.CampaignError
        A bad table or ``LINES``, ``RUNS`` not a folder, or ``out`` not a view (before any link).
    """
    runs, out = os.path.abspath(runs), os.path.abspath(out)
    _check_places(runs, out)
    camp = C.load(table, lines, root=runs)
    part = out + ".part"
    shutil.rmtree(part, ignore_errors=True)
    linked, missing = [], []
    for ln, line in camp.lines.items():
        if not line.node.done():
            missing.append(ln)
            continue
        for product in filter(os.path.exists, chain_products(camp, ln)):   # an upstream file removed since
            _link(product, os.path.join(part, os.path.relpath(product, runs)))
        linked.append(ln)
    with open(os.path.join(_mkdir(part), MARK), "w") as fh:
        fh.write(f"{table} lines {line_ranges(linked) or '-'} of {runs}\n")
    shutil.rmtree(out, ignore_errors=True)
    os.replace(part, out)
    log(f"view: {out}: {len(linked)} line(s) of {table} from {runs}"
        + (f"; left out (not finished or out of date): {line_ranges(missing)}" if missing else ""))
    return linked, missing


def _check_places(runs, out):
    """``runs`` a folder, ``out`` neither inside it nor holding it, and a view if it exists."""
    if not os.path.isdir(runs):
        raise C.CampaignError(f"RUNS={runs}: no such folder of runs")
    if os.path.commonpath([runs, out]) in (runs, out):
        raise C.CampaignError(f"view {out}: must lie outside RUNS={runs} and not hold it "
                              f"(make loci would read the runs twice)")
    if os.path.exists(out) and not os.path.isfile(os.path.join(out, MARK)):
        raise C.CampaignError(f"view {out}: exists and is not a view (no {MARK} in it): not replaced")


def _mkdir(path):
    os.makedirs(path, exist_ok=True)
    return path


def _link(src, dst):
    """Hard-link ``src`` at ``dst`` (a symbolic link across file systems); once per path."""
    if os.path.lexists(dst):
        return
    _mkdir(os.path.dirname(dst))
    try:
        os.link(src, dst)
    except OSError:
        os.symlink(src, dst)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.orchestration.view",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("table", help="yade-batch table (TABLE)")
    ap.add_argument("--lines", help="LINES: file lines, yade-batch syntax 3,5-7 (default all)")
    ap.add_argument("--runs", default=os.environ.get("RUNS", "runs"), help="RUNS: the campaign's output root")
    ap.add_argument("--out", required=True, help="the view's folder (replaced whole)")
    a = ap.parse_args(argv)
    try:
        build(a.table, a.lines, a.runs, a.out)
    except C.CampaignError as e:
        print(f"view: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
