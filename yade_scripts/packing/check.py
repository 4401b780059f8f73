"""Acceptance checks of a packing product, before any DEM step — pure, no YADE.

**Every route** checks its packing's spheres first (:func:`check_spheres`, from the stages'
configurations: the settling, ``PREP=none``, the periodic cell): radii finite and > 0,
centres finite and inside the box, no sphere through a wall and no two overlapping by more
than :data:`OVERLAP_MAX` mean diameters (items 3 and 4 below). Every such fault is reported at
once, each naming the sphere(s) and the value (:func:`sphere_faults`).

A packing brought from elsewhere (another code, a tomography scan, a crystal,
``yade_scripts/packing/import_xyzr.py``) is tested *as it is* by ``make triaxial PACKING=path.h5
PREP=none``: no settling, no compression, only confinement to P and shear. The state the
laboratory confines must then be the user's, so a packing is refused, with the number
and the limit, if

1. it is not a valid packing product (:mod:`postprocess.contract.schema`: ``/h5md``,
   ``/parameters`` with ``kind = "packing"``, radii, positions, box edges, units);
2. a box edge is under :data:`yade_scripts.scene.params.MIN_BOX_DIAMETERS` mean diameters or the
   solid fraction under :data:`yade_scripts.scene.params.MIN_SOLID_FRACTION` (the walls would
   dominate, or the spheres are too few for their box: the limits of every scene);
3. two spheres overlap by more than :data:`OVERLAP_MAX` mean diameters (the first DEM
   step would turn the overlap into a force of order E D² · 10⁻⁴·⁵ and blow the pair apart:
   the confined state would not be the user's);
4. a centre lies outside the box, or a sphere crosses a non-periodic face (a wall) by more
   than :data:`OVERLAP_MAX` mean diameters;
5. an axis is periodic: the laboratory's box has six walls, and turning a periodic face
   into a wall cuts every contact across it (the paper's protocol for its own packings,
   but not "as it is") — refused unless the caller allows it (``PERIODIC=walls``).

The box the checks use is the one the scene gets (:func:`yade_scripts.scene.boundary.wall_faces`):
the product's edges along non-periodic axes, the outermost spheres along periodic ones.

Command line (exit status 0 accepted, 2 refused, the reason on stderr)::

    /usr/bin/python3 -m yade_scripts.packing.check runs/packings/crystal-fcc-c3.h5 [--periodic walls]
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from yade_scripts.core import layout
from yade_scripts.scene import params as PRM

#: largest sphere–sphere overlap and sphere–wall crossing accepted, in mean diameters: a
#: Hertz contact at 1e-3 D carries ~E D² (1e-3)^1.5 / 3 ≈ 40 MPa × D², i.e. a stress of order
#: 40 MPa, above the highest confining pressure of the sweeps (5 MPa); larger overlaps are
#: a different packing, not the user's state
OVERLAP_MAX = 1e-3
#: what the caller may say about periodic axes (``PERIODIC=``): refuse them, or put walls there
PERIODIC_CHOICES = ("refuse", "walls")


class PackingError(PRM.ParameterError):
    """The packing product is refused; the message names PACKING, the number and the limit."""


def _fail(path, what):
    raise PackingError(f"PACKING={path}: {what}")


def read(path):
    """Read and validate a packing product; return its arrays.

    Returns
    -------
    dict
        ``centres`` (N, 3) [m], ``radius`` (N,) [m], ``edges`` (3, 2) [m], ``periodic`` (3,) bool,
        ``parameters`` (dict).

    Raises
    ------
    PackingError
        The file is missing, unreadable, not of the schema, not of kind ``packing`` or lacks
        radii, positions or box edges.
    """
    from postprocess.contract.h5md import Product, SchemaError
    try:
        with Product(path) as p:
            prm = p.parameters
            if prm.get("kind") != "packing":
                _fail(path, f"kind={prm.get('kind')!r}; a packing product has kind 'packing' "
                            f"(postprocess/contract/schema.py; yade_scripts/packing/import_xyzr.py writes one)")
            for what, ok in (("particles/spheres/radius", "radius" in p.f.get("particles/spheres", {})),
                             ("particles/spheres/position", p.has("position", "particles")),
                             ("particles/spheres/box/edges", p.has("edges", "box"))):
                if not ok:
                    _fail(path, f"no /{what}: not a packing product (postprocess/contract/schema.py)")
            pos, edges, periodic = p.last_positions()
            _, radius = p.particles()
    except (FileNotFoundError, SchemaError, OSError, KeyError) as e:
        _fail(path, f"not a valid packing product: {e}")
    return dict(centres=np.asarray(pos, float), radius=np.asarray(radius, float),
                edges=np.asarray(edges, float), periodic=np.asarray(periodic, bool), parameters=prm)


def max_overlap(centres, radius):
    """Largest overlap ``r_i + r_j − |x_j − x_i|`` over all pairs [m] (0 if none), and the pair.

    Distances are the plain (non-periodic) ones: the scene's walls replace any periodic face.
    """
    from scipy.spatial import cKDTree
    c = np.asarray(centres, float)
    r = np.asarray(radius, float)
    pairs = cKDTree(c).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if len(pairs) == 0:
        return 0.0, None
    i, j = pairs[:, 0], pairs[:, 1]
    ov = r[i] + r[j] - np.linalg.norm(c[j] - c[i], axis=1)
    k = int(np.argmax(ov))
    return (float(ov[k]), (int(i[k]), int(j[k]))) if ov[k] > 0 else (0.0, None)


#: faults of each kind a refusal names one by one (it counts them all)
LIST_MAX = 10


def _listed(n_what, items):
    """``"<n> <what>: a, b, … and k more"`` for the faults ``items`` of one kind."""
    shown = ", ".join(items[:LIST_MAX])
    more = f", … and {len(items) - LIST_MAX} more" if len(items) > LIST_MAX else ""
    return f"{n_what}: {shown}{more}"


def sphere_faults(centres, radius, edges, periodic):
    """Every fault of the spheres themselves, all at once, each naming the sphere and the value.

    The one packing check of every route (settle, ``PREP=none``, the periodic cell), before
    any YADE work: radii finite and > 0, centres finite and inside the box, no sphere through a
    non-periodic face (a wall) and no two spheres overlapping by more than :data:`OVERLAP_MAX`
    mean diameters (of the spheres with a valid radius and centre).

    Returns
    -------
    list of str
        One line per kind of fault (empty: none), e.g. ``"2 spheres overlap by more than
        0.001 D: spheres 4 and 9 overlap by 0.8 D, ..."``.
    """
    c, r = np.asarray(centres, float), np.asarray(radius, float)
    e, per = np.asarray(edges, float), np.asarray(periodic, bool)
    out = []
    bad_r = ~np.isfinite(r) | ~(r > 0)
    if bad_r.any():
        out.append(_listed(f"{int(bad_r.sum())} radii not finite or ≤ 0 (every radius must be > 0)",
                           [f"sphere {i} ({r[i]:.4g} m)" for i in np.flatnonzero(bad_r)]))
    bad_c = ~np.all(np.isfinite(c), axis=1)
    if bad_c.any():
        out.append(_listed(f"{int(bad_c.sum())} centres not finite",
                           [f"sphere {i} at {c[i].tolist()} m" for i in np.flatnonzero(bad_c)]))
    ok = ~bad_r & ~bad_c
    if not ok.any():
        return out
    d = 2.0 * float(r[ok].mean())
    lo, hi = e[:, 0], e[:, 1]
    outside = ok & np.any((c < lo) | (c > hi), axis=1)
    if outside.any():
        out.append(_listed(f"{int(outside.sum())} sphere centres outside the box {e.tolist()} m (allowed: every "
                           f"centre within the box)", [f"sphere {i} at {c[i].tolist()} m" for i in np.flatnonzero(outside)]))
    cross = []
    for ax in np.flatnonzero(~per):
        depth = np.maximum(lo[ax] - (c[:, ax] - r), c[:, ax] + r - hi[ax])
        cross += [(float(depth[i]), i, "xyz"[ax]) for i in np.flatnonzero(ok & ~outside & (depth > OVERLAP_MAX * d))]
    if cross:
        out.append(_listed(f"{len(cross)} spheres cross a wall by more than {OVERLAP_MAX:g} D; allowed ≤ "
                           f"{OVERLAP_MAX:g} D (the box edges are the walls' faces)",
                           [f"sphere {i} crosses the {a} wall by {x / d:.3g} D" for x, i, a in sorted(cross, reverse=True)]))
    pairs = overlaps(c, r, ok, OVERLAP_MAX * d)
    if pairs:
        out.append(_listed(f"{len(pairs)} pairs of spheres overlap by more than {OVERLAP_MAX:g} D; allowed ≤ "
                           f"{OVERLAP_MAX:g} D (larger overlaps explode at the first step)",
                           [f"spheres {i} and {j} overlap by {x / d:.3g} D" for x, i, j in pairs]))
    return out


def overlaps(centres, radius, ok, tol):
    """``[(overlap [m], i, j)]`` of the pairs of valid (``ok``) spheres overlapping by more than ``tol``, largest first."""
    from scipy.spatial import cKDTree
    idx = np.flatnonzero(ok)
    c, r = np.asarray(centres, float)[idx], np.asarray(radius, float)[idx]
    if len(idx) < 2:
        return []
    pairs = cKDTree(c).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if len(pairs) == 0:
        return []
    i, j = pairs[:, 0], pairs[:, 1]
    ov = r[i] + r[j] - np.linalg.norm(c[j] - c[i], axis=1)
    keep = np.flatnonzero(ov > tol)
    return sorted(((float(ov[k]), int(idx[i[k]]), int(idx[j[k]])) for k in keep), reverse=True)


def _refuse_faults(path, faults):
    """Refuse ``path`` with every fault of its spheres (:func:`sphere_faults`), if any."""
    if faults:
        _fail(path, "faults of its spheres (every one, by kind):\n  " + "\n  ".join(faults))


def check_spheres(path):
    """The packing check of the routes that prepare a packing (settle, the periodic cell):
    a valid packing product whose spheres have no fault (:func:`sphere_faults`); its arrays
    (:func:`read`).

    Raises
    ------
    PackingError
        Naming PACKING and every fault at once, before any YADE work.
    """
    pk = read(path)
    c, r, e = pk["centres"], pk["radius"], pk["edges"]
    if c.ndim != 2 or c.shape[1] != 3 or r.shape != (len(c),) or e.shape != (3, 2):
        _fail(path, f"positions {c.shape}, radius {r.shape}, edges {e.shape}: expected (N, 3), (N,), (3, 2)")
    if not np.all(np.isfinite(e)) or np.any(e[:, 1] <= e[:, 0]):
        _fail(path, f"box edges {e.tolist()} m: every axis needs finite lo < hi")
    _refuse_faults(path, sphere_faults(c, r, e, pk["periodic"]))
    return pk


def check(path, periodic="refuse"):
    """Refuse a packing that cannot be confined and sheared as it is; return its measures.

    Parameters
    ----------
    path : str
        Packing product (``.h5``).
    periodic : {"refuse", "walls"}
        What to do with periodic axes: refuse the packing, or accept walls at the outermost
        spheres along them (contacts across those faces are lost).

    Returns
    -------
    dict
        ``N``, ``D_mean`` [m], ``faces`` (3, 2) [m] (the walls of the scene), ``box_diameters``
        (3,), ``phi``, ``max_overlap_D``, ``periodic`` (3,) bool, ``content_hash`` (the file's, as
        :func:`yade_scripts.core.layout.content_hash` keys its run folder).

    Raises
    ------
    PackingError
        Every fault of its spheres at once (:func:`check_spheres`), else the first other failed
        check (module docstring), naming the number and the limit.
    """
    PRM.validate_choice("PERIODIC", periodic, PERIODIC_CHOICES)
    pk = check_spheres(path)
    c, r, e, per = pk["centres"], pk["radius"], pk["edges"], pk["periodic"]
    if np.any(per) and periodic == "refuse":
        axes = ", ".join("xyz"[a] for a in range(3) if per[a])
        _fail(path, f"periodic along {axes}: the laboratory's box has six walls, and a wall at a periodic "
                    f"face cuts every contact across it, so the packing would not be tested as it is; "
                    f"allowed: no periodic axis, or PERIODIC=walls to accept walls there")
    d = 2.0 * float(r.mean())
    from yade_scripts.scene.boundary import wall_faces
    faces = wall_faces(c, r, e, per)
    L = faces[:, 1] - faces[:, 0]
    # the limits of every scene (params); the count of spheres is not one of them here: a box
    # ≥ 4 D with φ ≥ 0.2 holds ≥ 25 spheres, and a crystal of 172 is an assembly
    if L.min() < PRM.MIN_BOX_DIAMETERS * d * (1 - 1e-12):
        ax = int(np.argmin(L))
        _fail(path, f"the {'xyz'[ax]} edge of the box is {L[ax] / d:.2f} mean diameters; allowed "
                    f"≥ {PRM.MIN_BOX_DIAMETERS:g} diameters (the walls would dominate)")
    phi = float(np.pi / 6.0 * np.sum((2.0 * r) ** 3) / np.prod(L))
    if phi < PRM.MIN_SOLID_FRACTION:
        _fail(path, f"solid fraction {phi:.3f} of {len(r)} spheres in a box of "
                    f"{(L / d).round(2).tolist()} D; allowed φ ≥ {PRM.MIN_SOLID_FRACTION:g} "
                    f"(too few spheres for the box)")
    ov, _ = max_overlap(c, r)
    return dict(N=len(r), D_mean=d, faces=faces, box_diameters=L / d, phi=float(phi), max_overlap_D=ov / d,
                periodic=per, content_hash=layout.content_hash(path))


def describe(m):
    """One line of the measures :func:`check` returns (N, box in diameters, φ, largest overlap)."""
    L = m["box_diameters"]
    return (f"N = {m['N']}, box {L[0]:.2f} × {L[1]:.2f} × {L[2]:.2f} D, φ = {m['phi']:.4f}, "
            f"max overlap {m['max_overlap_D']:.2g} D")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.packing.check",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("packing", help="packing product (.h5)")
    ap.add_argument("--periodic", default="refuse", help="refuse | walls (what to do with periodic axes)")
    a = ap.parse_args(argv)
    try:
        m = check(a.packing, periodic=a.periodic)
    except PRM.ParameterError as e:
        print(f"packing_check: refused: {e}", file=sys.stderr)
        return 2
    print(f"packing_check: {a.packing}: {describe(m)}, content {m['content_hash']}: accepted")
    return 0


if __name__ == "__main__":
    sys.exit(main())
