"""Can the bulk of a walled compressed state be made a periodic cell without losing its fabric?

    PYTHONPATH=. /usr/bin/python3 tools/cut_bulk.py runs/aniso-N2000-s1/hertz/compressed.yade.gz

Cuts the box ``margin`` (2) mean diameters inside the walls out of the walled state and
closes it periodically, two ways, and prints what each leaves (docs/study.md, "Matched
states"):

* *remove* — every pair that overlaps across a new face by more than the largest overlap
  inside the cut loses a sphere (greedy), the periods scanned ±0.5 d for the densest cell;
* *relax* — the spheres within 1 d of a face move (L-BFGS on the excess overlaps, the rest
  fixed) until no pair overlaps more than that, removing a sphere where one stays wedged.

For each: spheres kept and removed, spheres moved by more than 0.05 d, the cell's solid
fraction, and ε, k of the overlapping pairs (``postprocess.measures.packing_summary``), beside
the walled state's ``phi_bulk``, ``k_bulk``, ``eps_bulk`` and the ε of the cut's own
(uncut) contacts.
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def bulk_cut(centres, radius, faces, margin=2.0, overlap_tol=None, scan=0.5, scan_step=0.05, sweeps=2):
    """A periodic cell cut from the bulk of a walled state (module docstring, "remove").

    The cell is the box ``[faces_lo + margin d, faces_lo + margin d + L_a)`` per axis (d the
    mean diameter): the spheres whose centres lie in it are kept, with their positions, so
    every contact inside it — the bulk's fabric — is kept as it is. Across each face of the
    cell a sphere now meets the images of spheres it never touched: pairs that overlap by
    more than ``overlap_tol`` lose a sphere (greedy: the one in most such pairs first). The
    periods ``L_a`` are chosen, one axis at a time (``sweeps`` passes), among
    ``L_a⁰ + k scan_step d`` with ``|k scan_step| ≤ scan`` (``L_a⁰`` = the wall gap less
    2 margins) to make the cell's solid fraction largest: a seam with as few holes and gaps
    as the cut allows.

    Parameters
    ----------
    centres : ndarray (N, 3) [m]
    radius : ndarray (N,) [m]
    faces : ndarray (3, 2) [m]
        Inner faces of the walls.
    margin : float
        Distance of the cell from every wall [mean diameters].
    overlap_tol : float, optional
        Largest overlap allowed across a seam [m]; default the largest overlap of the pairs
        inside the cut (no seam contact more compressed than the bulk's most compressed).
    scan, scan_step : float
        Range and step of the period scan [mean diameters].
    sweeps : int

    Returns
    -------
    dict
        ``centres`` (in ``[0, L)``), ``radius``, ``edges`` ((3, 2), from 0), ``periodic`` (all
        True), ``kept`` (indices into the input), ``origin`` (3,) [m] (the cell's corner in
        the walled box), ``removed`` (spheres dropped at the seams), ``overlap_tol`` [m],
        ``phi`` (solid fraction of the cell).
    """
    from scipy.spatial import cKDTree
    c = np.asarray(centres, float)
    r = np.asarray(radius, float)
    f = np.asarray(faces, float)
    d = 2.0 * float(r.mean())
    o = f[:, 0] + margin * d
    L0 = f[:, 1] - f[:, 0] - 2.0 * margin * d
    if np.any(L0 < 4.0 * d):
        raise ValueError(f"bulk cut: the cell would be {np.round(L0 / d, 1).tolist()} diameters wide "
                         f"(< 4) at a margin of {margin} diameters")
    if overlap_tol is None:
        inside = np.all((c >= o) & (c < o + L0), axis=1)
        ci, ri = c[inside], r[inside]
        pr = cKDTree(ci).query_pairs(2.0 * r.max(), output_type="ndarray")
        ov = ri[pr[:, 0]] + ri[pr[:, 1]] - np.linalg.norm(ci[pr[:, 0]] - ci[pr[:, 1]], axis=1)
        overlap_tol = float(ov.max()) if np.any(ov > 0) else 0.0

    def cut(L):
        idx = np.flatnonzero(np.all((c >= o) & (c < o + L), axis=1))
        x = np.mod(c[idx] - o, L)
        rr = r[idx]
        pairs = cKDTree(x, boxsize=L).query_pairs(2.0 * r.max(), output_type="ndarray")
        dx = x[pairs[:, 0]] - x[pairs[:, 1]]
        dx -= L * np.round(dx / L)
        bad = pairs[rr[pairs[:, 0]] + rr[pairs[:, 1]] - np.linalg.norm(dx, axis=1) > overlap_tol]
        alive = np.ones(len(idx), bool)
        while len(bad):
            cnt = np.bincount(bad.ravel(), minlength=len(idx))
            worst = int(np.argmax(cnt))
            alive[worst] = False
            bad = bad[(bad[:, 0] != worst) & (bad[:, 1] != worst)]
        vol = 4.0 / 3.0 * np.pi * float(np.sum(rr[alive] ** 3))
        return idx[alive], x[alive], vol / float(np.prod(L)), int((~alive).sum())

    L = L0.copy()
    ks = np.arange(-round(scan / scan_step), round(scan / scan_step) + 1) * scan_step * d
    for _ in range(sweeps):
        for a in range(3):
            best = None
            for k in ks:
                trial = L.copy()
                trial[a] = L0[a] + k
                phi = cut(trial)[2]
                if best is None or phi > best[0]:
                    best = (phi, trial[a])
            L[a] = best[1]
    kept, x, phi, removed = cut(L)
    return dict(centres=x, radius=r[kept], edges=np.column_stack([np.zeros(3), L]), periodic=np.ones(3, bool),
                kept=kept, origin=o, removed=removed, overlap_tol=overlap_tol, phi=phi)


def relax_seams(centres, radius, L, overlap_tol, width=1.0, max_removed=None, maxiter=3000):
    """Move the spheres near the cell's faces, the rest fixed, until no pair overlaps by
    more than ``overlap_tol`` (module docstring, "relax").

    A geometric relaxation, no dynamics and no friction: the centres within ``width`` mean
    diameters of a face of the periodic box ``[0, L)`` minimise ``½ Σ δ²`` over the pairs'
    overlaps δ (L-BFGS), every other sphere stays where it is, so the contacts away from the
    seams — the bulk's fabric — are not touched. Where the minimum still leaves an overlap
    above the tolerance (a sphere wedged in), the sphere with the largest summed overlap is
    removed and the relaxation repeated.

    Parameters
    ----------
    centres : ndarray (n, 3) [m]
        In ``[0, L)``.
    radius : ndarray (n,) [m]
    L : ndarray (3,) [m]
        Periods.
    overlap_tol : float
        Largest overlap left [m].
    width : float
        Mobile layer at each face [mean diameters].
    max_removed : int, optional
        Removals allowed (default 10 % of n): more raises ``ValueError``.
    maxiter : int
        L-BFGS iterations per relaxation.

    Returns
    -------
    dict
        ``centres`` (wrapped into ``[0, L)``), ``radius``, ``kept`` (indices into the input),
        ``mobile`` (how many spheres moved), ``removed``, ``max_overlap`` [m],
        ``displacement_max`` [m].
    """
    from scipy.optimize import minimize
    from scipy.spatial import cKDTree
    x0 = np.mod(np.asarray(centres, float), L)
    r = np.asarray(radius, float)
    L = np.asarray(L, float)
    n = len(r)
    d = 2.0 * float(r.mean())
    cut = 2.0 * float(r.max())
    face = np.any(np.minimum(x0, L - x0) < width * d, axis=1)
    alive = np.ones(n, bool)
    # mobile: the spheres of the overlaps above the tolerance, growing as the relaxation
    # makes new ones (within ``width`` of a face); the first set are the seams' overlaps
    near = np.zeros(n, bool)
    max_removed = int(0.1 * n) if max_removed is None else int(max_removed)
    x = x0.copy()

    def overlaps(pos, idx):
        pairs = cKDTree(np.mod(pos[idx], L), boxsize=L).query_pairs(cut, output_type="ndarray")
        pairs = idx[pairs] if len(pairs) else np.zeros((0, 2), int)
        dx = pos[pairs[:, 0]] - pos[pairs[:, 1]]
        dx -= L * np.round(dx / L)
        dist = np.linalg.norm(dx, axis=1)
        dl = r[pairs[:, 0]] + r[pairs[:, 1]] - dist
        m = dl > 0
        return pairs[m], dx[m], dist[m], dl[m]

    def excess(pos, idx):
        # only what exceeds the tolerance pushes: a contact at the bulk's own overlap is left as it is
        pairs, dx, dist, dl = overlaps(pos, idx)
        m = dl > overlap_tol
        return pairs[m], dx[m], dist[m], dl[m] - overlap_tol

    while True:
        idx = np.flatnonzero(alive)
        pairs, _, _, dl = overlaps(x, idx)
        over = np.zeros(n, bool)
        over[pairs[dl > overlap_tol].ravel()] = True
        near |= over & face
        mob = np.flatnonzero(alive & near)

        def energy(v):
            pos = x.copy()
            pos[mob] = v.reshape(-1, 3)
            pairs, dx, dist, dl = excess(pos, idx)
            g = np.zeros_like(pos)
            f = (dl / dist)[:, None] * dx
            np.add.at(g, pairs[:, 0], -f)
            np.add.at(g, pairs[:, 1], f)
            return 0.5 * float(np.sum(dl ** 2)) / d ** 2, g[mob].ravel() / d ** 2

        res = minimize(energy, x[mob].ravel(), jac=True, method="L-BFGS-B",
                       options=dict(maxiter=maxiter, gtol=1e-14, ftol=1e-16))
        x[mob] = res.x.reshape(-1, 3)
        pairs, _, _, dl = overlaps(x, idx)
        worst = float(dl.max()) if len(dl) else 0.0
        if worst <= overlap_tol:
            break
        if (~alive).sum() >= max_removed:
            raise ValueError(f"seam relaxation: {max_removed} spheres removed and an overlap of "
                             f"{worst / d:.3g} d is left (tolerance {overlap_tol / d:.3g} d)")
        s = np.zeros(n)
        np.add.at(s, pairs[:, 0], np.maximum(dl - overlap_tol, 0))
        np.add.at(s, pairs[:, 1], np.maximum(dl - overlap_tol, 0))
        s[~face] = 0.0                   # only seam spheres go
        grown = (s > 0) & ~near
        if grown.any():                  # new overlaps: their spheres join the mobile set first
            near |= grown
            continue
        alive[int(np.argmax(s))] = False
    kept = np.flatnonzero(alive)
    disp = x[kept] - x0[kept]
    disp -= L * np.round(disp / L)
    return dict(centres=np.mod(x[kept], L), radius=r[kept], kept=kept, mobile=int((near & alive).sum()),
                removed=int((~alive).sum()), max_overlap=worst,
                displacement_max=float(np.linalg.norm(disp, axis=1).max()))


def walled_state(path):
    """Centres [m], radii [m] and wall faces (3, 2) [m] of a walled checkpoint (``.yade.gz``)."""
    from yade_scripts import yadeenv
    yadeenv.import_yade()
    from yade import O
    from yade_scripts.boundary import Walls
    O.load(path)
    sph = [b for b in O.bodies if b.shape.__class__.__name__ == "Sphere"]
    c = np.array([tuple(b.state.pos) for b in sph])
    r = np.array([b.shape.radius for b in sph])
    return c, r, Walls.detect(O).faces(O)


def main(argv=None):
    from postprocess import measures as ms
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint", help="walled compressed state (compressed.yade.gz)")
    ap.add_argument("--margin", type=float, default=2.0, help="distance from the walls [mean diameters]")
    a = ap.parse_args(argv)
    c, r, f = walled_state(a.checkpoint)
    d = 2.0 * float(r.mean())
    w = ms.packing_summary(c, r, f[:, 0], f[:, 1], periodic=(False,) * 3, tol=1e-9 * d)
    print(f"walled: box/d = {np.round((f[:, 1] - f[:, 0]) / d, 2).tolist()}, phi_bulk = {w['phi_bulk']:.4f}, "
          f"k_bulk = {w['k_bulk']:.3f}, eps_bulk = {w['eps_bulk']:.4f} (n_bulk = {w['n_bulk']})")
    rm = bulk_cut(c, r, f, margin=a.margin)
    x0 = c[rm["kept"]]
    pairs, nrm = ms.contacts_from_geometry(x0, rm["radius"], x0.min(0) - d, x0.max(0) + d, periodic=(False,) * 3,
                                           tol=1e-9 * d)
    print(f"cut's own contacts (no seam): eps = {ms.fabric_eps(ms.fabric_tensor(nrm)):.4f}, "
          f"seam overlap tolerance {rm['overlap_tol'] / d:.2e} d")

    def show(name, x, rad, L, removed, moved):
        s = ms.packing_summary(x, rad, np.zeros(3), L, periodic=(True,) * 3, tol=1e-9 * d)
        phi = 4.0 / 3.0 * np.pi * float(np.sum(rad ** 3)) / float(np.prod(L))
        print(f"{name}: n = {len(rad)}, removed {removed}, moved > 0.05 d: {moved}, L/d = "
              f"{np.round(L / d, 2).tolist()}, phi = {phi:.4f}, k = {s['k']:.3f}, eps = {s['eps']:.4f}")

    show("remove", rm["centres"], rm["radius"], rm["edges"][:, 1], rm["removed"], 0)
    full = bulk_cut(c, r, f, margin=a.margin, overlap_tol=np.inf, scan=0.0)
    L = full["edges"][:, 1]
    h = relax_seams(full["centres"], full["radius"], L, rm["overlap_tol"], width=1.0)
    dx = h["centres"] - full["centres"][h["kept"]]
    dx -= L * np.round(dx / L)
    show("relax", h["centres"], h["radius"], L, h["removed"], int(np.sum(np.linalg.norm(dx, axis=1) > 0.05 * d)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
