"""Session fixtures of the YADE tests: one small compressed scene, one reference triaxial run.

A 300-sphere cloud is pressed (μ = 0.2, 10 kPa), compacted by the compression stage
(μ = 0 until jammed) and sheared at P = 800 kPa to ε_q = 0.03; the tests read the
products. Everything runs in this process except the kill/resume test.

Under pytest-xdist the workers of one run share the laboratory folder: the first worker to need
the compressed scene or the reference run builds it under a lock, the others wait and read it.
The tests' own products in it have names of their own.
"""
import contextlib
import os
import sys

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

#: the triaxial run every test compares with (kwargs of run_triaxial); confined by the step to P,
#: whose path these tests read (the default ramp: tests/yade/test_preparations_yade.py)
REF = dict(P=800e3, inertial_number=1e-3, max_strain=0.03, record_strain=5e-4, quiet=True, consolidation="step")


@pytest.fixture(scope="session")
def lab(tmp_path_factory):
    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        return tmp_path_factory.mktemp("lab")
    d = tmp_path_factory.getbasetemp().parent / "lab"     # this run's, shared by its workers
    d.mkdir(exist_ok=True)
    return d


@contextlib.contextmanager
def built_once(lab, name):
    """Hold the product lock of ``lab / name`` (the runners' own); yields True if it has still
    to be built (a product appears at its name only when whole, so a failed build is retried)."""
    from yade_scripts.orchestration.lock import ProductLock
    with ProductLock(lab / name, wait=True):
        yield not (lab / name).exists()


@pytest.fixture(scope="session")
def compressed(lab):
    from scenes import dense_scene
    from yade_scripts.stages.compress import run_compress
    scene, out = str(lab / "dense.yade.gz"), str(lab / "compressed.h5")
    with built_once(lab, "compressed.h5") as todo:
        if todo:
            dense_scene(scene, n=300, seed=1)
            run_compress(scene, out, quiet=True, preparation="compaction")
    return out


@pytest.fixture(scope="session")
def triax(lab, compressed):
    from yade_scripts.stages.triaxial import run_triaxial
    out = str(lab / "triax_ref.h5")
    with built_once(lab, "triax_ref.h5") as todo:
        if todo:
            run_triaxial(compressed, out, confined_checkpoint=str(lab / "confined.yade.gz"), **REF)
    return out
