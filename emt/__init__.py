"""Effective-medium theory of La Ragione & Oger, Phys. Rev. E 86, 041309 (2012).

Pure numpy/scipy, SI units (Pa, m), axis 3 = z = symmetry axis h, stresses
tension-positive as in the paper's Eq. (1); p = −σ_kk/3 and the paper's
q ≡ (σ₁₁ − σ₃₃)/2 (half the soil-mechanics deviator, > 0 in triaxial
compression along z). Derivations and corrections of the text: docs/emt.md.

Quick use::

    import emt
    sp = emt.Specimen.make(eps=0.2)          # μ = ν = 0.2, G = 17 GPa, k = 6, φ = 0.64
    emt.omega(0.2)                           # q/p at first yield, Eq. (19)
    emt.consolidate([1e5, 8e5], sp).gamma    # γ̂(p), Figs. 1–2
    emt.sliding_threshold(0.2, 0.2)          # ε* of Eq. (6)
    emt.locus([1e6, 5e6], sp, p1=1e6)      # Fig. 3
    emt.AffineAssembly(sp).compute(p=8e5, gamma_t_max=-1e-3)   # contact-by-contact solver
"""
from .parameters import (ContactOpeningError, EMTError, Fabric, Material, Specimen,
                         DEFAULT_D, DEFAULT_G, DEFAULT_K, DEFAULT_MU, DEFAULT_NU, DEFAULT_PHI)
from .contact import (hertz_force_overlap, mindlin_stiffness_overlap, mu_hat, normal_force, overlap_from_delta,
                      tangential_force_secant, tangential_stiffness)
from .fabric import fabric_tensor, fabric_tensor_quadrature
from .stress import (pressure, shear_stress, shear_stress_parts, strain_invariants, strain_tensor,
                     stress_tensor_direct)
from .consolidation import (ConsolidationResult, SlidingThreshold, consolidate, contact_loss_pressure,
                            elastic_ratio, sliding_margin, sliding_threshold)
from .yield_locus import (ChiResult, LocusResult, chi, first_yield_elastic, omega, omega_exact, omega_isotropic,
                          triaxial_critical_angle, locus)

from .assembly import AffineAssembly, AssemblyResult, FirstYield
from .paper_data import figure_data

import types as _types

__all__ = sorted(n for n, v in globals().items() if not n.startswith("_") and not isinstance(v, _types.ModuleType))
__version__ = "0.1.0"
