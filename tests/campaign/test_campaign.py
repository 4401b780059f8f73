"""Campaigns without YADE: the graph of a table, its checks, the runner's scheduling, SLURM scripts, cost.

The runner tests use a stand-in for ``make`` (``fake_make.py`` in the test's folder) that
writes each product at the layout's path after a short sleep and logs when it ran, so the
order, the concurrency and the failure handling are checked in seconds.
"""
import json
import os
import shutil
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

from yade_scripts.orchestration import campaign as C
from yade_scripts.orchestration import cost as K
from yade_scripts.core import layout
from yade_scripts.orchestration import runner as R
from yade_scripts.orchestration import slurm as S
from yade_scripts.orchestration.lock import ProductLock

from fakes import calls

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
TINY = os.path.join(HERE, "tiny.table")
PY = sys.executable


def _table(tmp_path, text, name="t.table"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return str(p)


# --- the graph ------------------------------------------------------------------------------

def test_graph_of_a_table_shares_prepared_states(in_tmp):
    camp = C.load(TINY)
    assert list(camp.lines) == [3, 4, 5]
    kinds = [n.kind for n in camp.nodes.values()]
    assert kinds.count("triaxial") == 3 and kinds.count("compressed") == 2
    assert kinds.count("settled") == 2 and kinds.count("packing") == 2
    a, b, c = (camp.lines[k] for k in (3, 4, 5))
    assert a.state is b.state and a.state is not c.state       # lines 3, 4: one aniso state
    run = layout.Run("aniso", 200, 1, "hertz")
    assert a.state.product == run.compressed()
    assert a.node.product == run.triaxial(800e3, 5e-3) and b.node.product == run.triaxial(500e3, 5e-3)
    assert [n.product for n in camp.chain(a.node)] == [run.packing_file(), run.settled(), run.compressed(),
                                                       run.triaxial(800e3, 5e-3)]
    # every node comes after the nodes it reads
    order = list(camp.nodes)
    assert all(order.index(d.product) < order.index(n.product) for n in camp.nodes.values() for d in n.deps)
    # the shared state is wanted by both lines; the line's make call keeps its inputs as they are
    assert a.state.lines == [3, 4]
    assert "-o" in a.node.make_args and run.compressed() in a.node.make_args
    assert a.node.make_args[-6:] == ["P=800", "I=5e-3", "PACKING=aniso", "N=200", "SEED=1", "MODEL=hertz"]


def test_lines_subset_and_errors_before_any_work(in_tmp):
    assert list(C.load(TINY, "4-5").lines) == [4, 5]
    with pytest.raises(C.CampaignError, match=r"TABLE='nope.table': no such file"):
        C.load("nope.table")
    with pytest.raises(C.CampaignError, match=r"LINES=2: line\(s\) 2 of .*tiny.table are not parameter lines; its parameter lines are 3-5"):
        C.load(TINY, "2")
    with pytest.raises(C.CampaignError, match=r"LINES=3-x: '3-x' is not a line number or a range"):
        C.load(TINY, "3-x")
    for bad in ("0", "-1", "two", "65"):
        with pytest.raises(C.CampaignError, match=rf"JOBS='{bad}': must be an integer from 1 to 64"):
            R.validate_jobs(bad)
    assert not os.path.exists("runs")


def test_bad_lines_of_a_table(in_tmp, tmp_path):
    t = _table(tmp_path, """\
        P      packing  N    seed  model    I
        800e3  'aniso'  200  1     'hertz'  1e-2
        -1     'aniso'  200  1     'hertz'  1e-2
        """)
    with pytest.raises(C.CampaignError, match=r"t.table:3: column P: .*-1"):
        C.load(t)
    t = _table(tmp_path, """\
        P      packing  N    seed  model    I
        800e3  'aniso'  200  1     'hertz'  1e-2
        800.0e3  'aniso'  200  1   'hertz'  0.01
        """, "dup.table")
    with pytest.raises(C.CampaignError, match=r"lines 2 and 3 make the same product"):
        C.load(t)
    t = _table(tmp_path, "P packing bogus\n800e3 'aniso' 1\n", "col.table")
    with pytest.raises(C.CampaignError, match=r"columns \['bogus'\] are not parameters of make triaxial"):
        C.load(t)


def test_preparations_are_apart_in_the_graph(in_tmp, tmp_path):
    """A ``preparation`` column: the dense and the hand-over lines share the settled heap, never
    a compressed state or a triaxial product; the dense build is asked for by name."""
    t = _table(tmp_path, """\
        P      packing  N    seed  model    I     preparation
        800e3  'aniso'  200  1     'hertz'  1e-2  'handover'
        800e3  'aniso'  200  1     'hertz'  1e-2  'dense'
        400e3  'aniso'  200  1     'hertz'  1e-2  *
        """)
    camp = C.load(t)
    hand, dense, other = (camp.lines[k] for k in (2, 3, 4))
    assert dense.state is not hand.state and other.state is hand.state   # '*' is the default, handover
    assert dense.node.product != hand.node.product
    assert dense.state.deps[0] is hand.state.deps[0]                    # one settled heap
    run = layout.Run("aniso", 200, 1, "hertz", preparation="dense")
    assert dense.state.product == run.compressed() and dense.state.product.endswith("compressed-dense.h5")
    assert dense.node.product == run.triaxial(800e3, 1e-2)
    assert "PREPARATION=dense" in dense.state.make_args and "PREPARATION=dense" in dense.node.make_args
    assert not any(a.startswith("PREPARATION=") for a in hand.node.make_args)
    bad = _table(tmp_path, "P  packing  preparation\n800e3  'aniso'  'loose'\n", "bad.table")
    with pytest.raises(C.CampaignError, match=r"bad.table:2: column preparation: preparation='loose' is unknown; "
                                              r"allowed: handover, dense"):
        C.load(bad)
    per = _table(tmp_path, "P  packing  preparation  boundary\n800e3  'aniso'  'dense'  'periodic'\n", "per.table")
    with pytest.raises(C.CampaignError, match=r"per.table:2: PREPARATION=dense needs PREP=settle\+compress and "
                                              r"BOUNDARY=walls"):
        C.load(per)
    assert not os.path.exists("runs")


def test_the_dense_table_is_the_campaign_apart_from_its_preparation(in_tmp):
    """dense.table: the campaign's lines (packings, seeds, pressures, N, model, I) with the dense
    preparation; they share the settled heaps and nothing after them."""
    tables = os.path.join(ROOT, "yade_scripts", "tables")
    camp, dense = C.load(os.path.join(tables, "campaign.table")), C.load(os.path.join(tables, "dense.table"))
    key = lambda L: (L.run.packing, L.run.N, L.run.seed, L.run.model, L.P, L.I)   # noqa: E731
    assert sorted(map(key, camp.lines.values())) == sorted(map(key, dense.lines.values()))
    assert {L.run.preparation for L in dense.lines.values()} == {"dense"}
    by_kind = lambda c, k: {n.product for n in c.nodes.values() if n.kind == k}   # noqa: E731
    assert by_kind(camp, "settled") == by_kind(dense, "settled")
    for kind in ("compressed", "triaxial"):
        assert not by_kind(camp, kind) & by_kind(dense, kind), kind
    assert len(by_kind(dense, "compressed")) == 10 and len(by_kind(dense, "triaxial")) == 70


def test_batch_is_the_runner_one_job_at_a_time(fake_make, in_tmp, capsys):
    """``python -m yade_scripts.batch TABLE`` builds the runner's graph with JOBS=1: each state once,
    no two builds at a time, finished products skipped on a second call."""
    from yade_scripts import batch as B
    os.environ["FAKE_SECONDS"] = "0.2"
    assert B.main([TINY, "--make", fake_make]) == 0
    calls = _calls(in_tmp)
    camp = C.load(TINY)
    assert sorted(c["target"] for c in calls) == sorted(camp.nodes)        # every node once
    spans = sorted((c["start"], c["end"]) for c in calls)
    assert all(b[0] >= a[1] - 0.05 for a, b in zip(spans, spans[1:]))      # one at a time
    out = capsys.readouterr().out
    assert "JOBS=1" in out and "3 done" in out
    assert "estimate, " in out and "core-minute" in out                     # the cost, before it starts
    assert B.main([TINY, "--make", fake_make]) == 0
    assert len(_calls(in_tmp)) == len(calls)                                # nothing rebuilt


def test_a_finished_line_is_not_run_again_unless_redo(fake_make, in_tmp, capsys, monkeypatch):
    """``YADE_BATCH=table:line python -m yade_scripts.batch`` on a finished line says so and exits 0
    without building; ``--redo`` builds it again, its PNG redrawn (none of the old run left)."""
    from yade_scripts import batch as B
    os.environ["FAKE_SECONDS"] = "0.1"
    monkeypatch.setenv("YADE_BATCH", f"{TINY}:4")
    assert B.main(["--make", fake_make]) == 0                     # first: the state, then the line
    node = C.load(TINY, "4").lines[4].node
    png, js = node.stem + ".png", node.stem + ".json"
    before = {p: open(p, "rb").read() for p in (png, js)}
    n = len(_calls(in_tmp))
    capsys.readouterr()
    monkeypatch.setenv("YADE_BATCH", f"{TINY}:4")                 # the runner pops it for its stages
    assert B.main(["--make", fake_make]) == 0
    out = capsys.readouterr().out
    assert len(_calls(in_tmp)) == n, out                          # nothing built
    assert "line 4: finished (q/p = 0.0500 ± 0.0010)" in out and "--redo to run it again" in out
    monkeypatch.setenv("YADE_BATCH", f"{TINY}:4")
    assert B.main(["--make", fake_make, "--redo"]) == 0
    calls = _calls(in_tmp)
    assert [c["target"] for c in calls[n:]] == [node.product]     # the line again, not its state
    assert open(png, "rb").read() != before[png] and open(js, "rb").read() != before[js]
    assert os.path.getmtime(png) >= os.path.getmtime(node.product)
    with pytest.raises(SystemExit):                                # --redo is for one line
        B.main([TINY, "--redo", "--make", fake_make])


def test_status_marks_a_line_outside_the_tested_range(fake_make, in_tmp):
    """A finished line whose product says outside_tested_range shows "done (outside tested range) q/p = ..."."""
    os.environ["FAKE_UNTESTED_P"] = "500"
    os.environ["FAKE_UNTESTED"] = "N=200 is outside the tested 2000-8000: the anisotropic preparation ..."
    camp = C.load(TINY)
    sts, _ = R.run(camp, jobs=2, make=fake_make, log=lambda m: None)
    assert [sts[k][0] for k in (3, 4, 5)] == ["done", "done", "done"]
    assert sts[4][1] == "(outside tested range) q/p = 0.0500 ± 0.0010" and sts[3][1] == "q/p = 0.0800 ± 0.0010"
    text = C.format_states(camp, sts)
    assert "line   4  done (outside tested range) q/p = 0.0500 ± 0.0010" in text
    assert "line   3  done                 q/p = 0.0800" in text
    assert "3 done (1 outside the tested range)" in text


def test_status_gives_the_elastic_limit_first_and_the_plateau_beside_it(fake_make, in_tmp):
    """The elastic limit is the default yield point: a line whose product has one shows it, and
    the q_T plateau's q/p (or that it was not reached) beside it; such a line is done either way."""
    os.environ["FAKE_ELASTIC_P"] = "500"
    camp = C.load(TINY)
    sts, _ = R.run(camp, jobs=2, make=fake_make, log=lambda m: None)
    assert sts[4] == ("done", "elastic q/p = 0.0250 ± 0.0005, plateau q/p = 0.0500 ± 0.0010")
    assert sts[3] == ("done", "q/p = 0.0800 ± 0.0010")     # a product without one: the plateau alone
    os.environ["FAKE_NOT_REACHED_P"] = "500"
    os.remove(camp.lines[4].node.product)
    sts, _ = R.run(C.load(TINY), jobs=2, make=fake_make, log=lambda m: None)
    assert sts[4] == ("done", "elastic q/p = 0.0250 ± 0.0005, plateau not reached")


def _packing(path):
    from postprocess.contract.writer import RunWriter
    w = RunWriter(str(path), kind="packing", parameters={"N": 4, "seed": 1})
    w.write_particles(np.arange(4), np.full(4, 1.5e-4))
    w.set_box()
    w.append("position", 0, 0.0, np.random.default_rng(1).random((4, 3)) * 1e-3, group="particles")
    w.append("edges", 0, 0.0, [[0, 1e-3], [0, 1e-3], [0, 1e-3]], group="box")
    w.finish()
    return str(path)


def test_lines_disagreeing_on_a_prepared_state_are_refused(in_tmp, tmp_path):
    # one user packing, two lines: its folder ignores N, so N=2000 and N=4000 would share it
    pk = _packing(tmp_path / "pk.h5")
    t = _table(tmp_path, f"""\
        P      packing  N     seed  model    I
        800e3  '{pk}'   2000  1     'hertz'  1e-3
        400e3  '{pk}'   4000  1     'hertz'  1e-3
        """)
    with pytest.raises(C.CampaignError, match=r"lines 2 and 3 share the prepared state .*compressed.h5 "
                                              r"but disagree on N: 2000 vs 4000"):
        C.load(t)
    # environment columns are part of how a state is built (OpenMP threads change its bits)
    t = _table(tmp_path, """\
        P      packing  N    seed  model    I     !OMP_NUM_THREADS
        800e3  'aniso'  200  1     'hertz'  1e-2  1
        400e3  'aniso'  200  1     'hertz'  1e-2  2
        """, "env.table")
    with pytest.raises(C.CampaignError, match=r"disagree on !OMP_NUM_THREADS: '1' vs '2'"):
        C.load(t)
    # the same values again share the state without complaint
    t = _table(tmp_path, f"""\
        P      packing  N     seed  model    I
        800e3  '{pk}'   2000  1     'hertz'  1e-3
        400e3  '{pk}'   2000  1     'hertz'  1e-3
        """, "ok.table")
    camp = C.load(t)
    assert camp.lines[2].state is camp.lines[3].state
    assert [n.kind for n in camp.chain(camp.lines[2].node)] == ["settled", "compressed", "triaxial"]


# --- the local runner, with a stand-in for make ------------------------------------------------

def _calls(in_tmp):
    return calls(in_tmp)


def test_runner_builds_each_state_once_then_lines_concurrently(fake_make, in_tmp):
    # lines 3 and 4 share one state: built once, then both lines at the same time
    camp = C.load(TINY, "3-4")
    sts, stopped = R.run(camp, jobs=2, make=fake_make, log=lambda m: None)
    assert not stopped and [sts[k][0] for k in (3, 4)] == ["done", "done"]
    assert sts[3][1] == "q/p = 0.0800 ± 0.0010"  # the stand-in writes P [kPa] / 1e4
    when = {c["target"]: c for c in _calls(in_tmp)}
    assert len(when) == len(_calls(in_tmp)) == 5
    a, b = (when[camp.lines[k].node.product] for k in (3, 4))
    assert a["start"] >= when[camp.lines[3].state.product]["end"]
    assert a["start"] < b["end"] and b["start"] < a["end"]  # the two lines overlapped
    # the whole table: only what is missing (the iso chain and its line), each node once, in order
    camp = C.load(TINY)
    sts, _ = R.run(camp, jobs=2, make=fake_make, log=lambda m: None)
    assert {ln: s for ln, (s, _) in sts.items()} == {3: "done", 4: "done", 5: "done"}
    calls = _calls(in_tmp)
    targets = [c["target"] for c in calls]
    assert sorted(targets) == sorted(camp.nodes) and len(targets) == len(set(targets))
    when = {c["target"]: c for c in calls}
    for n in camp.nodes.values():                      # a node starts after what it reads ended
        for d in n.deps:
            assert when[n.product]["start"] >= when[d.product]["end"]
    # nothing again on a third pass: every product is whole
    R.run(C.load(TINY), jobs=2, make=fake_make, log=lambda m: None)
    assert len(_calls(in_tmp)) == len(calls)


def test_a_failed_line_fails_alone_with_its_reason_and_log(fake_make, in_tmp):
    os.environ["FAKE_FAIL_P"] = "500"
    os.environ["FAKE_NOT_REACHED_P"] = "800"
    camp = C.load(TINY)
    sts, _ = R.run(camp, jobs=2, make=fake_make, log=lambda m: None)
    assert [sts[k][0] for k in (3, 4, 5)] == ["plateau not reached", "failed", "plateau not reached"]
    log = camp.lines[4].node.log
    assert sts[4][1] == f"triaxial: UNSTABLE: kinetic energy grew 1e6x in 100 steps (log {log})"
    assert "UNSTABLE" in open(log).read()
    text = C.format_states(camp, C.states(camp))
    assert "line   4  failed" in text and "2 plateau not reached, 1 failed" in text
    # fixed and rerun: only the failed line runs, and its failure record is gone
    os.environ.pop("FAKE_FAIL_P")
    n = len(_calls(in_tmp))
    sts, _ = R.run(C.load(TINY), jobs=2, make=fake_make, log=lambda m: None)
    assert sts[4][0] == "done" and len(_calls(in_tmp)) == n + 1
    assert not os.path.exists(camp.lines[4].node.failed_record)


def test_a_failed_state_fails_only_its_lines(fake_make, in_tmp):
    camp = C.load(TINY)
    iso = camp.lines[5].state
    iso.make_args = ["--definitely-not-a-target"] + iso.make_args  # this one build fails
    bad = in_tmp / "failing_make.py"
    bad.write_text(f"#!{PY}\nimport os, sys\n"
                   f"if '--definitely-not-a-target' in sys.argv:\n"
                   f"    print('compress: no contact network: coordination 0.3', file=sys.stderr); sys.exit(2)\n"
                   f"os.execv({fake_make!r}, [{fake_make!r}] + sys.argv[1:])\n")
    bad.chmod(0o755)
    sts, _ = R.run(camp, jobs=2, make=str(bad), log=lambda m: None)
    assert sts[3][0] == sts[4][0] == "done"
    assert sts[5][0] == "failed" and "no contact network" in sts[5][1]
    assert sts[5][1].endswith(f"(log {iso.log})")  # the log that says why, not the line's


def test_runner_waits_for_a_builder_holding_the_lock(fake_make, in_tmp):
    camp = C.load(TINY, "5")
    product = camp.lines[5].state.product
    msgs = []
    lock = ProductLock(product, log=msgs.append)
    lock.acquire()
    # while another builder holds the state, the status says so and the runner waits
    assert C.states(camp)[5][0] == "pending" and "being built" in C.states(camp)[5][1]
    t = threading.Timer(2.0, lambda: (open(product, "w").write("x"), lock.release()))
    t.start()
    t0 = time.monotonic()
    sts, _ = R.run(camp, jobs=2, make=fake_make, log=lambda m: None)
    t.join()
    assert time.monotonic() - t0 >= 2.0
    assert sts[5][0] == "done"
    assert product not in [c["target"] for c in _calls(in_tmp)]  # built by the holder, not again


def test_make_batch_jobs_and_status_errors(in_tmp):
    for args, msg in ((["batch", "TABLE=nope.table", "JOBS=2"], "TABLE='nope.table': no such file"),
                      (["batch", f"TABLE={TINY}", "JOBS=0"], "JOBS='0': must be an integer from 1 to 64"),
                      (["batch", f"TABLE={TINY}", "LINES=9"], "LINES=9: line(s) 9 of"),
                      (["status", "TABLE=nope.table"], "TABLE='nope.table': no such file"),
                      (["slurm", f"TABLE={TINY}", "MAX_PARALLEL=0"], "MAX_PARALLEL='0': must be an integer")):
        r = subprocess.run(["make", "-s", "-C", ROOT] + args, capture_output=True, text=True, cwd=in_tmp)
        assert r.returncode != 0 and msg in r.stderr, (args, r.stderr)
    assert not os.path.exists(os.path.join(ROOT, "runs", "campaigns", "nope"))


# --- SLURM scripts ------------------------------------------------------------------------------

def test_slurm_dry_run_scripts(in_tmp, capsys):
    rc = S.main([TINY, "--dry-run", "--partition", "short", "--account", "lab", "--max-parallel", "3"])
    out = capsys.readouterr().out
    assert rc == 0
    prep, lines = out.split("#!/bin/bash")[1:]
    assert "#SBATCH --array=3,5%3" in prep and "runner prepare" in prep
    assert "#SBATCH --array=3-5%3" in lines and "runner line" in lines
    assert f"export YADE_BATCH={TINY}:$SLURM_ARRAY_TASK_ID" in lines  # outside the folder: absolute
    for s in (prep, lines):
        assert "#SBATCH --partition=short" in s and "#SBATCH --account=lab" in s
        assert "#SBATCH --time=00:10:00" in s  # the floor: these tiny tasks are predicted at seconds
        assert "export OMP_NUM_THREADS=1 " in s
    assert "--dependency=afterany:<prepare job id>" in out
    assert "core-minute" in out and "extrapolated: N=200 outside the measured 500 .. 8000" in out
    assert not os.path.exists("runs")  # a dry run writes nothing


def test_slurm_resubmission_skips_finished_lines(in_tmp, capsys):
    camp = C.load(TINY)
    for n in camp.chain(camp.lines[3].node):  # line 3 and the aniso state are whole
        os.makedirs(os.path.dirname(n.product), exist_ok=True)
        open(n.product, "w").close()
    assert S.plan(camp) == ([5], [4, 5])
    for n in camp.nodes.values():
        os.makedirs(os.path.dirname(n.product), exist_ok=True)
        open(n.product, "a").close()
    assert S.plan(camp) == ([], [])
    S.submit(camp, S.validate(), sbatch="/bin/false")  # nothing is submitted (sbatch would fail)
    assert "nothing to submit" in capsys.readouterr().out


def test_slurm_settings_are_checked():
    assert S.validate("1-02:00:00", "2", "4", "gpu", "proj")["TIME"] == "1-02:00:00"
    for kw, msg in ((dict(time="2 hours"), "TIME='2 hours'"), (dict(cpus="0"), "CPUS='0'"),
                    (dict(max_parallel="x"), "MAX_PARALLEL='x'"), (dict(partition="a b"), "PARTITION='a b'")):
        with pytest.raises(C.CampaignError, match=msg):
            S.validate(**kw)


def test_line_task_fails_fast_when_its_state_failed(in_tmp):
    camp = C.load(TINY, "5")
    st = camp.lines[5].state
    for n in camp.chain(st)[:-1]:
        os.makedirs(os.path.dirname(n.product), exist_ok=True)
        open(n.product, "w").close()
    C.record_failure(st, "compress: no contact network", 2)
    msgs = []
    assert R.run_line(camp, 5, make="/bin/false", log=msgs.append) == 1
    assert "no contact network" in msgs[0]
    assert "compressed" in C.failure(camp.lines[5].node)["reason"]
    assert C.line_from_env("t.table:12") == ("t.table", 12)
    with pytest.raises(C.CampaignError, match="YADE_BATCH='t.table': expected TABLE:LINE"):
        C.line_from_env("t.table")


# --- cost model ---------------------------------------------------------------------------------

def test_cost_fit_recovers_a_power_law():
    rng = np.random.default_rng(0)
    recs = []
    for N in (500, 1000, 2000, 4000):
        for P in (1e5, 8e5, 5e6):
            for I in (1e-3, 1e-2):
                for model in ("hertz", "linear"):
                    ps = np.exp(1.0) * N ** 1.5 * P ** 0.1 * I ** -1.0 * (2.0 if model == "linear" else 1.0)
                    rate = 3e6 * N ** -0.3 * (1.5 if model == "linear" else 1.0)
                    recs.append(dict(N=N, P=P, inertial_number=I, model=model, status="ok", dt_safety=0.5,
                                     record_strain=1e-3, compaction_end={"hertz": "walls", "linear": "servo"}[model],
                                     particle_steps=ps, wall_s=ps / rate * np.exp(rng.normal(0, 1e-9))))
    m = K.fit(recs)
    # no campaign rows: their protocol's terms are zero, and the study's protocol prices a line
    np.testing.assert_allclose(m.steps_coef, [1.0, 1.5, 0.1, -1.0, np.log(2.0), 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(m.rate_coef, [np.log(3e6), -0.3, np.log(1.5), 0.0], atol=1e-9)
    assert m.protocol == "study" and any("protocol" in c for c in m.caveats(2000, 8e5, 1e-3))
    assert m.sigma < 1e-8
    s = m.shear_seconds(2000, 8e5, 1e-3)
    assert s == pytest.approx(np.e * 2000 ** 1.5 * 8e5 ** 0.1 * 1e3 / (3e6 * 2000 ** -0.3), rel=1e-9)
    assert m.limit(s) == pytest.approx(s, rel=1e-6)  # margin exp(3σ) → 1


def test_cost_fit_prices_todays_protocol_from_its_own_rows():
    """Study rows span N, P, I; campaign rows (today's ramped consolidation, slow start) at one N
    and two pressures set the protocol's own factors, planted here: 1.8× the particle-steps at
    0.6× the rate. A line is then priced at the campaign protocol: 3× the study's prediction."""
    recs = []
    for N in (500, 1000, 2000, 4000):
        for P in (1e5, 8e5, 5e6):
            for I in (1e-3, 1e-2):
                ps = 2.0 * N ** 1.5 * I ** -1.0
                recs.append(dict(N=N, P=P, inertial_number=I, model="hertz", particle_steps=ps, wall_s=ps / 1e5))
    study = K.fit(recs)
    for P in (8e5, 5e6):
        ps = 1.8 * 2.0 * 2000 ** 1.5 * 1e3
        recs.append(dict(N=2000, P=P, inertial_number=1e-3, model="hertz", protocol="campaign",
                         particle_steps=ps, wall_s=ps / (0.6 * 1e5)))
    m = K.fit(recs)
    assert m.protocols == ("study", "campaign") and m.protocol == "campaign"
    assert m.steps_coef[5] == pytest.approx(np.log(1.8)) and m.rate_coef[3] == pytest.approx(np.log(0.6))
    assert m.steps_coef[6] == pytest.approx(0.0, abs=1e-9)   # rows at one N: no N exponent of its own
    assert m.shear_seconds(4000, 1e5, 1e-2) == pytest.approx(3.0 * study.shear_seconds(4000, 1e5, 1e-2))
    assert not any("protocol" in c for c in m.caveats(2000, 8e5, 1e-3))


def test_the_campaign_protocol_has_its_own_N_exponent_once_measured_at_two_N():
    """Campaign rows at N = 2000 and 8000 whose particle-steps grow as N^1.1 while the study's
    grow as N^1.5: the fit recovers both, prices the campaign's N = 8000 line from its own rows and
    leaves the study's prediction where the study rows put it."""
    recs = [dict(N=N, P=P, inertial_number=I, model="hertz", particle_steps=2.0 * N ** 1.5 / I,
                 wall_s=2.0 * N ** 1.5 / I / 1e5)
            for N in (500, 1000, 2000, 4000, 8000) for P in (1e5, 8e5, 5e6) for I in (1e-3, 1e-2)]
    study = K.fit(recs)
    for N in (2000, 8000):
        for P in (1e5, 8e5):
            ps = 1.8 * 2.0 * 2000 ** 1.5 * (N / 2000) ** 1.1 * 1e3
            recs.append(dict(N=N, P=P, inertial_number=1e-3, model="hertz", protocol="campaign",
                             particle_steps=ps, wall_s=ps / 1e5))
    m = K.fit(recs)
    b, g = m.steps_coef[1], m.steps_coef[6]
    assert b == pytest.approx(1.5) and b + g == pytest.approx(1.1)
    assert m.particle_steps(8000, 8e5, 1e-3) == pytest.approx(1.8 * 2.0 * 2000 ** 1.5 * 4 ** 1.1 * 1e3)
    assert m.shear_seconds(8000, 8e5, 1e-3, protocol="study") == pytest.approx(study.shear_seconds(8000, 8e5, 1e-3))


def test_a_preparation_is_priced_from_its_own_rows_then_its_route_then_the_default():
    prep = [(2000, "hertz", "aniso/handover", 100.0), (2000, "hertz", "aniso/handover", 140.0),
            (2000, "hertz", "aniso/aniso-dense", 600.0), (4000, "hertz", "aniso/aniso-dense", 1500.0),
            (2000, "hertz", "aniso/series-r3", 500.0), (2000, "linear", "iso/iso-loose", 250.0)]
    recs = [dict(N=N, P=P, inertial_number=1e-3, model="hertz", particle_steps=N ** 1.5, wall_s=N ** 1.5 / 1e5)
            for N in (500, 1000, 2000, 4000) for P in (1e5, 8e5, 5e6)]
    m = K.fit(recs, prep)
    b = m.steps_coef[1]
    assert m.prep_seconds(2000, "hertz", preparation="aniso/handover") == pytest.approx(120.0)   # the mean
    assert m.prep_seconds(8000, "hertz", preparation="aniso/aniso-dense") == pytest.approx(1500.0 * 2 ** b)
    # a fabric-series member without rows: the strain route's other states at the nearest N
    assert [r[2] for r in m.prep_rows(2000, "hertz", "aniso/series-r1")] == ["aniso/aniso-dense", "aniso/series-r3"]
    assert m.prep_seconds(2000, "hertz", preparation="aniso/series-r1") == pytest.approx(550.0)
    # a product no named preparation makes: the default preparation's rows
    assert m.prep_seconds(2000, "hertz", preparation="aniso/other") == pytest.approx(120.0)
    # another model's rows of the preparation: its measured rows, not the Hertz default's
    assert m.prep_seconds(2000, "linear", preparation="iso/iso-loose") == pytest.approx(250.0)
    assert K.preparation_key("aniso", "aniso-loose") == K.preparation_key("aniso", "handover") == "aniso/handover"
    assert K.preparation_key("iso", "iso-dense") == "iso/handover" and K.preparation_key("aniso", "dense") == "aniso/dense"


def test_cost_model_of_the_study_and_the_campaigns():
    m = K.load()
    a, b, c, d, e, f, g = m.steps_coef
    # steps to the plateau ∝ 1/I (a fixed strain at a rate ∝ I); particle-steps grow faster than N
    assert -1.2 < d < -0.6 and 1.2 < b < 2.0
    assert e > 0  # the linear model's smaller time step costs more steps
    assert 0.1 < m.sigma < 1.0
    # today's protocol (ramp, slow start) costs more than the study's step confinement
    assert m.protocol == "campaign" and m.shear_seconds(2000, 8e5, 1e-3) > m.shear_seconds(2000, 8e5, 1e-3, protocol="study")
    # every measured run is inside its predicted time limit
    for r in (r for r in K.read_table() if r["stage"] == "shear"):
        assert float(r["wall_s"]) < m.limit(m.shear_seconds(float(r["N"]), float(r["P_Pa"]), float(r["inertial_number"]),
                                                            r["model"], protocol=r["protocol"]))
    assert m.caveats(2000, 8e5, 1e-3) == []
    assert m.caveats(200, 8e5, 1e-3, boundary="periodic") == [
        "N=200 outside the measured 500 .. 8000", "boundary=periodic not measured (priced like walls)"]


def test_cost_table_is_the_only_input_and_the_preparation_is_measured(tmp_path):
    """The model reads its committed table only (no docs/ at run time); a preparation is priced from
    its measured row, scaled ∝ N^b, and a model without one says so; prep-bench's row replaces the old."""
    table = tmp_path / "cost_table.csv"
    table.write_text(open(K.TABLE).read())
    m = K.load(str(table))
    table.write_text("".join(ln for ln in open(K.TABLE) if not ln.startswith("prepare,")
                             or ",bench," in ln))          # the prep-bench row alone
    m = K.load(str(table))
    n0, model, prep, s0 = next(r for r in m.prepare if r[1] == "hertz")
    assert prep == K.DEFAULT_PREPARATION
    assert m.prep_seconds(n0, "hertz") == pytest.approx(s0, rel=1e-12)
    assert m.prep_seconds(2 * n0, "hertz") == pytest.approx(s0 * 2 ** m.steps_coef[1], rel=1e-12)
    assert m.prep_seconds(n0, "linear") == pytest.approx(s0 * np.exp(m.steps_coef[4]), rel=1e-12)
    assert any("preparation of model=linear not measured" in c for c in m.caveats(2000, 8e5, 1e-3, "linear"))
    K.set_prepare_row(int(n0), "hertz", 123, 99.5, "make prep-bench N=2000 SEED=1", path=str(table))
    rows = [r for r in K.read_table(str(table)) if r["stage"] == "prepare"]
    assert [(r["model"], r["protocol"], r["wall_s"]) for r in rows] == [("hertz", "bench", "99.5")]
    assert K.load(str(table)).prep_seconds(n0, "hertz") == pytest.approx(99.5)
    assert table.read_text().startswith("# Measured costs")            # its documentation is kept


def test_an_estimate_in_minutes_where_hours_round_to_zero():
    assert K.duration(7560, "core-") == "2.10 core-hours" and K.duration(3600) == "1.00 hours"
    assert K.duration(400, "core-") == "7 core-minutes" and K.duration(60) == "1 minute"
    assert K.duration(1) == "1 minute"                  # never "0 minutes" for work that is left


def test_time_formats_and_makespan():
    assert K.hms(1) == "00:01:00" and K.hms(3600) == "01:00:00" and K.hms(86400 + 61) == "1-00:02:00"
    assert K.makespan([4, 1, 1, 1, 1], 2) == 4 and K.makespan([1, 1, 1], 8) == 1 and K.makespan([], 2) == 0


def test_locked_stage_waits_for_the_holder_and_keeps_its_product(in_tmp, monkeypatch):
    monkeypatch.delenv(R.HELD_ENV, raising=False)
    product = str(in_tmp / "runs" / "x.h5")
    marker = str(in_tmp / "ran")
    cmd = [PY, "-c", f"open({marker!r}, 'a').write('x')"]
    msgs = []
    # nobody holds it: the command runs under the lock, which is gone afterwards
    assert R.locked(product, cmd, log=msgs.append) == 0 and open(marker).read() == "x"
    assert not os.path.exists(product + ".lock")
    # another builder holds it and finishes the product: this one waits, then runs nothing
    holder = ProductLock(product)
    holder.acquire()
    t = threading.Timer(1.5, lambda: (open(product, "w").write("whole"), holder.release()))
    t.start()
    t0 = time.monotonic()
    assert R.locked(product, cmd, log=msgs.append) == 0
    t.join()
    assert time.monotonic() - t0 >= 1.5 and open(marker).read() == "x"
    assert any("waiting" in m and "being built by" in m for m in msgs)
    # a build of the campaign holds the lock itself: its make's stage runs at once
    os.remove(product)
    with ProductLock(product):
        monkeypatch.setenv(R.HELD_ENV, os.path.abspath(product))
        assert R.locked(product, cmd) == 0 and open(marker).read() == "xx"


def test_a_chain_rebuilt_by_one_make_is_said_once(in_tmp, monkeypatch, capsys):
    """After a code change `make triaxial` said "is out of date ...; rebuilding it" for the packing, the
    settled, the compressed state and the run, each following from the one before; a product whose
    input this same make rebuilt now goes without its line (VERBOSE=1 says it), one rebuilt by an
    earlier make is said."""
    from postprocess.contract.writer import RunWriter
    monkeypatch.delenv(R.HELD_ENV, raising=False)
    monkeypatch.delenv("VERBOSE", raising=False)
    src, product = in_tmp / "settled.yade.gz", str(in_tmp / "compressed.h5")
    src.write_text("old")
    import hashlib
    w = RunWriter(product, kind="compress", parameters={"input_sha256": hashlib.sha256(b"old").hexdigest(),
                                                       "input_file": "settled.yade.gz"})
    w.write_particles(np.arange(2), np.full(2, 1e-4))
    w.set_box()
    w.finish()
    cmd = [PY, "-c", "pass"]
    monkeypatch.setenv(R.MAKE_STARTED_ENV, repr(time.time() + 3600))    # the input: rebuilt before this make
    src.write_text("new")
    assert R.locked(product, cmd) == 0
    assert f"campaign: {product} is out of date (its input {src} changed" in capsys.readouterr().err
    monkeypatch.setenv(R.MAKE_STARTED_ENV, repr(time.time() - 1))       # ... by this make
    src.write_text("newer")
    assert R.locked(product, cmd) == 0
    assert "out of date" not in capsys.readouterr().err
    monkeypatch.setenv("VERBOSE", "1")
    assert R.locked(product, cmd) == 0
    assert "out of date" in capsys.readouterr().err


def test_slurm_submission_chains_the_arrays(in_tmp, capsys):
    log = in_tmp / "sbatch.log"
    fake = in_tmp / "sbatch"
    fake.write_text(f"#!{PY}\nimport sys\nn = sum(1 for _ in open({str(log)!r})) if __import__('os').path.exists({str(log)!r}) else 0\n"
                    f"open({str(log)!r}, 'a').write(' '.join(sys.argv[1:]) + '\\n')\nprint(f'{{41 + n}};cluster')\n")
    fake.chmod(0o755)
    ids = S.submit(C.load(TINY), S.validate(max_parallel="2"), sbatch=str(fake))
    assert ids == {"prepare": "41", "lines": "42"}
    calls = log.read_text().splitlines()
    d = S.campaign_dir(TINY)
    assert calls[0] == f"--parsable {d}/prepare.sbatch"
    assert calls[1] == f"--parsable --dependency=afterany:41 --kill-on-invalid-dep=no {d}/lines.sbatch"
    assert "#SBATCH --array=3-5%2" in open(f"{d}/lines.sbatch").read()
    rec = json.loads(open(f"{d}/jobs.json").read().splitlines()[-1])
    assert (rec["prepare_job"], rec["lines_job"], rec["state_lines"], rec["lines"]) == ("41", "42", [3, 5], [3, 4, 5])
    out = capsys.readouterr().out
    assert "job 41 (prepared states of lines 3,5)" in out and "job 42 (lines 3-5)" in out


def test_local_cluster_says_why_it_cannot_start(tmp_path, monkeypatch):
    import localslurm
    monkeypatch.setenv("PATH", str(tmp_path))  # no client, no unshare
    why = localslurm.missing_prerequisites()
    assert why.startswith("not installed: ") and "sbatch" in why and "unshare" in why
    with pytest.raises(RuntimeError, match="not installed: .*sbatch"):
        localslurm.Cluster.start(str(tmp_path / "c"))


def test_runner_stopped_by_sigterm_stops_its_builds_and_reruns(fake_make, in_tmp):
    import signal
    started = in_tmp / "started"
    env = dict(os.environ, FAKE_SECONDS="30", PYTHONPATH=ROOT, FAKE_STARTED=str(started))
    p = subprocess.Popen([PY, "-m", "yade_scripts.orchestration.runner", "table", TINY, "--jobs", "2", "--make", fake_make],
                         cwd=in_tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    t0 = time.monotonic()
    # both packings' builds begun (JOBS=2): every line then has a build to be stopped in. Their
    # locks alone are not enough: on a loaded host SIGTERM then came before the second make began
    while not started.exists() or len(started.read_text().splitlines()) < 2:
        assert time.monotonic() - t0 < 60 and p.poll() is None
        time.sleep(0.1)
    t0 = time.monotonic()   # the builds sleep 30 s from before now
    p.send_signal(signal.SIGTERM)
    try:
        out = p.communicate(timeout=20)[0]
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail("the runner did not stop within 20 s of SIGTERM:\n" + p.communicate()[0])
    assert p.returncode == 130, out
    assert time.monotonic() - t0 < 25  # the 30 s builds were stopped, not waited for
    assert "SIGTERM: stopping the running builds" in out
    assert not [f for _, _, fs in os.walk(in_tmp / "runs") for f in fs if f.endswith(".lock")]
    # the runner's table and `make status` say the lines were stopped (they said "pending")
    assert "3 stopped" in out, out
    st = subprocess.run([PY, "-m", "yade_scripts.orchestration.campaign", "status", TINY], cwd=in_tmp, env=env,
                        capture_output=True, text=True, timeout=60)
    assert st.returncode == 0 and "line   3  stopped" in st.stdout and "3 stopped" in st.stdout, st.stdout
    assert C.STOPPED_BY_RUNNER in st.stdout
    env["FAKE_SECONDS"] = "0.1"
    r = subprocess.run([PY, "-m", "yade_scripts.orchestration.runner", "table", TINY, "--jobs", "2", "--make", fake_make],
                       cwd=in_tmp, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "3 done" in r.stdout, r.stdout + r.stderr


def test_cluster_task_stopped_by_sigterm_says_so_and_resumes(fake_make, in_tmp):
    import signal
    camp = C.load(TINY, "4")
    for n in camp.chain(camp.lines[4].state):  # the prepared state is whole
        os.makedirs(os.path.dirname(n.product), exist_ok=True)
        open(n.product, "w").close()
    env = dict(os.environ, FAKE_SECONDS="30", PYTHONPATH=ROOT, YADE_BATCH=f"{TINY}:4")
    cmd = [PY, "-m", "yade_scripts.orchestration.runner", "line", "--make", fake_make]
    p = subprocess.Popen(cmd, cwd=in_tmp, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lock = camp.lines[4].node.product + ".lock"
    t0 = time.monotonic()
    while not os.path.exists(lock):
        assert time.monotonic() - t0 < 20 and p.poll() is None
        time.sleep(0.1)
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)  # what SLURM sends before the time limit (--signal=B:TERM@120)
    out = p.communicate(timeout=20)[0]
    assert p.returncode == 1, out
    assert C.line_state(camp.lines[4]) == ("stopped", f"{R.STOPPED} (log {camp.lines[4].node.log})")
    env["FAKE_SECONDS"] = "0.1"
    assert subprocess.run(cmd, cwd=in_tmp, env=env, capture_output=True).returncode == 0
    assert C.line_state(camp.lines[4])[0] == "done"


def test_one_table_runner_for_batch_study_and_slurm(fake_make, in_tmp, monkeypatch):
    """``make batch`` and ``make study`` call the runner (and ``make -n`` only prints them); a SLURM
    task execs it; the study's settings are built by its :func:`build`, under locks, each once."""
    from yade_scripts.orchestration import study
    for target, module in (("batch", "yade_scripts.orchestration.runner table"),
                           ("study", "yade_scripts.orchestration.study")):
        r = subprocess.run(["make", "-n", "-C", ROOT, target, f"TABLE={TINY}", f"RUNS={in_tmp / 'runs'}"],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0 and module in r.stdout, r.stdout + r.stderr
        assert not (in_tmp / "runs").exists() and not os.path.exists(os.path.join(ROOT, "runs", "campaigns", "tiny"))
    camp = C.load(TINY)
    sc = S.scripts(camp, [3], [3, 4], S.validate(), {3: 60.0}, {3: 60.0, 4: 60.0})
    assert all("-m yade_scripts.orchestration.runner " in sc[k] for k in ("prepare", "lines"))
    built = []
    real = R.build
    monkeypatch.setattr(R, "build", lambda node, *a, **kw: built.append(node.product) or real(node, *a, **kw))
    three = study.settings("quick")[:3]
    monkeypatch.setattr(study, "settings", lambda plan: three)
    os.environ["FAKE_SECONDS"] = "0.05"
    assert study.main(["--plan", "quick", "--make", fake_make]) == 0
    products = [study.product(s) for s in three]
    assert all(os.path.exists(p) for p in products) and set(products) <= set(built)
    assert len(built) == len(set(built)) == len(products) + len({study.compressed(s) for s in three})
    made = len(_calls(in_tmp))
    assert study.main(["--plan", "quick", "--make", fake_make]) == 0
    assert len(_calls(in_tmp)) == made                   # finished settings are skipped, not rebuilt



def _measured(path, kind, prm, **summary):
    from postprocess.contract.writer import RunWriter
    os.makedirs(os.path.dirname(path), exist_ok=True)
    w = RunWriter(path, kind=kind, parameters=dict(n_particles=2000, model="hertz", packing="aniso", **prm))
    w.write_particles(np.arange(2), np.full(2, 1e-4))
    w.set_box()
    w.summary(**{"resumed_at_steps": [], **summary})
    w.finish()
    return path


def test_campaign_rows_come_from_finished_products_of_todays_protocol(tmp_path):
    """``make cost-table COST_RUNS=...``: a shear row per finished triaxial product of the default
    ramp, a prepare row per compressed product with its settling; a step confinement, another
    ramp, a resumed run and a copy of a product measure nothing more."""
    from yade_scripts.scene.params import RAMP_STEPS_PER_DECADE
    d = tmp_path / "runs" / "aniso-N2000-s1" / "hertz"
    _measured(str(d / "settled.h5"), "settle", {}, steps=1000, wall_seconds_last_run=10.0)
    _measured(str(d / "compressed-aniso-dense.h5"), "compress", {"route": "strain", "command": "compress --ratio -0.4,x"},
              steps=4000, preparation="aniso-dense", wall_seconds_last_run=50.0)
    tri = dict(consolidation="ramp", boundary="walls", ramp_steps_per_decade=RAMP_STEPS_PER_DECADE, dt_safety=0.5,
               record_strain=1e-3, P=8e5, inertial_number=1e-3, command="make triaxial P=800")
    _measured(str(d / "triax_P800_I1e-3_aniso-dense.h5"), "triaxial", tri, steps_total=20000,
              wall_seconds_last_run=200.0)
    _measured(str(d / "triax_P800_I1e-3_step.h5"), "triaxial", dict(tri, consolidation="step"), steps_total=9000,
              wall_seconds_last_run=90.0)
    _measured(str(d / "triax_P5000_I1e-3.h5"), "triaxial", dict(tri, ramp_steps_per_decade=2 * RAMP_STEPS_PER_DECADE),
              steps_total=40000, wall_seconds_last_run=400.0)
    _measured(str(d / "triax_P1600_I1e-3.h5"), "triaxial", tri, resumed_at_steps=[12000], steps_total=30000,
              wall_seconds_last_run=100.0)
    copy = tmp_path / "copy"
    copy.mkdir()
    shutil.copy(d / "triax_P800_I1e-3_aniso-dense.h5", copy / "triax_P800_I1e-3_aniso-dense.h5")
    rows = K.rows_from_runs([str(tmp_path / "runs"), str(copy)])
    shear = [r for r in rows if r["stage"] == "shear"]
    prep = [r for r in rows if r["stage"] == "prepare"]
    assert [(r["P_Pa"], r["particle_steps"], r["wall_s"], r["protocol"]) for r in shear] == [
        ("800000", 2000 * 20000, "200.00", "campaign")]
    assert [(r["preparation"], r["particle_steps"], r["wall_s"]) for r in prep] == [
        ("aniso/aniso-dense", 2000 * 5000, "60.0")]
    table = tmp_path / "cost_table.csv"
    rows = K.read_table() + rows
    shutil.copy(K.TABLE, table)
    K.write_table(rows, str(table))
    back = [r for r in K.read_table(str(table)) if r["stage"] == "prepare" and r["protocol"] == "campaign"]
    assert back[-1]["command"] == "compress --ratio -0.4,x"   # a comma, quoted


def test_add_without_runs_is_a_usage_error(capsys):
    """``--add`` with ``--from-study`` alone would be ignored: refused, naming both options,
    before the table is read or written."""
    with pytest.raises(SystemExit) as e:
        K.main(["--from-study", "no-such-study.json", "--add"])
    assert e.value.code == 2
    assert "--add adds the rows of --from-runs" in capsys.readouterr().err


def test_campaign_rows_replace_or_join_the_tables_own():
    """``--from-runs`` replaces the campaign rows; ``--add`` keeps them and adds the new ones,
    a measurement already in the table (the same product read again) kept once."""
    study = {"stage": "shear", "N": "2000", "protocol": "study", "wall_s": "10.0", "command": "make study"}
    old = {"stage": "prepare", "N": "2000", "protocol": "campaign", "preparation": "aniso/aniso-dense",
           "particle_steps": "176886000", "wall_s": "699.2", "command": "compress"}
    again = dict(old, particle_steps=176886000, command="compress, elsewhere")   # as rows_from_runs gives it
    big = dict(old, N=8000, particle_steps=900000000, wall_s="1800.0")
    assert K.with_campaign_rows([study, old], [again, big]) == [study, again, big]
    assert K.with_campaign_rows([study, old], [again, big, big], add=True) == [study, old, big]
