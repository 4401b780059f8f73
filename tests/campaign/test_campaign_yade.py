"""Campaigns for real (YADE): a local runner killed and rerun, and a SLURM cluster running the arrays.

Both run ``tests/campaign/tiny.table`` (N = 200, Hertz–Mindlin, I = 5e-3: three lines, two of
them sharing one prepared state) in their own laboratory folder, and their loci must be the
same numbers: the runs are deterministic with one OpenMP thread, whichever runner ran them and
whether or not a run was killed and resumed on the way.
"""
import csv
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from labs import make_lab

pytestmark = [pytest.mark.yade, pytest.mark.slow]

HERE = os.path.dirname(os.path.abspath(__file__))
TABLE = "tests/campaign/tiny.table"
#: a laboratory links docs/ to this checkout (tests/campaign/labs.py), so its `make loci` writes
#: the figures' tables into a folder of its own, not over the checkout's committed ones
LOCI = ["make", "-s", "loci", "FIG_TABLES=figure-tables", "INCLUDE_UNTESTED=1"]   # N = 200, I = 5e-3: outside the tested ranges
#: the checkout's committed figure tables before any laboratory ran (what they must leave alone)
FIG_DIR = os.path.join(os.path.dirname(os.path.dirname(HERE)), "docs", "figures")


def _tables(folder):
    out = {}
    for f in sorted(os.listdir(folder)):
        if f.endswith(".csv"):
            with open(os.path.join(folder, f), "rb") as fh:
                out[f] = fh.read()
    return out


COMMITTED = _tables(FIG_DIR)
#: seconds allowed for the whole campaign (it takes about 1-2 min on 2 cores)
BUDGET = 170


def _descendants(pid):
    """PIDs of every process below ``pid`` (from /proc)."""
    children = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as fh:
                    ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(d))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for c in children.get(p, []):
            out.append(c)
            todo.append(c)
    return out


def _whole_products(lab):
    """``{path: (inode, mtime_ns)}`` of every whole product (``.h5`` at its final name)."""
    out = {}
    for dp, _, files in os.walk(os.path.join(lab, "runs")):
        for f in files:
            if f.endswith(".h5"):
                st = os.stat(os.path.join(dp, f))
                out[os.path.relpath(os.path.join(dp, f), lab)] = (st.st_ino, st.st_mtime_ns)
    return out


def _points(lab):
    with open(os.path.join(lab, "results", "loci_points.csv")) as fh:
        return list(csv.reader(fh))


@pytest.fixture(scope="module")
def killed_lab(tmp_path_factory):
    """``make batch JOBS=2`` killed (SIGKILL, every process of it) during a shear, then rerun."""
    lab = make_lab(tmp_path_factory.mktemp("killed") / "lab")
    sys.path.insert(0, lab)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cmd = ["make", "-s", "batch", f"TABLE={TABLE}", "JOBS=2"]
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, cwd=lab, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         start_new_session=True)
    from yade_scripts.orchestration import campaign as C
    cwd = os.getcwd()
    os.chdir(lab)
    seen = last = None
    try:
        camp = C.load(TABLE)
        while time.monotonic() - t0 < BUDGET and p.poll() is None:
            # killed in the shear proper, past its first records and far from its end (a line
            # near its end may finish between this look and the kill; a shear stops at the
            # earliest at its 40th record, ε_q = 0.04), and not while the other
            # job prepares a state (a line sheared from a resumed preparation is no fresh line
            # left to compare digit for digit). A shear of 200 spheres at I = 5e-3 crosses that
            # window in about two seconds: the look reads the live .part files alone (make status
            # reads every product, 0.3 s a look)
            preparing = any(os.path.exists(n.product + ".part") for n in camp.nodes.values()
                            if n.kind != "triaxial")
            running = []
            for ln, line in camp.lines.items():
                # one read of the live .part a look, the status's own (a read that meets the
                # writer mid-flush finds no record: its text then says "confining")
                text = "" if preparing or not os.path.exists(line.node.product + ".part") else C.line_state(line)[1]
                eq = re.match(r"ε_q = ([0-9.]+), q/p", text)
                if eq and 0.003 < float(eq[1]) < 0.03:
                    running.append((ln, text))
            last = {ln: ("running", t) for ln, t in running}
            if running and not preparing:
                seen = running[0]
                break
            time.sleep(0.02)
        victims = [p.pid] + _descendants(p.pid)
        for q in victims:  # a crash of the machine: nobody cleans up
            try:
                os.kill(q, signal.SIGKILL)
            except ProcessLookupError:
                pass
        first = p.communicate()[0].decode(errors="replace")
        t1 = time.monotonic()  # until the orphans are reaped (a zombie still "runs" for kill(pid, 0))
        while any(os.path.exists(f"/proc/{q}") for q in victims) and time.monotonic() - t1 < 20:
            time.sleep(0.2)
        before = _whole_products(lab)
        after_kill = C.states(camp)
        # every line that can resume: seen running before the kill, or one that started between
        # the last look and the kill and left a partial product or a checkpoint, or whose
        # prepared state (settled, compressed) did — the other job may have been preparing it
        # when a shear was killed (a resumed stage is another realisation, not the
        # uninterrupted run bit for bit)
        partial = {ln for ln, line in camp.lines.items()
                   if any(os.path.exists(n.product + sfx) for n in camp.chain(line.node)
                          for sfx in (".part", ".ckpt.yade.gz"))}
        left = sorted(f for dp, _, fs in os.walk("runs") for f in fs if f.endswith((".part", ".lock")))
        r = subprocess.run(cmd, cwd=lab, env=env, capture_output=True, text=True, timeout=BUDGET)
        os.makedirs(os.path.join(lab, "figure-tables"), exist_ok=True)
        loci = subprocess.run(LOCI, cwd=lab, env=env, capture_output=True, text=True)
        killed = sorted({ln for ln, (st, _) in (last or {}).items() if st == "running"} | partial)
        return dict(lab=lab, seen=seen, last=last, killed=killed, first=first, before=before, after_kill=after_kill, left=left, rerun=r,
                    loci=loci, camp=camp, final=C.states(camp), after=_whole_products(lab))
    finally:
        os.chdir(cwd)
        sys.path.remove(lab)


def test_killed_runner_reruns_to_the_end_without_rebuilding_whole_products(killed_lab):
    k = killed_lab
    assert k["seen"], f"no line was seen running (ε_q, q/p from its live .part) before the kill:\n{k['last']}\n{k['first']}"
    ln, text = k["seen"]
    assert re.search(r"ε_q = 0\.[0-9]{4}, q/p = 0\.[0-9]{4} \[host \S+, pid \d+", text), text
    # the kill left half-written files behind, and nothing of them is taken for finished
    assert any(f.endswith(".h5.part") for f in k["left"]) and any(f.endswith(".lock") for f in k["left"])
    assert k["after_kill"][ln][0] == "stopped"  # its holder is dead: not running, not done, its .part left
    assert k["rerun"].returncode == 0, k["rerun"].stdout + k["rerun"].stderr
    assert all(s == "done" for s, _ in k["final"].values()), k["final"]
    # every product that was whole before the kill is the same file, untouched
    for path, ident in k["before"].items():
        assert k["after"][path] == ident, f"{path} was rebuilt"
    assert all(f"line {ln:>3}  done" in k["rerun"].stdout for ln in (3, 4, 5)), k["rerun"].stdout
    assert k["loci"].returncode == 0, k["loci"].stderr


@pytest.fixture(scope="module")
def slurm_lab(tmp_path_factory, slurm_cluster):
    """The whole table through ``make slurm`` on the local cluster, waited for."""
    lab = make_lab(tmp_path_factory.mktemp("slurm") / "lab")
    c = slurm_cluster
    env = c.env(OMP_NUM_THREADS="1")
    t0 = time.monotonic()
    sub = c.run(["make", "-s", "slurm", f"TABLE={TABLE}", "MAX_PARALLEL=2"], cwd=lab, env=env,
                capture_output=True, text=True, timeout=60)
    ids = re.findall(r"submitted \S+: job (\d+)", sub.stdout)
    while time.monotonic() - t0 < BUDGET:
        q = c.run(["squeue", "-h", "-o", "%i %T"], env=env, capture_output=True, text=True)
        if q.returncode == 0 and not q.stdout.strip():
            break
        time.sleep(2)
    else:
        c.run(["scancel"] + ids, env=env)
        pytest.fail(f"the SLURM arrays did not finish within {BUDGET} s: {q.stdout}")
    status = c.run(["make", "-s", "status", f"TABLE={TABLE}"], cwd=lab, env=env, capture_output=True, text=True)
    again = c.run(["make", "-s", "slurm", f"TABLE={TABLE}"], cwd=lab, env=env, capture_output=True, text=True)
    os.makedirs(os.path.join(lab, "figure-tables"), exist_ok=True)
    loci = c.run(LOCI, cwd=lab, env=env, capture_output=True, text=True)
    return dict(lab=lab, sub=sub, ids=ids, status=status, again=again, loci=loci)


def test_slurm_arrays_run_the_table(slurm_lab):
    s = slurm_lab
    assert s["sub"].returncode == 0, s["sub"].stdout + s["sub"].stderr
    assert len(s["ids"]) == 2, s["sub"].stdout  # prepared states, then lines
    assert "core-minute" in s["sub"].stdout
    cwd = os.getcwd()
    os.chdir(s["lab"])
    try:
        sys.path.insert(0, s["lab"])
        from yade_scripts.orchestration import campaign as C
        camp = C.load(TABLE)
        for ln, line in camp.lines.items():
            assert C.line_state(line)[0] == "done", (ln, s["status"].stdout)
            assert os.path.exists(line.node.log) and "triaxial" in open(line.node.log).read()
            from postprocess.contract.h5md import Product
            with Product(line.node.product) as pr:
                prm = pr.parameters
            assert prm["P"] == pytest.approx(line.P) and prm["model"] == "hertz"
        out = os.listdir(os.path.join("runs", "campaigns", "tiny"))
        assert {"prepare.sbatch", "lines.sbatch", "jobs.json"} <= set(out)
        assert sum(f.startswith("slurm-") for f in out) == 5  # 2 state tasks + 3 line tasks
    finally:
        os.chdir(cwd)
        sys.path.remove(s["lab"])
    assert len(re.findall(r"line +\d+  done", s["status"].stdout)) == 3
    assert s["again"].returncode == 0 and "nothing to submit" in s["again"].stdout
    assert s["loci"].returncode == 0, s["loci"].stderr


def test_both_runners_give_the_same_numbers(slurm_lab, killed_lab):
    """Lines run from start to end give the same numbers, digit for digit, under both runners.

    A line killed during its shear resumes from its last checkpoint, which does not retrace the
    uninterrupted run bit for bit; its yield point must agree within the error bars.
    """
    def rows(lab):
        with open(os.path.join(lab, "results", "loci_runs.csv")) as fh:
            r = list(csv.DictReader(fh))
        return {float(x["P_Pa"]) if x["packing"] == "aniso" else -1.0: x for x in r}
    a, b = rows(slurm_lab["lab"]), rows(killed_lab["lab"])
    line_key = {3: 800e3, 4: 500e3, 5: -1.0}
    assert len(a) == len(b) == 3
    fresh = [ln for ln in line_key if ln not in killed_lab["killed"]]
    assert fresh, "every line was killed: nothing to compare digit for digit"
    skip = {"path", "file", "source"}
    for ln in fresh:
        x, y = a[line_key[ln]], b[line_key[ln]]
        assert {k: v for k, v in x.items() if k not in skip} == {k: v for k, v in y.items() if k not in skip}, ln
    for ln in killed_lab["killed"]:
        x, y = a[line_key[ln]], b[line_key[ln]]
        def ratio(r):
            q, p, qe, pe = (float(r[k]) for k in ("q_Pa", "p_Pa", "q_err_Pa", "p_err_Pa"))
            return q / p, q / p * ((qe / q) ** 2 + (pe / p) ** 2) ** 0.5
        (rx, ex), (ry, ey) = ratio(x), ratio(y)
        assert abs(rx - ry) <= 2 * (ex ** 2 + ey ** 2) ** 0.5, (ln, rx, ex, ry, ey)


def test_the_laboratories_leave_the_checkouts_figure_tables_alone(slurm_lab, killed_lab):
    """Both laboratories ran `make loci` (their tables in their own folder); the checkout's
    committed tables, which `make figures` draws the paper's figures from, are byte for byte
    what they were before."""
    for lab in (slurm_lab, killed_lab):
        assert lab["loci"].returncode == 0, lab["loci"].stderr
        assert os.path.exists(os.path.join(lab["lab"], "figure-tables", "loci_runs.csv"))
    assert _tables(FIG_DIR) == COMMITTED
