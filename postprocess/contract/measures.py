"""Geometric and structural measures of sphere packings (numpy + scipy only, arrays in, SI).

The same functions measure generated packings (Table I of the paper) and DEM states
(the triaxial recorder calls them with YADE's arrays), so they take plain arrays:
centres ``(N, 3)`` [m], radii ``(N,)`` [m], box corners ``lo``, ``hi`` ``(3,)`` [m],
and ``periodic`` (3 bools).

Conventions: z (index 2) is gravity and the paper's symmetry axis; the fabric
anisotropy is the paper's ε with ``A_zz = 1/3 + 4ε/15``, ``A_xx = A_yy = 1/3 − 2ε/15``,
i.e. the contact-normal density ``a(θ) = (1 − ε) + 3ε cos²θ`` (normalised to a unit
mean over the sphere).

The solid fractions rest on the exact sphere–box intersection volumes of
:mod:`postprocess.contract.sphere_box`.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from postprocess.contract.sphere_box import sphere_box_volume

#: default contact gap tolerance, relative to the mean diameter (see docs/packings.md):
#: a geometric packing has exact contacts (gap ~ 1e-16 D) where the algorithm made them
#: and a continuum of near contacts above; 1e-6 D counts the former and almost none of
#: the latter (k is flat in tol from 1e-12 to 1e-5 for both generators).
CONTACT_TOL = 1e-6


# --------------------------------------------------------------------------------------
# solid fraction
# --------------------------------------------------------------------------------------
def solid_fraction(centres, radius, lo, hi, window=None, periodic=(False, False, False)):
    """Solid volume fraction φ of a packing in its box or in a sub-window.

    Parameters
    ----------
    centres : ndarray (N, 3)
        Sphere centres [m].
    radius : ndarray (N,) or float
        Radii [m].
    lo, hi : array-like (3,)
        Box corners [m] (wall faces or periodic cell).
    window : (array-like (3,), array-like (3,)), optional
        ``(wlo, whi)`` of a sub-box [m]; default the box itself.
    periodic : sequence of 3 bool
        Axes along which the box is periodic: sphere parts that leave the box on one
        side are counted where they re-enter (periodic images at ±L are included).

    Returns
    -------
    float
        Σ_i vol(B_i ∩ W) / vol(W), with exact sphere–box intersection volumes
        (:func:`postprocess.contract.sphere_box.sphere_box_volume`).
    """
    c = np.atleast_2d(np.asarray(centres, dtype=float))
    r = np.broadcast_to(np.asarray(radius, dtype=float), (len(c),))
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    wlo, whi = (lo, hi) if window is None else (np.asarray(window[0], float), np.asarray(window[1], float))
    if np.any(whi <= wlo):
        raise ValueError(f"window {wlo}..{whi}: empty (hi must exceed lo on every axis)")
    L = hi - lo
    shifts = [np.zeros(3)]
    for ax in range(3):
        if periodic[ax]:
            new = []
            for s in shifts:
                for k in (-1, 1):
                    t = s.copy()
                    t[ax] += k * L[ax]
                    new.append(t)
            shifts += new
    vol = 0.0
    for s in shifts:
        cs = c + s
        near = np.all((cs + r[:, None] > wlo) & (cs - r[:, None] < whi), axis=1)
        if np.any(near):
            vol += sphere_box_volume(cs[near], r[near], wlo, whi).sum()
    return float(vol / np.prod(whi - wlo))


def bulk_window(lo, hi, margin, periodic=(False, False, False)):
    """The box shrunk by ``margin`` [m] on its non-periodic faces: ``(wlo, whi)``."""
    lo = np.asarray(lo, float).copy()
    hi = np.asarray(hi, float).copy()
    for ax in range(3):
        if not periodic[ax]:
            lo[ax] += margin
            hi[ax] -= margin
    return lo, hi


#: margin of the bulk window in mean diameters (docs/compress.md, "Solid fraction: box and bulk")
BULK_MARGIN_D = 2.0


def bulk_solid_fraction(centres, radius, faces, margin_d=BULK_MARGIN_D):
    """Solid fraction φ_bulk of a walled packing, away from its walls.

    Estimator: the inner box ``W`` = the walls' box shrunk by ``margin_d`` mean diameters
    on each of its six faces; φ_bulk = Σ_i vol(B_i ∩ W) / vol(W), with every sphere cut
    exactly at the faces of ``W`` (:func:`~postprocess.contract.sphere_box.sphere_box_volume`). Each point of ``W`` is
    counted once, so this is the volume fraction of the region whose points lie at least
    ``margin_d`` D from every wall — not a per-sphere (Voronoi) average. The wall layer
    (ordered, dilute within ~1 D of a flat wall) is outside ``W``; the paper's φ ≈ 0.64
    is a bulk value (Sec. III C: random close packing), comparable to this one, while
    the box's Σ V_i / V_box is lower by the wall layer's deficit.

    Parameters
    ----------
    centres : ndarray (N, 3)
        Sphere centres [m].
    radius : ndarray (N,)
        Radii [m].
    faces : ndarray (3, 2)
        Inner faces (lo, hi) of the six walls [m].
    margin_d : float
        Distance of the inner box from every wall, in mean diameters [1].

    Returns
    -------
    float
        φ_bulk [1]; NaN if the box is thinner than two margins on some axis.
    """
    r = np.asarray(radius, float)
    faces = np.asarray(faces, float)
    if faces.shape != (3, 2):
        raise ValueError(f"faces: shape {faces.shape}, expected (3, 2)")
    if not margin_d >= 0:
        raise ValueError(f"margin_d={margin_d!r}: must be >= 0 (mean diameters)")
    wlo, whi = bulk_window(faces[:, 0], faces[:, 1], margin_d * 2.0 * float(r.mean()))
    if np.any(whi <= wlo):
        return float("nan")
    return solid_fraction(centres, r, faces[:, 0], faces[:, 1], window=(wlo, whi))


# --------------------------------------------------------------------------------------
# contacts
# --------------------------------------------------------------------------------------
def minimum_image(d, lo, hi, periodic):
    """Apply the minimum-image convention to difference vectors ``d`` (..., 3) [m]."""
    d = np.array(d, dtype=float, copy=True)
    L = np.asarray(hi, float) - np.asarray(lo, float)
    for ax in range(3):
        if periodic[ax]:
            d[..., ax] -= L[ax] * np.round(d[..., ax] / L[ax])
    return d


def _tree(centres, lo, hi, periodic, reach):
    """cKDTree of the centres, periodic along ``periodic`` axes (others padded)."""
    c = np.asarray(centres, dtype=float)
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    L = hi - lo
    x = c - lo
    box = np.empty(3)
    for ax in range(3):
        if periodic[ax]:
            x[:, ax] = np.mod(x[:, ax], L[ax])
            x[:, ax][x[:, ax] >= L[ax]] = 0.0
            box[ax] = L[ax]
        else:
            # non-periodic axis: a period much longer than the data and the search reach
            span = max(x[:, ax].max(), L[ax]) - min(x[:, ax].min(), 0.0)
            x[:, ax] -= min(x[:, ax].min(), 0.0)
            box[ax] = 3.0 * span + 4.0 * reach + 1.0
    return cKDTree(x, boxsize=box), x


def contacts_from_geometry(centres, radius, lo, hi, periodic=(True, True, False), tol=CONTACT_TOL,
                           return_gaps=False):
    """Contacts of a geometric packing: pairs with gap < ``tol`` × mean diameter.

    Parameters
    ----------
    centres : ndarray (N, 3)
        Sphere centres [m].
    radius : ndarray (N,) or float
        Radii [m].
    lo, hi : array-like (3,)
        Box corners [m]; along periodic axes the period is ``hi − lo``.
    periodic : sequence of 3 bool
        Periodic axes; branch vectors use the minimum image along them, and pairs
        across a non-periodic face are never formed.
    tol : float
        Relative gap tolerance: a pair (i, j) is a contact if
        ``|x_j − x_i| − (r_i + r_j) < tol · mean(2 r)``.
    return_gaps : bool
        Also return the gaps [m] and branch vectors ``x_j − x_i`` [m].

    Returns
    -------
    pairs : ndarray (M, 2) int
        ``i < j``.
    normals : ndarray (M, 3)
        Unit vectors from i to j.
    gaps, branch : ndarray (M,), (M, 3), only with ``return_gaps``
    """
    c = np.asarray(centres, dtype=float)
    n = len(c)
    r = np.broadcast_to(np.asarray(radius, dtype=float), (n,))
    if n < 2:
        z = np.zeros((0, 2), int), np.zeros((0, 3))
        return z + ((np.zeros(0), np.zeros((0, 3))) if return_gaps else ())
    dm = 2.0 * float(np.mean(r))
    reach = 2.0 * float(np.max(r)) + abs(tol) * dm
    L = np.asarray(hi, float) - np.asarray(lo, float)
    for ax in range(3):
        if periodic[ax] and L[ax] <= 2 * reach:
            raise ValueError(f"periodic axis {ax}: period {L[ax]:.3g} m is not larger than "
                             f"twice the contact reach {reach:.3g} m")
    tree, _ = _tree(c, lo, hi, periodic, reach)
    pairs = tree.query_pairs(reach, output_type="ndarray")
    if len(pairs) == 0:
        pairs = np.zeros((0, 2), dtype=np.int64)
    pairs = np.sort(pairs, axis=1)
    b = minimum_image(c[pairs[:, 1]] - c[pairs[:, 0]], lo, hi, periodic)
    dist = np.sqrt(np.einsum("ij,ij->i", b, b))
    gap = dist - r[pairs[:, 0]] - r[pairs[:, 1]]
    keep = gap < tol * dm
    pairs, b, dist, gap = pairs[keep], b[keep], dist[keep], gap[keep]
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))       # deterministic order
    pairs, b, dist, gap = pairs[order], b[order], dist[order], gap[order]
    normals = b / dist[:, None]
    if return_gaps:
        return pairs.astype(np.int64), normals, gap, b
    return pairs.astype(np.int64), normals


def coordination(pairs, n_particles, remove_rattlers=False, min_contacts=2):
    """Mean coordination number.

    Parameters
    ----------
    pairs : ndarray (M, 2) int
        Particle–particle contacts.
    n_particles : int
        Number of particles N.
    remove_rattlers : bool
        Remove, iteratively, the particles with fewer than ``min_contacts`` contacts
        (and their contacts), and average over the remaining particles.
    min_contacts : int
        Threshold of the rattler criterion.

    Returns
    -------
    float
        ``2M/N``, or ``2M'/N'`` over non-rattlers (0 if none is left).
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if n_particles <= 0:
        raise ValueError(f"n_particles={n_particles}: must be > 0")
    if not remove_rattlers:
        return 2.0 * len(pairs) / n_particles
    alive = np.ones(n_particles, dtype=bool)
    p = pairs
    while True:
        z = np.bincount(p.ravel(), minlength=n_particles)
        bad = alive & (z < min_contacts)
        if not np.any(bad):
            break
        alive &= ~bad
        p = p[alive[p[:, 0]] & alive[p[:, 1]]]
    na = int(alive.sum())
    return 2.0 * len(p) / na if na else 0.0


def rattlers(pairs, n_particles, min_contacts=2):
    """Boolean mask of rattlers (iterative removal of particles with < ``min_contacts``)."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    alive = np.ones(n_particles, dtype=bool)
    p = pairs
    while True:
        z = np.bincount(p.ravel(), minlength=n_particles)
        bad = alive & (z < min_contacts)
        if not np.any(bad):
            return ~alive
        alive &= ~bad
        p = p[alive[p[:, 0]] & alive[p[:, 1]]]


# --------------------------------------------------------------------------------------
# fabric
# --------------------------------------------------------------------------------------
def fabric_tensor(normals):
    """Fabric tensor ``A_ij = <n_i n_j>`` of unit contact normals (3×3, unit trace).

    The normals are normalised here, so branch vectors may be passed; with no contact
    the isotropic tensor I/3 is returned.
    """
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    if len(n) == 0:
        return np.eye(3) / 3.0
    n = n / np.linalg.norm(n, axis=1)[:, None]
    return np.einsum("ki,kj->ij", n, n) / len(n)


def fabric_eps(A):
    """Anisotropy ε = (15/4)(A_zz − 1/3) of the paper (A_zz = 1/3 + 4ε/15)."""
    A = np.asarray(A, dtype=float)
    return 15.0 / 4.0 * (A[..., 2, 2] - 1.0 / 3.0)


#: levels of the mobilised friction m = |f_t|/(μ f_n) whose exceedance fractions are recorded
MOBILISATION_LEVELS = (0.9, 0.99)


def mobilised_friction(fn, fs, mu):
    """Mobilised friction m = |f_t| / (μ |f_n|) of each loaded contact (|f_n| > 0).

    Parameters
    ----------
    fn, fs : ndarray (M, 3) or (M,)
        Normal and tangential contact forces [N] (vectors or magnitudes).
    mu : float
        Interparticle friction coefficient (> 0).

    Returns
    -------
    ndarray (M',)
        m of the contacts with a normal force; m = 1 at the Coulomb limit (sliding),
        the contacts without normal force are left out.
    """
    if not mu > 0:
        raise ValueError(f"mu={mu!r}: the mobilised friction needs mu > 0")
    fn = np.asarray(fn, float)
    fs = np.asarray(fs, float)
    # magnitudes of (M, 3) vectors or of (M,) values; M = 0 (no contact) gives empty arrays
    fnm = np.sqrt(np.sum(fn * fn, axis=tuple(range(1, fn.ndim)))) if fn.ndim > 1 else np.abs(fn)
    fsm = np.sqrt(np.sum(fs * fs, axis=tuple(range(1, fs.ndim)))) if fs.ndim > 1 else np.abs(fs)
    loaded = fnm > 0
    return fsm[loaded] / (mu * fnm[loaded])


def mobilisation_stats(m, weights=None, levels=MOBILISATION_LEVELS):
    """Mean of the mobilised friction and the fractions of contacts at or above ``levels``.

    Parameters
    ----------
    m : ndarray (M,)
        Mobilised friction per contact (:func:`mobilised_friction`), or per orientation node.
    weights : ndarray (M,), optional
        Contact fraction carried by each entry (e.g. the EMT's orientation weights);
        default equal.
    levels : tuple of float

    Returns
    -------
    dict
        ``mean`` (weighted mean of m) and ``above`` (tuple, fraction with m ≥ each level);
        NaN for no contact.
    """
    m = np.asarray(m, float).ravel()
    w = np.ones_like(m) if weights is None else np.broadcast_to(np.asarray(weights, float), m.shape)
    tot = float(np.sum(w))
    if len(m) == 0 or tot <= 0:
        return {"mean": float("nan"), "above": tuple(float("nan") for _ in levels)}
    return {"mean": float(np.sum(w * m) / tot),
            "above": tuple(float(np.sum(w[m >= lv]) / tot) for lv in levels)}


def a_theta(cos_theta, eps):
    """The paper's contact-normal density a(θ) = (1 − ε) + 3ε cos²θ (unit mean over the sphere)."""
    c = np.asarray(cos_theta, dtype=float)
    return (1.0 - eps) + 3.0 * eps * c * c


def normal_histogram(normals, bins=20):
    """Density of ``|cos θ| = |n_z|`` of the contact normals.

    Because dΩ = dφ d(cos θ), an isotropic distribution has a flat density 1 on
    [0, 1]; the paper's distribution has density :func:`a_theta` (ε).

    Parameters
    ----------
    normals : ndarray (M, 3)
    bins : int

    Returns
    -------
    centres : ndarray (bins,)
        Bin centres in ``|cos θ|``.
    density : ndarray (bins,)
        Normalised so that ∫_0^1 density d|cos θ| = 1.
    """
    n = np.asarray(normals, dtype=float).reshape(-1, 3)
    c = np.abs(n[:, 2]) / np.linalg.norm(n, axis=1)
    h, edges = np.histogram(c, bins=bins, range=(0.0, 1.0), density=True)
    return 0.5 * (edges[1:] + edges[:-1]), h


# --------------------------------------------------------------------------------------
# pair correlation
# --------------------------------------------------------------------------------------
def radial_distribution(centres, lo, hi, periodic, r_max, bins=100):
    """Radial distribution function g(r).

    Reference particles closer than ``r_max`` to a non-periodic face are not used as
    centres of shells (no edge correction needed); along periodic axes the minimum
    image applies.

    Parameters
    ----------
    centres : ndarray (N, 3) [m]
    lo, hi : array-like (3,) [m]
    periodic : sequence of 3 bool
    r_max : float
        Largest distance [m] (less than half of every periodic period).
    bins : int

    Returns
    -------
    r : ndarray (bins,)
        Bin centres [m].
    g : ndarray (bins,)
    """
    c = np.asarray(centres, dtype=float)
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    L = hi - lo
    for ax in range(3):
        if periodic[ax] and r_max >= 0.5 * L[ax]:
            raise ValueError(f"r_max={r_max:.3g} m must be < half the period {0.5 * L[ax]:.3g} m (axis {ax})")
    ref = np.ones(len(c), dtype=bool)
    for ax in range(3):
        if not periodic[ax]:
            ref &= (c[:, ax] - lo[ax] >= r_max) & (hi[ax] - c[:, ax] >= r_max)
    if not np.any(ref):
        raise ValueError(f"r_max={r_max:.3g} m: no particle is farther than r_max from the non-periodic faces")
    tree, x = _tree(c, lo, hi, periodic, r_max)
    edges = np.linspace(0.0, r_max, bins + 1)
    ref_tree = cKDTree(x[ref], boxsize=tree.boxsize)
    counts = ref_tree.count_neighbors(tree, edges, cumulative=True).astype(float)
    shell = np.diff(counts)                   # pairs with edges[k] < d <= edges[k+1]; self pairs drop out
    rho = len(c) / np.prod(L)
    vol = 4.0 / 3.0 * np.pi * (edges[1:] ** 3 - edges[:-1] ** 3)
    g = shell / (ref.sum() * rho * vol)
    return 0.5 * (edges[1:] + edges[:-1]), g


# --------------------------------------------------------------------------------------
# the Table I measures of a packing
# --------------------------------------------------------------------------------------
def wall_box(centres, radius, lo, hi, periodic):
    """Box whose walls replace the periodic faces without overlapping any sphere.

    Along periodic axes the faces move out to ``min(x − r)`` and ``max(x + r)``
    (the paper's "plus almost one radius"); other faces stay.
    """
    c = np.asarray(centres, float)
    r = np.broadcast_to(np.asarray(radius, float), (len(c),))
    wlo = np.asarray(lo, float).copy()
    whi = np.asarray(hi, float).copy()
    for ax in range(3):
        if periodic[ax]:
            wlo[ax] = min(wlo[ax], float(np.min(c[:, ax] - r)))
            whi[ax] = max(whi[ax], float(np.max(c[:, ax] + r)))
    return wlo, whi


def packing_summary(centres, radius, lo, hi, periodic, tol=CONTACT_TOL, bulk_margin=None):
    """The measures of Table I, in the several readings reported in docs/packings.md.

    Keys: ``phi_box`` (in ``[lo, hi]`` with periodic images), ``phi_walls`` (in the
    box of :func:`wall_box`), ``phi_bulk`` (in the box shrunk by ``bulk_margin``,
    default 2 mean diameters, on its non-periodic faces), ``k`` (all particles,
    contacts across periodic faces included), ``k_walls`` (periodic contacts cut, as
    when walls replace the periodic faces), ``k_nonrattler``, ``k_bulk`` (mean
    contact number of the particles whose centre is in the bulk window), ``eps``
    (all contacts), ``eps_walls``, ``eps_bulk`` (contacts between bulk particles),
    ``A_zz``, ``n_contacts``, ``n_bulk``, ``rattler_fraction``, ``tol``,
    ``bulk_margin_m``.
    """
    c = np.asarray(centres, float)
    r = np.broadcast_to(np.asarray(radius, float), (len(c),))
    n = len(c)
    dm = 2.0 * float(np.mean(r))
    margin = 2.0 * dm if bulk_margin is None else bulk_margin
    pairs, nrm = contacts_from_geometry(c, r, lo, hi, periodic=periodic, tol=tol)
    wlo, whi = wall_box(c, r, lo, hi, periodic)
    pw, nw = contacts_from_geometry(c, r, wlo, whi, periodic=(False, False, False), tol=tol)
    A = fabric_tensor(nrm)
    Aw = fabric_tensor(nw)
    # bulk window: away from every real boundary (floor, top, walls) by `margin`; along
    # periodic axes the whole period is bulk
    blo, bhi = bulk_window(lo, hi, margin, periodic)
    has_bulk = bool(np.all(bhi > blo))             # a box thinner than 2 margins has no bulk
    # bulk particles: centre in the bulk window; their coordination counts all their
    # contacts, the bulk fabric the contacts between two bulk particles
    inb = np.all((c >= blo) & (c <= bhi), axis=1) if has_bulk else np.zeros(n, bool)
    zc = np.bincount(pairs.ravel(), minlength=n)
    both = inb[pairs[:, 0]] & inb[pairs[:, 1]] if len(pairs) else np.zeros(0, bool)
    out = dict(
        k_bulk=float(zc[inb].mean()) if np.any(inb) else float("nan"),
        eps_bulk=float(fabric_eps(fabric_tensor(nrm[both]))) if np.any(both) else float("nan"),
        n_bulk=int(inb.sum()),
        phi_box=solid_fraction(c, r, lo, hi, periodic=periodic),
        phi_walls=solid_fraction(c, r, wlo, whi),
        phi_bulk=(solid_fraction(c, r, lo, hi, window=(blo, bhi), periodic=periodic) if has_bulk
                  else float("nan")),
        k=coordination(pairs, n),
        k_walls=coordination(pw, n),
        k_nonrattler=coordination(pairs, n, remove_rattlers=True),
        rattler_fraction=float(rattlers(pairs, n).mean()),
        eps=float(fabric_eps(A)),
        eps_walls=float(fabric_eps(Aw)),
        A_zz=float(A[2, 2]),
        n_contacts=int(len(pairs)),
        tol=float(tol),
        bulk_margin_m=float(margin),
    )
    return out
