"""A packing replaced under the same name: ``make triaxial`` rebuilds every product after it and
prints what a clean run of that packing prints (N = 200, I = 1e-2, P = 800 kPa, through make).

Before, the product lock kept every product that existed ("settled.h5 was built by another
runner while this one waited; kept", with no other runner), the shear resumed or kept the old
seed's run and the old q/p was printed with exit status 0 — after a finished run and after one
killed in its shear alike.
"""
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
pytestmark = [pytest.mark.yade, pytest.mark.slow]
ENV = dict(os.environ, PYTHONPATH=ROOT, OMP_NUM_THREADS="1")
ARGS = ["N=200", "I=1e-2", "P=800"]
CHAIN = ("settled.h5", "compressed.h5", "triax_P800_I1e-2.h5")


def _command(runs):
    return ["make", "--no-print-directory", "-C", ROOT, "triaxial", *ARGS, f"RUNS={runs}"]


def _make(runs, **kw):
    return subprocess.run(_command(runs), env=ENV, capture_output=True, text=True, timeout=1200, **kw)


def _result(r, runs):
    """The printed result block (stdout), the RUNS folder written as RUNS."""
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    return r.stdout.replace(str(runs), "RUNS")


def _products(runs):
    d = os.path.join(runs, "aniso-N200-s1", "hertz")
    out = {}
    for f in CHAIN:
        st = os.stat(os.path.join(d, f))
        out[f] = (st.st_ino, st.st_mtime_ns)
    return out


def _inputs(runs):
    from postprocess.contract.h5md import Product
    from yade_scripts.stages.provenance import file_sha256, recorded_input
    d = os.path.join(runs, "aniso-N200-s1", "hertz")
    for f in CHAIN:
        p = os.path.join(d, f)
        with Product(p) as pr:
            prm = pr.parameters
        src = recorded_input(p, prm)
        assert prm["input_sha256"] == file_sha256(src), (f, src)


def _kill_in_shear(runs, log):
    """``make triaxial`` stopped by SIGTERM (its process group) once the shear has records; its
    stderr goes to ``log``."""
    with open(log, "w") as err:
        p = subprocess.Popen(_command(runs), env=ENV, stdout=subprocess.DEVNULL, stderr=err, start_new_session=True)
        part = os.path.join(runs, "aniso-N200-s1", "hertz", "triax_P800_I1e-2.h5.part")
        t0 = time.monotonic()
        while time.monotonic() - t0 < 900 and p.poll() is None:
            if os.path.exists(part) and os.path.exists(part[: -len(".part")] + ".ckpt.yade.gz"):
                break
            time.sleep(0.2)
        assert p.poll() is None, "the run ended before its shear could be stopped"
        time.sleep(0.3)      # the shear of 200 spheres at I = 1e-2 takes ~2 s: stopped early in it
        os.killpg(p.pid, signal.SIGTERM)
        p.wait(timeout=120)
    assert os.path.exists(part), "the shear ended before the signal: nothing to resume (the test stopped nothing)"
    with open(log) as err:
        return err.read()


def _powell(seed, out):
    subprocess.run([sys.executable, "-m", "yade_scripts.packing.powell", "--n", "200", "--seed", str(seed),
                    "--out", str(out)], check=True, cwd=ROOT, env=ENV, capture_output=True)


def test_a_replaced_packing_rebuilds_everything_after_it(tmp_path):
    runs = tmp_path / "runs"
    packing = runs / "packings" / "aniso-N200-s1.h5"
    os.makedirs(packing.parent)
    _powell(1, tmp_path / "seed1.h5")
    shutil.copy(tmp_path / "seed1.h5", packing)
    old = _result(_make(runs), runs)
    assert "yield point" in old or "no yield point" in old
    before = _products(runs)

    # another seed's packing put in its place: everything after it is out of date and rebuilt
    _powell(2, packing)
    err = _kill_in_shear(runs, tmp_path / "killed.log")  # ... and killed in its new shear
    assert "is out of date (its input" in err and "kept" not in err, err[-3000:]
    rebuilt = _products(runs)
    assert all(rebuilt[f] != before[f] for f in CHAIN[:2]), (before, rebuilt)

    # seed 1's packing back: the killed shear of seed 2 is not resumed, and the run prints what
    # the clean run of seed 1 printed
    shutil.copy(tmp_path / "seed1.h5", packing)
    r = _make(runs)
    assert _result(r, runs) == old
    assert "not resuming" in r.stderr and "the input changed" in r.stderr, r.stderr[-3000:]
    after = _products(runs)
    assert all(after[f] != rebuilt[f] for f in CHAIN[:2]), (rebuilt, after)
    _inputs(runs)
