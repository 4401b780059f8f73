"""Sign conventions and the stress measures of the paper — the only place signs change.

See ``docs/conventions.md``. Stresses are stored tension-positive (YADE's sign);
this module turns them into the compression-positive measures people plot:

* ``p = −tr σ / 3`` (positive in compression);
* the paper's ``q ≡ (σ_xx − σ_zz)/2`` with tension-positive σ — half the
  soil-mechanics deviator, positive in triaxial compression along z (the default q);
* the soil-mechanics ``q_sm = σ'_1 − σ'_3 = 2 q`` for axisymmetric states.

Axis index 2 (z) is gravity, the loading axis and the paper's symmetry axis h.
For a lateral stress that is not exactly axisymmetric, σ_xx is replaced by the
lateral mean (σ_xx + σ_yy)/2, which is what the paper's axisymmetric theory means.
"""
from __future__ import annotations

import numpy as np

Z = 2  #: index of the symmetry / gravity / loading axis


def compression_positive(sigma_t):
    """Tension-positive stress (as stored) → compression-positive stress [same unit]."""
    return -np.asarray(sigma_t, dtype=float)


def mean_pressure(sigma_t):
    """p = −tr σ / 3 [Pa] of tension-positive stress(es), shape (..., 3, 3) or (..., 3)."""
    return -_diag(sigma_t).sum(axis=-1) / 3.0


def _diag(sigma_t):
    s = np.asarray(sigma_t, dtype=float)
    if s.shape[-2:] == (3, 3):
        return np.diagonal(s, axis1=-2, axis2=-1)
    if s.shape[-1:] == (3,):
        return s
    raise ValueError(f"stress must have shape (..., 3, 3) or (..., 3), got {s.shape}")


def deviator_q(sigma_t):
    """The paper's q = (σ_xx − σ_zz)/2 [Pa], tension-positive σ, lateral mean for σ_xx.

    Positive in triaxial compression along z. Half the soil-mechanics deviator.
    """
    d = _diag(sigma_t)
    lateral = 0.5 * (d[..., 0] + d[..., 1])
    return 0.5 * (lateral - d[..., Z])


def deviator_q_soil(sigma_t):
    """Soil-mechanics deviator q_sm = σ'_zz − σ'_xx = 2 × :func:`deviator_q` [Pa]."""
    return 2.0 * deviator_q(sigma_t)


def stress_ratio(sigma_t):
    """q/p with the paper's q (dimensionless)."""
    return deviator_q(sigma_t) / mean_pressure(sigma_t)


def axial_lateral_ratio(sigma_t):
    """Principal stress ratio σ'_zz/σ'_lat of compression-positive stresses (lateral mean for σ'_lat).

    3 at the peak of a rotation-blocked fcc crystal with μ = 0.2 (docs/own-packing.md, "A crystal
    check"); related to the paper's q/p by q/p = 3(R − 1)/(2(R + 2)) when σ_xx = σ_yy.
    """
    d = -_diag(sigma_t)
    return d[..., Z] / (0.5 * (d[..., 0] + d[..., 1]))


def _principal(strain_t):
    """Principal strains, shape (..., 3): the box's, as every strain is stored and observed. Never
    read as a tensor: three records, shape (3, 3), are three strains."""
    e = np.asarray(strain_t, dtype=float)
    if e.shape[-1:] != (3,):
        raise ValueError(f"principal strains must have shape (..., 3), got {e.shape}")
    return e


def deviatoric_strain(strain_t):
    """Deviatoric strain ε_q = −(2/3)(ε_zz − (ε_xx + ε_yy)/2) from tension-positive principal
    strains, shape (..., 3).

    Positive when z shortens relative to the lateral axes (triaxial compression);
    it is the work-conjugate of the soil-mechanics q (Figs. 5–7 abscissa).
    """
    e = _principal(strain_t)
    return -(2.0 / 3.0) * (e[..., Z] - 0.5 * (e[..., 0] + e[..., 1]))


def volumetric_strain(strain_t):
    """Volumetric strain ε_v = −tr ε (positive in compaction) of principal strains, shape (..., 3)."""
    return -_principal(strain_t).sum(axis=-1)
