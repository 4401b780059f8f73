"""A packing replaced under the same name: ``make triaxial`` rebuilds every product after it and
prints what a clean run of the new packing prints (N = 200, I = 1e-2, P = 800 kPa, through make).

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


def _make(runs, **kw):
    return subprocess.run(["make", "--no-print-directory", "-C", ROOT, "triaxial", *ARGS, f"RUNS={runs}"],
                          env=ENV, capture_output=True, text=True, timeout=1200, **kw)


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


def _kill_in_shear(runs):
    """``make triaxial`` stopped by SIGTERM (its process group) once the shear has records."""
    p = subprocess.Popen(["make", "--no-print-directory", "-C", ROOT, "triaxial", *ARGS, f"RUNS={runs}"], env=ENV,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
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


def test_a_replaced_packing_rebuilds_everything_after_it(tmp_path):
    new = str(tmp_path / "seed2.h5")   # another seed's packing, to be put where seed 1's is
    subprocess.run([sys.executable, "-m", "yade_scripts.packing.powell", "--n", "200", "--seed", "2", "--out", new],
                   check=True, cwd=ROOT, env=ENV, capture_output=True)
    clean, done, killed = (tmp_path / k for k in ("clean", "done", "killed"))
    os.makedirs(clean / "packings")
    shutil.copy(new, clean / "packings" / "aniso-N200-s1.h5")
    want = _result(_make(clean), clean)
    assert "yield point" in want or "no yield point" in want

    # a finished run of seed 1, then its packing replaced: everything after it is rebuilt
    old = _result(_make(done), done)
    assert old != want
    before = _products(done)
    shutil.copy(new, done / "packings" / "aniso-N200-s1.h5")
    r = _make(done)
    assert _result(r, done) == want
    after = _products(done)
    assert all(after[f] != before[f] for f in CHAIN), (before, after)
    assert "is out of date (its input" in r.stderr and "kept" not in r.stderr, r.stderr[-3000:]
    _inputs(done)

    # killed in its shear, then the packing replaced: the old shear is not resumed
    _kill_in_shear(killed)
    shutil.copy(new, killed / "packings" / "aniso-N200-s1.h5")
    r = _make(killed)
    assert _result(r, killed) == want
    assert "not resuming" in r.stderr and "the input changed" in r.stderr, r.stderr[-3000:]
    _inputs(killed)
