"""Fixture of the campaign tests: a throwaway SLURM cluster.

``slurm_cluster`` starts Debian's slurmctld and slurmd (``tests/campaign/localslurm.py``) in a
loopback-only network namespace; every command of the test that talks to it runs in that
namespace (:meth:`localslurm.Cluster.run`). The test is skipped, with the reason, when the
cluster cannot start here (packages missing, no root for ``unshare -n``, daemons failing).
"""
import os
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
if HERE not in sys.path:  # labs.py, localslurm.py
    sys.path.insert(0, HERE)


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    """The test's folder as the working directory, RUNS unset."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("RUNS", raising=False)
    return tmp_path


@pytest.fixture
def fake_make(in_tmp):
    """The stand-in for make (fakes.FAKE_MAKE) in the test's folder, logging to make.jsonl."""
    from fakes import FAKE_MAKE
    root = os.path.dirname(os.path.dirname(HERE))
    p = in_tmp / "fake_make.py"
    p.write_text(FAKE_MAKE.format(py=sys.executable, root=root))
    p.chmod(0o755)
    os.environ["FAKE_LOG"] = str(in_tmp / "make.jsonl")
    yield str(p)
    for k in ("FAKE_LOG", "FAKE_FAIL_P", "FAKE_SECONDS", "FAKE_NOT_REACHED_P", "FAKE_UNTESTED_P", "FAKE_UNTESTED", "FAKE_ELASTIC_P"):
        os.environ.pop(k, None)


@pytest.fixture(scope="module")
def slurm_cluster(tmp_path_factory):
    import localslurm
    d = str(tmp_path_factory.mktemp("slurm"))
    try:
        c = localslurm.Cluster.start(d, python=sys.executable)
    except RuntimeError as e:
        pytest.skip(f"local SLURM cluster cannot start here: {e}")
    yield c
    c.stop()
    alive = [f"{n} (pid {p})" for n, p in c.pids.items() if os.path.exists(f"/proc/{p}")]
    assert not alive, f"daemons still running after stop: {alive}"
