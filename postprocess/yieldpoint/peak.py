"""Peak strength of a shear, accumulated at every control tick — pure, no YADE.

The sparse records of the triaxial stage (every 10⁻³ of ε_q) miss a sharp peak: a crystal's
lasts a few 10⁻⁴ of strain. The shear phase sees the wall stress at every control tick
(every 10 steps) anyway, to hold p; it passes it here, and this module keeps the largest

* ``peak_q_over_p`` — the paper's q/p, q = (σ_xx − σ_zz)/2 (tension-positive σ, lateral
  mean for σ_xx), p = −tr σ/3 (:mod:`postprocess.contract.conventions`), and ε_q, p, q where it was
  reached (``eps_q_peak``, ``peak_p``, ``peak_q`` [Pa]);
* ``peak_stress_ratio`` — σ'_zz/σ'_lat, compression-positive (for σ_xx = σ_yy it peaks at
  the same tick: q/p = 3(R − 1)/(2(R + 2)) is increasing in R).

The state is a small JSON-able dict (``O.tags`` through ``stage.tag_json``: it survives a
checkpoint and a resume), updated in O(1) per tick. The peak is the largest tick value,
dynamic fluctuations included: a run whose stress oscillates (stick-slip of a crystal
sheared too fast, docs/own-packing.md) reports the top of the oscillation, so the rate must be
slow enough for the curve to be smooth on the scale of ten steps.
"""
from __future__ import annotations

import math

import numpy as np

from postprocess.contract import conventions as C

#: summary keys written by :func:`summary` (the triaxial product's ``/summary`` and JSON)
SUMMARY_KEYS = ("peak_q_over_p", "peak_stress_ratio", "eps_q_peak", "peak_p", "peak_q", "peak_ticks")


def start():
    """A fresh peak state (no tick seen)."""
    return {"ticks": 0, "q_over_p": None, "stress_ratio": None, "eps_q": None, "p": None, "q": None}


def update(state, eps_q, sigma_t):
    """Take one control tick into ``state`` (changed in place and returned).

    Parameters
    ----------
    state : dict
        From :func:`start` (or a resumed checkpoint's tag).
    eps_q : float
        Deviatoric strain of the tick (:func:`postprocess.contract.conventions.deviatoric_strain`).
    sigma_t : array_like (3, 3) or (3,)
        Wall stress of the tick, tension-positive [Pa].
    """
    p = float(C.mean_pressure(sigma_t))
    q = float(C.deviator_q(sigma_t))
    state["ticks"] += 1
    if not (p > 0 and math.isfinite(q)):
        return state                     # a state with no pressure has no ratio to peak
    qp = q / p
    if state["q_over_p"] is None or qp > state["q_over_p"]:
        state.update(q_over_p=qp, eps_q=float(eps_q), p=p, q=q)
    ratio = float(C.axial_lateral_ratio(sigma_t))
    if state["stress_ratio"] is None or ratio > state["stress_ratio"]:
        state["stress_ratio"] = ratio
    return state


def from_series(eps_q, sigma_t):
    """The state :func:`update` reaches over a whole series (the same rule, vectorised).

    Parameters
    ----------
    eps_q : array_like (T,)
    sigma_t : array_like (T, 3, 3) or (T, 3)
        Tension-positive stresses [Pa].
    """
    e = np.asarray(eps_q, float)
    p = C.mean_pressure(sigma_t)
    q = C.deviator_q(sigma_t)
    ok = (p > 0) & np.isfinite(q)
    st = start()
    st["ticks"] = int(len(e))
    if not np.any(ok):
        return st
    qp = np.where(ok, q / np.where(ok, p, 1.0), -np.inf)
    k = int(np.argmax(qp))                # the first of equal maxima, as the tick rule keeps it
    R = np.where(ok, C.axial_lateral_ratio(sigma_t), -np.inf)
    st.update(q_over_p=float(qp[k]), eps_q=float(e[k]), p=float(p[k]), q=float(q[k]),
              stress_ratio=float(np.max(R)))
    return st


def summary(state):
    """The peak as ``/summary`` entries (:data:`SUMMARY_KEYS`; NaN where no tick had p > 0)."""
    nan = float("nan")

    def get(k):
        v = state.get(k)
        return nan if v is None else float(v)
    return {"peak_q_over_p": get("q_over_p"), "peak_stress_ratio": get("stress_ratio"),
            "eps_q_peak": get("eps_q"), "peak_p": get("p"), "peak_q": get("q"),
            "peak_ticks": int(state.get("ticks", 0))}


def text(summary):
    """The peak of a product's ``/summary`` in words (``""`` if it has none)."""
    v = summary.get("peak_q_over_p")
    if v is None or not math.isfinite(float(v)):
        return ""
    return (f"peak q/p = {float(v):.4f} (σ'_zz/σ'_lat = {float(summary['peak_stress_ratio']):.4f}) at "
            f"ε_q = {float(summary['eps_q_peak']):.5f}, every control tick")


def thornton_fcc_ratio(mu):
    """Peak σ'_zz/σ'_lat of an fcc crystal compressed along a cube axis, rotations blocked.

    ``2 (1 + μ)/(1 − μ)`` (Thornton 1979; derivation in docs/own-packing.md, "A crystal check"):
    at the peak the 8 contacts inclined at 45° to z slide, each carrying
    f_z/f_x = (1 + μ)/(1 − μ), and the 4 contacts in the xy plane carry nothing; σ_zz sums
    the z-forces of all 8, σ_xx the x-forces of the 4 in the xz planes.
    """
    mu = float(mu)
    if not 0 <= mu < 1:
        raise ValueError(f"mu={mu!r}: the closed form holds for 0 ≤ μ < 1")
    return 2.0 * (1.0 + mu) / (1.0 - mu)


def q_over_p_of_ratio(ratio):
    """The paper's q/p of an axisymmetric state with σ'_zz/σ'_lat = ``ratio``: 3(R − 1)/(2(R + 2))."""
    R = np.asarray(ratio, float)
    return 3.0 * (R - 1.0) / (2.0 * (R + 2.0))


def ratio_of_q_over_p(q_over_p):
    """σ'_zz/σ'_lat of an axisymmetric state with the paper's q/p: (3 + 4 q/p)/(3 − 2 q/p)."""
    x = np.asarray(q_over_p, float)
    return (3.0 + 4.0 * x) / (3.0 - 2.0 * x)
