"""The shear's small-strain schedule (yade_scripts/stages/triaxial/schedule.py), without YADE:
the slow start's rate against its closed form, the time to a strain against the integral done by
hand, and the fine records' spacing.
"""
import math

import pytest

from yade_scripts.stages.triaxial.config import TriaxialConfig
from yade_scripts.stages.triaxial.schedule import next_fine_strain, rate_factor, time_to_strain


def _ramp_time(eps, rate, f0, a, b):
    """∫₀^eps dε / (rate f(ε)) by hand: f = f0 to a, f0 (ε/a)^k with k = ln(1/f0)/ln(b/a) to b, 1 after."""
    k = math.log(1.0 / f0) / math.log(b / a)
    t = min(eps, a) / (rate * f0)
    e1 = min(max(eps, a), b)
    t += a / (rate * f0) * ((e1 / a) ** (1.0 - k) - 1.0) / (1.0 - k)
    return t + max(0.0, eps - b) / rate


def test_the_rate_factor_is_the_start_factor_then_geometric_then_one():
    f0, a, b = 0.1, 8e-4, 2e-3
    assert rate_factor(0.0, f0, a, b) == f0 and rate_factor(a, f0, a, b) == f0
    assert rate_factor(b, f0, a, b) == 1.0 and rate_factor(0.05, f0, a, b) == 1.0
    mid = math.sqrt(a * b)                       # half way in log ε_q: half way in log rate
    assert rate_factor(mid, f0, a, b) == pytest.approx(math.sqrt(f0), rel=1e-12)
    assert rate_factor(1e-4, 1.0, a, b) == 1.0   # no slow start


@pytest.mark.parametrize("f0, a, b", [(0.1, 1e-4, 2e-3), (0.1, 8e-4, 2e-3), (0.025, 1e-4, 2e-3)])
@pytest.mark.parametrize("eps", [5e-5, 1e-3, 0.034])
def test_the_time_to_a_strain_is_the_integral_of_the_inverse_rate(f0, a, b, eps):
    rate = 37.0
    assert time_to_strain(eps, rate, f0, a, b) == pytest.approx(_ramp_time(eps, rate, f0, a, b), rel=1e-4)
    assert time_to_strain(eps, rate) == pytest.approx(eps / rate, rel=1e-12)


def test_a_bad_strain_or_rate_is_refused():
    with pytest.raises(ValueError, match="eps=0"):
        time_to_strain(0.0, 1.0)
    with pytest.raises(ValueError, match="rate=-1"):
        time_to_strain(1e-3, -1.0)


def test_the_default_shear_crosses_the_elastic_limit_at_its_start_rate():
    """The elastic limit lies at ε_q ≈ 6–10·10⁻⁴ (docs/yield.md, "Error and rate"): the default
    slow start holds its rate there, so the limit does not depend on where the ramp to the full
    rate lies."""
    c = TriaxialConfig(compressed="x.h5", out="y.h5", P=8e5, model="hertz")
    for eq in (1e-5, 6e-4, 7.3e-4):
        assert rate_factor(eq, c.start_factor, c.start_from, c.start_to) == c.start_factor
    assert rate_factor(c.start_to, c.start_factor, c.start_from, c.start_to) == 1.0


def test_fine_records_are_geometric_until_the_regular_spacing_is_finer():
    assert next_fine_strain(0.0, 1e-3, 0.02) == 1e-5
    assert next_fine_strain(1e-4, 1e-3, 0.02) == pytest.approx(1.02e-4)
    assert next_fine_strain(0.05, 1e-3, 0.02) is None     # 0.05 × 0.02 = 1e-3: the regular record
    assert next_fine_strain(1e-4, 1e-3, 0.0) is None
