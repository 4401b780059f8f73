"""Shared test configuration.

YADE tests are marked ``yade``; they run in CI (``make test`` installs YADE first).
Where YADE cannot be imported they are skipped with the reason, except under CI
(``CI`` set), where a missing YADE is an error: CI must not pass by skipping.
"""
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
# one OpenMP thread, as make sets it: YADE is imported in this process before any stage could set
# it, and two threads make the in-process settles differ from run to run (not bit-reproducible)
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
# `make test` exports the time it started (LAB_MAKE_STARTED, for the runner's one-line chains):
# a make a test starts is a make of its own, not part of that one
os.environ.pop("LAB_MAKE_STARTED", None)


def _yade_available():
    try:
        from yade_scripts.core.yadeenv import import_yade
        import_yade()
        return True, ""
    except Exception as e:  # noqa: BLE001 - report any import failure
        return False, str(e)


def _heavy_files_first(items):
    """Files with a test marked ``slow`` first, then those with a ``yade`` test, each group in its
    own order: ``make test`` runs files on two processes (pytest-xdist, ``--dist loadfile``, which
    hands them out in this order), so the longest start first and none is left running alone at the end."""
    rank = {}
    for item in items:
        r = 0 if "slow" in item.keywords else 1 if "yade" in item.keywords else 2
        rank[item.path] = min(rank.get(item.path, 2), r)
    items.sort(key=lambda item: rank[item.path])


def pytest_collection_modifyitems(config, items):
    _heavy_files_first(items)
    if not any("yade" in item.keywords for item in items):
        return
    ok, why = _yade_available()
    if ok:
        return
    if os.environ.get("CI"):
        raise pytest.UsageError(f"CI: YADE tests selected but YADE is unavailable: {why}")
    skip = pytest.mark.skip(reason=f"YADE unavailable: {why}")
    for item in items:
        if "yade" in item.keywords:
            item.add_marker(skip)
