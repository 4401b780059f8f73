"""Contact laws of the theory (Sec. II) and their relation to Hertz–Mindlin.

The paper's displacements are those of a *contact point relative to its particle
centre*, u = (D/2) E·α. The normal one is δ = −(D/2) α·E·α (> 0 in compression)
and the tangential one s = (D/2) t̂·E·α. For a pair of particles under the same
affine strain the centres approach by −D α·E·α = 2δ, so

    overlap h = 2δ,   relative tangential displacement = 2s.

With these, the paper's laws are exactly Hertz and the initial Mindlin stiffness
for two equal spheres (R* = D/4, E* = E/[2(1−ν²)] = G/(1−ν), G* = G/[2(2−ν)]):

    P = (4/3) E* √R* h^{3/2} = 2GD²(6δ/D)^{3/2}/[9√3(1−ν)]  = (4√2/3) G D^{1/2} δ^{3/2}/(1−ν),
    K_Mindlin = 8 G* a,  a = √(R* h) = √(Dδ/2)   ⇒   T = K_Mindlin · 2s = 2^{5/2} G D^{1/2} δ^{1/2} s/(2−ν).

T = μP ⇔ s = μ̂δ with μ̂ = μ(2−ν)/(3−3ν).
"""
from __future__ import annotations

import math

import numpy as np

from .parameters import ContactOpeningError, Material

__all__ = [
    "overlap_from_delta",
    "normal_force",
    "tangential_stiffness",
    "tangential_force_secant",
    "mu_hat",
    "hertz_force_overlap",
    "mindlin_stiffness_overlap",
    "P_COEF",
    "KT_COEF",
]

#: P = P_COEF · G D^{1/2} δ^{3/2}/(1−ν): P_COEF = 2·6^{3/2}/(9√3) = 4√2/3
P_COEF = 2.0 * 6.0**1.5 / (9.0 * math.sqrt(3.0))
#: T = KT_COEF · G D^{1/2} δ^{1/2} s/(2−ν): KT_COEF = 2^{5/2}
KT_COEF = 2.0**2.5


def _delta(delta, opening):
    d = np.asarray(delta, dtype=float)
    if opening == "raise":
        if np.any(~np.isfinite(d)) or np.any(d <= 0.0):
            raise ContactOpeningError(
                "normal contact displacement delta <= 0 (contact open): delta must be > 0 [m]; "
                "pass opening='zero' to treat open contacts as force-free")
        return d
    if opening == "zero":
        return np.where(d > 0.0, d, 0.0)
    raise ValueError(f"opening = {opening!r} is not allowed: use 'raise' or 'zero'")


def overlap_from_delta(delta):
    """Overlap h = 2δ [m] of a pair whose contact points each approach their centre by δ."""
    return 2.0 * np.asarray(delta, dtype=float)


def normal_force(delta, material=Material(), opening="raise"):
    """Hertz normal force P(δ) = 2GD²(6δ/D)^{3/2}/[9√3(1−ν)] [N] (Sec. II).

    Parameters
    ----------
    delta : array_like
        Normal displacement δ of the contact point relative to the centre [m];
        δ = overlap/2.
    material : Material
    opening : {'raise', 'zero'}
        δ ≤ 0 raises :class:`ContactOpeningError`, or gives P = 0 (contact lost).
    """
    d = _delta(delta, opening)
    m = material
    return 2.0 * m.G * m.D**2 * (6.0 * d / m.D) ** 1.5 / (9.0 * math.sqrt(3.0) * (1.0 - m.nu))


def tangential_stiffness(delta, material=Material(), opening="raise"):
    """K_t = 2^{5/2} G D^{1/2} δ^{1/2}/(2−ν) [N/m], with T = K_t s (paper's law)."""
    d = _delta(delta, opening)
    m = material
    return KT_COEF * m.G * math.sqrt(m.D) * np.sqrt(d) / (2.0 - m.nu)


def tangential_force_secant(delta, s, material=Material(), opening="raise"):
    """Secant tangential force T = K_t(δ) s capped at |T| ≤ μP [N] (Sec. II).

    Parameters
    ----------
    delta, s : array_like
        Normal and tangential (signed, along t̂) displacements [m].

    Returns
    -------
    T : ndarray
        Signed force along t̂ (the force on the particle is Pα − T t̂).
    sliding : ndarray of bool
        Where the Coulomb cap is active.
    """
    K = tangential_stiffness(delta, material, opening)
    P = normal_force(delta, material, opening)
    T = K * np.asarray(s, dtype=float)
    cap = material.mu * P
    sliding = np.abs(T) >= cap
    return np.where(sliding, np.sign(T) * cap, T), sliding


def mu_hat(mu, nu):
    """μ̂ = μ(2−ν)/(3−3ν), so that K_t s = μP ⇔ s = μ̂ δ."""
    return mu * (2.0 - nu) / (3.0 - 3.0 * nu)


def hertz_force_overlap(h, G, nu, D):
    """Textbook Hertz force (4/3) E* √R* h^{3/2} [N] for two equal spheres of diameter D.

    E = 2G(1+ν), E* = E/[2(1−ν²)], R* = D/4; h is the overlap [m].
    """
    E = 2.0 * G * (1.0 + nu)
    Estar = E / (2.0 * (1.0 - nu**2))
    return 4.0 / 3.0 * Estar * math.sqrt(D / 4.0) * np.asarray(h, dtype=float) ** 1.5


def mindlin_stiffness_overlap(h, G, nu, D):
    """Textbook initial Mindlin tangential stiffness 8 G* a [N/m] for two equal spheres.

    G* = G/[2(2−ν)], contact radius a = √(R* h), R* = D/4; relates the force to
    the *relative* tangential displacement of the two contact points.
    """
    Gstar = G / (2.0 * (2.0 - nu))
    return 8.0 * Gstar * np.sqrt(D / 4.0 * np.asarray(h, dtype=float))
