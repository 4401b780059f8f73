"""Results outside the tested ranges (yade_scripts/scene/params.py TESTED) say so, without YADE: the
triaxial product's /summary ``outside_tested_range``, the one warning line of what ``make triaxial``
prints, the figure's title."""
import re
import subprocess

import numpy as np
import pytest

from postprocess.contract import schema
from postprocess.contract.writer import RunWriter
from postprocess.figures import fig_run
from tests.postprocess.fixtures import write_triaxial
from yade_scripts.stages.triaxial import summary as S
from yade_scripts.stages.triaxial.config import TriaxialConfig

N_REASON = "N=300 is outside the tested 2000-8000: the anisotropic preparation keeps its fabric from N = 2000"


def _compressed(path, N):
    """A compressed product of a packing of ``N`` spheres (what the triaxial stage reads its N from)."""
    w = RunWriter(str(path), kind="compress", parameters={"packing": "aniso", "N": N, "seed": 1})
    w.write_particles(np.arange(2), np.full(2, 1e-4))
    w.set_box()
    return w.finish()


def test_the_triaxial_summary_names_every_parameter_outside_its_tested_range(tmp_path):
    small = _compressed(tmp_path / "small" / "compressed.h5", 300)
    cfg = TriaxialConfig(small, str(tmp_path / "t.h5"), 800e3, model="hertz")
    why = S.outside_tested_range(cfg, 300)
    assert why.startswith(N_REASON) and "opposite sign" in why
    assert schema.untested_reasons({schema.OUTSIDE_TESTED: why}) == [why]   # one reason, its ';' kept
    fast = TriaxialConfig(small, str(tmp_path / "t.h5"), 50e3, model="hertz", inertial_number=1e-2)
    reasons = schema.untested_reasons({schema.OUTSIDE_TESTED: S.outside_tested_range(fast, 300)})
    assert [r.split(" is outside")[0] for r in reasons] == ["P=50 kPa", "I=0.01", "N=300"]
    # inside every tested range: empty; a packing tested as it is has no preparation to keep a fabric
    big = _compressed(tmp_path / "big" / "compressed.h5", 2000)
    assert S.outside_tested_range(TriaxialConfig(big, str(tmp_path / "t.h5"), 800e3, model="hertz"), 2000) == ""
    as_is = TriaxialConfig(small, str(tmp_path / "t.h5"), 800e3, model="hertz", preparation="none")
    assert S.outside_tested_range(as_is, 300) == ""


def _summary(**kw):
    s = {"yield_p": 800e3, "yield_p_stderr": 1e2, "yield_q": 80e3, "yield_q_stderr": 1e3, "yield_q_over_p": 0.1,
         "yield_q_over_p_stderr": 0.001, "yield_eps_q": 0.02, "yield_reached": True, "p_dev_max": 0.006,
         "p_dev_rms": 0.001, "yield_criterion": "plateau:mser"}
    s.update(kw)
    return s


def test_the_stage_result_carries_exactly_one_warning_line():
    outside = _summary(outside_tested_range=f"{N_REASON} | I=0.01 is outside the tested 1e-05-0.003: fast")
    text = S.yield_line(outside, 800e3)
    warnings = [ln for ln in text.splitlines() if "WARNING" in ln]
    assert len(warnings) == 1 and warnings[0].startswith("WARNING: outside the tested range")
    assert N_REASON in warnings[0] and "I=0.01" in warnings[0]
    for inside in (_summary(outside_tested_range=""), _summary()):    # "" and a product made before the entry
        assert "WARNING" not in S.yield_line(inside, 800e3) and "\n" not in S.yield_line(inside, 800e3)


def test_the_printed_block_and_the_figure_carry_the_warning(tmp_path):
    """``make triaxial`` prints the product's block (fig_run --print): one warning line under its path."""
    import h5py
    path = write_triaxial(str(tmp_path / "triax_P800.h5"), P=800e3, n=200)["path"]
    with h5py.File(path, "a") as f:
        f["/summary"].attrs.update(_summary(outside_tested_range=N_REASON + " (ε = 0.036 ± 0.003; at N = 300 ...)"))
    lines = fig_run.yield_text(path).splitlines()
    assert [i for i, ln in enumerate(lines) if "WARNING" in ln] == [1], lines
    assert N_REASON in lines[1]
    title = fig_run.make_figure(path).axes[0].get_title()
    assert "outside the tested range: N=300" in title and max(map(len, title.splitlines())) <= 120
    with h5py.File(path, "a") as f:
        f["/summary"].attrs["outside_tested_range"] = ""
    assert "WARNING" not in fig_run.yield_text(path)
    assert "outside" not in fig_run.make_figure(path).axes[0].get_title()


def test_make_triaxial_prints_the_result_once():
    """The stage's own result line said every number of the block make prints after it again: under
    make the stage is run with --no-result (also when no stage runs, the block is printed)."""
    import os
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    r = subprocess.run(["make", "-n", "--no-print-directory", "triaxial", "RUNS=/nonexistent-runs", "N=300"],
                       cwd=root, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    stage = [ln for ln in r.stdout.split("\n\n") if "yade_scripts.stages.triaxial" in ln]
    assert stage and all("--no-result" in s for s in stage), r.stdout
    assert re.search(r"fig_run --no-figure --print \S+triax_P800_I1e-3\.h5", r.stdout), r.stdout


@pytest.mark.parametrize("flag, report", [([], True), (["--no-result"], False)])
def test_the_stage_command_line_turns_its_result_off(monkeypatch, flag, report):
    from yade_scripts.stages.triaxial import cli
    seen = {}
    monkeypatch.setattr(cli, "run_triaxial", lambda *a, **kw: seen.update(kw))
    assert cli.main(["--compressed", "c.h5", "--out", "t.h5", *flag]) == 0
    assert seen["report"] is report
