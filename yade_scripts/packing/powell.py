"""Anisotropic packing by sequential geometric deposition (Powell 1980), Sec. III A of the paper.

Reading of the paper (La Ragione & Oger, PRE 86, 041309, Sec. III A), see ``docs/packings.md``:

* Spheres of mean diameter ``D`` (0.3 mm) with a "linear distribution of 5 %":
  diameters uniform in ``D·[1 − s, 1 + s]`` with ``s = 0.05`` (flat, i.e. "linear",
  cumulative distribution of half-width 5 %).
* Box periodic in x and y (square base of side ``L``), rigid floor at ``z = 0``, no
  ceiling. ``L = (N <V> / φ_guess)^{1/3}`` with ``φ_guess = 0.58`` so that the final
  packing is close to cubic.
* First layer: "touching spheres sitting on the bottom wall". It grows from two
  touching seed spheres; every later floor sphere rests on the floor and touches two
  floor spheres (floor + 2 supports), until no sphere fits on the floor. Those sites
  are at height ``z = r``, the lowest possible, so the lowest-first rule fills the
  floor first without a special case.
* Every other sphere rests on three already placed spheres: its centre is the upper
  point at contact distance from the three support centres, and it is stable under
  gravity (frictionless supports) iff the horizontal projection of its centre lies
  inside the triangle of the projections of the three support centres.
* "Its centre is inside a given layer close to the upper surface [...] the layer
  thickness is on the order 1/10 of the sphere radius": each new sphere goes to a site
  drawn at random (uniformly) among the candidate sites whose height (computed for the
  mean radius) lies within ``Δ = layer·R`` (default ``layer = 0.1``) of the lowest
  candidate site.

Algorithm (near-linear in N): a cell grid of the placed spheres (cell ≥ 4 r_max, x and y
periodic); a heap of candidate sites keyed by their height for the mean radius, plus
the "front" list of the sites within ``Δ`` of the lowest. Placing a sphere creates the
sites that use it as a support (vectorised over the pairs of its neighbours), already
filtered for stability and overlap; sites blocked by later spheres are discarded lazily
when drawn. The drawn sphere's own radius ``r`` is used to recompute the drawn site
exactly; a site that does not fit ``r`` but fits the smallest radius is kept for later
spheres. Where a sphere rests on its supports is :mod:`yade_scripts.packing.site_geometry`;
the file written is the packing product of :mod:`yade_scripts.packing.product`.

Command line::

    /usr/bin/python3 -m yade_scripts.packing.powell --n 16000 --seed 1 --out runs/packings/aniso-N16000-s1.h5
"""
from __future__ import annotations

import argparse
import heapq
import math
import sys
import time
from dataclasses import dataclass

import numpy as np

from postprocess.contract import measures as ms
from yade_scripts.packing.product import write_product
from yade_scripts.packing.site_geometry import (exact_floor, exact_triplet, minimum_image_xy, solve_floor_pair,
                                                solve_triplet)

#: paper values (Sec. III A)
D_MEAN = 0.3e-3          #: mean diameter [m]
SIZE_SPREAD = 0.05       #: half-width of the uniform diameter distribution (relative)
PHI_GUESS = 0.58         #: solid fraction used to size the box so that the packing is ~cubic
LAYER = 0.1              #: thickness of the deposition layer / mean radius
N_MIN = 200              #: smaller boxes are narrower than the 3 cells the neighbour grid needs
OVERLAP_TOL = 1e-9       #: allowed numerical overlap / mean diameter (supports touch exactly)

FLOOR = -1               #: support index of the floor


class _Grid:
    """Cell list of placed spheres: x, y periodic with period ``L``, z in ``[0, nz h)``.

    Cells hold at most ``cap`` sphere indices (numpy array ``members``), so that a
    query gathers the 3×3×3 block around a point in one fancy-indexing operation.
    """

    def __init__(self, L, h, z_max, cap=64):
        self.L = L
        self.n = max(1, int(L // h))          # cells per periodic axis, side L/n >= h
        self.hx = L / self.n
        self.hz = h
        self.nz = int(z_max // h) + 2
        self.cap = cap
        self.members = np.full((self.n, self.n, self.nz, cap), -1, dtype=np.int64)
        self.count = np.zeros((self.n, self.n, self.nz), dtype=np.int64)
        # neighbour cell offsets along x, y without duplicates when n < 3
        self._off = {w: [np.unique((i + np.arange(-w, w + 1)) % self.n) for i in range(self.n)]
                     for w in (1, 2)}

    def _cell(self, p):
        ix = int(p[0] // self.hx) % self.n
        iy = int(p[1] // self.hx) % self.n
        iz = min(max(int(p[2] // self.hz), 0), self.nz - 1)
        return ix, iy, iz

    def add(self, i, p):
        ix, iy, iz = self._cell(p)
        if iz >= self.nz - 2:               # grow upwards (the packing is taller than planned)
            extra = self.nz
            self.members = np.concatenate(
                [self.members, np.full((self.n, self.n, extra, self.cap), -1, np.int64)], axis=2)
            self.count = np.concatenate([self.count, np.zeros((self.n, self.n, extra), np.int64)], axis=2)
            self.nz += extra
        c = self.count[ix, iy, iz]
        if c >= self.cap:
            raise RuntimeError("cell capacity exceeded: spheres overlap (bug)")
        self.members[ix, iy, iz, c] = i
        self.count[ix, iy, iz] = c + 1

    def near(self, p, w=1):
        """Indices of the spheres in the (2w+1)³ cells around point ``p`` (a superset of
        those within ``w`` cell sizes of ``p``)."""
        ix, iy, iz = self._cell(p)
        zs = np.arange(max(iz - w, 0), min(iz + w + 1, self.nz))
        block = self.members[np.ix_(self._off[w][ix], self._off[w][iy], zs)].ravel()
        return block[block >= 0]


def check_args(n, seed, d_mean=D_MEAN, spread=SIZE_SPREAD, layer=LAYER, phi_guess=PHI_GUESS):
    """Raise ``ValueError`` naming the parameter and its allowed range."""
    if not isinstance(n, (int, np.integer)) or n < N_MIN:
        raise ValueError(f"n={n!r}: the number of spheres must be an integer >= {N_MIN}")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={seed!r}: must be an integer >= 0")
    if not (d_mean > 0):
        raise ValueError(f"d_mean={d_mean!r}: the mean diameter must be > 0 [m]")
    if not (0 <= spread < 0.5):
        raise ValueError(f"spread={spread!r}: the relative half-width must be in [0, 0.5)")
    if not (0 < layer <= 2):
        raise ValueError(f"layer={layer!r}: the layer thickness / mean radius must be in (0, 2]")
    if not (0.3 <= phi_guess <= 0.74):
        raise ValueError(f"phi_guess={phi_guess!r}: must be in [0.3, 0.74]")


TRIPLET = 0              #: site kind: resting on three spheres
FLOOR_PAIR = 1           #: site kind: resting on the floor and two spheres


@dataclass(eq=False)
class Site:
    """A candidate site: where a sphere would rest on its supports.

    ``eq=False``: sites are compared by identity (a site leaves the front as itself).
    """

    key: float           #: height of the centre for the mean radius [m] (heap key)
    order: int           #: creation counter, breaks ties between equal keys
    kind: int            #: :data:`TRIPLET` or :data:`FLOOR_PAIR`
    s0: int              #: first support: the sphere whose placement created the site
    s1: int              #: second support
    s2: int              #: third support (:data:`FLOOR` for a floor site)
    side: float          #: floor site: which of the two circle intersections (±1)
    r_lo: float = 0.0    #: lower bound of the radii the site may still take [m]
    r_hi: float = math.inf  #: upper bound (both narrowed when a drawn sphere does not fit)


class _Deposit:
    """State of one sequential deposition: placed spheres, their cell grid, candidate sites.

    Sites live in a heap of ``(key, order, site)`` keyed by height, apart from the
    "front": the sites within ``Δ`` of the lowest one, among which a new sphere's site
    is drawn.
    """

    def __init__(self, rad, L, R, spread, delta, tol):
        self.rad = rad
        self.L = L
        self.R = R
        self.r_min = R * (1 - spread)
        self.r_max = R * (1 + spread)
        self.delta = delta
        self.tol = tol
        self.samples = (R, self.r_min, self.r_max)   # radii at which sites are created and tested
        self.probe = (self.r_min, 0.5 * (self.r_min + R), R, 0.5 * (R + self.r_max), self.r_max)  # re-tested
        cut = 4 * self.r_max                 # r_m + r_j + 2 r_max: neighbours able to share a site
        # cells of side >= 2 r_max: overlap checks look one cell around, site searches two
        self.grid = _Grid(L, 2 * self.r_max * 1.0001, 1.5 * L + 4 * cut, cap=16)
        n = len(rad)
        self.pos = np.zeros((n, 3))
        self.sup = np.full((n, 3), -2, dtype=np.int64)
        self.heap = []                       # (key, order, site)
        self.front = []                      # sites with key <= zfront + delta
        self.zfront = math.inf
        self.counter = 0

    # -- the candidate sites ----------------------------------------------------------------
    def push(self, key, kind, s0, s1, s2, side):
        e = Site(key, self.counter, kind, s0, s1, s2, side)
        self.counter += 1
        if key <= self.zfront + self.delta:
            self.front.append(e)
            if key < self.zfront:
                self.zfront = key
                # sites that fell out of the (lowered) layer go back to the heap
                self._split_front(key + self.delta)
        else:
            heapq.heappush(self.heap, (key, e.order, e))

    def _split_front(self, top):
        """Keep in the front the sites with key <= ``top``; the others go back to the heap."""
        keep = []
        for f in self.front:
            if f.key <= top:
                keep.append(f)
            else:
                heapq.heappush(self.heap, (f.key, f.order, f))
        self.front = keep

    def _pop(self):
        """Move the lowest site of the heap to the front and return it."""
        f = heapq.heappop(self.heap)[2]
        self.front.append(f)
        return f

    def refill(self):
        """Restore the invariant: ``front`` holds exactly the sites within Δ of the lowest."""
        self.zfront = min((f.key for f in self.front), default=math.inf)
        if self.heap and self.heap[0][0] < self.zfront:
            self.zfront = self.heap[0][0]
        top = self.zfront + self.delta
        if any(f.key > top for f in self.front):
            self._split_front(top)
        while self.heap and self.heap[0][0] <= top:
            self._pop()

    def admissible(self, r):
        """The sites of the layer that may take radius ``r``; if none, the layer is widened
        upwards to the lowest site that may (and Δ above it)."""
        adm = [f for f in self.front if f.r_lo < r < f.r_hi]
        while not adm and self.heap:
            f = self._pop()
            if f.r_lo < r < f.r_hi:
                adm.append(f)
                while self.heap and self.heap[0][0] <= f.key + self.delta:
                    g = self._pop()
                    if g.r_lo < r < g.r_hi:
                        adm.append(g)
        return adm

    def drop(self, e):
        """Remove site ``e`` (placed or dead) from the front."""
        front = self.front
        for k, f in enumerate(front):
            if f is e:
                front[k] = front[-1]
                front.pop()
                break

    def narrow(self, e, r):
        """Record that radius ``r`` does not fit site ``e``; False if no radius is left.

        The admissible radii of a site are an interval: a small sphere falls through a
        wide triangle that holds a large one, a large one overlaps where a small one fits.
        Blocking only grows with time, so a radius that fails now fails for ever and the
        bounds stay valid.
        """
        okr = []
        for rr in self.probe:
            q = self.exact(e, rr)
            if q is not None and self.fits(q, rr):
                okr.append(rr)
        if not okr:
            return False
        if max(okr) < r:
            e.r_hi = min(e.r_hi, r)          # only smaller radii may fit
        elif min(okr) > r:
            e.r_lo = max(e.r_lo, r)          # only larger radii may fit (falls through)
        return True

    # -- geometry ---------------------------------------------------------------------------
    def place(self, m, p, supports):
        """Put sphere ``m`` at ``p`` (x, y wrapped into the box) and create its sites."""
        p = p.copy()
        p[:2] %= self.L
        self.pos[m] = p
        self.sup[m] = supports
        self.grid.add(m, p)
        self.new_sites(m)

    def new_sites(self, m):
        """Push the candidate sites that have sphere m as a support.

        A site is kept if it is stable and free for at least one of the sample radii
        ``r_min, R, r_max``: its admissible radii need not contain R (a small sphere
        fits a pocket where R overlaps a neighbour) nor be an interval. Its key is its
        height for R, or for the first admissible sample if R has no contact position.
        """
        pos, rad, r_max = self.pos, self.rad, self.r_max
        cand = self.grid.near(pos[m], 2)
        cand = cand[cand != m]
        if len(cand) == 0:
            return
        u = minimum_image_xy(pos[cand] - pos[m], self.L)
        dist = np.sqrt(np.einsum("ij,ij->i", u, u))
        ok = dist < rad[m] + rad[cand] + 2 * r_max
        cand, u = cand[ok], u[ok]
        if len(cand) == 0:
            return
        # floor + 2 supports (m, j): only if both can touch a sphere resting on the floor
        if pos[m, 2] < rad[m] + 2 * r_max:
            self._floor_sites(m, cand, u)
        if len(cand) >= 2:
            self._triplet_sites(m, cand, u)

    def _floor_sites(self, m, cand, u):
        """Sites on the floor and two spheres: m and a neighbour ``cand`` (at ``u`` from m)."""
        pos, rad, r_max = self.pos, self.rad, self.r_max
        zm = pos[m, 2]
        lowj = np.nonzero(pos[cand, 2] < rad[cand] + 2 * r_max)[0]
        if not len(lowj):
            return
        for side in (1.0, -1.0):
            good = np.zeros(len(lowj), bool)
            for rs in self.samples:
                pf, okf = solve_floor_pair(np.full(len(lowj), zm), u[lowj], rad[m],
                                           rad[cand[lowj]], rs, side)
                pf[:, 2] -= zm
                okf &= self._free(pf, rs, u, cand, m)
                good |= okf
            for q in np.nonzero(good)[0]:
                self.push(self.R, FLOOR_PAIR, m, int(cand[lowj[q]]), FLOOR, side)

    def _triplet_sites(self, m, cand, u):
        """Sites on three spheres: m and two of its neighbours ``cand`` (at ``u`` from m)."""
        rad, R = self.rad, self.R
        zm = self.pos[m, 2]
        ii, jj = np.triu_indices(len(cand), 1)
        bc = u[jj] - u[ii]
        close = np.einsum("ij,ij->i", bc, bc) < (rad[cand[ii]] + rad[cand[jj]] + 2 * self.r_max) ** 2
        ii, jj = ii[close], jj[close]
        if len(ii) == 0:
            return
        good = np.zeros(len(ii), bool)
        key = np.full(len(ii), np.nan)
        for rs in self.samples:                 # R first: it gives the key when it exists
            p, st = solve_triplet(u[ii], u[jj], rad[m], rad[cand[ii]], rad[cand[jj]], rs)
            st &= p[:, 2] + zm >= rs - self.tol      # not through the floor
            sel = np.nonzero(st)[0]
            if len(sel):
                st[sel] = self._free(p[sel], rs, u, cand, m)
            good |= st
            unset = np.isnan(key) & (st | (rs == R) & np.isfinite(p[:, 2]))
            key[unset] = zm + p[unset, 2]
        for q in np.nonzero(good)[0]:
            self.push(float(key[q]), TRIPLET, m, int(cand[ii[q]]), int(cand[jj[q]]), 0.0)

    def _free(self, p, r, u, cand, m):
        """Which positions ``p`` (relative to sphere m) of a radius-``r`` sphere overlap
        neither sphere m nor its neighbours ``cand`` (at relative positions ``u``)."""
        rad, tol = self.rad, self.tol
        d = p[:, None, :] - u[None, :, :]
        gap = np.sqrt(np.einsum("ijk,ijk->ij", d, d)) - (r + rad[cand])[None, :]
        gap_m = np.sqrt(np.einsum("ij,ij->i", p, p)) - (r + rad[m])
        return np.all(gap > -tol, axis=1) & (gap_m > -tol)

    def exact(self, e, r):
        """Exact centre (absolute, x-y unwrapped) of site ``e`` for radius ``r``, or None.

        Scalar twin of :func:`solve_triplet` / :func:`solve_floor_pair` (the tests check
        that they agree): one site per call, so plain floats are ~10× faster than numpy.
        """
        pos, rad, L = self.pos, self.rad, self.L
        s0, s1, s2 = e.s0, e.s1, e.s2
        ax, ay, az = pos[s0]
        ra = rad[s0]
        bx, by, bz = pos[s1, 0] - ax, pos[s1, 1] - ay, pos[s1, 2] - az
        bx -= L * round(bx / L)
        by -= L * round(by / L)
        if e.kind == TRIPLET:
            cx, cy, cz = pos[s2, 0] - ax, pos[s2, 1] - ay, pos[s2, 2] - az
            cx -= L * round(cx / L)
            cy -= L * round(cy / L)
            return exact_triplet(ax, ay, az, bx, by, bz, cx, cy, cz, ra, rad[s1], rad[s2], r, self.tol)
        return exact_floor(ax, ay, az, bx, by, bz, ra, rad[s1], r, e.side)

    def fits(self, p, r):
        """Whether a radius-``r`` sphere at ``p`` overlaps no placed sphere."""
        near = self.grid.near(p, 1)
        if len(near) == 0:
            return True
        d = self.pos[near] - p
        d[:, :2] -= self.L * np.round(d[:, :2] / self.L)
        s = r + self.rad[near]
        return bool(np.all(np.einsum("ij,ij->i", d, d) > (s - self.tol) ** 2))

    # -- deposition -------------------------------------------------------------------------
    def seed_pair(self, rng):
        """The first two spheres: touching seeds on the floor."""
        rad, L = self.rad, self.L
        p0 = np.array([rng.uniform(0, L), rng.uniform(0, L), rad[0]])
        self.place(0, p0, (-2, -2, FLOOR))
        ang = rng.uniform(0, 2 * math.pi)
        h = math.sqrt((rad[0] + rad[1]) ** 2 - (rad[0] - rad[1]) ** 2)
        p1 = np.array([p0[0] + h * math.cos(ang), p0[1] + h * math.sin(ang), rad[1]])
        self.place(1, p1, (0, -2, FLOOR))

    def deposit(self, m, rng):
        """Place sphere ``m`` at a site drawn uniformly among the lowest admissible ones."""
        r = self.rad[m]
        while True:
            self.refill()
            adm = self.admissible(r)
            if not adm:
                raise RuntimeError(f"no candidate site left after {m} spheres (box too small?)")
            z_adm = min(f.key for f in adm)
            adm = [f for f in adm if f.key <= z_adm + self.delta]
            e = adm[int(rng.integers(len(adm)))]
            p = self.exact(e, r)
            ok = p is not None and self.fits(p, r)
            if not ok and self.narrow(e, r):
                continue                     # the site stays for other radii
            self.drop(e)
            if ok:
                break
        self.place(m, np.array(p), (e.s0, e.s1, e.s2))


def generate(n, seed, d_mean=D_MEAN, spread=SIZE_SPREAD, layer=LAYER, phi_guess=PHI_GUESS,
             return_supports=False):
    """Deposit ``n`` spheres sequentially (Powell 1980) in an x-y periodic box on a floor.

    Parameters
    ----------
    n : int
        Number of spheres (>= :data:`N_MIN`).
    seed : int
        Seed of ``numpy.random.default_rng`` (>= 0); a seed gives one packing.
    d_mean : float
        Mean diameter [m].
    spread : float
        Relative half-width of the uniform diameter distribution.
    layer : float
        Thickness of the deposition layer in mean radii.
    phi_guess : float
        Solid fraction used to size the square base so that the packing is ~cubic.
    return_supports : bool
        Also return the supports of every sphere.

    Returns
    -------
    centres : ndarray (n, 3)
        Sphere centres [m], x and y in ``[0, L)``, z > 0.
    radius : ndarray (n,)
        Radii [m].
    lo, hi : ndarray (3,)
        Box: ``lo = (0, 0, 0)``, ``hi = (L, L, max(z + r))`` [m]; periodic in x, y.
    supports : ndarray (n, 3) int, only with ``return_supports``
        Indices of the supporting spheres in placement order (:data:`FLOOR` = −1
        for the floor, −2 for none: the first seed).
    """
    check_args(n, seed, d_mean, spread, layer, phi_guess)
    rng = np.random.default_rng(seed)
    R = 0.5 * d_mean
    rad = R * rng.uniform(1 - spread, 1 + spread, size=n)
    # r³ by the C library's pow, one radius at a time: numpy's own loop for ** 3 depends on the
    # CPU (AVX-512 or not) in the last bit, which a settling's chaos turns into another state
    v_mean = 4.0 / 3.0 * math.pi * np.mean([math.pow(r, 3) for r in rad])
    L = (n * v_mean / phi_guess) ** (1.0 / 3.0)
    dep = _Deposit(rad, L, R, spread, delta=layer * R, tol=OVERLAP_TOL * d_mean)
    dep.seed_pair(rng)
    for m in range(2, n):
        dep.deposit(m, rng)
    pos = dep.pos
    hi = np.array([L, L, float(np.max(pos[:, 2] + rad))])
    lo = np.zeros(3)
    if return_supports:
        return pos, rad, lo, hi, dep.sup
    return pos, rad, lo, hi


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.packing.powell", description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=16000, help=f"number of spheres (>= {N_MIN})")
    ap.add_argument("--seed", type=int, default=1, help="random seed (>= 0)")
    ap.add_argument("--out", required=True, help="output product (.h5)")
    ap.add_argument("--d-mean", type=float, default=D_MEAN, help="mean diameter [m] (default 3e-4)")
    ap.add_argument("--spread", type=float, default=SIZE_SPREAD, help="relative half-width of diameters")
    ap.add_argument("--layer", type=float, default=LAYER, help="deposition layer / mean radius")
    ap.add_argument("--tol", type=float, default=None, help="contact gap tolerance / mean diameter")
    a = ap.parse_args(argv)
    tol = ms.CONTACT_TOL if a.tol is None else a.tol
    try:
        check_args(a.n, a.seed, a.d_mean, a.spread, a.layer)
        if not a.out.endswith(".h5"):
            raise ValueError(f"out={a.out!r}: the product must end in .h5")
        if not (0 <= tol < 0.5):
            raise ValueError(f"tol={tol!r}: the contact tolerance must be in [0, 0.5)")
    except ValueError as e:
        ap.error(str(e))
    t0 = time.process_time()
    w0 = time.perf_counter()
    centres, radius, lo, hi = generate(a.n, a.seed, a.d_mean, a.spread, a.layer)
    cpu = time.process_time() - t0
    wall = time.perf_counter() - w0
    periodic = (True, True, False)
    summ = ms.packing_summary(centres, radius, lo, hi, periodic=periodic, tol=tol)
    summ.update(generation_time_s=wall, generation_cpu_s=cpu)
    prm = dict(algorithm="powell-sequential-deposition", N=a.n, D_mean=a.d_mean, size_spread=a.spread,
               size_distribution="diameter uniform in D_mean*[1-size_spread, 1+size_spread]",
               seed=a.seed, layer=a.layer, phi_guess=PHI_GUESS, tolerance=tol,
               overlap_tol=OVERLAP_TOL, L=float(hi[0]))
    write_product(a.out, centres, radius, lo, hi, periodic, prm, summ)
    print(f"powell: N={a.n} seed={a.seed} L={hi[0]*1e3:.3f} mm H={hi[2]*1e3:.3f} mm "
          f"time={wall:.1f} s  phi_bulk={summ['phi_bulk']:.4f} k={summ['k']:.3f} "
          f"eps={summ['eps']:.4f} -> {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
