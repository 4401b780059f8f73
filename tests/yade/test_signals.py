"""SIGTERM at any moment of a stage's life: status 130, the "interrupted" message, and a rerun
that finishes (resuming from a checkpoint when one was written).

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


def _term_after(cmd, seconds):
    p = subprocess.Popen(cmd, cwd=ROOT, env=ENV, stderr=subprocess.PIPE, text=True)
    time.sleep(seconds)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=300)
    return p.returncode, err


@pytest.mark.parametrize("stage, seconds", [("compress", 3.0), ("triaxial", 6.0), ("compress", 0.3)])
def test_sigterm_anywhere_stops_cleanly_and_the_rerun_finishes(lab, compressed, tmp_path, stage, seconds):
    out = str(tmp_path / f"{stage}.h5")
    if stage == "compress":
        cmd = [sys.executable, "-m", "yade_scripts.stages.compress", "--settled", str(lab / "dense.yade.gz"),
               "--out", out, "--progress-seconds", "30"]
    else:
        cmd = [sys.executable, "-m", "yade_scripts.stages.triaxial", "--compressed", compressed, "--P-kPa", "800",
               "--I", "1e-2", "--max-strain", "0.01", "--record-strain", "5e-4", "--out", out,
               "--progress-seconds", "30"]
    rc, err = _term_after(cmd, seconds)
    assert rc == 130, err[-2000:]
    assert "interrupted (SIGTERM)" in err and "rerun to" in err, err[-2000:]
    assert "Traceback" not in err, err[-2000:]
    assert not os.path.exists(out)
    r = subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert os.path.exists(out)
    if os.path.exists(out + ".ckpt.yade.gz") or "checkpoint" in err.split("interrupted (SIGTERM)")[-1][:200]:
        assert "resuming from" in r.stderr, r.stderr[-2000:]
