"""Validated, immutable model parameters of the effective-medium theory (EMT).

La Ragione & Oger, Phys. Rev. E 86, 041309 (2012), Sec. II: identical elastic,
frictional spheres (diameter D, shear modulus G, Poisson ratio ν, friction μ),
contact distribution A(α) = k/(4π) a(ε, θ) (Eq. 2) and solid fraction φ.

Every constructor raises :class:`ValueError` whose message names the parameter
and its allowed range, so bad input never propagates into a silent NaN.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "EMTError",
    "ContactOpeningError",
    "check_range",
    "check_positive_array",
    "Material",
    "Fabric",
    "Specimen",
    "DEFAULT_G",
    "DEFAULT_NU",
    "DEFAULT_MU",
    "DEFAULT_K",
    "DEFAULT_PHI",
    "DEFAULT_D",
]

#: glass beads of the paper's simulations (Sec. III A)
DEFAULT_G = 17e9  # [Pa]
DEFAULT_NU = 0.2
DEFAULT_MU = 0.2
#: coordination number and solid fraction of a dense random packing (Table I, ~0.64)
DEFAULT_K = 6.0
DEFAULT_PHI = 0.64
#: particle diameter [m] (Sec. III A); stresses do not depend on it, contact forces do
DEFAULT_D = 0.3e-3


class EMTError(ValueError):
    """Bad input or a state outside the model's domain (a ValueError)."""


class ContactOpeningError(EMTError):
    """Contacts lose contact (normal displacement δ ≤ 0) at some orientation.

    Attributes
    ----------
    theta : float or None
        Polar angle [rad] where δ first reaches zero (0 or π/2 for the
        axisymmetric strains of the theory), if known.
    """

    def __init__(self, message, theta=None):
        super().__init__(message)
        self.theta = theta


def check_range(name, value, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False):
    """Return ``float(value)`` if it lies in the interval, else raise :class:`EMTError`.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : float
    lo, hi : float
        Bounds (±inf for none).
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise EMTError(f"{name} must be a real number, got {value!r}") from None
    ok = math.isfinite(v)
    if ok and lo > -math.inf:
        ok = v > lo if lo_open else v >= lo
    if ok and hi < math.inf:
        ok = v < hi if hi_open else v <= hi
    if not ok:
        raise EMTError(f"{name} = {value!r} is outside the allowed range {_interval(lo, hi, lo_open, hi_open, name)}")
    return v


def _interval(lo, hi, lo_open, hi_open, name):
    left = "" if lo == -math.inf else f"{lo:g} {'<' if lo_open else '<='} "
    right = "" if hi == math.inf else f" {'<' if hi_open else '<='} {hi:g}"
    return f"{left}{name}{right}"


def check_positive_array(name, values, unit=""):
    """Float array of strictly positive, finite values, else :class:`EMTError`."""

    a = np.atleast_1d(np.asarray(values, dtype=float))
    bad = ~np.isfinite(a) | (a <= 0.0)
    if bad.any():
        raise EMTError(f"{name} must be > 0{' ' + unit if unit else ''} and finite; got {a[bad][0]!r}")
    return a


@dataclass(frozen=True)
class Material:
    """Grain material: shear modulus, Poisson ratio, interparticle friction, diameter.

    Parameters
    ----------
    G : float
        Shear modulus of the grains [Pa], > 0.
    nu : float
        Poisson ratio, −1 < ν < 0.5.
    mu : float
        Coulomb friction coefficient, μ ≥ 0.
    D : float
        Grain diameter [m], > 0. Stresses of the theory do not depend on D.
    """

    G: float = DEFAULT_G
    nu: float = DEFAULT_NU
    mu: float = DEFAULT_MU
    D: float = DEFAULT_D

    def __post_init__(self):
        object.__setattr__(self, "G", check_range("G", self.G, 0.0, lo_open=True))
        object.__setattr__(self, "nu", check_range("nu", self.nu, -1.0, 0.5, True, True))
        object.__setattr__(self, "mu", check_range("mu", self.mu, 0.0))
        object.__setattr__(self, "D", check_range("D", self.D, 0.0, lo_open=True))

    @property
    def mu_hat(self):
        """μ̂ = μ(2−ν)/(3−3ν): T = μP ⇔ s = μ̂δ (text after Eq. 3)."""
        return self.mu * (2.0 - self.nu) / (3.0 - 3.0 * self.nu)

    @property
    def v_star(self):
        """v* = (1−ν)/(2−ν) (after Eq. A4)."""
        return (1.0 - self.nu) / (2.0 - self.nu)

    @property
    def kappa(self):
        """Right side of Eq. (6): 6γ̂/(Δ̂+2γ̂) at first sliding in consolidation.

        κ = 2μ̂√(1+μ̂²)/(1+μ̂²+μ̂√(1+μ̂²)) = 2μ̂/(√(1+μ̂²)+μ̂).
        """
        m = self.mu_hat
        return 2.0 * m / (math.sqrt(1.0 + m * m) + m)

    @property
    def rho(self):
        """ρ after Eq. (18): −6Γ/(Δ+2Γ) at first sliding when the shear strain Γ < 0.

        ρ = 2μ̂√(1+μ̂²)/(1+μ̂²−μ̂√(1+μ̂²)) = 2μ̂/(√(1+μ̂²)−μ̂).
        """
        m = self.mu_hat
        return 2.0 * m / (math.sqrt(1.0 + m * m) - m)


@dataclass(frozen=True)
class Fabric:
    """Contact fabric A(α) = k/(4π)[(1−ε) + 3ε cos²θ] (Eq. 2).

    Parameters
    ----------
    eps : float
        Anisotropy strength ε; a(ε, θ) ≥ 0 for all θ requires −1/2 ≤ ε ≤ 1.
    k : float
        Coordination number (contacts per particle), > 0.
    """

    eps: float = 0.0
    k: float = DEFAULT_K

    def __post_init__(self):
        object.__setattr__(self, "eps", check_eps(self.eps))
        object.__setattr__(self, "k", check_range("k", self.k, 0.0, lo_open=True))


def check_eps(eps):
    """ε as float if −1/2 ≤ ε ≤ 1 (a(ε,θ) ≥ 0 at θ = 0 and π/2), else :class:`EMTError`."""
    return check_range("eps", eps, -0.5, 1.0)


@dataclass(frozen=True)
class Specimen:
    """Everything the EMT needs: material, fabric and solid fraction.

    Parameters
    ----------
    material : Material
    fabric : Fabric
    phi : float
        Solid volume fraction φ = nπD³/6, 0 < φ < 1.
    """

    material: Material = Material()
    fabric: Fabric = Fabric()
    phi: float = DEFAULT_PHI

    def __post_init__(self):
        if not isinstance(self.material, Material):
            raise EMTError(f"material must be a Material, got {type(self.material).__name__}")
        if not isinstance(self.fabric, Fabric):
            raise EMTError(f"fabric must be a Fabric, got {type(self.fabric).__name__}")
        object.__setattr__(self, "phi", check_range("phi", self.phi, 0.0, 1.0, True, True))

    @classmethod
    def make(cls, eps=0.0, mu=DEFAULT_MU, nu=DEFAULT_NU, G=DEFAULT_G, k=DEFAULT_K, phi=DEFAULT_PHI, D=DEFAULT_D):
        """Convenience constructor from scalars (SI units)."""
        return cls(Material(G=G, nu=nu, mu=mu, D=D), Fabric(eps=eps, k=k), phi)

    @property
    def stress_scale(self):
        """S₀ = kφG/[9π√3(1−ν)] [Pa], the prefactor of Eqs. (7), (A2).

        p = S₀ ∫₀^π a(ε,θ) (6δ/D)^{3/2} sinθ dθ.
        """
        m = self.material
        return self.fabric.k * self.phi * m.G / (9.0 * math.pi * math.sqrt(3.0) * (1.0 - m.nu))

    def replace(self, **kw):
        """Copy with scalar fields replaced (eps, mu, nu, G, k, phi, D)."""
        d = dict(eps=self.fabric.eps, k=self.fabric.k, mu=self.material.mu, nu=self.material.nu,
                 G=self.material.G, D=self.material.D, phi=self.phi)
        unknown = set(kw) - set(d)
        if unknown:
            raise EMTError(f"unknown parameter(s) {sorted(unknown)}; allowed: {sorted(d)}")
        d.update(kw)
        return Specimen.make(**d)
