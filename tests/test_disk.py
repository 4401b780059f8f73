"""Full disks and busy files: free-space check, one clear error from RunWriter, no product
or temp file that lies, readers that do not block writers.

ENOSPC is produced on a 3 MB tmpfs mounted for the test (root only; skipped with the
reason elsewhere), never by filling the real disk.
"""
import os
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from postprocess.contract.atomic import DiskSpaceError, atomic_write_json, check_free_space, free_bytes
from postprocess.contract.h5md import FileBusyError, Product, SchemaError
from postprocess.contract.writer import NotResumable, RunWriter, WriteError

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture
def small_fs(tmp_path):
    """A 3 MB tmpfs: a disk that fills after ~60 records of 2000 positions."""
    d = tmp_path / "fs"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(d)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs to produce ENOSPC (needs root): {r.stderr.strip()}")
    yield d
    subprocess.run(["umount", "-l", str(d)], check=False)


def test_free_space_check_names_path_and_bytes(tmp_path):
    target = tmp_path / "sub" / "ckpt.yade.gz"  # need not exist, nor its folder
    free = free_bytes(target)
    assert check_free_space(target, 1000) == free
    with pytest.raises(DiskSpaceError) as e:
        check_free_space(target, 10 * free)
    msg = str(e.value)
    assert str(target) in msg and f"{free} bytes free" in msg and f"{int(12.5 * free) + (1 << 20)} needed" in msg
    assert e.value.errno == 28  # ENOSPC


def test_free_space_on_a_small_disk(small_fs):
    assert 2.9e6 < free_bytes(small_fs / "x") <= 3 * 2 ** 20
    with pytest.raises(DiskSpaceError, match="bytes free"):
        check_free_space(small_fs / "x", 3e6)
    (small_fs / "big").write_bytes(b"\0" * 2_500_000)
    with pytest.raises(DiskSpaceError):
        check_free_space(small_fs / "x", 600_000)


WRITER = textwrap.dedent("""\
    import sys, numpy as np
    sys.path.insert(0, {root!r})
    from postprocess.contract import writer
    from postprocess.contract.writer import RunWriter, WriteError
    if sys.argv[2] == "hdf5-fails":  # no check ahead: HDF5 itself meets the full disk
        writer.CHECK_EVERY_BYTES = 1 << 62
    n = 2000
    w = RunWriter(sys.argv[1], "packing", {{"x": 1}}, n_particles=n)
    w.write_particles(np.arange(n), np.full(n, 1e-4))
    w.set_box()
    try:
        for i in range(10000):
            w.append("position", i, i * 1e-3, np.random.default_rng(i).random((n, 3)), group="particles")
            w.flush()
    except WriteError as e:
        print("WRITE ERROR", e, file=sys.stderr)
        try:
            w.summary(stop="after the failure")  # a stage's error path writes its stop reason
        except WriteError as e2:
            print("AGAIN", e2 == e or str(e2) == str(e), file=sys.stderr)
        sys.exit(4)
    w.finish()
""")


@pytest.mark.parametrize("how", ["checked-ahead", "hdf5-fails"])
def test_full_disk_gives_one_clear_error_and_no_product(small_fs, tmp_path, how):
    """At 2 MB free a stage printed hundreds of h5py lines and died in a segmentation fault."""
    script = tmp_path / "writer.py"
    script.write_text(WRITER.format(root=ROOT))
    out = small_fs / "run" / "settled.h5"
    r = subprocess.run([sys.executable, str(script), str(out), how], capture_output=True, text=True, timeout=300)
    err = r.stderr.splitlines()
    assert r.returncode == 4, r.stderr[-3000:]  # handled, no segfault, no hang
    assert len(err) <= 3, r.stderr[-3000:]  # one message, not hundreds of HDF5 lines
    assert err[0].startswith(f"WRITE ERROR [Errno 28] {out}.part: ") and "failed: No space left on device" in err[0]
    assert "bytes free" in err[0] and "rerun" in err[0]
    assert err[1] == "AGAIN True"
    assert not out.exists() and not os.path.exists(f"{out}.part")  # nothing resumable, no product
    failed = f"{out}.part.failed"
    assert os.path.exists(failed)
    with pytest.raises(SchemaError):
        Product(failed)
    with pytest.raises(SchemaError):
        Product(failed, partial=True)
    if how == "checked-ahead":  # stopped before HDF5 met the full disk: closed whole, readable
        import h5py
        with h5py.File(failed, "r", locking=False) as f:
            assert "stopped before the disk is full" in f["h5md"].attrs["write_failed"]
            n = f["particles/spheres/position/step"].shape[0]
            assert n > 5 and f["particles/spheres/position/value"].shape[0] == n


def test_unfinished_file_is_not_a_product(tmp_path):
    path = str(tmp_path / "p.h5")
    w = RunWriter(path, "packing", {"x": 1})
    w.summary(a=1.0)
    w.flush()
    with Product(path + ".part") as p:  # a .part is readable as what it is
        assert p.summary == {"a": 1.0}
    w.close()  # crash-like: never finished
    os.rename(path + ".part", path)  # e.g. a hand "fix", or a rename by a broken script
    with pytest.raises(SchemaError, match="unfinished"):
        Product(path)
    w2 = RunWriter(str(tmp_path / "q.h5"), "packing", {"x": 1})
    with Product(w2.finish()) as p:
        assert p.kind == "packing"


def test_broken_part_is_moved_aside_not_resumed(tmp_path):
    path = str(tmp_path / "p.h5")
    (tmp_path / "p.h5.part").write_bytes(b"\x89HDF\r\n\x1a\n" + b"\xff" * 4000)  # what a crash mid-write can leave
    with pytest.raises(NotResumable, match="moved it to .*p.h5.part.broken"):
        RunWriter(path, "packing", {"x": 1}, resume=True)
    assert not os.path.exists(path + ".part") and os.path.exists(path + ".part.broken")
    w = RunWriter(path, "packing", {"x": 1}, resume=True)  # the rerun starts afresh
    w.finish()


def test_atomic_json_on_a_full_disk_leaves_no_temp(small_fs):
    (small_fs / "fill").write_bytes(b"\0" * (free_bytes(small_fs) - 50_000))
    before = set(os.listdir(small_fs))
    with pytest.raises(OSError) as e:
        atomic_write_json(small_fs / "triax.json", {"records": list(range(100_000))})
    assert e.value.errno == 28
    assert set(os.listdir(small_fs)) == before  # no 0-byte or partial temp, no json
    atomic_write_json(small_fs / "small.json", {"ok": 1})
    assert (small_fs / "small.json").read_text() == '{\n "ok": 1\n}\n'


READER = textwrap.dedent("""\
    import sys, time
    sys.path.insert(0, {root!r})
    path, how = sys.argv[1], sys.argv[2]
    if how == "h5py-default":
        import h5py
        f = h5py.File(path, "r")          # what h5dump or a user's script does
    else:
        from postprocess.contract.h5md import Product
        f = Product(path)                 # the project's reader
    open(path + ".reading", "w").close()
    time.sleep(30)
""")


def _reader(tmp_path, part, how):
    script = tmp_path / "reader.py"
    script.write_text(READER.format(root=ROOT))
    env = {k: v for k, v in os.environ.items() if k != "HDF5_USE_FILE_LOCKING"}
    p = subprocess.Popen([sys.executable, str(script), part, how], env=env)
    t0 = time.time()
    while not os.path.exists(part + ".reading"):
        assert time.time() - t0 < 60 and p.poll() is None
        time.sleep(0.05)
    return p


def _interrupted(tmp_path):
    path = str(tmp_path / "t.h5")
    w = RunWriter(path, "triaxial", {"x": 1})
    w.append("mean_pressure", 10, 0.1, 8e5)
    w.close()
    return path


def test_our_reader_does_not_block_a_resume(tmp_path):
    path = _interrupted(tmp_path)
    p = _reader(tmp_path, path + ".part", "product")
    try:
        w = RunWriter(path, "triaxial", {"x": 1}, resume=True)
        assert w.last_step() == 10
        w.append("mean_pressure", 20, 0.2, 8e5)
        w.finish()
    finally:
        p.kill()
        p.wait()


def test_a_locking_reader_is_named_when_it_blocks_a_resume(tmp_path):
    path = _interrupted(tmp_path)
    p = _reader(tmp_path, path + ".part", "h5py-default")
    try:
        with pytest.raises(FileBusyError) as e:
            RunWriter(path, "triaxial", {"x": 1}, resume=True)
        assert f"pid {p.pid} (" in str(e.value) and "is locked by HDF5 in another process" in str(e.value)
        assert os.path.exists(path + ".part")  # left as it was: resumable once the reader is gone
    finally:
        p.kill()
        p.wait()
    RunWriter(path, "triaxial", {"x": 1}, resume=True).finish()


def test_finish_after_close_still_marks_the_product_complete(tmp_path):
    w = RunWriter(str(tmp_path / "p.h5"), "packing", {"x": 1})
    w.close()
    with Product(w.finish()) as p:
        assert p.kind == "packing"


LIVE_WRITER = textwrap.dedent("""\
    import sys, time
    sys.path.insert(0, {root!r})
    from postprocess.contract.writer import RunWriter
    w = RunWriter(sys.argv[1], "triaxial", {{"x": 1}})
    w.append("mean_pressure", 10, 0.1, 8e5)
    w.flush()
    open(sys.argv[1] + ".writing", "w").close()
    time.sleep(30)
""")


def test_a_live_part_is_readable_while_its_writer_runs(tmp_path):
    """A running .part used to be reported as corrupt ("unable to lock file, errno = 11")."""
    path = str(tmp_path / "t.h5")
    script = tmp_path / "live.py"
    script.write_text(LIVE_WRITER.format(root=ROOT))
    env = {k: v for k, v in os.environ.items() if k != "HDF5_USE_FILE_LOCKING"}
    p = subprocess.Popen([sys.executable, str(script), path], env=env)
    try:
        t0 = time.time()
        while not os.path.exists(path + ".writing"):
            assert time.time() - t0 < 60 and p.poll() is None
            time.sleep(0.05)
        with Product(path + ".part") as pr:
            step, _, value = pr.series("mean_pressure")
        assert step.tolist() == [10] and value.tolist() == [8e5]
    finally:
        p.kill()
        p.wait()


def test_the_rerun_after_a_full_disk_removes_the_failed_leftover(small_fs):
    """A full disk leaves ``<product>.part.failed``; the successful rerun of the same product
    removed nothing, and the leftover stayed beside the finished product."""
    out = small_fs / "run" / "settled.h5"
    fill = small_fs / "fill"
    fill.write_bytes(b"\0" * (free_bytes(small_fs) - 1_500_000))
    n = 2000
    w = RunWriter(str(out), "packing", {"x": 1}, n_particles=n)
    w.write_particles(np.arange(n), np.full(n, 1e-4))
    w.set_box()
    with pytest.raises(WriteError):
        for i in range(1000):
            w.append("position", i, i * 1e-3, np.random.default_rng(i).random((n, 3)), group="particles")
            w.flush()
    assert os.path.exists(f"{out}.part.failed")
    fill.unlink()                                   # space freed: the rerun
    w = RunWriter(str(out), "packing", {"x": 1}, n_particles=n)
    w.write_particles(np.arange(n), np.full(n, 1e-4))
    w.set_box()
    w.append("position", 0, 0.0, np.zeros((n, 3)), group="particles")
    w.finish()
    assert out.exists()
    assert not os.path.exists(f"{out}.part.failed"), os.listdir(out.parent)


def test_a_resumed_writer_knows_its_particle_count(tmp_path):
    """A stage resumed in its confinement, whose first per-particle record (the positions at the
    shear's start) came after the resume, died with "series 'position' needs the particle count"."""
    path = str(tmp_path / "t.h5")
    w = RunWriter(path, "triaxial", {"x": 1})
    w.write_particles(np.arange(5), np.full(5, 1e-4))
    w.append("mean_pressure", 10, 0.1, 8e5)
    w.close()                                   # interrupted
    w = RunWriter(path, "triaxial", resume=True)
    w.append("position", 20, 0.2, np.zeros((5, 3)), group="particles")
    w.finish()
    with Product(path) as p:
        assert p.has("position", "particles")
