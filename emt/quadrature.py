"""Gauss–Legendre quadrature in x = cosθ for the orientation integrals of the theory.

All θ-integrals of the paper have the form ∫₀^π f(cos²θ) sinθ dθ = 2∫₀¹ f(x²) dx,
with f smooth where every contact is closed, so Gauss–Legendre on x ∈ [0, 1]
converges geometrically (error ~1e-15 with 64 nodes far from contact loss).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from .parameters import EMTError

__all__ = ["DEFAULT_NODES", "half_nodes", "sphere_nodes", "integrate_even"]

#: default number of Gauss–Legendre nodes on x = cosθ ∈ [0, 1]
DEFAULT_NODES = 64


def _check_n(n):
    if not isinstance(n, (int, np.integer)) or n < 2:
        raise EMTError(f"n (number of quadrature nodes) = {n!r} is outside the allowed range: integer >= 2")
    return int(n)


@lru_cache(maxsize=64)
def _gl(n):
    x, w = np.polynomial.legendre.leggauss(n)
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


def half_nodes(n=DEFAULT_NODES):
    """Nodes x ∈ (0, 1) and weights for ∫₀^π f sinθ dθ of an even f(cosθ).

    Returns
    -------
    x, w : ndarray
        ``sum(w * f(x))`` equals ∫₀^π f(cosθ) sinθ dθ for f even in cosθ
        (the weights include the factor 2 of the mirror half θ > π/2).
    """
    x, w = _gl(_check_n(n))
    return 0.5 * (x + 1.0), w.copy()  # (w/2) on [0,1], times 2 for the mirror half


def sphere_nodes(n=DEFAULT_NODES):
    """Nodes x ∈ (−1, 1) and weights for ∫₀^π f(cosθ) sinθ dθ, any f."""
    x, w = _gl(_check_n(n))
    return x.copy(), w.copy()


def integrate_even(f, n=DEFAULT_NODES):
    """∫₀^π f(cosθ) sinθ dθ for f even in cosθ; ``f`` maps an array of x to values."""
    x, w = half_nodes(n)
    return float(np.sum(w * f(x)))
