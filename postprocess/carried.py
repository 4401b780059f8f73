"""Rows of a committed table carried into its rebuild: a campaign run in parts, on machines
that keep no runs.

A campaign's triaxial products stay on the machine that made them; its committed tables
(``docs/figures/<campaign>/``) outlive it. Rebuilt from the runs of one part with the committed
table kept (``--keep``; ``make paper-tables KEEP=1``), a table holds the rows of the runs at hand
and the committed rows of every run not at hand, so it grows part by part. A row's identity is
its run's key (sweep point and seed), not its file: a run at hand supersedes the committed row of
the same key, which is how a part run again replaces its rows.

What cannot be carried is what needs the product itself; each table's builder says what it
carries (:func:`postprocess.loci.carried_runs`, :func:`postprocess.elastic_level.main`,
:func:`postprocess.consolidation.main`, :func:`postprocess.figures.all.write_tables`).
"""
from __future__ import annotations


def carry(rows, kept, key):
    """``rows`` followed by the rows of ``kept`` whose ``key(row)`` no row of ``rows`` has.

    Parameters
    ----------
    rows : list
        The rows built from the runs at hand (they win).
    kept : list
        The rows of the committed table, in its order.
    key : callable
        A row's identity (hashable), the same function for both lists.

    Returns
    -------
    list
        ``rows`` then the kept rows not superseded, each list in its own order.
    """
    have = {key(r) for r in rows}
    return list(rows) + [r for r in kept if key(r) not in have]
