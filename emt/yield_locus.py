"""Triaxial compression at constant p: first yield and yield loci (Sec. II B, Eqs. 14–25, A4, B1).

Straight locus (no sliding in consolidation): the secant model is
path-independent while elastic, so first sliding depends on the *total*
strain only. With Γ = γ̂ + γ̃ < 0 and X = Δ̂ + Δ̃ + 2Γ, sliding first occurs
(Eqs. 17–18) when 6Γ/X = −ρ, at cot2θ_c = −μ̂; then δ_t = (D/6) X z,
z = 1 + ρcos²θ, and q/p = ω(ε, μ, ν) (Eq. 19/A4) independent of p.

Bent locus (after sliding in consolidation, p > p₁): tangential displacement
s_t = −(D/2)(γ̃ + γ̂⁽¹⁾) sin2θ (Eq. 22), δ_t from Eq. (14). First sliding
(Eq. 23 and the corrected Eq. 24, printed without its number) is

    √(Γ₁² + μ̂²Γ²) = (μ̂/3)(Δ − Γ),   Γ₁ = γ̃ + γ̂⁽¹⁾ < 0,  Γ = γ̃ + γ̂,  Δ = Δ̂ + Δ̃,

solved together with p(δ_t) = p (Eq. A2 = Eq. 7; the text's "Eq. (27)"), and
q/p = χ(μ, ε, γ̂⁽¹⁾) from Eq. (B1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .consolidation import R_MIN, consolidate, elastic_state, first_sliding_angle, sliding_margin
from .fabric import a as a_fun
from .parameters import ContactOpeningError, EMTError, Material, Specimen, check_eps, check_positive_array
from .quadrature import DEFAULT_NODES, half_nodes
from .stress import check_closed, shear_stress_parts

__all__ = [
    "omega",
    "omega_exact",
    "omega_isotropic",
    "moment",
    "triaxial_critical_angle",
    "first_yield_elastic",
    "eq24_residual",
    "ChiResult",
    "chi",
    "LocusResult",
    "locus",
]


def _material(mu, nu):
    return Material(mu=mu, nu=nu)


def omega(eps, mu=0.2, nu=0.2, n=DEFAULT_NODES):
    """ω(ε, μ, ν) = q/p at first sliding for an elastic initial state (Eq. 19/A4).

    ω = (3/4) ∫a z^{3/2}(3cos²θ−1) / ∫a z^{3/2} + (27/4) ρ v* ∫a z^{1/2}cos²θ sin²θ / ∫a z^{3/2},
    all ∫₀^π (...) sinθ dθ, z = 1 + ρcos²θ. Gauss–Legendre with n nodes on cosθ ∈ [0,1].
    Depends on ν through μ̂ and v*; independent of p, G, k, φ.
    """
    eps = check_eps(eps)
    m = _material(mu, nu)
    x, w = half_nodes(n)
    wa = w * a_fun(eps, x)
    z = 1.0 + m.rho * x * x
    I0 = np.sum(wa * z**1.5)
    I1 = np.sum(wa * z**1.5 * (3 * x * x - 1))
    I2 = np.sum(wa * np.sqrt(z) * x * x * (1 - x * x))
    return float(0.75 * I1 / I0 + 6.75 * m.rho * m.v_star * I2 / I0)


def moment(k, m, rho):
    """M(k, m; ρ) = ∫₀¹ x^{2k} (1 + ρx²)^{m/2} dx, exact (no quadrature), m odd ≥ −1.

    ρ < 1/2: binomial series Σ_j C(m/2, j) ρ^j/(2k+2j+1) (geometric convergence).
    ρ ≥ 1/2: recursions from M(0, −1) = asinh(√ρ)/√ρ:
    integration by parts gives (2k+1)M(k,m) + mρM(k+1,m−2) = (1+ρ)^{m/2} and
    M(k,m) = [m M(k,m−2) + (1+ρ)^{m/2}]/(m+2k+1).
    """
    if rho < 0.0:
        raise EMTError(f"rho = {rho!r} is outside the allowed range rho >= 0")
    if m < -1 or m % 2 == 0:
        raise EMTError(f"m = {m!r} is outside the allowed range: odd integer >= -1")
    if rho < 0.5:
        total, coef, j = 0.0, 1.0, 0
        half = m / 2.0
        while True:
            term = coef * rho**j / (2 * k + 2 * j + 1)
            total += term
            if abs(term) < 1e-18 * abs(total) or j > 400:
                return total
            coef *= (half - j) / (j + 1)
            j += 1
    s2 = 1.0 + rho
    # M(j, -1) for j = 0..k by the parts identity with m = 1:
    # (2j+1) M(j,1) + ρ M(j+1,-1) = √(1+ρ),  M(j,1) = [M(j,-1) + √(1+ρ)]/(2j+2)
    Mm1 = [math.asinh(math.sqrt(rho)) / math.sqrt(rho)]
    for j in range(k):
        M1 = (Mm1[j] + math.sqrt(s2)) / (2 * j + 2)
        Mm1.append((math.sqrt(s2) - (2 * j + 1) * M1) / rho)
    val = Mm1[k]
    for mm in range(1, m + 1, 2):
        val = (mm * val + s2 ** (mm / 2.0)) / (mm + 2 * k + 1)
    return val


def omega_exact(eps, mu=0.2, nu=0.2):
    """ω of Eq. (A4) from exact moments (:func:`moment`), any −1/2 ≤ ε ≤ 1.

    a = (1−ε) + 3εx² is a polynomial in x = cosθ, so every integral of Eq. (A4)
    is a combination of M(k, m; ρ); a reference independent of Gauss–Legendre.
    """
    eps = check_eps(eps)
    m = _material(mu, nu)
    r = m.rho
    M = lambda k, mm: moment(k, mm, r)
    b0, b1 = 1.0 - eps, 3.0 * eps  # a = b0 + b1 x²
    I0 = b0 * M(0, 3) + b1 * M(1, 3)
    I1 = b0 * (3 * M(1, 3) - M(0, 3)) + b1 * (3 * M(2, 3) - M(1, 3))
    I2 = b0 * (M(1, 1) - M(2, 1)) + b1 * (M(2, 1) - M(3, 1))
    return 0.75 * I1 / I0 + 6.75 * r * m.v_star * I2 / I0


def omega_isotropic(mu=0.2, nu=0.2):
    """ω(0, μ, ν) in elementary closed form (a ≡ 1), docs/emt.md §6.

    With b = √ρ, c = √(1+ρ), L = asinh b:
    A₀ = ∫₀¹(1+ρx²)^{3/2} = c(2ρ+5)/8 + 3L/(8b),
    A₁ = ∫₀¹x²(1+ρx²)^{3/2} = c(ρ/6 + 7/24 + 1/(16ρ)) − L/(16b³),
    B₁ = ∫₀¹x²(1+ρx²)^{1/2} = c(2ρ+1)/(8ρ) − L/(8b³),
    B₂ = ∫₀¹x⁴(1+ρx²)^{1/2} = c(8ρ²+2ρ−3)/(48ρ²) + L/(16b⁵),
    ω = (3/4)(3A₁ − A₀)/A₀ + (27/4) ρ v* (B₁ − B₂)/A₀.
    Exact but loses ~|log₁₀ρ|·2 digits to cancellation for small ρ (small μ); ω(0, 0) = 0.
    """
    m = _material(mu, nu)
    r = m.rho
    if r == 0.0:
        return 0.0
    b, c = math.sqrt(r), math.sqrt(1.0 + r)
    L = math.asinh(b)
    A0 = c * (2 * r + 5) / 8 + 3 * L / (8 * b)
    A1 = c * (r / 6 + 7 / 24 + 1 / (16 * r)) - L / (16 * b**3)
    B1 = c * (2 * r + 1) / (8 * r) - L / (8 * b**3)
    B2 = c * (8 * r * r + 2 * r - 3) / (48 * r * r) + L / (16 * b**5)
    return 0.75 * (3 * A1 - A0) / A0 + 6.75 * r * m.v_star * (B1 - B2) / A0


def triaxial_critical_angle(mu, nu):
    """θ_c^t ∈ (π/4, π/2] [rad] of first sliding in triaxial compression: cot2θ = −μ̂ (Eq. 18)."""
    m = _material(mu, nu)
    return 0.5 * math.atan2(1.0, -m.mu_hat)


def first_yield_elastic(p, specimen=Specimen(), n=DEFAULT_NODES):
    """Total strains (Γ, Δ) and q [Pa] at first sliding from an elastic state at pressure p.

    From Eq. (17): Γ = −ρX/6 with X = Δ + 2Γ fixed by p = S₀ X^{3/2} ∫a z^{3/2} sinθdθ.

    Returns
    -------
    Gamma, Delta, q : float
    """
    p = float(check_positive_array("p", p, "Pa")[0])
    m = specimen.material
    x, w = half_nodes(n)
    wa = w * a_fun(specimen.fabric.eps, x)
    z = 1.0 + m.rho * x * x
    X = (p / (specimen.stress_scale * float(np.sum(wa * z**1.5)))) ** (2.0 / 3.0)
    G = -m.rho * X / 6.0
    return G, X - 2.0 * G, omega(specimen.fabric.eps, m.mu, m.nu, n) * p


def eq24_residual(Gamma, Gamma1, Delta, mu_hat, branch="corrected"):
    """Residual of Eq. (24), printed without its number after Eq. (23) (first sliding, bent locus).

    ``branch='corrected'``: Γ₁²/(μ̂S) − [Δ/3 − Γ(1/3 + μ̂Γ/S)], S = √(Γ₁² + μ̂²Γ²),
    equal to [S − (μ̂/3)(Δ − Γ)]/μ̂ (the maximum over θ of |s_t| − μ̂δ_t, ×2/(Dμ̂)).
    ``branch='printed'``: the text's −Γ₁²/(μ̂S) − [Δ/3 − Γ(1/3 − μ̂Γ/S)]
    = −[S + (μ̂/3)(Δ − Γ)]/μ̂ < 0: no root while contacts are closed.
    """
    S = math.hypot(Gamma1, mu_hat * Gamma)
    if branch == "corrected":
        return Gamma1**2 / (mu_hat * S) - (Delta / 3 - Gamma * (1 / 3 + mu_hat * Gamma / S))
    if branch == "printed":
        return -(Gamma1**2) / (mu_hat * S) - (Delta / 3 - Gamma * (1 / 3 - mu_hat * Gamma / S))
    raise EMTError(f"branch = {branch!r} is not allowed: use 'corrected' or 'printed'")


@dataclass(frozen=True)
class ChiResult:
    """First sliding in triaxial compression from a consolidated state (Eqs. 20–25, B1).

    Attributes
    ----------
    chi : float
        q/p at first sliding (Eq. 25, B1).
    q, q_N, q_T : float
        q = (σ₁₁ − σ₃₃)/2 at yield and its normal/tangential parts [Pa].
    gamma_t, Delta_t : float
        Triaxial strain increments γ̃ (< 0) and Δ̃.
    theta_c : float
        Angle of first sliding [rad] (Eq. 23).
    """

    chi: float
    q: float
    q_N: float
    q_T: float
    gamma_t: float
    Delta_t: float
    theta_c: float


def chi(p, gamma, Delta, gamma1, specimen=Specimen(), n=DEFAULT_NODES):
    """χ(μ, ε, γ̂⁽¹⁾) = q/p at first sliding in triaxial compression at constant p (Eq. 25/B1).

    Parameters
    ----------
    p : float
        Pressure [Pa] of the consolidated state (kept constant).
    gamma, Delta : float
        Consolidation strains γ̂, Δ̂ at p.
    gamma1 : float
        γ̂⁽¹⁾ entering the tangential displacement (Eq. 22); γ̂⁽¹⁾ = γ̂ gives ω.

    Returns
    -------
    ChiResult
    """
    p = float(check_positive_array("p", p, "Pa")[0])
    m, eps = specimen.material, specimen.fabric.eps
    mh = m.mu_hat

    check_closed(gamma, Delta, "consolidated state")
    if mh == 0.0:
        raise EMTError("mu = 0: contacts slide at any shear, chi is undefined (allowed range for chi: mu > 0)")
    t0 = gamma / Delta

    def state(t):
        g, D = elastic_state(p, t, specimen, n)
        return float(g), float(D)

    def g1_of(t):  # Γ₁ = γ̃ + γ̂⁽¹⁾ = Γ − γ̂ + γ̂⁽¹⁾
        g, _ = state(t)
        return g - gamma + gamma1

    # Γ₁ changes sign (tangential displacement reverses) at t_a ≤ t0
    if g1_of(t0) <= 0.0:
        t_a = t0
    else:
        t_a = brentq(g1_of, R_MIN, t0, xtol=1e-15, rtol=1e-15)

    def margin(t):
        g, D = state(t)
        return sliding_margin(g - gamma + gamma1, g, D, mh)

    lo = R_MIN + 1e-12
    if margin(t_a) >= 0.0:
        t = t_a
    elif margin(lo) < 0.0:
        raise ContactOpeningError("triaxial compression reaches delta = 0 at theta = pi/2 before any contact slides",
                                  theta=math.pi / 2)
    else:
        t = brentq(margin, lo, t_a, xtol=1e-15, rtol=1e-15, maxiter=200)
    G, D = state(t)
    G1 = G - gamma + gamma1
    qN, qT = shear_stress_parts(G, D, specimen, gamma_t=G1, n=n)
    q = qN + qT
    return ChiResult(chi=float(q / p), q=float(q), q_N=float(qN), q_T=float(qT), gamma_t=float(G - gamma), Delta_t=float(D - Delta),
                     theta_c=first_sliding_angle(G1, G, mh))


@dataclass(frozen=True)
class LocusResult:
    """Yield locus q(p) in triaxial compression at constant p (Fig. 3).

    Attributes
    ----------
    p : ndarray
        Pressures [Pa].
    q : ndarray
        q = (σ₁₁ − σ₃₃)/2 at first sliding [Pa] (half the soil-mechanics deviator).
    ratio : ndarray
        q/p (ω on the straight part, χ on the bent part).
    bent : ndarray of bool
        True where consolidation slid (p > p₁) and χ applies.
    omega : float
        ω(ε, μ, ν).
    consolidation : ConsolidationResult
    """

    p: np.ndarray
    q: np.ndarray
    ratio: np.ndarray
    bent: np.ndarray
    omega: float
    consolidation: object


def locus(p, specimen=Specimen(), p1=None, freeze="displacement", n=DEFAULT_NODES):
    """Yield locus q(p) [Pa]: q = ωp for p ≤ p₁, q = χp for p > p₁ (Eqs. 19, 25).

    Parameters
    ----------
    p : array_like
        Pressures [Pa] > 0.
    p1 : float or None
        First-sliding pressure [Pa], as in :func:`emt.consolidation.consolidate`.
    freeze : {'displacement', 'force'}
        Reading of Eq. (10) for the consolidated state at p > p₁: frozen
        tangential elastic displacement (default; the reading of Eqs. 20–22 and
        the only one under which Eq. B1 at γ̃ = 0 gives back q = 0) or frozen
        tangential force (Eq. 10 as printed). The triaxial stage is Eqs. (22)–(25)
        and (B1) in both cases (docs/emt.md §4, §7).
    """
    p = check_positive_array("p", p, "Pa")
    m = specimen.material
    cons = consolidate(p, specimen, p1=p1, freeze=freeze, n=n)
    w = omega(specimen.fabric.eps, m.mu, m.nu, n)
    ratio = np.full(p.shape, w)
    for i in np.flatnonzero(cons.sliding):
        ratio[i] = chi(p[i], cons.gamma[i], cons.Delta[i], cons.gamma1, specimen, n).chi
    return LocusResult(p=p, q=ratio * p, ratio=ratio, bent=cons.sliding.copy(), omega=w, consolidation=cons)
