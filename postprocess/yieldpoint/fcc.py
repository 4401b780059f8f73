"""The fcc crystal's first sliding in closed form — the elastic limit's known answer. Pure numpy.

A face-centred cubic crystal of equal spheres, cube axes along x, y, z, rotations blocked,
confined isotropically to P with no tangential force, then compressed along z at constant
mean pressure, deforms affinely by symmetry (docs/yield.md, "A known answer"; the derivation
by hand). Its 8 contacts inclined at 45° to z all slide at once, at the stress ratio

    linear law:     R* = 2κ(1 + μ)/(2κ − μ(1 + κ))                         (32/21 at μ = ν = 0.2)
    Hertz–Mindlin:  R* = 2(1 + μ) a^{3/2}/((1 − μ) a^{3/2} + b^{3/2}),       (1.51795 at μ = ν = 0.2)

R = σ'_zz/σ'_lat (compression-positive), κ = k_t/k_n = 2(1 − ν)/(2 − ν), a = δ/δ0 and b = δ_h/δ0
the inclined and horizontal overlaps over the isotropic one, on the constant-p curve
2 a^{3/2} + b^{3/2} = 3, b* the root of T/N0 = μ a^{3/2} with the incremental Mindlin shear force
T/N0 = κ (1 − b^{3/2})/2 + (3κ/2) ∫_b^1 a(β)^{1/2} dβ. Neither depends on P or on E.
Thornton's peak 2(1 + μ)/(1 − μ) is :func:`postprocess.yieldpoint.peak.thornton_fcc_ratio`.
"""
from __future__ import annotations

import numpy as np

LAWS = ("hertz", "linear")
#: 48-point Gauss–Legendre nodes and weights on [−1, 1]
_GL_X, _GL_W = np.polynomial.legendre.leggauss(48)


def stiffness_ratio(nu):
    """κ = k_t/k_n = 2(1 − ν)/(2 − ν) of both contact laws (Mindlin's; models.py gives it to the linear law)."""
    return 2.0 * (1.0 - nu) / (2.0 - nu)


def hertz_tangential(b, kappa):
    """T/N0 of an inclined contact, not sliding, once the horizontal overlap ratio has fallen to ``b``."""
    x = 0.5 * (1.0 - b) * _GL_X + 0.5 * (1.0 + b)
    J = 0.5 * (1.0 - b) * float(np.sum(_GL_W * np.sqrt(((3.0 - x ** 1.5) / 2.0) ** (2.0 / 3.0))))
    return kappa * (1.0 - b ** 1.5) / 2.0 + 1.5 * kappa * J


def first_sliding_ratio(mu=0.2, nu=0.2, law="hertz"):
    """σ'_zz/σ'_lat at the first sliding of the rotation-blocked fcc crystal (module docstring).

    Parameters
    ----------
    mu : float
        Interparticle friction coefficient, 0 < μ < κ (with μ ≥ κ the linear law's horizontal
        contacts open first, and the first sliding is Thornton's peak).
    nu : float
        The grains' Poisson ratio.
    law : {"hertz", "linear"}

    Returns
    -------
    float
        R* (compression-positive).
    """
    if law not in LAWS:
        raise ValueError(f"law={law!r}: allowed {LAWS}")
    k = stiffness_ratio(nu)
    if not 0.0 < mu < k:
        raise ValueError(f"mu={mu!r}: the closed form holds for 0 < μ < κ = {k:.4f}")
    if law == "linear":
        return 2.0 * k * (1.0 + mu) / (2.0 * k - mu * (1.0 + k))
    lo, hi = 0.0, 1.0                    # F(b) = T/N0 − μ a^{3/2}: > 0 at b = 0, −μ at b = 1
    for _ in range(200):
        b = 0.5 * (lo + hi)
        if hertz_tangential(b, k) - mu * (3.0 - b ** 1.5) / 2.0 > 0.0:
            lo = b
        else:
            hi = b
    a32 = (3.0 - b ** 1.5) / 2.0
    return 2.0 * (1.0 + mu) * a32 / ((1.0 - mu) * a32 + b ** 1.5)
