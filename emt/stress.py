"""Average stress of Eq. (1) for an axisymmetric average strain.

Strain (tension positive) E = diag(E₁₁, E₁₁, E₃₃), written with the paper's

    γ = −(E₁₁ − E₃₃)/2,   Δ = −(2E₁₁ + E₃₃)      (Sec. II A),

so that (Eq. 3) 6δ/D = Y(x) ≡ Δ + 2γ − 6γx² and s = −(D/2) γ_T sin2θ, x = cosθ.
Here γ_T is the *tangential* shear strain: γ_T = γ for an elastic contact; the
paper replaces it by γ̂⁽¹⁾ + γ̃ after sliding (Eq. 22).

Eq. (1), σ_ij = −(nD/2)∫ A F_i α_j dΩ with F = Pα − T t̂, n = 6φ/(πD³), reduces to

    p = S₀ ∫₀^π a Y^{3/2} sinθ dθ                                    (Eqs. 7, A2)
    q = S₀ ∫₀^π a Y^{1/2} [¾ Y (3cos²θ−1) − (81/2) v* γ_T cos²θ sin²θ] sinθ dθ   (Eqs. 8, A1)

with S₀ = kφG/[9π√3(1−ν)] and v* = (1−ν)/(2−ν); q ≡ (σ₁₁ − σ₃₃)/2 is half the
soil-mechanics deviator and is positive in triaxial compression along z.
The first term of q is q_N (normal forces), the second q_T (tangential forces).
"""
from __future__ import annotations

import math

import numpy as np

from . import contact
from .fabric import a as a_fun
from .parameters import ContactOpeningError, Specimen
from .quadrature import DEFAULT_NODES, half_nodes, sphere_nodes

__all__ = [
    "strain_tensor",
    "strain_invariants",
    "normal_displacement",
    "check_closed",
    "pressure",
    "shear_stress",
    "shear_stress_parts",
    "stress_tensor_direct",
]


def strain_tensor(gamma, Delta):
    """E = 2γ hh − (2γ + Δ)/3 I (Eq. 12), tension positive, shape (3, 3)."""
    E = -(2.0 * gamma + Delta) / 3.0 * np.eye(3)
    E[2, 2] += 2.0 * gamma
    return E


def strain_invariants(E):
    """(γ, Δ) of a strain tensor: γ = −(E₁₁ − E₃₃)/2, Δ = −(2E₁₁ + E₃₃) (lateral mean for E₁₁)."""
    E = np.asarray(E, dtype=float)
    e11 = 0.5 * (E[0, 0] + E[1, 1])
    return -(e11 - E[2, 2]) / 2.0, -(2.0 * e11 + E[2, 2])


def normal_displacement(gamma, Delta, cos_theta):
    """Y = 6δ/D = Δ + 2γ − 6γ cos²θ (Eq. 3, Eq. 14), dimensionless."""
    c = np.asarray(cos_theta, dtype=float)
    return Delta + 2.0 * gamma - 6.0 * gamma * c * c


def check_closed(gamma, Delta, what="strain"):
    """Raise :class:`ContactOpeningError` unless δ > 0 at every θ.

    Y = Δ + 2γ − 6γcos²θ is monotone in cos²θ, so its minimum over θ is at
    θ = π/2 (Y = Δ + 2γ) or θ = 0 (Y = Δ − 4γ): the check is exact, not nodal.
    """
    y_eq, y_ax = Delta + 2.0 * gamma, Delta - 4.0 * gamma
    if not (np.isfinite(y_eq) and np.isfinite(y_ax)):
        raise ContactOpeningError(f"{what}: non-finite strain (gamma={gamma!r}, Delta={Delta!r})")
    if y_ax <= 0.0:
        raise ContactOpeningError(
            f"{what}: contacts along the axis (theta = 0) open: Delta - 4*gamma = {y_ax:.3e} <= 0 "
            f"(gamma={gamma:.4e}, Delta={Delta:.4e}); the theory needs delta > 0 at every theta", theta=0.0)
    if y_eq <= 0.0:
        raise ContactOpeningError(
            f"{what}: equatorial contacts (theta = pi/2) open: Delta + 2*gamma = {y_eq:.3e} <= 0 "
            f"(gamma={gamma:.4e}, Delta={Delta:.4e}); the theory needs delta > 0 at every theta",
            theta=math.pi / 2)


def pressure(gamma, Delta, specimen=Specimen(), n=DEFAULT_NODES, check=True):
    """Mean pressure p = −σ_kk/3 [Pa] for strain (γ, Δ), Eq. (7) / (A2).

    Parameters
    ----------
    gamma, Delta : float
        Shear and volume strain (dimensionless, Sec. II A definitions).
    specimen : Specimen
    n : int
        Gauss–Legendre nodes on cosθ ∈ [0, 1].
    check : bool
        Raise :class:`ContactOpeningError` if δ ≤ 0 somewhere.
    """
    if check:
        check_closed(gamma, Delta)
    x, w = half_nodes(n)
    Y = normal_displacement(gamma, Delta, x)
    aa = a_fun(specimen.fabric.eps, x)
    return specimen.stress_scale * float(np.sum(w * aa * Y**1.5))


def shear_stress_parts(gamma, Delta, specimen=Specimen(), gamma_t=None, n=DEFAULT_NODES, check=True):
    """(q_N, q_T) [Pa]: normal- and tangential-force parts of q = (σ₁₁ − σ₃₃)/2, Eq. (8)/(A1).

    Parameters
    ----------
    gamma, Delta : float
        Strains entering δ (Eq. 3 / Eq. 14).
    gamma_t : float, optional
        Shear strain entering the tangential displacement s = −(D/2)γ_T sin2θ
        (γ_T = γ if omitted; γ̃ + γ̂⁽¹⁾ after sliding, Eq. 22).
    """
    if check:
        check_closed(gamma, Delta)
    gt = gamma if gamma_t is None else gamma_t
    x, w = half_nodes(n)
    Y = normal_displacement(gamma, Delta, x)
    aa = a_fun(specimen.fabric.eps, x)
    S0 = specimen.stress_scale
    vs = specimen.material.v_star
    qN = S0 * 0.75 * float(np.sum(w * aa * Y**1.5 * (3.0 * x * x - 1.0)))
    qT = -S0 * 40.5 * vs * gt * float(np.sum(w * aa * np.sqrt(Y) * x * x * (1.0 - x * x)))
    return qN, qT


def shear_stress(gamma, Delta, specimen=Specimen(), gamma_t=None, n=DEFAULT_NODES, check=True):
    """q = (σ₁₁ − σ₃₃)/2 [Pa] (half the soil-mechanics deviator), Eq. (8)/(A1); see :func:`shear_stress_parts`."""
    qN, qT = shear_stress_parts(gamma, Delta, specimen, gamma_t, n, check)
    return qN + qT


def stress_tensor_direct(E, specimen=Specimen(), n_theta=48, n_phi=32, opening="raise"):
    """σ_ij [Pa] from a direct 2-D quadrature of Eq. (1) over θ and φ (elastic secant law).

    Independent of the axisymmetric reduction: builds α, the displacement
    u = (D/2)E·α, its normal part δ = −α·u and tangential vector part
    u − (α·u)α, the forces P α and T = K_t (tangential vector) (no sliding), and sums
    σ_ij = −(nD/2) Σ w A(α) F_i α_j with F = Pα − T. Works for any symmetric E.

    Parameters
    ----------
    E : array_like, shape (3, 3)
        Average strain, tension positive.
    n_theta : int
        Gauss–Legendre nodes in cosθ ∈ [−1, 1].
    n_phi : int
        Uniform nodes in φ ∈ [0, 2π) (exact for trigonometric polynomials).
    opening : {'raise', 'zero'}
        Action where δ ≤ 0 at a node.
    """
    E = np.asarray(E, dtype=float)
    m, f = specimen.material, specimen.fabric
    x, wx = sphere_nodes(n_theta)
    ph = 2.0 * math.pi * np.arange(n_phi) / n_phi
    X, PH = np.meshgrid(x, ph, indexing="ij")
    S = np.sqrt(1.0 - X * X)
    alpha = np.stack([S * np.cos(PH), S * np.sin(PH), X], axis=-1)
    u = 0.5 * m.D * np.einsum("kl,ijl->ijk", E, alpha)
    un = np.einsum("ijk,ijk->ij", u, alpha)
    delta = -un
    s_vec = u - un[..., None] * alpha
    P = contact.normal_force(delta, m, opening)
    K = contact.tangential_stiffness(delta, m, opening)
    F = P[..., None] * alpha - K[..., None] * s_vec
    A = f.k / (4.0 * math.pi) * a_fun(f.eps, X)
    wgt = wx[:, None] * (2.0 * math.pi / n_phi) * A
    n_density = 6.0 * specimen.phi / (math.pi * m.D**3)
    return -(n_density * m.D / 2.0) * np.einsum("ij,ijk,ijl->kl", wgt, F, alpha)
