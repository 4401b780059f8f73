"""The load hand-over preparation (yade_scripts/stages/compress/) on a small settled deposit.

One N = 300 Powell deposit is settled under 1000 g and prepared once, killed (SIGTERM) in
its gravity fade and resumed; the tests read that product. Thresholds (docs/compress.md,
"Fig. 4"): on this scene the coordination stays ≥ 2.5 once the walls touch (its minimum,
early in the load, was 2.73, 3.14 and 3.22 in three runs; above 4.3 by the end of the load) and
≥ 3.3 once p is half the hand-over pressure (3.48 with the default 8000-step load from a deposit
settled to ub < 0.01; ≥ 3.5 on the 20 000-step load), and ε never falls below its end value by more than
its sampling noise; the strain-rate compaction it replaces drops to k = 0.02 and ε = −1.24 on
the same scene before recovering to −0.03.
"""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from postprocess.contract.h5md import Product

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _compress_cmd(settled, out, *extra):
    # a progress line every 0.1 s: the 2000-step fade of 300 spheres lasts about half a second here
    return [sys.executable, "-m", "yade_scripts.stages.compress", "--settled", settled, "--out", out,
            "--progress-seconds", "0.1", *extra]


@pytest.fixture(scope="module")
def prepared(tmp_path_factory):
    """(settled, product, log of the killed run) of the default preparation, killed in its fade."""
    from yade_scripts.packing import powell
    from yade_scripts.stages import settle
    d = tmp_path_factory.mktemp("prep")
    pk, settled, out = str(d / "aniso.h5"), str(d / "settled.h5"), str(d / "compressed.h5")
    assert powell.main(["--n", "300", "--seed", "1", "--out", pk]) == 0
    settle.run_settle(pk, settled, quiet=True)
    env = {**os.environ, "PYTHONPATH": ROOT}
    proc = subprocess.Popen(_compress_cmd(settled, out), cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)
    log = []
    for line in proc.stderr:
        log.append(line)
        if line.startswith("[compress:fade]"):
            proc.send_signal(signal.SIGTERM)
            break
    _, rest = proc.communicate(timeout=300)
    log.append(rest)
    killed_rc = proc.returncode
    r = subprocess.run(_compress_cmd(settled, out), cwd=ROOT, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    return {"settled": settled, "out": out, "killed_rc": killed_rc, "killed_log": "".join(log),
            "resumed_log": r.stderr}


@pytest.mark.yade
def test_killed_preparation_resumes_in_its_phase(prepared):
    assert prepared["killed_rc"] == 130, prepared["killed_log"][-2000:]
    assert "interrupted (SIGTERM) at step" in prepared["killed_log"]
    assert "resuming from" in prepared["resumed_log"] and "(phase fade)" in prepared["resumed_log"]
    with Product(prepared["out"]) as p:
        s = p.summary
        steps = p.series("fabric_eps")[0]
    assert len(s["resumed_at_steps"]) == 1
    assert np.all(np.diff(steps) >= 0)            # the records up to the checkpoint, then the rest
    assert "gravity faded" in s["fade_stop"] and "held at" in s["hold_stop"]


@pytest.mark.yade
def test_handover_keeps_the_network_and_records_both_solid_fractions(prepared):
    with Product(prepared["out"]) as p:
        prm, s = p.parameters, p.summary
        _, _, eps = p.series("fabric_eps")
        _, _, k = p.series("coordination")
        _, _, phi = p.series("solid_fraction")
        _, _, phib = p.series("solid_fraction_bulk")
        _, _, pres = p.series("mean_pressure")
    assert prm["preparation"] == "handover" and s["preparation"] == "handover"
    assert prm["gravity_settled"] == pytest.approx(9.81e3)
    # coordination floor once the walls are on the heap (the first record is the settled state):
    # no collapse, and a jammed frictional network once p is half the hand-over pressure
    assert k[1:].min() >= 2.5, k
    assert np.max(-np.diff(k[1:])) <= 1.0, k
    assert k[pres >= 0.5 * prm["p_handover"]].min() >= 3.3, k
    # ε of M contacts has a sampling noise σ = (15/4) sqrt(4/45) / sqrt(M) = sqrt(5)/2 / sqrt(M)
    # (isotropic normals: Var n_z² = 1/5 − 1/9); here M ≈ 600, σ ≈ 0.046. No dip: ε never falls
    # more than 3σ below where it ends; smooth: no drop between two records above 4σ
    sigma = np.sqrt(5.0) / 2.0 / np.sqrt(0.5 * s["coordination_final"] * 300)
    assert eps.min() >= eps[-1] - 3 * sigma, (eps.min(), eps[-1], sigma)
    assert np.max(-np.diff(eps)) <= 4 * sigma, (np.diff(eps), sigma)
    # the hand-over pressure is held at the end, by a loaded network
    assert s["p_final"] == pytest.approx(prm["p_handover"], rel=0.05)
    assert pres[-1] == pytest.approx(prm["p_handover"], rel=0.05)
    # φ of the bulk exceeds the box's (the wall layer is looser) and both are recorded
    assert s["phi_bulk_final"] == pytest.approx(phib[-1]) and s["phi_reached"] == pytest.approx(phi[-1])
    assert np.all(phib > phi)


@pytest.mark.yade
@pytest.mark.parametrize("args, name", [
    (["--preparation", "fast"], "preparation='fast'"),
    (["--p-handover-kPa", "1"], "p_handover="),
    (["--load-steps", "10"], "load_steps="),
    (["--wall-speed", "0"], "wall_speed="),
    (["--phi-bulk-target", "0.7"], "phi_bulk_target="),
])
def test_bad_preparation_input_is_refused_before_any_work(tmp_path, args, name):
    out = str(tmp_path / "c.h5")
    t = time.time()
    r = subprocess.run(_compress_cmd(str(tmp_path / "missing.h5"), out, *args), cwd=ROOT,
                       env={**os.environ, "PYTHONPATH": ROOT}, capture_output=True, text=True)
    assert r.returncode == 2 and name in r.stderr and "allowed" in r.stderr, r.stderr
    assert time.time() - t < 30 and not os.listdir(tmp_path)
