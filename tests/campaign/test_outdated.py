"""Out-of-date products, without YADE: a product whose recorded input changed is not done and is
rebuilt with everything after it (the table runner), and the product lock rebuilds what make found
out of date, keeping only a product of the current input (``runner locked``)."""
import os
import threading

from fakes import calls
from yade_scripts.orchestration import campaign as C
from yade_scripts.orchestration import runner as R
from yade_scripts.orchestration.lock import ProductLock

HERE = os.path.dirname(os.path.abspath(__file__))
TINY = os.path.join(HERE, "tiny.table")
PY = __import__("sys").executable


def _calls(folder):
    return calls(folder)


def test_a_product_whose_input_changed_is_rebuilt_with_everything_after_it(fake_make, in_tmp):
    """The packing replaced under the same name: the runner took every existing product as done
    and printed the old run's q/p; now the settled state, the compressed state and the line are
    out of date (their recorded input changed), said so, and rebuilt in order."""
    camp = C.load(TINY, "3")
    sts, _ = R.run(camp, jobs=1, make=fake_make, log=lambda m: None)
    assert sts[3][0] == "done"
    first = len(_calls(in_tmp))
    packing, settled, compressed, line = (n for n in camp.chain(camp.lines[3].node))
    assert all(n.done() for n in (packing, settled, compressed, line))
    with open(packing.product, "w") as fh:             # another seed's file at the same path
        fh.write("another packing")
    assert not settled.done() and "its input" in settled.stale() and "changed since it was built" in settled.stale()
    assert C.node_state(settled) == ("pending", f"out of date: {settled.stale()}")
    msgs = []
    sts, _ = R.run(C.load(TINY, "3"), jobs=1, make=fake_make, log=msgs.append)
    rebuilt = [c["target"] for c in _calls(in_tmp)[first:]]
    assert rebuilt == [settled.product, compressed.product, line.product], rebuilt
    assert any("out of date" in m and settled.product in m for m in msgs), msgs
    assert sts[3][0] == "done" and all(n.done() for n in (packing, settled, compressed, line))


def test_locked_rebuilds_what_make_found_out_of_date_and_keeps_only_a_current_product(in_tmp, monkeypatch, capsys):
    """``runner locked`` kept any product that existed when its turn came ("built by another runner
    while this one waited; kept"), even one make had found out of date before any wait."""
    import hashlib
    from postprocess.contract.writer import RunWriter
    monkeypatch.delenv(R.HELD_ENV, raising=False)
    src, product = in_tmp / "runs" / "packings" / "pk.h5", str(in_tmp / "runs" / "pk" / "settled.h5")
    os.makedirs(src.parent)
    src.write_text("seed 1")
    marker = str(in_tmp / "ran")
    cmd = [PY, "-c", f"open({marker!r}, 'a').write('x')"]

    def file_sha256(path):
        return hashlib.sha256(open(path, "rb").read()).hexdigest()

    def build(sha):
        w = RunWriter(product, "settle", {"input_sha256": sha, "input_file": os.path.relpath(src, os.path.dirname(product))})
        w.finish()

    def ran():
        return open(marker).read() if os.path.exists(marker) else ""

    build(file_sha256(src))           # there before: make asks for it again (a prerequisite is newer)
    assert R.locked(product, cmd) == 0 and ran() == "x"
    assert "is out of date (make found a prerequisite newer than it); rebuilding" in capsys.readouterr().err
    src.write_text("seed 2")          # its input replaced: the message says so
    assert R.locked(product, cmd) == 0 and ran() == "xx"
    assert f"its input {src} changed since it was built" in capsys.readouterr().err
    for current, runs in ((True, "xx"), (False, "xxx")):   # built while this one waited: kept if current
        os.remove(product)
        holder = ProductLock(product)
        holder.acquire()
        sha = file_sha256(src) if current else "0" * 64
        t = threading.Timer(1.0, lambda: (build(sha), holder.release()))
        t.start()
        assert R.locked(product, cmd) == 0
        t.join()
        err = capsys.readouterr().err
        assert ran() == runs, err
        assert ("from the current input; kept" in err) if current else ("but its input" in err and "rebuilding" in err)
    killed = [PY, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGTERM)"]
    # a stage killed before its handlers were installed stopped cleanly too: the documented 130, said
    assert R.locked(str(in_tmp / "runs" / "other.h5"), killed) == 130
    assert "interrupted (SIGTERM) while its stage started" in capsys.readouterr().err
    crashed = [PY, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)"]
    assert R.locked(str(in_tmp / "runs" / "other.h5"), crashed) == 128 + 11   # a shell's status, not Python's -11
