"""Love–Weber contact stress and its Thornton–Antony normal/tangential partition.

Pure numpy: arrays of contact forces and branch vectors in, 3×3 tensors out. YADE's
``utils.normalShearStressTensors`` refuses aperiodic (walled) scenes, so the DEM
scripts extract the contact arrays and call :func:`partition` (see ``docs/triaxial.md``).

Conventions (``docs/conventions.md``)
-------------------------------------
For every contact ``c`` between a body ``a`` and a body ``b``:

* ``force_on_a`` — the force body ``b`` exerts **on body a** [N]. In YADE, with
  ``id1 = a`` and ``id2 = b``, it is ``-(phys.normalForce + phys.shearForce)``;
* ``branch`` — the vector from the centre of ``a`` to the centre of ``b`` [m] for two
  particles, or from the centre of ``a`` to the contact point for a particle ``a``
  touching a wall (the boundary term: then ``force_on_a`` is the wall's force on ``a``).

The stress is then tension-positive (negative in compression), as stored in the HDF5
products::

    σ_ij = (1/V) Σ_c f_i^c l_j^c

Identity behind the choice: for bodies in static equilibrium,
``Σ_particles Σ_c f^c ⊗ (x^c − x_p) = Σ_walls f_w ⊗ x_w`` — the particle–particle sum
with centre-to-centre branches plus the particle–wall sum with centre-to-contact-point
branches equals the moment of the boundary forces, i.e. ``V`` × the wall stress. The
particle–particle sum alone misses the half-particle layer along each wall (a relative
deficit of about ``d/L`` per axis).

The Thornton–Antony partition (Thornton & Antony, Phil. Trans. R. Soc. A 356, 2763
(1998)) splits the sum by force component: ``σ = σ_N + σ_T`` with ``σ_N`` from the
normal forces and ``σ_T`` from the tangential forces. The tensors are returned as summed
(not symmetrised): ``σ_T`` of a single contact, ``f_t ⊗ l`` with ``f_t ⊥ l``, is
traceless and not symmetric; only the sum over an assembly in rotational equilibrium is.
"""
from __future__ import annotations

import numpy as np

from postprocess.contract.conventions import deviator_q


def _as_vectors(a, name):
    a = np.asarray(a, dtype=float)
    if a.ndim == 1 and a.size == 3:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (M, 3), got {np.shape(a)}")
    return a


def _check_volume(volume):
    v = float(volume)
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"volume must be a positive finite number [m^3], got {volume!r}")
    return v


def love_weber(force_on_a, branch, volume):
    """Love–Weber stress ``σ_ij = (1/V) Σ_c f_i l_j`` [Pa], tension-positive.

    Parameters
    ----------
    force_on_a : array_like, shape (M, 3)
        Contact force on body ``a`` of each contact [N] (module docstring).
    branch : array_like, shape (M, 3)
        Branch vector from ``a`` [m] (centre of ``b``, or contact point for a wall).
    volume : float
        Volume the stress is averaged over [m^3] (the box between the wall faces).

    Returns
    -------
    ndarray, shape (3, 3)
        Stress [Pa]; zero for no contacts.
    """
    f = _as_vectors(force_on_a, "force_on_a")
    l = _as_vectors(branch, "branch")
    if f.shape != l.shape:
        raise ValueError(f"force_on_a {f.shape} and branch {l.shape} must have the same shape")
    return np.einsum("ci,cj->ij", f, l) / _check_volume(volume)


def split_force(force, normal):
    """Split forces into components along and across unit normals.

    Parameters
    ----------
    force : array_like, shape (M, 3)
        Contact forces [N].
    normal : array_like, shape (M, 3)
        Contact normals (need not be normalised; zero rows give zero normal part).

    Returns
    -------
    (ndarray, ndarray)
        Normal and tangential parts, each (M, 3) [N], summing to ``force``.
    """
    f = _as_vectors(force, "force")
    n = _as_vectors(normal, "normal")
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)
    fn = np.sum(f * n, axis=1, keepdims=True) * n
    return fn, f - fn


def partition(normal_force_on_a, tangential_force_on_a, branch, volume):
    """Thornton–Antony partition of the Love–Weber stress.

    Parameters
    ----------
    normal_force_on_a : array_like, shape (M, 3)
        Normal part of the force on ``a`` [N] (YADE: ``-phys.normalForce``).
    tangential_force_on_a : array_like, shape (M, 3)
        Tangential part of the force on ``a`` [N] (YADE: ``-phys.shearForce``).
    branch : array_like, shape (M, 3)
        Branch vectors from ``a`` [m].
    volume : float
        Averaging volume [m^3].

    Returns
    -------
    sigma, sigma_n, sigma_t : ndarray, each (3, 3)
        Total, normal-force and tangential-force stress [Pa], tension-positive, with
        ``sigma = sigma_n + sigma_t`` to rounding.
    """
    sn = love_weber(normal_force_on_a, branch, volume)
    st = love_weber(tangential_force_on_a, branch, volume)
    return sn + st, sn, st


def partition_yade(normal_force, shear_force, branch, volume):
    """:func:`partition` from YADE's ``phys.normalForce`` / ``phys.shearForce`` arrays.

    YADE stores in ``phys`` the force on ``id2`` (the one Law2 adds to ``id2``); the
    force on ``a = id1`` is its negative. ``branch`` runs from ``id1``'s centre to
    ``id2``'s centre (or to the contact point, if ``id1`` is the particle touching a wall).
    """
    return partition(-np.asarray(normal_force, float), -np.asarray(shear_force, float),
                     branch, volume)


def deviatoric_partition(sigma_n, sigma_t):
    """The paper's ``q_N`` and ``q_T`` [Pa] of a partition (:func:`postprocess.contract.conventions.deviator_q`)."""
    return float(deviator_q(sigma_n)), float(deviator_q(sigma_t))
