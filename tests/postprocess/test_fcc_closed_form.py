"""The fcc crystal's first sliding (postprocess.yieldpoint.fcc): the hand derivation's numbers
(docs/yield.md, "A known answer"; an independent step-by-step integration of the 12 contacts
agreed to < 1e-5 when the derivation was made). New: fails on the old code (no module)."""
import pytest

from postprocess.yieldpoint import fcc


def test_the_derivations_numbers_at_mu_nu_02():
    assert fcc.first_sliding_ratio(0.2, 0.2, "linear") == pytest.approx(32.0 / 21.0, rel=1e-12)
    assert fcc.first_sliding_ratio(0.2, 0.2, "hertz") == pytest.approx(1.51795, abs=5e-6)


def test_at_mu_04():
    assert fcc.first_sliding_ratio(0.4, 0.2, "linear") == pytest.approx(2.4348, abs=5e-5)
    assert fcc.first_sliding_ratio(0.4, 0.2, "hertz") == pytest.approx(2.3801, abs=5e-5)


@pytest.mark.parametrize("law", fcc.LAWS)
def test_small_friction_is_a_linear_spring_of_ratio_kappa(law):
    k = fcc.stiffness_ratio(0.2)
    mu = 1e-4
    assert fcc.first_sliding_ratio(mu, 0.2, law) - 1.0 == pytest.approx(mu * (3 * k + 1) / (2 * k), rel=1e-3)


def test_out_of_range():
    with pytest.raises(ValueError, match="law"):
        fcc.first_sliding_ratio(0.2, 0.2, "mindlin")
    with pytest.raises(ValueError, match="κ"):
        fcc.first_sliding_ratio(0.95, 0.2, "linear")
