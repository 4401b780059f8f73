"""SIGTERM at any moment of a stage's life: status 130, the "interrupted" message, and a rerun
that finishes (resuming from a checkpoint when one was written). The stages run as make runs
them, under their product's lock, the signal sent to the process group: as soon as the stage's
process exists, Python is still importing its modules (the lock says so), 3 s later the
compression loads its scene.

The handlers were installed only inside a phase's loop: a SIGTERM 3 s into the compression,
while it loaded, or 6 s into the triaxial test ended the stage without a message (make's
"Error 241", Python's −15 through the product lock). Now a signal outside the loop is kept
until the next safe point (a phase's start: checkpoint, message, status 130).
"""
import os
import signal
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
pytestmark = [pytest.mark.yade, pytest.mark.slow]
ENV = dict(os.environ, PYTHONPATH=ROOT, OMP_NUM_THREADS="1")


def _children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return fh.read().split()
    except OSError:
        return []


def _term_after(cmd, out, seconds):
    """``cmd`` run as make runs it (under the product's lock, ``runner locked``), SIGTERM sent to its
    process group (a runner stopping its builds, SLURM, Ctrl-C) ``seconds`` after the stage's process started."""
    locked = [sys.executable, "-m", "yade_scripts.orchestration.runner", "locked", out, "--", *cmd]
    p = subprocess.Popen(locked, cwd=ROOT, env=ENV, stderr=subprocess.PIPE, text=True, start_new_session=True)
    t0 = time.monotonic()
    while not _children(p.pid) and time.monotonic() - t0 < 60:   # the stage's process has started
        time.sleep(0.01)
    time.sleep(seconds)
    os.killpg(p.pid, signal.SIGTERM)
    _, err = p.communicate(timeout=300)
    return p.returncode, err


@pytest.mark.parametrize("stage, seconds", [("compress", 3.0), ("triaxial", 6.0), ("compress", 0.0)])
def test_sigterm_anywhere_stops_cleanly_and_the_rerun_finishes(lab, compressed, tmp_path, stage, seconds):
    out = str(tmp_path / f"{stage}.h5")
    if stage == "compress":
        cmd = [sys.executable, "-m", "yade_scripts.stages.compress", "--settled", str(lab / "dense.yade.gz"),
               "--out", out, "--progress-seconds", "30"]
    else:
        cmd = [sys.executable, "-m", "yade_scripts.stages.triaxial", "--compressed", compressed, "--P-kPa", "800",
               "--I", "1e-2", "--max-strain", "0.01", "--record-strain", "5e-4", "--out", out,
               "--progress-seconds", "30"]
    rc, err = _term_after(cmd, out, seconds)
    assert rc == 130, err[-2000:]
    assert "interrupted (SIGTERM)" in err and "rerun to" in err, err[-2000:]
    assert "Traceback" not in err, err[-2000:]
    assert not os.path.exists(out)
    r = subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert os.path.exists(out)
    if os.path.exists(out + ".ckpt.yade.gz") or "checkpoint" in err.split("interrupted (SIGTERM)")[-1][:200]:
        assert "resuming from" in r.stderr, r.stderr[-2000:]


def test_a_test_stopped_in_its_confinement_resumes_and_confines(compressed, tmp_path):
    """Resumed from a checkpoint saved between two ticks, the confinement's checks (every 10th tick
    of the step count) never ran again: it "did not converge in 400006 steps" with the wall
    stresses at P. Its checks now count ticks."""
    out = str(tmp_path / "triax.h5")
    cmd = [sys.executable, "-m", "yade_scripts.stages.triaxial", "--compressed", compressed, "--P-kPa", "800",
           "--I", "1e-2", "--max-strain", "0.01", "--record-strain", "5e-4", "--out", out]
    p = subprocess.Popen(cmd + ["--checkpoint-minutes", "0.003", "--progress-seconds", "0.1"], cwd=ROOT, env=ENV,
                         stderr=subprocess.PIPE, text=True)
    seen = []
    for line in p.stderr:
        seen.append(line)
        if "[triaxial:confine]" in line and os.path.exists(out + ".ckpt.yade.gz"):
            p.send_signal(signal.SIGTERM)
            break
    _, err = p.communicate(timeout=300)
    assert p.returncode == 130 and "interrupted (SIGTERM)" in err, "".join(seen)[-2000:] + err[-2000:]
    r = subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "resuming from" in r.stderr and "(phase confine)" in r.stderr, r.stderr[-2000:]
