"""Data of the paper's Figs. 1–3 (γ̂(p), Δ̂(p), yield loci q(p)) for several ε.

The paper does not state p₁ nor the exact ε of its sliding curve ("ε ≃ 0.38–0.4").
In this model sliding in consolidation needs ε ≥ ε* (Eq. 6; ε* ≈ 0.371 for
μ = ν = 0.2), and at ε = ε* any p₁ is consistent with Eq. 6, so the sliding curve
is drawn at ε = ε* with an imposed p₁ (default 1000 kPa), docs/emt.md §4.
"""
from __future__ import annotations

import numpy as np

from .consolidation import consolidate, sliding_threshold
from .parameters import Specimen
from .yield_locus import locus

__all__ = ["DEFAULT_EPS", "DEFAULT_P1", "pressure_grid", "figure_data"]

#: ε of the elastic curves; ε* is appended as the sliding curve
DEFAULT_EPS = (0.0, 0.1, 0.2, 0.3, 0.35)
#: imposed first-sliding pressure of the ε* curve [Pa]
DEFAULT_P1 = 1.0e6


def pressure_grid(n=60, p_max=6.0e6):
    """Pressures [Pa] for the figures: n points, uniform on (0, p_max]."""
    return p_max * np.arange(1, n + 1) / n


def figure_data(specimen=Specimen(), eps_values=DEFAULT_EPS, p=None, p1=DEFAULT_P1, with_star=True):
    """γ̂, Δ̂ and first-yield q at each pressure for each ε (Figs. 1–3).

    Parameters
    ----------
    specimen : Specimen
        Material, k, φ (its ε is ignored).
    eps_values : sequence of float
        Fabric anisotropies of the curves (no sliding expected below ε*).
    p : array_like, optional
        Pressures [Pa]; default :func:`pressure_grid`.
    p1 : float
        First-sliding pressure [Pa] imposed on the ε* curve.
    with_star : bool
        Append the sliding curve at ε = ε*(μ, ν).

    Returns
    -------
    dict
        ``p`` [Pa], ``eps_star``, ``p1`` [Pa] and ``curves``: a list of dicts with
        keys ``eps``, ``gamma``, ``Delta``, ``q`` [Pa], ``omega``, ``sliding``, ``p1``.
    """
    p = pressure_grid() if p is None else np.asarray(p, dtype=float)
    m = specimen.material
    star = sliding_threshold(m.mu, m.nu).eps_plus
    curves = []
    todo = [(e, None) for e in eps_values] + ([(star, p1)] if with_star and star is not None else [])
    for eps, pp1 in todo:
        sp = specimen.replace(eps=eps)
        c = consolidate(p, sp, p1=pp1)
        L = locus(p, sp, p1=pp1)
        curves.append({"eps": eps, "gamma": c.gamma, "Delta": c.Delta, "q": L.q, "omega": L.omega,
                       "sliding": c.sliding, "p1": c.p1})
    return {"p": p, "eps_star": star, "p1": p1, "curves": curves}
