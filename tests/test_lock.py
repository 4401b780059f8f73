"""yade_scripts.orchestration.lock: one builder per product, with and without HDF5 file locking (two processes)."""
import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from yade_scripts.orchestration.lock import LockBusy, ProductLock, lock_holder, lock_path, read_lock

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: a second process: hold the product's lock, write the product with RunWriter, log the interval
HOLDER = """
import os, sys, time
sys.path.insert(0, {root!r})
from yade_scripts.orchestration.lock import ProductLock, LockBusy
from postprocess.contract.writer import RunWriter
product, hold, wait, log = sys.argv[1], float(sys.argv[2]), sys.argv[3] == "wait", sys.argv[4]
try:
    with ProductLock(product, wait=wait, poll_seconds=0.05, heartbeat_seconds=0.2):
        t0 = time.time()
        open(product + ".held", "w").close()
        w = RunWriter(product, "packing", {{"holder": os.getpid()}})
        time.sleep(hold)
        w.finish()
        open(log, "a").write(f"{{os.getpid()}} {{t0}} {{time.time()}}\\n")
except LockBusy as e:
    print("BUSY", e, file=sys.stderr)
    sys.exit(3)
"""


#: seconds the first process holds the lock: longer than the second one takes to start and reach
#: the lock on a loaded machine (1 s was not, under make test's two processes and a campaign)
HOLD = 4.0


def _spawn(tmp_path, product, hold, mode, hdf5_locking):
    script = tmp_path / "holder.py"
    script.write_text(HOLDER.format(root=ROOT))
    env = {**os.environ, "HDF5_USE_FILE_LOCKING": "TRUE" if hdf5_locking else "FALSE", "PYTHONPATH": ROOT}
    return subprocess.Popen([sys.executable, str(script), str(product), str(hold), mode, str(tmp_path / "log")],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _holder_and_second(tmp_path, hold, second_mode, hdf5_locking):
    """A first process holding the lock for ``hold`` s, then a second one trying to take it."""
    product = tmp_path / "p.h5"
    a = _spawn(tmp_path, product, hold, "wait", hdf5_locking)
    _wait_for(str(product) + ".held")
    return product, a, _spawn(tmp_path, product, 0.2, second_mode, hdf5_locking)


def _wait_for(path, seconds=30):
    t0 = time.time()
    while not os.path.exists(path):
        assert time.time() - t0 < seconds, f"{path} never appeared"
        time.sleep(0.02)


@pytest.mark.parametrize("hdf5_locking", [True, False], ids=["hdf5-locking", "HDF5_USE_FILE_LOCKING=FALSE"])
def test_second_runner_waits_and_the_builds_do_not_overlap(tmp_path, hdf5_locking):
    product, a, b = _holder_and_second(tmp_path, HOLD, "wait", hdf5_locking)
    out_a, out_b = a.communicate(timeout=60), b.communicate(timeout=60)
    assert a.returncode == 0 and b.returncode == 0, (out_a, out_b)
    assert f"lock: waiting: {product} is being built by host {socket.gethostname()}, pid {a.pid}" in out_b[1]
    (pa, s1, e1), (pb, s2, e2) = [ln.split() for ln in (tmp_path / "log").read_text().splitlines()]
    assert (int(pa), int(pb)) == (a.pid, b.pid) and float(s2) >= float(e1)  # b started after a finished
    assert not os.path.exists(lock_path(product)) and os.path.exists(product)


@pytest.mark.parametrize("hdf5_locking", [True, False], ids=["hdf5-locking", "HDF5_USE_FILE_LOCKING=FALSE"])
def test_second_runner_fails_clearly_without_wait(tmp_path, hdf5_locking):
    product, a, b = _holder_and_second(tmp_path, HOLD, "nowait", hdf5_locking)
    _, err = b.communicate(timeout=60)
    a.communicate(timeout=60)
    assert b.returncode == 3
    assert f"is being built by host {socket.gethostname()}, pid {a.pid}" in err and "Traceback" not in err
    assert len((tmp_path / "log").read_text().splitlines()) == 1  # only the holder wrote


def test_lock_of_a_killed_holder_is_taken_over(tmp_path):
    product = tmp_path / "p.h5"
    a = _spawn(tmp_path, product, 60.0, "wait", True)
    _wait_for(str(product) + ".held")
    a.send_signal(signal.SIGKILL)
    a.wait()
    assert read_lock(product)["pid"] == a.pid  # left behind
    msgs = []
    t0 = time.time()
    with ProductLock(product, wait=False, log=msgs.append) as lk:
        assert read_lock(product)["token"] == lk.token
    assert time.time() - t0 < 5  # no stale_seconds wait: the pid is dead on this host
    assert len(msgs) == 1 and "taking over the stale lock" in msgs[0] and f"pid {a.pid}" in msgs[0]
    assert "no longer runs" in msgs[0]
    assert not os.path.exists(lock_path(product))


def _foreign_lock(product, age):
    path = lock_path(product)
    with open(path, "w") as fh:
        json.dump({"host": "elsewhere.example", "pid": 1, "started": "earlier", "token": "t"}, fh)
    t = time.time() - age
    os.utime(path, (t, t))


def test_lock_without_heartbeat_is_stale_after_the_stated_time(tmp_path):
    product = tmp_path / "p.h5"
    _foreign_lock(product, age=5.0)  # another host: only the heartbeat tells
    with pytest.raises(LockBusy, match="host elsewhere.example, pid 1"):
        ProductLock(product, wait=False, stale_seconds=10).acquire()
    assert lock_holder(product, stale_seconds=10).startswith("host elsewhere.example")
    msgs = []
    with ProductLock(product, wait=False, stale_seconds=4, log=msgs.append):
        pass
    assert "no heartbeat for 5 s (> 4 s)" in msgs[0]
    assert lock_holder(product) is None


def test_wait_gives_up_after_timeout(tmp_path):
    product = tmp_path / "p.h5"
    _foreign_lock(product, age=0.0)
    msgs = []
    t0 = time.time()
    with pytest.raises(LockBusy, match="gave up after waiting 0.3 s"):
        ProductLock(product, wait=True, timeout=0.3, poll_seconds=0.05, log=msgs.append).acquire()
    assert 0.3 <= time.time() - t0 < 3 and len(msgs) == 1 and msgs[0].startswith("lock: waiting:")


def test_heartbeat_keeps_a_long_hold_live_and_release_on_error(tmp_path):
    product = tmp_path / "p.h5"
    with pytest.raises(ZeroDivisionError):
        with ProductLock(product, heartbeat_seconds=0.05, stale_seconds=0.3):
            time.sleep(0.6)  # twice stale_seconds: only the heartbeat keeps it live
            assert lock_holder(product, stale_seconds=0.3) is not None
            1 / 0
    assert not os.path.exists(lock_path(product))


def test_lost_lock_is_noticed(tmp_path):
    product = tmp_path / "p.h5"
    msgs = []
    with ProductLock(product, heartbeat_seconds=0.05, log=msgs.append) as lk:
        os.unlink(lock_path(product))
        time.sleep(0.3)
        assert lk.lost
    assert "removed or taken over" in msgs[0]
