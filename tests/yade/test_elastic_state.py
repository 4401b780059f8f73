"""The triaxial product holds the state at its elastic limit: measured on the fine records while
the shear runs (yade_scripts/stages/triaxial/fine_records.py, LiveLimit) and stored at the first
record at or past it, so that ``/summary``'s elastic_limit_* has its positions and contacts
(docs/states.md). On the 300-sphere session scene sheared at 800 kPa past the dissipation
accounting's end (ε_q = 5e-3), where the limit is final. New: the old code stored no such state.
"""
import os
import subprocess
import sys

import numpy as np
import pytest

from postprocess import state
from postprocess.contract import conventions as C
from postprocess.contract.h5md import Product

pytestmark = pytest.mark.yade
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RECORD = 5e-4
#: a short shear: past energy_to (5e-3), where the fine records' limit can no longer change
SHEAR = dict(P=800e3, inertial_number=1e-3, max_strain=0.01, record_strain=RECORD, quiet=True,
             consolidation="step")


@pytest.fixture(scope="module")
def product(lab, compressed):
    from yade_scripts.stages.triaxial import run_triaxial
    out = str(lab / "triax_elastic_state.h5")
    run_triaxial(compressed, out, **SHEAR)
    return out


def test_the_elastic_limit_state_is_the_first_records_past_the_summarys_limit(product):
    with Product(product) as p:
        s = p.summary
        assert "elastic_limit_q_over_p" in s, s.get("elastic_limit_not_reached_reason")   # the scene reaches it
        assert "elastic_limit" in p.states()
        st = p.state("elastic_limit")
        steps, _, strain = p.series("strain")
        _, _, sig = p.series("stress")
        pos_steps, _, _ = p.series("position", "particles")
    limit = float(s["elastic_limit_eps_q"])
    eq = C.deviatoric_strain(strain)
    at = st["attrs"]
    assert at["eps_q"] >= limit
    assert at["eps_q"] - limit <= 3 * RECORD                   # within a few records of it
    k = int(np.searchsorted(steps, st["step"]))               # a shear record's state, with its numbers
    assert steps[k] == st["step"] and at["eps_q"] == eq[k]
    assert at["q_over_p"] == pytest.approx(float(C.deviator_q(sig[k]) / C.mean_pressure(sig[k])), rel=1e-12)
    assert st["step"] in pos_steps
    assert len(st["contacts"]["id"]) > 0


def test_the_state_cli_recomputes_its_measures(product):
    r = subprocess.run([sys.executable, "-m", "postprocess.state", product], cwd=ROOT, capture_output=True,
                       text=True, env=dict(os.environ, PYTHONPATH=ROOT))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "elastic_limit" in r.stdout and "within tolerance" in r.stdout
    got = {x["state"]: x for x in state.check(product)}
    assert state.failures(list(got.values())) == []
    assert set(got["elastic_limit"]["record"]) and got["elastic_limit"]["worst"]   # compared with its record


def test_the_live_measure_costs_at_most_one_percent_of_the_shear(product):
    with Product(product) as p:
        s = p.summary
    assert s["shear_limit_measures_last_run"] > 0
    assert s["shear_limit_seconds_last_run"] <= 0.01 * s["shear_seconds_last_run"]
