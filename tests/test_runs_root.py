"""A read-only or empty ``RUNS``: one clear error naming RUNS, before any work, from every front door.

The read-only folder is a small tmpfs remounted read-only (root only; skipped with the reason
elsewhere). A product's lock was the first file written there, and the stage died with a raw
``OSError: [Errno 30] … .h5.lock`` traceback.
"""
import os
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = os.path.join(ROOT, "tests", "campaign", "tiny.table")


@pytest.fixture
def read_only(tmp_path):
    d = tmp_path / "ro"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(d)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs to make a read-only RUNS (needs root): {r.stderr.strip()}")
    (d / "packings").mkdir()        # a results folder brought read-only, its layout in place
    r = subprocess.run(["mount", "-o", "remount,ro", str(d)], capture_output=True, text=True)
    try:
        if r.returncode != 0:
            pytest.skip(f"cannot remount the tmpfs read-only: {r.stderr.strip()}")
        yield d
    finally:
        subprocess.run(["umount", "-l", str(d)], check=False)


def _make(*args):
    env = {k: v for k, v in os.environ.items() if k != "RUNS"}
    return subprocess.run(["make", "--no-print-directory", "-C", ROOT, *args], capture_output=True, text=True,
                          timeout=300, env=env)


def _clear(r, root):
    out = r.stdout + r.stderr
    assert r.returncode != 0, out[-2000:]
    assert "Traceback" not in out and "Errno 30" not in out, out[-2000:]
    assert f"RUNS={root}" in out and "writ" in out, out[-2000:]


def test_a_read_only_runs_is_named_by_every_front_door(read_only):
    _clear(_make("triaxial", f"RUNS={read_only}", "N=200"), read_only)                 # check-params
    _clear(_make(f"{read_only}/packings/aniso-N200-s1.h5", f"RUNS={read_only}", "N=200"), read_only)  # the lock
    _clear(_make("batch", f"TABLE={TINY}", f"RUNS={read_only}"), read_only)            # the table runner


def test_an_empty_runs_is_refused_by_name():
    r = _make("triaxial", "RUNS=", "N=200")
    assert r.returncode != 0 and "RUNS is empty" in r.stderr, r.stderr[-2000:]
