"""Interrupt a stage and rerun it: it resumes only its own run, and ends where an
uninterrupted run ends.

A resumed run is not the uninterrupted one to the last bit: after ``O.load`` YADE's
collider sorts the bodies afresh, the contacts are visited in another order, the force sums
round differently and the trajectory, chaotic as granular flow is, wanders off (measured on a
Powell deposit of 200 spheres: resumed at step 5000, during its collapse, it settled with ε
0.125 instead of 0.120, and at another early step with 0.160). So the test interrupts late,
past the collapse (step ≥ 25 000 of ~43 500), and the tolerance is on the state it ends in:
the same box, coordination within 0.1 and fabric ε within 0.015, at equilibrium. What the test guards against is a resume that changes the science (the old
compression resume ended at Z 3.65 instead of 4.07). A checkpoint of another input is not
resumed: the stage says so and starts fresh, and then the result is bit-identical.
"""
import os
import re
import signal
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
pytestmark = [pytest.mark.yade, pytest.mark.slow]

ENV = dict(os.environ, PYTHONPATH=ROOT, OMP_NUM_THREADS="1")


def _packing(path, n=200, seed=1):
    subprocess.run([sys.executable, "-m", "yade_scripts.packing.powell", "--n", str(n), "--seed", str(seed),
                    "--out", str(path)], check=True, env=ENV, cwd=ROOT, capture_output=True)
    return str(path)


def _settle(packing, out, *extra):
    # the strict equilibrium (ub < 1e-3, E_kin < 1e-6 m g D) keeps the run long enough to be
    # interrupted well past the collapse, where a resume changes little
    return [sys.executable, "-m", "yade_scripts.stages.settle", "--packing", packing, "--out", out,
            "--record-every", "250", "--ub-tol", "1e-3", "--ke-tol", "1e-6", *extra]


def _interrupt(cmd, ckpt, sig, after_step, timeout=300):
    """Start ``cmd``, wait until its progress lines pass ``after_step`` and it has a
    checkpoint, send ``sig``; return its exit status and stderr."""
    p = subprocess.Popen(cmd, env=ENV, cwd=ROOT, stderr=subprocess.PIPE, text=True)
    t0, lines = time.time(), []
    for line in p.stderr:
        lines.append(line)
        m = re.search(r" step (\d+) ", line)
        if m and int(m.group(1)) >= after_step and os.path.exists(ckpt):
            break
        if time.time() - t0 > timeout:
            break
    else:
        p.wait()
        pytest.fail(f"the run ended before step {after_step}: {''.join(lines)[-2000:]}")
    p.send_signal(sig)
    _, err = p.communicate(timeout=timeout)
    return p.returncode, "".join(lines) + err


@pytest.fixture(scope="module")
def settled_reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("resume")
    pk = _packing(d / "pk.h5")
    ref = str(d / "ref.h5")
    subprocess.run(_settle(pk, ref, "--quiet"), check=True, env=ENV, cwd=ROOT)
    return d, pk, ref


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_interrupted_settling_resumes_to_the_uninterrupted_result(settled_reference, sig):
    from postprocess.contract.h5md import Product
    d, pk, ref = settled_reference
    out = str(d / f"cut-{sig.name}.h5")
    ckpt = out + ".ckpt.yade.gz"
    # late in the settling (70 % of the uninterrupted run's steps), past the deposit's
    # collapse, where a resume changes little
    with Product(ref) as a:
        late = int(0.7 * a.summary["steps"])
    rc, err = _interrupt(_settle(pk, out, "--checkpoint-minutes", "0.01", "--progress-seconds", "0.2"),
                         ckpt, sig, after_step=late)
    assert rc != 0 and not os.path.exists(out), err[-1000:]
    if sig == signal.SIGTERM:
        assert rc == 130 and "interrupted (SIGTERM) at step" in err
    r = subprocess.run(_settle(pk, out), env=ENV, cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "resuming from" in r.stderr
    with Product(ref) as a, Product(out) as b:
        s0, s1 = a.summary, b.summary
    assert s1["converged"] and s1["stop"] == "equilibrium"
    assert s1["phi_box"] == s0["phi_box"]
    assert abs(s1["coordination"] - s0["coordination"]) < 0.1
    assert abs(s1["eps"] - s0["eps"]) < 0.015
    assert len(s1["resumed_at_steps"]) == 1 and s1["resumed_at_steps"][0] > 0
    assert not os.path.exists(ckpt)


def test_a_checkpoint_of_another_input_is_not_resumed(settled_reference):
    from postprocess.contract.h5md import Product
    d, _, _ = settled_reference
    pk = _packing(d / "pk-other.h5", seed=1)
    out = str(d / "other.h5")
    ckpt = out + ".ckpt.yade.gz"
    rc, err = _interrupt(_settle(pk, out, "--checkpoint-minutes", "0.01", "--progress-seconds", "0.2"),
                         ckpt, signal.SIGTERM, after_step=2000)
    assert rc == 130
    _packing(pk, seed=2)                       # the packing regenerated, same file name
    r = subprocess.run(_settle(pk, out), env=ENV, cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "not resuming" in r.stderr and "the input changed" in r.stderr
    assert "resuming from" not in r.stderr
    from yade_scripts.stages.skeleton import file_sha256
    with Product(out) as p:   # a fresh run of the new packing
        assert len(p.summary["resumed_at_steps"]) == 0
        assert p.parameters["input_sha256"] == file_sha256(pk)


def test_interrupted_compression_resumes_to_the_uninterrupted_state(lab, compressed, tmp_path):
    """SIGTERM in the compression (the default hand-over preparation), then rerun: the
    phases' bookkeeping comes back with the checkpoint, and the resumed compression ends in
    the uninterrupted state: φ_box within 0.003, coordination within 0.15, ε within 0.015,
    p within 2 % (the servo holds it). (The strain-rate compaction's end is a threshold on a
    chaotic trajectory — jammed or creep limit — and a resumed run may take the other one:
    measured φ 0.5550 against 0.5534, p 5.3 against 0.8 kPa; docs/reliability.md.)"""
    from postprocess.contract.h5md import Product
    base = [sys.executable, "-m", "yade_scripts.stages.compress", "--settled", str(lab / "dense.yade.gz")]
    ref, out = str(tmp_path / "ref.h5"), str(tmp_path / "cut.h5")
    subprocess.run(base + ["--out", ref, "--progress-seconds", "0.2"], check=True, env=ENV, cwd=ROOT,
                   capture_output=True)
    with Product(ref) as p:
        s0, steps0 = p.summary, int(p.summary["steps"])
    start = int(subprocess.run([sys.executable, "-c", "import sys; sys.path.insert(0, %r)\n"
                                "from yade_scripts.core.yadeenv import import_yade; O = import_yade().O\n"
                                "O.load(%r); print(O.iter)" % (ROOT, str(lab / "dense.yade.gz"))],
                               env=ENV, capture_output=True, text=True, check=True).stdout.split()[-1])
    cut = base + ["--out", out, "--checkpoint-minutes", "0.01", "--progress-seconds", "0.2"]
    rc, err = _interrupt(cut, out + ".ckpt.yade.gz", signal.SIGTERM, after_step=start + steps0 // 2)
    assert rc == 130, err[-1500:]
    r = subprocess.run(base + ["--out", out], env=ENV, cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "resuming from" in r.stderr, r.stderr[-2000:]
    with Product(out) as p:
        s1 = p.summary
    assert abs(s1["phi_reached"] - s0["phi_reached"]) < 0.003
    assert abs(s1["coordination_final"] - s0["coordination_final"]) < 0.15
    assert abs(s1["fabric_eps_final"] - s0["fabric_eps_final"]) < 0.015
    assert abs(s1["p_final"] / s0["p_final"] - 1) < 0.02
    assert len(s1["resumed_at_steps"]) == 1


#: how far the printed measures of a test on a resumed preparation may be from those on the
#: uninterrupted one, at N = 2000 (docs/reliability.md, "Checkpoints and resume"): the compression's (as above),
#: and the triaxial test's q/p at the peak, at ε_q = 0.03 (the fixed-strain measure), at the
#: elastic limit and at the q_T plateau (its combined standard errors)
RESUME_TOL_N2000 = {"peak_q_over_p": 0.03, "fixed_q_over_p": 0.03, "yield_se": 3.0, "elastic_q_over_p": 0.03}


def _shear(compressed, out):
    """The triaxial test on a compressed state, quick (I = 1e-2) but to ε_q ≥ 0.03; its summary and q/p at 0.03."""
    from postprocess.contract.h5md import Product
    from postprocess.runs import load_triaxial
    from postprocess.yieldpoint.measures import strain_yield
    subprocess.run([sys.executable, "-m", "yade_scripts.stages.triaxial", "--compressed", compressed, "--P-kPa", "800",
                    "--I", "1e-2", "--max-strain", "0.035", "--record-strain", "1e-3", "--out", out],
                   check=True, env=ENV, cwd=ROOT, capture_output=True)
    c = load_triaxial(out)
    with Product(out) as p:
        return p.summary, strain_yield(c.eps_q, c.q, c.p).q_over_p


@pytest.mark.long
def test_a_resumed_preparation_changes_no_printed_measure_beyond_its_tolerance_at_N2000(tmp_path):
    """SIGTERM in the compression of N = 2000 spheres, resumed: the compressed state within the
    tolerances above, and the triaxial test on it within RESUME_TOL_N2000 of the test on the
    uninterrupted state, for every measure ``make triaxial`` prints (at N = 300 the state was within
    its tolerances while q/p at ε_q = 0.03 came out 24 % low). The test on the resumed state says
    that its input was resumed (``upstream_resumed``); the other says nothing."""
    from postprocess.contract.h5md import Product
    pk = _packing(tmp_path / "pk.h5", n=2000)
    settled = str(tmp_path / "settled.h5")
    subprocess.run(_settle(pk, settled, "--quiet"), check=True, env=ENV, cwd=ROOT)
    base = [sys.executable, "-m", "yade_scripts.stages.compress", "--settled", settled]
    ref, cut = str(tmp_path / "ref.h5"), str(tmp_path / "cut.h5")
    subprocess.run(base + ["--out", ref], check=True, env=ENV, cwd=ROOT, capture_output=True)
    with Product(ref) as p:
        s0 = p.summary
    with Product(settled) as p:
        start = int(p.summary["steps"])      # the compression starts at the settled state's step
    rc, err = _interrupt(base + ["--out", cut, "--checkpoint-minutes", "0.01", "--progress-seconds", "0.5"],
                         cut + ".ckpt.yade.gz", signal.SIGTERM, after_step=start + int(s0["steps"]) // 2, timeout=900)
    assert rc == 130, err[-1500:]
    r = subprocess.run(base + ["--out", cut], env=ENV, cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "resuming from" in r.stderr, r.stderr[-2000:]
    with Product(cut) as p:
        s1 = p.summary
    assert len(s1["resumed_at_steps"]) == 1
    assert abs(s1["phi_reached"] - s0["phi_reached"]) < 0.003
    assert abs(s1["coordination_final"] - s0["coordination_final"]) < 0.15
    assert abs(s1["fabric_eps_final"] - s0["fabric_eps_final"]) < 0.015
    assert abs(s1["p_final"] / s0["p_final"] - 1) < 0.02
    t0, f0 = _shear(ref, str(tmp_path / "triax_ref.h5"))
    t1, f1 = _shear(cut, str(tmp_path / "triax_cut.h5"))
    print(f"N = 2000 resumed vs uninterrupted: peak q/p {t1['peak_q_over_p']:.4f} vs {t0['peak_q_over_p']:.4f}, "
          f"q/p(0.03) {f1:.4f} vs {f0:.4f}, yield q/p {t1.get('yield_q_over_p')} ± {t1.get('yield_q_over_p_stderr')} "
          f"vs {t0.get('yield_q_over_p')} ± {t0.get('yield_q_over_p_stderr')}, elastic limit q/p "
          f"{t1.get('elastic_limit_q_over_p')} vs {t0.get('elastic_limit_q_over_p')}")
    assert abs(t1["peak_q_over_p"] / t0["peak_q_over_p"] - 1) < RESUME_TOL_N2000["peak_q_over_p"]
    assert abs(f1 / f0 - 1) < RESUME_TOL_N2000["fixed_q_over_p"]
    if "yield_q_over_p" in t0 and "yield_q_over_p" in t1:
        se = (t0["yield_q_over_p_stderr"] ** 2 + t1["yield_q_over_p_stderr"] ** 2) ** 0.5
        assert abs(t1["yield_q_over_p"] - t0["yield_q_over_p"]) < RESUME_TOL_N2000["yield_se"] * se
    assert abs(t1["elastic_limit_q_over_p"] / t0["elastic_limit_q_over_p"] - 1) < RESUME_TOL_N2000["elastic_q_over_p"]
    assert t0["upstream_resumed"] == ""
    assert t1["upstream_resumed"].startswith(f"compress {cut} resumed at steps [{s1['resumed_at_steps'][0]}]")
