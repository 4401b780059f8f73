"""Parameter validation of the compression/triaxial stages (pure, no YADE)."""
import numpy as np
import pytest

from yade_scripts.params import (ParameterError, validate_compress, validate_packing, validate_scene,
                                 validate_triaxial)


def test_good_parameters_pass():
    out = validate_triaxial(8e5, 1e-3, "hertz", packing="aniso", N=2000, seed=1)
    assert out["P"] == 8e5 and out["model"] == "hertz" and out["N"] == 2000


@pytest.mark.parametrize("kw, name", [
    ({"P": 0.0}, "P="), ({"P": -8e5}, "P="), ({"P": float("nan")}, "P="),
    ({"P": 8e5, "inertial_number": 0.0}, "inertial_number="),
    ({"P": 8e5, "inertial_number": 0.5}, "inertial_number="),
    ({"P": 8e5, "inertial_number": -1e-3}, "inertial_number="),
    ({"P": 8e5, "model": "viscoelastic"}, "model="),
    ({"P": 8e5, "packing": "hexagonal"}, "packing="),
    ({"P": 8e5, "packing": "/nonexistent/p.h5"}, "packing="),
    ({"P": 8e5, "N": 10}, "N="),
    ({"P": 8e5, "N": 100.5}, "N="),
    ({"P": 8e5, "seed": -1}, "seed="),
    ({"P": 8e5, "dt_safety": 3.0}, "dt_safety="),
])
def test_bad_parameters_name_parameter_and_range(kw, name):
    with pytest.raises(ParameterError, match=name) as e:
        validate_triaxial(**kw)
    assert "allowed" in str(e.value) or "must be" in str(e.value)


def test_packing_path(tmp_path):
    p = tmp_path / "mine.h5"
    p.write_bytes(b"")
    assert validate_packing(str(p)) == str(p)


def test_compress_ranges():
    assert validate_compress()["phi_target"] == 0.64
    with pytest.raises(ParameterError, match="phi_target"):
        validate_compress(phi_target=0.8)
    with pytest.raises(ParameterError, match="mu_compaction"):
        validate_compress(mu_compaction=-0.1)


def test_scene_too_small_for_its_box():
    r = np.full(100, 1.5e-4)
    L = 4.0e-3  # 100 spheres of d = 0.3 mm in a 4 mm cube: φ ≈ 0.02
    with pytest.raises(ParameterError, match="too small for its box"):
        validate_scene([L, L, L], r)
    with pytest.raises(ParameterError, match="diameters"):
        validate_scene([1e-3, 4e-3, 4e-3], np.full(2000, 1.5e-4))
    with pytest.raises(ParameterError, match="N="):
        validate_scene([1e-3] * 3, np.full(10, 1.5e-4))
    phi = validate_scene([1.5e-3] * 3, np.full(100, 1.5e-4))
    assert phi == pytest.approx(100 * np.pi / 6 * 0.3e-3 ** 3 / 1.5e-3 ** 3)


def test_each_model_has_its_compaction_end():
    """Hertz keeps the walls-at-rest end (the study's baseline); the frictionless linear
    assembly unjams at fixed volume, so it ends under the servo; an unknown model is refused."""
    from yade_scripts.params import ParameterError, default_compaction_end
    assert default_compaction_end("hertz") == "walls"
    assert default_compaction_end("linear") == "servo"
    with pytest.raises(ParameterError, match="model='spring' is unknown"):
        default_compaction_end("spring")
