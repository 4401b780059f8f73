"""Eq. (1) reduced to θ-integrals (Eqs. 7, 8, A1, A2) vs a direct 2-D quadrature over θ and φ."""
import math

import numpy as np
import pytest

import emt
from emt import contact, stress
from emt.parameters import Specimen


@pytest.mark.parametrize("eps", [-0.4, 0.0, 0.2, 0.8])
@pytest.mark.parametrize("gamma, Delta", [(1e-5, 2e-4), (-3e-5, 1e-4), (4.9e-5, 2e-4)])
def test_theta_integrals_equal_direct_quadrature_of_eq1(eps, gamma, Delta):
    sp = Specimen.make(eps=eps)
    sig = stress.stress_tensor_direct(stress.strain_tensor(gamma, Delta), sp, n_theta=64, n_phi=16)
    p = -np.trace(sig) / 3
    q = (sig[0, 0] - sig[2, 2]) / 2
    assert p == pytest.approx(stress.pressure(gamma, Delta, sp), rel=1e-12)
    assert q == pytest.approx(stress.shear_stress(gamma, Delta, sp), rel=1e-10, abs=1e-10 * p)
    # axisymmetry: sigma11 = sigma22, no shear components
    assert abs(sig[0, 0] - sig[1, 1]) < 1e-12 * p
    assert np.abs(sig - np.diag(np.diag(sig))).max() < 1e-12 * p


def test_strain_definitions_round_trip():
    E = stress.strain_tensor(1.3e-5, 4.1e-4)
    g, D = stress.strain_invariants(E)
    assert g == pytest.approx(1.3e-5, rel=1e-14) and D == pytest.approx(4.1e-4, rel=1e-14)
    assert g == pytest.approx(-(E[0, 0] - E[2, 2]) / 2) and D == pytest.approx(-(2 * E[0, 0] + E[2, 2]))
    # Eq. (3): delta = -(D/2) a.E.a for any orientation
    th = 0.7
    al = np.array([math.sin(th), 0, math.cos(th)])
    Dm = 3e-4
    delta = -(Dm / 2) * al @ E @ al
    assert 6 * delta / Dm == pytest.approx(stress.normal_displacement(1.3e-5, 4.1e-4, math.cos(th)), rel=1e-13)


def test_isotropic_pressure_is_phi_k_F_over_pi_D2():
    # standard micromechanics for equal spheres: p = phi k <F> / (pi D^2); under isotropic strain
    # every contact has overlap h = D*Delta/3 (delta = D*Delta/6)
    sp = Specimen.make(eps=0.0, k=6.3, phi=0.61, G=30e9, nu=0.25)
    Dm, Delta = sp.material.D, 3e-3
    F = contact.hertz_force_overlap(Dm * Delta / 3, sp.material.G, sp.material.nu, Dm)
    p_micro = sp.phi * sp.fabric.k * F / (math.pi * Dm**2)
    assert stress.pressure(0.0, Delta, sp) == pytest.approx(p_micro, rel=1e-13)
    assert stress.shear_stress(0.0, Delta, sp) == pytest.approx(0.0, abs=1e-12 * p_micro)


def test_stress_scales_with_G_k_phi_and_not_with_D():
    base = Specimen.make(eps=0.3)
    g, D = 2e-5, 5e-4
    p0, q0 = stress.pressure(g, D, base), stress.shear_stress(g, D, base)
    other = base.replace(G=2 * base.material.G, k=3.0, phi=0.32, D=1e-2)
    f = 2 * 0.5 * 0.5
    assert stress.pressure(g, D, other) == pytest.approx(f * p0, rel=1e-13)
    assert stress.shear_stress(g, D, other) == pytest.approx(f * q0, rel=1e-13)


def test_open_contacts_raise_with_angle():
    sp = Specimen.make(eps=0.2)
    with pytest.raises(emt.ContactOpeningError) as ei:
        stress.pressure(1e-4, 3.9e-4, sp)  # Delta - 4 gamma < 0: axis opens
    assert ei.value.theta == 0.0 and "theta = 0" in str(ei.value)
    with pytest.raises(emt.ContactOpeningError) as ei:
        stress.shear_stress(-1e-4, 1.9e-4, sp)  # Delta + 2 gamma < 0: equator opens
    assert ei.value.theta == pytest.approx(math.pi / 2)
