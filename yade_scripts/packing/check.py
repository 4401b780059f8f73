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

Every failed check is reported at once (:func:`faults`), each naming the sphere(s) or the box and
the value; a refusal of one of the lab's own periodic packings for its periodic axes also says
what it is made for (:func:`periodic_hint`). :func:`faults` takes arrays, so that a converter
(``import_xyzr``) refuses a packing before it writes anything.

The box the checks use is the one the scene gets (:func:`yade_scripts.scene.boundary.wall_faces`):
the product's edges along non-periodic axes, the outermost spheres along periodic ones.

Command line (exit status 0 accepted, 2 refused, the reason on stderr)::

    /usr/bin/python3 -m yade_scripts.packing.check runs/packings/crystal-fcc-c3.h5 [--periodic walls]
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
from scipy.spatial import cKDTree

from postprocess.contract.h5md import Product, SchemaError
from yade_scripts.core import layout
from yade_scripts.scene import params as PRM
from yade_scripts.scene.boundary import wall_faces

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


def sphere_faults(centres, radius, edges, periodic, names=None):
    """Every fault of the spheres themselves, all at once, each naming the sphere and the value.

    The one packing check of every route (settle, ``PREP=none``, the periodic cell), before
    any YADE work: radii finite and > 0, centres finite and inside the box, no sphere through a
    non-periodic face (a wall) and no two spheres overlapping by more than :data:`OVERLAP_MAX`
    mean diameters (of the spheres with a valid radius and centre).

    Parameters
    ----------
    centres, radius, edges, periodic
        As :func:`read` returns them [m].
    names : sequence of str, optional
        What to call each sphere (e.g. ``"sphere 4 (spheres.txt:6)"``); default ``"sphere <index>"``.

    Returns
    -------
    list of str
        One line per kind of fault (empty: none), e.g. ``"2 spheres overlap by more than
        0.001 D: spheres 4 and 9 overlap by 0.8 D, ..."``.
    """
    c, r = np.asarray(centres, float), np.asarray(radius, float)
    e, per = np.asarray(edges, float), np.asarray(periodic, bool)

    def name(i):
        return f"sphere {i}" if names is None else names[i]

    def pair(i, j):
        return f"spheres {i} and {j}" if names is None else f"{names[i]} and {names[j]}"
    out = []
    bad_r = ~np.isfinite(r) | ~(r > 0)
    if bad_r.any():
        out.append(_listed(f"{int(bad_r.sum())} radii not finite or ≤ 0 (every radius must be > 0)",
                           [f"{name(i)} ({r[i]:.4g} m)" for i in np.flatnonzero(bad_r)]))
    bad_c = ~np.all(np.isfinite(c), axis=1)
    if bad_c.any():
        out.append(_listed(f"{int(bad_c.sum())} centres not finite",
                           [f"{name(i)} at {c[i].tolist()} m" for i in np.flatnonzero(bad_c)]))
    ok = ~bad_r & ~bad_c
    if not ok.any():
        return out
    d = 2.0 * float(r[ok].mean())
    lo, hi = e[:, 0], e[:, 1]
    outside = ok & np.any((c < lo) | (c > hi), axis=1)
    if outside.any():
        out.append(_listed(f"{int(outside.sum())} sphere centres outside the box {e.tolist()} m (allowed: every "
                           f"centre within the box)", [f"{name(i)} at {c[i].tolist()} m" for i in np.flatnonzero(outside)]))
    cross = []
    for ax in np.flatnonzero(~per):
        depth = np.maximum(lo[ax] - (c[:, ax] - r), c[:, ax] + r - hi[ax])
        cross += [(float(depth[i]), i, "xyz"[ax]) for i in np.flatnonzero(ok & ~outside & (depth > OVERLAP_MAX * d))]
    if cross:
        out.append(_listed(f"{len(cross)} spheres cross a wall by more than {OVERLAP_MAX:g} D; allowed ≤ "
                           f"{OVERLAP_MAX:g} D (the box edges are the walls' faces)",
                           [f"{name(i)} crosses the {a} wall by {x / d:.3g} D" for x, i, a in sorted(cross, reverse=True)]))
    pairs = overlaps(c, r, ok, OVERLAP_MAX * d)
    if pairs:
        out.append(_listed(f"{len(pairs)} pairs of spheres overlap by more than {OVERLAP_MAX:g} D; allowed ≤ "
                           f"{OVERLAP_MAX:g} D (larger overlaps explode at the first step)",
                           [f"{pair(i, j)} overlap by {x / d:.3g} D" for x, i, j in pairs]))
    return out


def overlaps(centres, radius, ok, tol):
    """``[(overlap [m], i, j)]`` of the pairs of valid (``ok``) spheres overlapping by more than ``tol``, largest first."""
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


#: the line that heads a refusal's list of failed checks
FAILED_CHECKS = "failed checks (every one, by kind)"


def _refuse_faults(path, faults):
    """Refuse ``path`` with every failed check (:func:`sphere_faults`, :func:`faults`), if any."""
    if faults:
        _fail(path, refusal(faults))


def refusal(faults):
    """The text of a refusal for the failed checks ``faults`` (one line each under :data:`FAILED_CHECKS`)."""
    head = f"{len(faults)} {FAILED_CHECKS}" if len(faults) > 1 else "1 failed check"
    return f"{head}:\n  " + "\n  ".join(faults)


def read_checked(path):
    """:func:`read`, and arrays of the shapes a packing has and a box of finite edges (nothing else
    can be checked without them)."""
    pk = read(path)
    c, r, e = pk["centres"], pk["radius"], pk["edges"]
    if c.ndim != 2 or c.shape[1] != 3 or r.shape != (len(c),) or e.shape != (3, 2):
        _fail(path, f"positions {c.shape}, radius {r.shape}, edges {e.shape}: expected (N, 3), (N,), (3, 2)")
    if not np.all(np.isfinite(e)) or np.any(e[:, 1] <= e[:, 0]):
        _fail(path, f"box edges {e.tolist()} m: every axis needs finite lo < hi")
    return pk


def check_spheres(path):
    """The packing check of the routes that prepare a packing (settle, the periodic cell):
    a valid packing product whose spheres have no fault (:func:`sphere_faults`); its arrays
    (:func:`read`).

    Raises
    ------
    PackingError
        Naming PACKING and every fault at once, before any YADE work.
    """
    pk = read_checked(path)
    _refuse_faults(path, sphere_faults(pk["centres"], pk["radius"], pk["edges"], pk["periodic"]))
    return pk


def faults(centres, radius, edges, periodic, allow_periodic=False, names=None):
    """Every failed check of a packing to be confined and sheared as it is (module docstring),
    all at once: its spheres' faults (:func:`sphere_faults`), then a periodic axis (unless
    ``allow_periodic``: ``PERIODIC=walls``), a box edge under
    :data:`~yade_scripts.scene.params.MIN_BOX_DIAMETERS` mean diameters, a solid fraction under
    :data:`~yade_scripts.scene.params.MIN_SOLID_FRACTION`. The box and φ are those of the spheres
    with a valid radius and centre, in the walls the scene would get.

    Parameters
    ----------
    centres, radius, edges, periodic
        As :func:`read` returns them [m].
    allow_periodic : bool
        Accept walls at periodic faces.
    names : sequence of str, optional
        What to call each sphere (:func:`sphere_faults`).

    Returns
    -------
    list of str
        One line per failed check, naming the number and the limit (empty: accepted).
    """
    c, r = np.asarray(centres, float), np.asarray(radius, float)
    e, per = np.asarray(edges, float), np.asarray(periodic, bool)
    out = sphere_faults(c, r, e, per, names)
    if np.any(per) and not allow_periodic:
        axes = ", ".join("xyz"[a] for a in range(3) if per[a])
        out.append(f"periodic along {axes}: the laboratory's box has six walls, and a wall at a periodic "
                   f"face cuts every contact across it, so the packing would not be tested as it is; "
                   f"allowed: no periodic axis, or PERIODIC=walls to accept walls there")
    ok = np.isfinite(r) & (r > 0) & np.all(np.isfinite(c), axis=1)
    if not ok.any():
        return out
    c, r = c[ok], r[ok]
    d = 2.0 * float(r.mean())
    L = np.diff(wall_faces(c, r, e, per), axis=1)[:, 0]
    # the limits of every scene (params); the count of spheres is not one of them here: a box
    # ≥ 4 D with φ ≥ 0.2 holds ≥ 25 spheres, and a crystal of 172 is an assembly
    for ax in np.flatnonzero(L < PRM.MIN_BOX_DIAMETERS * d * (1 - 1e-12)):
        out.append(f"the {'xyz'[ax]} edge of the box is {L[ax] / d:.2f} mean diameters; allowed "
                   f"≥ {PRM.MIN_BOX_DIAMETERS:g} diameters (the walls would dominate)")
    phi = float(np.pi / 6.0 * np.sum((2.0 * r) ** 3) / np.prod(L))
    if phi < PRM.MIN_SOLID_FRACTION:
        out.append(f"solid fraction {phi:.3f} of {len(r)} spheres in a box of {(L / d).round(2).tolist()} D; "
                   f"allowed φ ≥ {PRM.MIN_SOLID_FRACTION:g} (too few spheres for the box)")
    return out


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
        Every failed check at once (:func:`faults`), each naming the number and the limit.
    """
    PRM.validate_choice("PERIODIC", periodic, PERIODIC_CHOICES)
    pk = read_checked(path)
    c, r, e, per = pk["centres"], pk["radius"], pk["edges"], pk["periodic"]
    failed = faults(c, r, e, per, allow_periodic=periodic == "walls")
    if failed:
        _fail(path, refusal(failed) + periodic_hint(pk["parameters"], failed))
    return dict(measures(c, r, e, per), content_hash=layout.content_hash(path))


def measures(centres, radius, edges, periodic):
    """The measures of an accepted packing: ``N``, ``D_mean`` [m], ``faces`` (3, 2) [m] (the walls of
    the scene), ``box_diameters`` (3,), ``phi``, ``max_overlap_D``, ``periodic`` (3,) bool."""
    c, r, per = np.asarray(centres, float), np.asarray(radius, float), np.asarray(periodic, bool)
    d = 2.0 * float(r.mean())
    faces = wall_faces(c, r, np.asarray(edges, float), per)
    L = faces[:, 1] - faces[:, 0]
    ov, _ = max_overlap(c, r)
    return dict(N=len(r), D_mean=d, faces=faces, box_diameters=L / d,
                phi=float(np.pi / 6.0 * np.sum((2.0 * r) ** 3) / np.prod(L)), max_overlap_D=ov / d, periodic=per)


#: the lab's own packings, by their generator (``/parameters`` ``algorithm``): what they are made for
OWN_PACKINGS = {
    "powell-sequential-deposition": (
        "PACKING=aniso, a Powell deposit on a floor, periodic along x and y",
        "the walled route settles it first (make triaxial: walls at its outermost spheres, gravity "
        "settling, then the compression; yade_scripts/stages/settle.py), and BOUNDARY=periodic compacts its bulk "
        "slab in a periodic cell (yade_scripts/stages/cell.py)"),
    "jodrey-tory-inner-outer": (
        "PACKING=iso, a Jodrey-Tory cube, periodic along x, y and z",
        "the walled route puts walls at its outermost spheres and compresses it (make triaxial; no gravity "
        "settling), and BOUNDARY=periodic compacts it in a periodic cell (yade_scripts/stages/cell.py)"),
}


def periodic_hint(parameters, failed):
    """What to do with one of the lab's own periodic packings refused for its periodic axes
    (``""`` for any other packing or refusal): it is made for the prepared routes, not to be tested as it is."""
    own = OWN_PACKINGS.get(str(parameters.get("algorithm", "")))
    if own is None or not any(f.startswith("periodic along") for f in failed):
        return ""
    what, routes = own
    return (f"\n  hint: this is the lab's own {what}: not a packing to test as it is; {routes}. "
            f"PERIODIC=walls tests it as it is between walls at its outermost spheres (the contacts across "
            f"its periodic faces cut)")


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
