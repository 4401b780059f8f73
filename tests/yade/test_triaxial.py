"""Constant-p triaxial test on a 300-sphere scene: control, stresses, partition, products."""
import json
import os

import numpy as np
import pytest

from postprocess.contract import conventions as C
from postprocess.contract.h5md import Product

pytestmark = pytest.mark.yade


def _series(path, *names):
    with Product(path) as p:
        return [p.series(n)[2] for n in names], p.summary, p.parameters


def test_compressed_product(compressed):
    with Product(compressed) as p:
        assert p.kind == "compress"
        s = p.summary
        prm = p.parameters
        phi = p.series("solid_fraction")[2]
        eps = p.series("fabric_eps")[2]
    assert prm["mu_compaction"] == 0.0 and prm["mu"] == pytest.approx(0.2)
    assert np.all(np.diff(phi[1:-1]) >= -1e-4)        # compaction: φ never decreases (to noise)
    assert s["phi_reached"] > phi[0] + 0.005
    assert np.all(np.isfinite(eps)) and len(phi) > 5
    assert os.path.exists(compressed[:-3] + ".yade.gz")  # the checkpoint of the next stage


def test_mean_pressure_held_during_shear(triax):
    (sig,), s, prm = _series(triax, "stress")
    p = C.mean_pressure(sig)
    assert s["p_dev_max"] < 0.02, s["p_dev_max"]           # every control tick (10 steps)
    assert s["p_dev_rms"] < 0.005, s["p_dev_rms"]
    np.testing.assert_allclose(p, prm["P"], rtol=0.02)       # every record


def test_shear_is_compression_along_z(triax):
    (eps, sig), s, prm = _series(triax, "strain", "stress")
    assert eps[-1, 2] < 0 and np.all(eps[-1, :2] > eps[-1, 2])  # z shortens (goal3 < 0)
    eq = C.deviatoric_strain(eps)
    assert eq[-1] > 0.02 and np.all(np.diff(eq) > 0)
    q = C.deviator_q(sig)
    assert q[-1] > 0.1 * prm["P"]                            # σ_zz more compressive than lateral
    assert s["shear_records"] == len(eq)


def test_wall_stress_equals_contact_stress(triax):
    (sw, sc, ub), s, prm = _series(triax, "stress", "stress_contact", "unbalanced_force")
    P = prm["P"]
    # confined equilibrium (first record): the identity holds to 1 % of P (docs/triaxial.md)
    assert ub[0] < 0.02
    np.testing.assert_allclose(np.diagonal(sc[0]), np.diagonal(sw[0]), atol=0.01 * P)
    # during the quasi-static shear (I = 1e-3): within 3 % of P, q within 3 % of P
    np.testing.assert_allclose(np.diagonal(sc, axis1=1, axis2=2), np.diagonal(sw, axis1=1, axis2=2),
                               atol=0.03 * P)
    np.testing.assert_allclose(C.deviator_q(sc), C.deviator_q(sw), atol=0.03 * P)


def test_partition_adds_up(triax):
    (sc, sn, st), _, prm = _series(triax, "stress_contact", "stress_normal", "stress_tangential")
    np.testing.assert_allclose(sn + st, sc, atol=1e-9 * prm["P"])
    qn, qt, q = C.deviator_q(sn), C.deviator_q(st), C.deviator_q(sc)
    np.testing.assert_allclose(qn + qt, q, atol=1e-9 * prm["P"])
    assert np.all(np.abs(np.trace(st, axis1=1, axis2=2)) < 1e-6 * prm["P"])  # f_t ⊥ branch
    assert np.max(np.abs(qt)) > 0                                              # friction works


def test_product_and_summary(triax):
    with Product(triax) as p:
        prm, s = p.parameters, p.summary
        names = [n for n in ("stress", "stress_contact", "stress_normal", "stress_tangential", "strain",
                             "solid_fraction", "coordination", "coordination_nonrattler", "fabric",
                             "fabric_eps", "sliding_fraction", "unbalanced_force", "kinetic_energy",
                             "inertial_number", "dt", "mean_pressure", "box_size") if p.has(n)]
        assert len(names) == 17
        I = p.series("inertial_number")[2]
        zr = p.series("coordination_nonrattler")[2]
        z = p.series("coordination")[2]
    assert prm["kind"] == "triaxial" and prm["P"] == 800e3 and prm["model"] == "hertz"
    assert prm["inertial_number"] == 1e-3 and prm["dt_safety"] == 0.5
    np.testing.assert_allclose(I[len(I) // 2:], 1e-3, rtol=0.05)   # strain rate from I
    assert np.all(zr >= z - 1e-12)
    js = json.load(open(triax[:-3] + ".json"))
    assert js["summary"]["yield_p"] == pytest.approx(s["yield_p"])
    assert 0 < s["yield_q_over_p"] < 1 and s["yield_q_over_p_stderr"] > 0
