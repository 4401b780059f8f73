"""Parameters, contact laws (vs textbook Hertz–Mindlin) and the fabric of Eq. (2)."""
import math

import numpy as np
import pytest

import emt
from emt import contact, fabric
from emt.parameters import EMTError, Material, Specimen


@pytest.mark.parametrize("kw, name, rng", [
    (dict(nu=0.5), "nu", "-1 < nu < 0.5"),
    (dict(nu=-1.0), "nu", "-1 < nu < 0.5"),
    (dict(mu=-0.1), "mu", "0 <= mu"),
    (dict(G=0.0), "G", "0 < G"),
    (dict(eps=1.01), "eps", "-0.5 <= eps <= 1"),
    (dict(eps=-0.51), "eps", "-0.5 <= eps <= 1"),
    (dict(k=-6), "k", "0 < k"),
    (dict(phi=1.0), "phi", "0 < phi < 1"),
    (dict(nu=float("nan")), "nu", "-1 < nu < 0.5"),
])
def test_bad_parameters_name_parameter_and_range(kw, name, rng):
    with pytest.raises(ValueError) as ei:
        Specimen.make(**kw)
    msg = str(ei.value)
    assert msg.startswith(f"{name} = ") and rng in msg


def test_mu_hat_is_where_secant_force_reaches_coulomb_limit():
    # T = K_t s = mu P  <=>  s = mu_hat delta, for any delta (law homogeneous in delta)
    for nu in (-0.5, 0.0, 0.2, 0.45):
        m = Material(G=17e9, nu=nu, mu=0.3, D=1e-3)
        delta = np.array([1e-9, 1e-7, 3e-6])
        s = m.mu_hat * delta
        K = contact.tangential_stiffness(delta, m)
        P = contact.normal_force(delta, m)
        np.testing.assert_allclose(K * s, m.mu * P, rtol=1e-13)
        assert m.mu_hat == pytest.approx(contact.mu_hat(0.3, nu), rel=1e-15)


def test_paper_hertz_law_is_textbook_hertz_with_overlap_twice_delta():
    G, nu, D = 17e9, 0.2, 3e-4
    m = Material(G=G, nu=nu, D=D)
    delta = np.geomspace(1e-10, 1e-6, 7)
    P_paper = contact.normal_force(delta, m)
    P_hertz = contact.hertz_force_overlap(contact.overlap_from_delta(delta), G, nu, D)
    np.testing.assert_allclose(P_paper, P_hertz, rtol=1e-13)
    # overlap = delta would be off by 2^{3/2}: the factor is not a convention
    assert contact.hertz_force_overlap(delta, G, nu, D)[0] == pytest.approx(P_paper[0] / 2**1.5, rel=1e-13)


def test_paper_tangential_law_is_mindlin_stiffness_times_relative_displacement():
    G, nu, D = 17e9, 0.2, 3e-4
    m = Material(G=G, nu=nu, D=D)
    delta, s = 2e-7, 3e-8
    T_paper = contact.tangential_stiffness(delta, m) * s
    T_mindlin = contact.mindlin_stiffness_overlap(2 * delta, G, nu, D) * (2 * s)
    assert T_paper == pytest.approx(T_mindlin, rel=1e-13)


def test_secant_force_capped_and_opening_detected():
    m = Material(mu=0.2)
    delta = np.array([1e-7, 1e-7])
    s = np.array([0.5, 2.0]) * m.mu_hat * delta
    T, sl = contact.tangential_force_secant(delta, s, m)
    P = contact.normal_force(delta, m)
    assert not sl[0] and sl[1]
    assert T[1] == pytest.approx(m.mu * P[1], rel=1e-14)
    assert T[0] == pytest.approx(0.5 * m.mu * P[0], rel=1e-13)
    with pytest.raises(emt.ContactOpeningError):
        contact.normal_force([1e-7, 0.0], m)
    assert contact.normal_force([-1e-7], m, opening="zero")[0] == 0.0


def test_distribution_normalised_to_k_and_fabric_tensor():
    for eps in (-0.5, -0.2, 0.0, 0.37, 1.0):
        x, w = emt.quadrature.sphere_nodes(32)
        k = 5.47
        integral = 2 * math.pi * np.sum(w * fabric.distribution(eps, k, x))
        assert integral == pytest.approx(k, rel=1e-14)
        A = fabric.fabric_tensor(eps)
        np.testing.assert_allclose(fabric.fabric_tensor_quadrature(eps), A, atol=1e-15)
        assert np.trace(A) == pytest.approx(1.0, abs=1e-15)
        assert fabric.eps_from_fabric(A[2, 2]) == pytest.approx(eps, abs=1e-14)


def test_fabric_range_is_where_a_is_nonnegative():
    x = np.linspace(0, 1, 101)
    assert fabric.a(-0.5, x).min() == pytest.approx(0.0, abs=1e-15)  # at theta = 0
    assert fabric.a(1.0, x).min() == pytest.approx(0.0, abs=1e-15)   # at theta = pi/2
    # just outside, the formula itself would go negative: the range check is the physical one
    assert (1 - 1.001) + 3 * 1.001 * 0.0 < 0 and (1 + 0.501) + 3 * (-0.501) * 1.0 < 0
    with pytest.raises(EMTError, match=r"eps = .* -0.5 <= eps <= 1"):
        fabric.a(1.001, x)
