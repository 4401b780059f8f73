"""Consolidation at q = 0 (Sec. II A, Eqs. 3–10).

Structural fact (settled here, see docs/emt.md §4): Hertz P ∝ δ^{3/2} and the
secant T ∝ δ^{1/2}s make p and q homogeneous of degree 3/2 in (γ̂, Δ̂). The
elastic q = 0 condition (Eq. 9, corrected sign) therefore fixes only the ratio
r = γ̂/Δ̂ = r(ε, ν), and the path is proportional:

    γ̂ = r Δ̂,   Δ̂ = [p / (S₀ I(r))]^{2/3},   I(r) = ∫₀^π a (1 + 2r − 6r cos²θ)^{3/2} sinθ dθ.

The first-sliding condition (Eqs. 4–6) depends on r only, so sliding starts at
p → 0⁺ or never: there is a threshold ε* (Eq. 6 met exactly), ≈ 0.371 for
μ = ν = 0.2, and the model itself cannot produce a first-sliding pressure p₁.
Here p₁ is an explicit input (``p1``) with this reading:

* ``p1=None`` – the model's own prediction: p₁ = ∞ (never) if ε is on the
  non-sliding side of ε*, p₁ = 0⁺ otherwise (then γ̂⁽¹⁾ = Δ̂⁽¹⁾ = 0 and the
  frozen tangential contribution to q vanishes);
* ``p1=value`` – the paper's Figs. 1–3 reading: the elastic state at p₁ is the
  first-sliding state; consistent with Eq. 6 only at ε = ε* (flagged by
  :attr:`ConsolidationResult.sliding_consistent`).

For p > p₁ (Eq. 10, corrected sign) the tangential part of q is frozen:
``freeze='displacement'`` keeps the tangential elastic displacement at
s⁽¹⁾ = −(D/2)γ̂⁽¹⁾ sin2θ (T = K_t(δ) s⁽¹⁾, the reading of Eqs. 20–22 and B1,
the default), ``freeze='force'`` keeps T = K_t(δ⁽¹⁾) s⁽¹⁾ (Eq. 10 as printed).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .fabric import a as a_fun
from .parameters import ContactOpeningError, EMTError, Material, Specimen, check_positive_array
from .quadrature import DEFAULT_NODES, half_nodes
from .stress import shear_stress_parts

__all__ = [
    "R_MIN",
    "R_MAX",
    "pressure_integral",
    "eq9_residual",
    "elastic_ratio",
    "elastic_state",
    "sliding_margin",
    "first_sliding_angle",
    "critical_ratios",
    "sliding_threshold",
    "SlidingThreshold",
    "ConsolidationResult",
    "consolidate",
    "contact_loss_pressure",
]

#: admissible r = γ̂/Δ̂: δ > 0 at θ = π/2 needs r > −1/2, at θ = 0 needs r < 1/4
R_MIN, R_MAX = -0.5, 0.25

#: |q| below this fraction of the sum of its quadrature terms' magnitudes counts as q = 0
#: (the rounding of a 64-node sum is ~1e-14 of it; a genuine q that small moves r by as little)
Q_ROUNDING = 1e-12


def _nodes(eps, n):
    x, w = half_nodes(n)
    return x, w * a_fun(eps, x)


def pressure_integral(r, eps, n=DEFAULT_NODES):
    """I(r) = ∫₀^π a(ε,θ)(1 + 2r − 6r cos²θ)^{3/2} sinθ dθ, so p = S₀ I(r) Δ̂^{3/2} (Eq. 7)."""
    x, wa = _nodes(eps, n)
    Y = np.maximum(1.0 + 2.0 * r - 6.0 * r * x * x, 0.0)
    return float(np.sum(wa * Y**1.5))


def eq9_residual(gamma, Delta, eps, nu, n=DEFAULT_NODES, printed_sign=False):
    """Integral of Eq. (9) (∝ q at elastic contacts), dimensionless.

    ∫₀^π a Y^{1/2} [Y(3cos²θ−1)/(9(1−ν)) − 6γ̂ cos²θ sin²θ/(2−ν)] sinθ dθ with the
    corrected Y = Δ̂ + 2γ̂ − 6γ̂cos²θ (Eq. 3). ``printed_sign=True`` uses the
    text's Y = Δ̂ − 2γ̂ − 6γ̂cos²θ (wrong) for comparison.
    """
    x, wa = _nodes(eps, n)
    Y = Delta + (-2.0 if printed_sign else 2.0) * gamma - 6.0 * gamma * x * x
    Y = np.maximum(Y, 0.0)
    return float(np.sum(wa * np.sqrt(Y) * (Y * (3 * x * x - 1) / (9 * (1 - nu)) - 6 * gamma * x * x * (1 - x * x) / (2 - nu))))


def elastic_ratio(eps, nu, n=DEFAULT_NODES):
    """r(ε, ν) = γ̂/Δ̂ on the elastic consolidation path (root of Eq. 9 at Δ̂ = 1).

    Unique root in the admissible interval R_MIN < r < R_MAX; r(0, ν) = 0
    and sign(r) = sign(ε). Independent of p, G, k, φ and μ.
    """
    if eps == 0.0:
        return 0.0  # a ≡ 1: γ̂ = 0 satisfies Eq. (9) exactly, ∫₀^π (3cos²θ − 1) sinθ dθ = 0
    f = lambda r: eq9_residual(r, 1.0, eps, nu, n)
    return brentq(f, R_MIN, R_MAX, xtol=1e-15, rtol=1e-15, maxiter=200)


def elastic_state(p, r, specimen, n=DEFAULT_NODES):
    """(γ̂, Δ̂) at pressure p [Pa] on a proportional path of ratio r (Eq. 7 inverted)."""
    p = np.asarray(p, dtype=float)
    Delta = (p / (specimen.stress_scale * pressure_integral(r, specimen.fabric.eps, n))) ** (2.0 / 3.0)
    return r * Delta, Delta


def sliding_margin(gamma_t, gamma_n, Delta, mu_hat):
    """max_θ (|s| − μ̂δ)/(D/2) for δ from (γ_n, Δ) and s = −(D/2)γ_t sin2θ.

    Closed-form maximum of Eq. (4) (γ_t = γ_n = γ̂) and of its triaxial
    versions (Eqs. 17, 23–24): √(γ_t² + μ̂²γ_n²) − (μ̂/3)(Δ − γ_n).
    Sliding occurs somewhere iff the margin is ≥ 0.
    """
    return np.hypot(gamma_t, mu_hat * gamma_n) - mu_hat / 3.0 * (Delta - gamma_n)


def first_sliding_angle(gamma_t, gamma_n, mu_hat):
    """θ_c ∈ [0, π/2] [rad] maximizing |s| − μ̂δ: cot2θ_c = μ̂γ_n/|γ_t| (Eqs. 5, 18, 23)."""
    return 0.5 * math.atan2(abs(gamma_t), mu_hat * gamma_n)


def critical_ratios(material):
    """(r₊, r₋): γ̂/Δ̂ at which Eq. (6) (γ̂ > 0) or its γ̂ < 0 analogue is met.

    6r/(1+2r) = κ (Eq. 6) gives r₊ = κ/(6 − 2κ); 6r/(1+2r) = −ρ gives r₋ = −ρ/(6 + 2ρ).
    """
    kap, rho = material.kappa, material.rho
    return kap / (6.0 - 2.0 * kap), -rho / (6.0 + 2.0 * rho)


@dataclass(frozen=True)
class SlidingThreshold:
    """Fabric anisotropy at which consolidation at q = 0 slides (Eq. 6 met).

    Attributes
    ----------
    eps_plus : float or None
        ε* > 0: for ε ≥ ε* contacts slide from p → 0⁺ (None if > 1).
    eps_minus : float or None
        ε*₋ < 0: for ε ≤ ε*₋ contacts slide from p → 0⁺ (None if < −1/2).
    """

    eps_plus: float | None
    eps_minus: float | None

    def slides(self, eps):
        """Whether the elastic consolidation path at this ε violates the Coulomb limit."""
        return (self.eps_plus is not None and eps >= self.eps_plus) or (
            self.eps_minus is not None and eps <= self.eps_minus)


def sliding_threshold(mu, nu, n=DEFAULT_NODES):
    """ε* for friction μ and Poisson ratio ν (independent of p, G, k, φ).

    Returns
    -------
    SlidingThreshold
    """

    m = Material(mu=mu, nu=nu)
    rp, rm = critical_ratios(m)
    out = []
    for rc, lo, hi in ((rp, 0.0, 1.0), (rm, -0.5, 0.0)):
        f = lambda e: elastic_ratio(e, nu, n) - rc
        flo, fhi = f(lo), f(hi)
        if abs(flo) <= 1e-15:
            out.append(lo)
        elif abs(fhi) <= 1e-15:
            out.append(hi)
        elif flo * fhi > 0:
            out.append(None)
        else:
            out.append(brentq(f, lo, hi, xtol=1e-14, rtol=1e-15))
    return SlidingThreshold(*out)


@dataclass(frozen=True)
class ConsolidationResult:
    """γ̂(p), Δ̂(p) of consolidation at q = 0 (Figs. 1–2).

    Attributes
    ----------
    p : ndarray
        Pressures [Pa].
    gamma, Delta : ndarray
        γ̂ = −(E₁₁−E₃₃)/2 and Δ̂ = −(2E₁₁+E₃₃) (dimensionless).
    sliding : ndarray of bool
        True where p > p₁ (post-sliding branch, Eq. 10).
    p1 : float
        First-sliding pressure [Pa] used (inf: never, 0: from the start).
    gamma1, Delta1 : float
        γ̂⁽¹⁾, Δ̂⁽¹⁾ at p₁ (0 if p₁ = 0, nan if p₁ = inf).
    r_elastic : float
        γ̂/Δ̂ of the elastic branch (Eq. 9).
    sliding_consistent : bool
        Whether the first-sliding state satisfies Eq. (6) (margin ≥ 0).
    margin1 : float
        Sliding margin of the elastic path per unit Δ̂ (Eq. 4 maximum ×2/(DΔ̂),
        :func:`sliding_margin`): ≥ 0 iff the elastic path slides.
    freeze : str
    q_N, q_T : ndarray
        Normal/tangential parts of q [Pa] (q_N + q_T = 0 to solver tolerance).
    """

    p: np.ndarray
    gamma: np.ndarray
    Delta: np.ndarray
    sliding: np.ndarray
    p1: float
    gamma1: float
    Delta1: float
    r_elastic: float
    sliding_consistent: bool
    margin1: float
    freeze: str
    q_N: np.ndarray = field(repr=False)
    q_T: np.ndarray = field(repr=False)


def _check_freeze(freeze):
    if freeze not in ("displacement", "force"):
        raise EMTError(f"freeze = {freeze!r} is not allowed: use 'displacement' (Eqs. 20-22, B1) or 'force' (Eq. 10 as printed)")
    return freeze


class _PostSliding:
    """q(r) on the post-sliding branch at fixed p (Eq. 10), r = γ̂/Δ̂."""

    def __init__(self, specimen, gamma1, Delta1, freeze, n):
        self.sp, self.g1, self.D1, self.freeze, self.n = specimen, gamma1, Delta1, freeze, n
        self.x, self.wa = _nodes(specimen.fabric.eps, n)
        x = self.x
        self.w_t = self.wa * x * x * (1 - x * x)
        self.w_n = self.wa * (3 * x * x - 1)
        Y1 = np.maximum(Delta1 + 2 * gamma1 - 6 * gamma1 * x * x, 0.0)
        tT1 = -40.5 * specimen.material.v_star * gamma1 * self.w_t * np.sqrt(Y1)
        self.qT_force, self.qT_force_scale = float(np.sum(tT1)), float(np.sum(np.abs(tT1)))

    def parts(self, r, p, scale=False):
        """(q_N, q_T)/S₀ at ratio r, pressure p; with ``scale=True`` also the sum of the
        magnitudes of the quadrature terms (the size of the rounding error of q_N + q_T)."""
        gamma, Delta = elastic_state(p, r, self.sp, self.n)
        Y = np.maximum(Delta + 2 * gamma - 6 * gamma * self.x**2, 0.0)
        tN = 0.75 * self.w_n * Y**1.5
        qN = float(np.sum(tN))
        if self.freeze == "force":
            qT, sT = self.qT_force, self.qT_force_scale
        else:
            tT = -40.5 * self.sp.material.v_star * self.g1 * self.w_t * np.sqrt(Y)
            qT, sT = float(np.sum(tT)), float(np.sum(np.abs(tT)))
        if scale:
            return qN, qT, float(np.sum(np.abs(tN))) + sT
        return qN, qT

    def q(self, r, p):
        qN, qT = self.parts(r, p)
        return qN + qT

    def q_is_zero(self, r, p):
        """Whether q(r, p) vanishes to the rounding of its quadrature.

        At ε = 0 with γ̂⁽¹⁾ = 0 the root r = 0 is exact, but the computed q is
        ~1e-21 S₀ of either sign; comparing with 0.0 would read it as "no root"."""
        qN, qT, s = self.parts(r, p, scale=True)
        return abs(qN + qT) <= Q_ROUNDING * s


def consolidate(p, specimen=Specimen(), p1=None, freeze="displacement", n=DEFAULT_NODES):
    """γ̂(p), Δ̂(p) at q = 0 (Eqs. 7, 9, 10 with corrected signs); Figs. 1–2.

    Parameters
    ----------
    p : float or array_like
        Pressures [Pa], > 0.
    specimen : Specimen
    p1 : float or None
        First-sliding pressure [Pa] (see module docstring): None for the model's
        own prediction (∞ or 0⁺ depending on ε vs ε*), 0 for sliding from the
        start, ``math.inf`` for never, or a value > 0 (paper's Figs. 1–3).
    freeze : {'displacement', 'force'}
        What stays constant after first sliding (module docstring).
    n : int
        Gauss–Legendre nodes on cosθ ∈ [0, 1].

    Returns
    -------
    ConsolidationResult

    Raises
    ------
    ContactOpeningError
        If keeping q = 0 on the post-sliding branch needs δ ≤ 0 at θ = 0
        (see :func:`contact_loss_pressure`).
    """
    p = check_positive_array("p", p, "Pa")
    freeze = _check_freeze(freeze)
    m, eps = specimen.material, specimen.fabric.eps
    r_el = elastic_ratio(eps, m.nu, n)
    margin = float(sliding_margin(r_el, r_el, 1.0, m.mu_hat))  # per unit Δ̂ (path is proportional)
    if p1 is None:
        p1 = 0.0 if margin >= 0.0 else math.inf
    p1 = _check_p1(p1)
    if p1 == math.inf:
        g1 = D1 = math.nan
        consistent = margin < 0.0
    elif p1 == 0.0:
        g1 = D1 = 0.0
        consistent = margin >= 0.0
    else:
        g1, D1 = (float(v) for v in elastic_state(p1, r_el, specimen, n))
        consistent = abs(margin) <= 1e-9  # Eq. 6 holds at p1 > 0 only at eps = eps*

    gamma = np.empty_like(p)
    Delta = np.empty_like(p)
    qN = np.empty_like(p)
    qT = np.empty_like(p)
    sliding = p > p1
    g_el, D_el = elastic_state(p, r_el, specimen, n)
    gamma[~sliding], Delta[~sliding] = g_el[~sliding], D_el[~sliding]
    S0 = specimen.stress_scale
    for i in np.flatnonzero(~sliding):
        qN[i], qT[i] = _parts_elastic(gamma[i], Delta[i], specimen, n)
    if sliding.any():
        ps = _PostSliding(specimen, g1, D1, freeze, n)
        r_open = R_MAX if r_el >= 0.0 else R_MIN
        for i in np.flatnonzero(sliding):
            pi = p[i]
            f = lambda r: ps.q(r, pi)
            f_el, f_open = f(r_el), f(r_open)
            if ps.q_is_zero(r_el, pi):
                r = r_el
            elif f_el * f_open > 0.0:
                raise ContactOpeningError(
                    f"consolidation at p = {pi:.6g} Pa (p1 = {p1:.6g} Pa, eps = {eps:g}): keeping q = 0 after "
                    f"first sliding needs delta <= 0 at theta = {'0' if r_open > 0 else 'pi/2'} "
                    f"(contact loss, not modelled); see contact_loss_pressure()",
                    theta=0.0 if r_open > 0 else math.pi / 2)
            else:
                r = brentq(f, min(r_el, r_open), max(r_el, r_open), xtol=1e-15, rtol=1e-15, maxiter=200)
            gamma[i], Delta[i] = elastic_state(pi, r, specimen, n)
            a_, b_ = ps.parts(r, pi)
            qN[i], qT[i] = S0 * a_, S0 * b_
    return ConsolidationResult(p=p, gamma=gamma, Delta=Delta, sliding=sliding, p1=p1, gamma1=g1, Delta1=D1,
                               r_elastic=r_el, sliding_consistent=bool(consistent), margin1=margin, freeze=freeze,
                               q_N=qN, q_T=qT)


def _check_p1(p1):
    try:
        v = float(p1)
    except (TypeError, ValueError):
        raise EMTError(f"p1 must be a pressure in Pa (0 <= p1 <= inf) or None, got {p1!r}") from None
    if math.isnan(v) or v < 0.0:
        raise EMTError(f"p1 = {p1!r} is outside the allowed range 0 <= p1 <= inf [Pa] (or None)")
    return v


def _parts_elastic(gamma, Delta, specimen, n):
    return shear_stress_parts(gamma, Delta, specimen, n=n, check=False)


def contact_loss_pressure(specimen, p1, freeze="displacement", n=DEFAULT_NODES, p_max=1e12):
    """Pressure [Pa] at which the post-sliding branch reaches δ = 0 (θ = 0 for ε > 0).

    Returns ``math.inf`` if no contact opens up to ``p_max``. For p₁ = 0 the
    branch is proportional, so the result is 0 (opens at once) or inf.
    """
    m, eps = specimen.material, specimen.fabric.eps
    p1 = _check_p1(p1)
    r_el = elastic_ratio(eps, m.nu, n)
    r_open = R_MAX if r_el >= 0.0 else R_MIN
    g1, D1 = (0.0, 0.0) if p1 == 0.0 else (float(v) for v in elastic_state(p1, r_el, specimen, n))
    ps = _PostSliding(specimen, g1, D1, _check_freeze(freeze), n)
    def sgn(pp):  # > 0: q keeps its sign up to r_open, no root (opened)
        if ps.q_is_zero(r_el, pp):
            return -1.0  # the elastic ratio itself keeps q = 0
        return math.copysign(1.0, ps.q(r_el, pp)) * ps.q(r_open, pp)

    if p1 == 0.0:
        return 0.0 if sgn(1.0) > 0.0 else math.inf
    if sgn(p_max) < 0.0:
        return math.inf
    lo, hi = math.log(p1), math.log(p_max)
    return math.exp(brentq(lambda lp: sgn(math.exp(lp)), lo + 1e-12, hi, xtol=1e-12))
