"""Failure modes the laboratory must notice (issue 7, "stability where methods fail").

Each test provokes one failure and checks the diagnosis; the YADE and EMT ones live
beside their code (see docs/study.md for the index): oversized time step
(tests/yade/test_reliability.py), settling blow-up (tests/packing/test_packing_settle.py),
EMT at the sliding threshold and at contact loss (tests/emt), plateau on a record too
short (tests/postprocess/test_plateau.py).
"""
import pytest

from yade_scripts import params


@pytest.mark.parametrize("I", [1e-2, 0.05, 0.1])
def test_fast_shear_warns_it_is_not_quasi_static(I):
    w = params.quasi_static_warning(I)
    assert w is not None and f"inertial_number={I:g}" in w and "docs/study.md" in w
    params.validate_triaxial(8e5, inertial_number=I)  # allowed: a study needs such runs


@pytest.mark.parametrize("I", [1e-4, 1e-3, params.I_QUASI_STATIC])
def test_quasi_static_shear_does_not_warn(I):
    assert params.quasi_static_warning(I) is None


def test_too_fast_shear_is_refused():
    with pytest.raises(params.ParameterError, match=r"inertial_number=0.5 .* outside the allowed range"):
        params.validate_triaxial(8e5, inertial_number=0.5)


def test_too_few_particles_for_the_box_is_refused():
    """Wall effects: a box a few diameters wide is refused before any YADE work."""
    r = [1.5e-4] * 60
    with pytest.raises(params.ParameterError, match="mean diameters"):
        params.validate_scene([9e-4, 9e-4, 9e-3], r)
