"""The elastic limit in the triaxial product (docs/yield.md): the fcc crystal's first sliding
against its hand derivation and its peak against Thornton's, in one product; the fine records
against the full records of the same states; the summary's keys. New (fails on the old code:
no fine records, no elastic_limit_* entries).
"""
import json

import numpy as np
import pytest

from postprocess.contract import conventions as C
from postprocess.contract.h5md import Product
from postprocess.yieldpoint import elastic, fcc
from postprocess.yieldpoint import peak as PK
from yade_scripts.packing import crystal

#: the crystal's shear: confined without friction (no tangential force at the shear's start), the
#: interior contacts' sliding recorded at every tick up to its first sliding, no slow start (I = 1e-5
#: is quasi-static for it: docs/own-packing.md), past the peak (ε_q ≈ 5.6e-4)
CRYSTAL = dict(P=100e3, inertial_number=1e-5, max_strain=1e-3, record_strain=5e-5, quiet=True, preparation="none",
               rotations="blocked", mu=0.2, confine_frictionless=True, interior_depth=1.75, fine_ratio=0.005,
               start_factor=1.0)


@pytest.fixture(scope="module")
def fcc_product(tmp_path_factory):
    from yade_scripts.stages.triaxial import run_triaxial
    d = tmp_path_factory.mktemp("fcc")
    packing = str(d / "crystal-fcc-c3.h5")
    assert crystal.main(["--lattice", "fcc", "--cells", "3", "--out", packing]) == 0
    out = str(d / "triax.h5")
    run_triaxial(packing, out, **CRYSTAL)
    with Product(out) as p:
        return p.summary, p.series("fine_sliding_interior")[2]


@pytest.mark.yade
def test_fcc_elastic_limit_and_peak_in_one_product(fcc_product):
    """Hertz–Mindlin, μ = ν = 0.2: the first sliding of the contacts ≥ 2 layers from the walls at
    R* = 1.51795 (the hand derivation; the wall contacts slide ~5 % earlier: docs/yield.md), the
    peak at Thornton's 3.00, each within 1 %, both in the product's summary."""
    s, si = fcc_product
    assert s["elastic_limit_method"] == elastic.FIRST_SLIDING
    assert s["elastic_limit_stress_ratio"] == pytest.approx(fcc.first_sliding_ratio(0.2, 0.2, "hertz"), rel=0.01)
    assert s["peak_stress_ratio"] == pytest.approx(PK.thornton_fcc_ratio(0.2), rel=0.01)
    assert s["elastic_limit_eps_q"] < s["eps_q_peak"]
    assert si[0] == 0.0 and np.nanmax(si) == 1.0      # no tangential force at the start; all slide at the peak


@pytest.mark.yade
def test_fine_records_agree_with_the_full_records(triax):
    """At the steps where both were taken, the fine records' wall stress is the full record's, their
    q_T and q_N (YADE's C++ partition, the wall lever arm corrected) within 0.5 % of the largest of q, q_T and
    q_N plus 1e-4 p (they differ by ≈ 0.2 % of q_T, and by 4e-5 p at the start); ≥ 100 fine
    records at ε_q ≤ 0.01; the elastic limit in the summary and the JSON."""
    with Product(triax) as p:
        fs, _, fsig = p.series("fine_stress")
        _, _, fst = p.series("fine_stress_tangential")
        _, _, fsn = p.series("fine_stress_normal")
        _, _, feps = p.series("fine_strain")
        steps, _, sig = p.series("stress")
        _, _, st = p.series("stress_tangential")
        _, _, sn = p.series("stress_normal")
        s = p.summary
    common, i, j = np.intersect1d(fs, steps, return_indices=True)
    assert common.size >= 3
    assert np.allclose(fsig[i], sig[j], rtol=1e-12, atol=1e-6)
    # q_T and q_N are small differences of diagonal components of order p: at the shear's start,
    # where q ~ 0, their difference is read against 1e-4 p
    q = np.max(np.abs([C.deviator_q(sig[j]), C.deviator_q(st[j]), C.deviator_q(sn[j])]), axis=0)
    tol = 5e-3 * q + 1e-4 * C.mean_pressure(sig[j])
    assert np.all(np.abs(C.deviator_q(fst[i]) - C.deviator_q(st[j])) <= tol)
    assert np.all(np.abs(C.deviator_q(fsn[i]) - C.deviator_q(sn[j])) <= tol)
    assert np.sum(C.deviatoric_strain(feps) <= 0.01) >= 100
    for k in elastic.SUMMARY_KEYS:
        assert k in s, k
    with open(triax[:-3] + ".json") as fh:
        js = json.load(fh)["summary"]
    assert js["elastic_limit_method"] == "dissipation:0.0001"
    assert 0 < js["elastic_limit_q_over_p"] < js["peak_q_over_p"]
    assert js["elastic_limit_stress_ratio"] == pytest.approx(float(elastic.stress_ratio(js["elastic_limit_q_over_p"])))
