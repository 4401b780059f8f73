"""Orientational distribution of contacts and fabric tensor (Eq. 2, Sec. III C).

A(α) = k/(4π) a(ε, θ), a(ε, θ) = (1−ε) + 3ε (h·α)², with h = e_z the symmetry axis.
∫ A dΩ = k for any ε (∫₀^π a sinθ dθ = 2). a ≥ 0 at every θ requires
a(θ=π/2) = 1−ε ≥ 0 and a(θ=0) = 1+2ε ≥ 0, i.e. −1/2 ≤ ε ≤ 1.
"""
from __future__ import annotations

import math

import numpy as np

from .parameters import check_eps
from .quadrature import DEFAULT_NODES, sphere_nodes

__all__ = ["EPS_MIN", "EPS_MAX", "a", "distribution", "fabric_tensor", "fabric_tensor_quadrature", "eps_from_fabric"]

EPS_MIN = -0.5  #: smallest ε with a(ε, θ) ≥ 0 (a(θ=0) = 1 + 2ε)
EPS_MAX = 1.0  #: largest ε with a(ε, θ) ≥ 0 (a(θ=π/2) = 1 − ε)


def a(eps, cos_theta):
    """a(ε, θ) = (1−ε) + 3ε cos²θ (Eq. 2), dimensionless.

    Parameters
    ----------
    eps : float
        Anisotropy, −1/2 ≤ ε ≤ 1 (checked).
    cos_theta : array_like
        cosθ, θ the polar angle from the symmetry axis h.
    """
    eps = check_eps(eps)
    c = np.asarray(cos_theta, dtype=float)
    return (1.0 - eps) + 3.0 * eps * c * c


def distribution(eps, k, cos_theta):
    """A(α) = k/(4π) a(ε, θ) [contacts per particle per steradian] (Eq. 2)."""
    return k / (4.0 * math.pi) * a(eps, cos_theta)


def fabric_tensor(eps):
    """Unit-trace fabric tensor (1/k)∫A αα dΩ (Sec. III C), closed form.

    A₁₁ = A₂₂ = 1/3 − 2ε/15, A₃₃ = 1/3 + 4ε/15. (The paper writes ∫A αα dΩ
    without the 1/k that makes the trace 1.)

    Returns
    -------
    ndarray, shape (3, 3)
    """
    eps = check_eps(eps)
    return np.diag([1.0 / 3.0 - 2.0 * eps / 15.0, 1.0 / 3.0 - 2.0 * eps / 15.0, 1.0 / 3.0 + 4.0 * eps / 15.0])


def fabric_tensor_quadrature(eps, n_theta=DEFAULT_NODES, n_phi=16):
    """(1/k)∫A αα dΩ by direct quadrature over θ (Gauss–Legendre) and φ (uniform)."""
    x, wx = sphere_nodes(n_theta)
    ph = 2.0 * math.pi * np.arange(n_phi) / n_phi
    X, PH = np.meshgrid(x, ph, indexing="ij")
    S = np.sqrt(1.0 - X * X)
    alpha = np.stack([S * np.cos(PH), S * np.sin(PH), X], axis=-1)
    wgt = (wx[:, None] * (2.0 * math.pi / n_phi)) * a(eps, X) / (4.0 * math.pi)
    return np.einsum("ij,ijk,ijl->kl", wgt, alpha, alpha)


def eps_from_fabric(A33):
    """ε from the zz component of the unit-trace fabric tensor: ε = 15(A₃₃ − 1/3)/4."""
    return 15.0 * (float(A33) - 1.0 / 3.0) / 4.0
