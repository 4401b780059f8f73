"""A face-centred cubic crystal confined and sheared as it is (PREP=none): the peak stress ratio
against Thornton's closed form, and the refusals of a packing that confinement would change.

The 172-sphere fcc block of ``make crystal`` (cube axes along x, y, z; z the loading axis) with
its spheres' rotations blocked has, at the peak, its 8 contacts inclined at 45° to z sliding and
its 4 horizontal contacts open, so σ'_zz/σ'_lat = 2 (1 + μ)/(1 − μ) (Thornton 1979; derived in
docs/own-packing.md, "A crystal check"): 3.00 at μ = 0.2 and 4.67 at μ = 0.4 — two values, so the test
checks the formula, not one number. The tolerance is 1 %: at I = 1e-5 the tick-level peak was
3.0023 and 4.669 (docs/own-packing.md gives the measured rate dependence); faster shears oscillate
(stick-slip) and overshoot.
"""
import os

import numpy as np
import pytest

from postprocess.yieldpoint import peak as PK
from postprocess.contract.h5md import Product
from yade_scripts.packing import crystal
from yade_scripts.core import layout
from yade_scripts.packing.check import PackingError

#: the crystal test's shear: slow enough for a smooth peak, just past it (ε_q ≈ 5.6e-4); no slow
#: start (I = 1e-5 is quasi-static for the crystal from the first step: docs/own-packing.md)
AS_IS = dict(P=100e3, inertial_number=1e-5, max_strain=1e-3, record_strain=5e-5, quiet=True,
             preparation="none", start_factor=1.0)


@pytest.fixture(scope="module")
def fcc(tmp_path_factory):
    out = str(tmp_path_factory.mktemp("crystal") / "crystal-fcc-c3.h5")
    assert crystal.main(["--lattice", "fcc", "--cells", "3", "--out", out]) == 0
    return out


def shear(packing, out, **kw):
    from yade_scripts.stages.triaxial import run_triaxial
    run_triaxial(packing, str(out), **(AS_IS | kw))
    with Product(str(out)) as p:
        return p.parameters, p.summary


@pytest.mark.yade
@pytest.mark.parametrize("mu", [0.2, 0.4])
def test_fcc_peak_is_thorntons_with_rotations_blocked(fcc, tmp_path, mu):
    prm, s = shear(fcc, tmp_path / f"triax_mu{mu}.h5", rotations="blocked", mu=mu)
    R = PK.thornton_fcc_ratio(mu)
    assert s["peak_stress_ratio"] == pytest.approx(R, rel=0.01)
    assert s["peak_q_over_p"] == pytest.approx(float(PK.q_over_p_of_ratio(R)), rel=0.01)
    # the peak is where the lattice slides: after the elastic rise, well inside the record
    assert 2e-4 < s["eps_q_peak"] < 9e-4
    # the state tested is the packing's: confinement changed its volume by ~ (P/E*)^(2/3), not 1 %
    assert 0 < s["confine_eps_v"] < 2e-3
    assert s["confine_coordination"] == pytest.approx(2 * 756 / 172, rel=1e-9)   # every lattice contact
    assert s["p_dev_max"] < 0.01
    assert prm["preparation"] == "none" and prm["rotations"] == "blocked"
    assert prm["mu"] == pytest.approx(mu) and prm["packing_hash"] == layout.content_hash(fcc)


@pytest.mark.yade
def test_confinement_that_compacts_the_packing_is_refused(tmp_path):
    # a crystal with 1 % gaps: confinement closes them, ε_v ≈ 3 × 1 %, > the 1 % allowed
    loose = str(tmp_path / "fcc-gap.h5")
    assert crystal.main(["--gap", "1e-2", "--out", loose]) == 0
    out = tmp_path / "triax.h5"
    with pytest.raises(PackingError, match=r"ε_v = \+3\.\d+%; allowed \|ε_v\| ≤ 1%"):
        shear(loose, out)
    assert not out.exists() and os.path.exists(str(out) + ".part")   # kept for inspection


@pytest.mark.yade
def test_confinement_without_enough_contacts_is_refused(fcc, tmp_path):
    # the fcc block keeps Z = 8.79 when confined; a floor above it shows the refusal and its number
    with pytest.raises(PackingError, match=r"Z = 8\.79; allowed Z ≥ 9"):
        shear(fcc, tmp_path / "triax.h5", min_coordination=9.0)


def test_bad_packing_is_refused_before_any_step(tmp_path):
    from yade_scripts.stages.triaxial import run_triaxial
    c, r, lo, hi = crystal.generate("fcc", 3)
    c = c.copy()
    c[0] += 0.01 * crystal.D_DEFAULT                        # into its neighbours
    from yade_scripts.packing.product import write_product
    bad = write_product(str(tmp_path / "bad.h5"), c, r, lo, hi, (False,) * 3, {"algorithm": "test"}, {})
    out = tmp_path / "triax.h5"
    with pytest.raises(PackingError, match="overlap by"):
        run_triaxial(bad, str(out), **AS_IS)
    assert not os.path.exists(str(out) + ".part")


def test_mu_is_only_for_a_packing_tested_as_it_is(tmp_path):
    from yade_scripts.scene.params import ParameterError
    from yade_scripts.stages.triaxial import run_triaxial
    with pytest.raises(ParameterError, match="mu=0.4: a prepared state keeps the friction"):
        run_triaxial(str(tmp_path / "compressed.h5"), str(tmp_path / "t.h5"), 100e3, mu=0.4)
    with pytest.raises(ParameterError, match="ROTATIONS='some'"):
        run_triaxial(str(tmp_path / "compressed.h5"), str(tmp_path / "t.h5"), 100e3, rotations="some")
