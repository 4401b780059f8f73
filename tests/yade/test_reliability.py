"""Bad inputs, instability detection, crash-readable products, checkpoint and resume."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from postprocess.contract import conventions as C
from postprocess.contract.h5md import Product
from yade_scripts.scene.params import ParameterError

pytestmark = pytest.mark.yade
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HERE = os.path.dirname(os.path.abspath(__file__))


@pytest.mark.parametrize("kw, name", [({"P": -800e3}, "P="), ({"P": 0.0}, "P="),
                                      ({"P": 800e3, "inertial_number": 0.5}, "inertial_number="),
                                      ({"P": 800e3, "inertial_number": 0.0}, "inertial_number="),
                                      ({"P": 800e3, "model": "plastic"}, "model=")])
def test_bad_inputs_rejected_before_any_yade_work(tmp_path, kw, name):
    from yade_scripts.stages.triaxial import run_triaxial
    t = time.time()
    with pytest.raises(ParameterError, match=name):
        run_triaxial(str(tmp_path / "none.h5"), str(tmp_path / "t.h5"), **kw)
    assert time.time() - t < 1.0 and not os.path.exists(tmp_path / "t.h5.part")


def test_cli_reports_parameter_and_range(tmp_path):
    r = subprocess.run([sys.executable, "-m", "yade_scripts.stages.triaxial", "--compressed", "x.h5",
                        "--out", str(tmp_path / "t.h5"), "--P-kPa", "-5"], cwd=ROOT,
                       capture_output=True, text=True, env={**os.environ, "PYTHONPATH": ROOT})
    assert r.returncode == 2 and "P=" in r.stderr and "allowed" in r.stderr


def test_scene_too_small_for_its_box(tmp_path):
    from scenes import loose_scene
    from yade_scripts.stages.compress import run_compress
    path, n = loose_scene(str(tmp_path / "gas.yade.gz"), n=60, phi=0.05)
    with pytest.raises(ParameterError, match="too small for its box"):
        run_compress(path, str(tmp_path / "c.h5"), quiet=True)


def test_compress_refuses_a_state_settled_with_another_law(lab, compressed):
    """Settled overlaps are an equilibrium of their own contact law: Hertz → linear is refused.

    (Fed to linear springs, a state settled under 1000 g with Hertz holds ~1000× its forces,
    explodes when gravity goes off and once ended its compaction as a gas, p = 0, k = 0.005.)
    """
    from yade_scripts.stages.compress import input_checkpoint, run_compress
    out = str(lab / "cross_model.h5")
    t = time.time()
    with pytest.raises(ParameterError, match=r"model='linear'.*settled with 'hertz'"):
        run_compress(input_checkpoint(compressed), out, model="linear", quiet=True)
    assert time.time() - t < 10.0 and not os.path.exists(out) and not os.path.exists(out + ".part")


def test_compaction_that_ends_as_a_gas_is_refused(tmp_path):
    """A compaction whose end state has no contact network stops with a diagnosis, .part kept.

    Provoked with a cloud at φ ≈ 0.31 and a target φ = 0.32 it reaches before the spheres touch.
    """
    from scenes import loose_scene
    from yade_scripts.stages.compress import run_compress
    from yade_scripts.stages.skeleton import Instability
    path, n = loose_scene(str(tmp_path / "cloud.yade.gz"), n=200, phi=0.31)
    out = str(tmp_path / "c.h5")
    with pytest.raises(Instability, match="no contact network: coordination"):
        run_compress(path, out, phi_target=0.32, inertial_number=1e-2, validate=False, quiet=True,
                     preparation="compaction")
    assert not os.path.exists(out)
    with Product(out + ".part") as p:
        assert "unstable" in p.summary["stop"] and p.summary["coordination_final"] < 2


def test_servo_end_of_compaction_holds_p_cap(lab, compressed):
    """relax="servo": the compaction ends with the walls stress-controlled at p_cap, so the
    relaxed state carries p_cap (±5 %) with its network, where fixed walls let it unload."""
    from yade_scripts.stages.compress import run_compress
    out = str(lab / "compressed_servo.h5")
    run_compress(str(lab / "dense.yade.gz"), out, relax="servo", quiet=True, preparation="compaction")
    with Product(out) as p:
        s, prm = p.summary, p.parameters
        pres = p.f["/observables/mean_pressure/value"][()]
    assert prm["compaction_end"] == "servo"
    assert "relaxed (servo)" in s["relax_stop"] or "step limit" in s["relax_stop"]
    assert abs(s["p_final"] - prm["p_cap"]) < 0.05 * prm["p_cap"], (s["p_final"], s["relax_stop"])
    assert abs(pres[-1] - prm["p_cap"]) < 0.05 * prm["p_cap"]
    assert s["coordination_final"] > 4.0
    with Product(compressed) as p:   # the default product says how it ended
        assert p.parameters["compaction_end"] == "walls"


def test_unknown_compaction_end_is_refused(tmp_path):
    from yade_scripts.stages.compress import run_compress
    with pytest.raises(ParameterError, match="relax='fixed' is unknown; allowed: walls, servo"):
        run_compress(str(tmp_path / "none.yade.gz"), str(tmp_path / "c.h5"), relax="fixed")


def test_oversized_time_step_is_caught(lab, compressed):
    from yade_scripts.stages.skeleton import Instability
    from yade_scripts.stages.triaxial import run_triaxial
    out = str(lab / "triax_bad_dt.h5")
    with pytest.raises(Instability) as e:
        run_triaxial(compressed, out, 800e3, dt_safety=20.0, validate=False, quiet=True)
    assert any(w in str(e.value) for w in ("kinetic energy", "pressure", "non-finite", "unbalanced"))
    assert "step" in str(e.value)
    with Product(out + ".part") as p:   # the product stays readable
        assert p.kind == "triaxial"


def _run_script(out, checkpoint_seconds):
    code = ("import sys; sys.path[:0] = [%r, %r]\n"
            "from conftest import REF\n"
            "from yade_scripts.stages.triaxial import run_triaxial\n"
            "kw = dict(REF); kw['quiet'] = False\n"
            "run_triaxial(%r, %r, checkpoint_seconds=%r, progress_seconds=0.5, **kw)\n")
    return code


def test_kill_and_resume_give_the_same_record(lab, compressed, triax):
    """SIGKILL a run after a shear checkpoint: the .part is valid, a rerun resumes from the
    checkpoint, keeps every record up to it (bit-identical to an uninterrupted run), says so
    (``resumed_at_steps``), and finishes with the yield point within 3 combined standard errors."""
    out = str(lab / "triax_killed.h5")
    code = _run_script(out, 0.5) % (ROOT, HERE, compressed, out, 0.5)
    env = {**os.environ, "PYTHONPATH": ROOT}
    log = open(str(lab / "killed.log"), "w")
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=env, stderr=log, stdout=log)
    ckpt = out + ".ckpt.yade.gz"
    t0 = time.time()
    while time.time() - t0 < 120:
        time.sleep(0.1)
        txt = open(str(lab / "killed.log")).read()
        if os.path.exists(ckpt) and "[triaxial:shear]" in txt:
            break
        assert proc.poll() is None, txt
    time.sleep(1.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    log.close()
    assert not os.path.exists(out), "the run finished before it was killed; make it longer"
    with Product(out + ".part") as p:                    # readable after a crash
        n_before = len(p.series("stress")[0])
    assert n_before > 1
    code2 = _run_script(out, 1000) % (ROOT, HERE, compressed, out, 1000.0)
    r = subprocess.run([sys.executable, "-c", code2], cwd=ROOT, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "resuming from" in r.stderr
    with Product(triax) as a, Product(out) as b:
        sa, _, va = a.series("stress")
        sb, _, vb = b.series("stress")
        assert np.all(np.diff(sb) > 0)                   # no record twice, none out of order
        resumed_at = int(r.stderr.split("at step ")[1].split()[0])
        keep = sb <= resumed_at
        ia = np.searchsorted(sa, sb[keep])
        np.testing.assert_array_equal(sa[ia], sb[keep])
        np.testing.assert_array_equal(va[ia], vb[keep])  # same records up to the checkpoint
        P = a.parameters["P"]
        # after it: the checkpoint does not hold TSC's servo memory, yet the servo holds p within
        # 0.5 % of P. (Not the whole stress against the uninterrupted run's: the two realisations
        # wander apart in q, the more the earlier the kill, which a slower host makes earlier.)
        p_after = C.mean_pressure(vb[~keep])
        assert p_after.size > 0 and np.abs(p_after - P).max() < 0.005 * P, np.abs(p_after - P).max() / P
        # a resumed run is another realisation of the same test (after O.load the collider
        # visits the contacts in another order and the trajectory wanders off): its yield
        # point agrees within 3 combined standard errors, and the product says it resumed
        sa_, sb_ = a.summary, b.summary
        tol = 3.0 * np.hypot(sa_["yield_q_over_p_stderr"], sb_["yield_q_over_p_stderr"])
        assert abs(sb_["yield_q_over_p"] - sa_["yield_q_over_p"]) <= tol
        assert list(sb_["resumed_at_steps"]) == [resumed_at] and len(sa_["resumed_at_steps"]) == 0


def test_a_compaction_cut_at_its_step_limit_says_it_is_not_relaxed(lab, compressed, capsys):
    """A relaxation stopped by its step limit is no equilibrium: the product says so
    (``relaxed`` False), the stage's last line and ``make triaxial``'s state line warn."""
    from yade_scripts.stages.compress import report_line, run_compress
    out = str(lab / "compressed_cut_short.h5")
    run_compress(str(lab / "dense.yade.gz"), out, preparation="compaction", relax_max_steps=20)
    with Product(out) as p:
        assert p.summary["relaxed"] is False or p.summary["relaxed"] == 0
        assert "step limit" in p.summary["relax_stop"]
    assert "NOT RELAXED" in capsys.readouterr().err
    assert "NOT RELAXED" in report_line(out)
    with Product(compressed) as p:
        assert p.summary["relaxed"] == ("step limit" not in p.summary["relax_stop"])
