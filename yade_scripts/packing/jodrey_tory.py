"""Isotropic packing by the Jodrey–Tory algorithm in a triply periodic cube, Sec. III B of the paper.

Reading (see ``docs/packings.md``): the classic Jodrey–Tory scheme (Jodrey & Tory,
Powder Technol. 30, 111 (1981); Phys. Rev. A 32, 2347 (1985)) with two diameters:

* every sphere i has a fixed relative size ``σ_i`` (diameters uniform in
  ``D·[1 − s, 1 + s]``, the same reading of the paper's "linear distribution of 5 %"
  as the anisotropic packing); the packing is scaled by an *outer* factor ``s_out``
  (the sizes the spheres are pushed apart to) and an *inner* factor
  ``s_in = min_ij d_ij / (σ_i + σ_j)`` (the largest sizes without any overlap);
* each step moves every pair that overlaps at ``s_out`` apart along its line of
  centres, each sphere by half the overlap (the paper's "centers are moved apart
  according to the opposite direction of the overlaps in order to be just in
  contact"), all pairs at once (Jacobi, relaxation factor ``α``), plus a fraction
  ``β`` of its previous move (heavy-ball acceleration: the sum of moves is what the
  relaxation converges to, it only gets there in fewer steps; ``β = 0`` is the plain
  rule and needs ~5× more steps for the same φ);
* the outer scale contracts towards the inner one, ``s_out ← s_out − (s_out − s_in)/τ``
  (Jodrey–Tory's contraction; τ sets how slowly — slower is denser);
* it stops when the inner solid fraction reaches the target φ (default 0.64), when
  ``s_out − s_in < gap_tol · s_in`` (jammed), or after ``max_steps`` steps. The
  result is the packing at the inner scale: no overlap at all.

The paper's text (grow seeds, remove all overlaps, grow again) is the same method with
the inner/outer pair replaced by "grow / relax until no overlap": both push centres
apart along the overlap directions; the contraction is what lets a finite number of
steps reach φ ≈ 0.64.

Lengths are then rescaled so that the mean diameter is ``D``, and the periodic images
are unwrapped into one cube (centres in the periodic cell) inside walls that just
touch the outermost spheres: the box solid fraction drops below the periodic one, as
the paper notes.

Neighbour search: a Verlet list of the pairs closer than their own outer contact
distance plus a skin (cKDTree with periodic ``boxsize``), rebuilt when a sphere has
moved (Euclidean norm) more than half the skin. The skin adapts to the motion: wide
(0.15 of the largest diameter) while the spheres move a lot early on, down to 0.005 of
it once they barely move, so that late steps carry ~3.2 pairs per sphere instead of
~5.3. A step is then two sparse products with the pair–sphere incidence matrix
(branch vectors ``B^T x``, displacement sums ``B m``), O(N) and without ``np.add.at``
or per-component ``bincount`` passes.

Command line::

    /usr/bin/python3 -m yade_scripts.packing.jodrey_tory --n 16000 --seed 1 --out runs/packings/iso-N16000-s1.h5
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from postprocess.contract import measures as ms
from yade_scripts.packing.product import write_product

D_MEAN = 0.3e-3        #: mean diameter [m]
SIZE_SPREAD = 0.05     #: half-width of the uniform diameter distribution (relative)
PHI_TARGET = 0.64      #: target solid fraction of the periodic packing (paper: "close to 0.64")
PHI_START = 0.70       #: nominal solid fraction of the initial outer diameters
TAU = 3000.0           #: contraction time of the outer diameter [steps]
ALPHA = 1.0            #: relaxation factor of the Jacobi overlap removal
BETA = 0.8             #: heavy-ball memory of the previous displacement (0: plain JT moves)
GAP_TOL = 1e-5         #: stop when (s_out − s_in)/s_in < GAP_TOL (jammed)
MAX_STEPS = 20000      #: step limit
SKIN_MAX = 0.15        #: widest Verlet skin / largest (outer) diameter
SKIN_MIN = 0.005       #: narrowest Verlet skin / largest (outer) diameter
LIST_LIFE = 100        #: steps a Verlet list should last; sets the skin from the recent motion
LIST_CHECK = 50        #: every so many steps of a list's life, narrow the skin if the motion allows
#: contact tolerance for Jodrey–Tory packings / mean diameter (docs/packings.md): the
#: contacts of the final state are the pairs that overlap at the outer diameter, gaps
#: below (s_out/s_in − 1) D ≈ 4e-4 D at φ = 0.64; the next gaps are ≳ 1e-3 D
TOL_JT = 1e-3
N_MIN = 50             #: the periodic cube must be several diameters wide


def check_args(n, seed, d_mean=D_MEAN, spread=SIZE_SPREAD, phi_target=PHI_TARGET, max_steps=MAX_STEPS,
               tau=TAU, alpha=ALPHA, beta=BETA):
    """Raise ``ValueError`` naming the parameter and its allowed range."""
    if not isinstance(n, (int, np.integer)) or n < N_MIN:
        raise ValueError(f"n={n!r}: the number of spheres must be an integer >= {N_MIN}")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={seed!r}: must be an integer >= 0")
    if not (d_mean > 0):
        raise ValueError(f"d_mean={d_mean!r}: the mean diameter must be > 0 [m]")
    if not (0 <= spread < 0.5):
        raise ValueError(f"spread={spread!r}: the relative half-width must be in [0, 0.5)")
    if not (0.05 <= phi_target <= 0.70):
        raise ValueError(f"phi_target={phi_target!r}: must be in [0.05, 0.70] (random packings jam below ~0.66)")
    if not (isinstance(max_steps, (int, np.integer)) and max_steps >= 1):
        raise ValueError(f"max_steps={max_steps!r}: must be an integer >= 1")
    if not (tau >= 1):
        raise ValueError(f"tau={tau!r}: the contraction time must be >= 1 step")
    if not (0 <= beta < 1):
        raise ValueError(f"beta={beta!r}: the momentum factor must be in [0, 1)")
    if not (0 < alpha <= 1):
        raise ValueError(f"alpha={alpha!r}: the relaxation factor must be in (0, 1]")


def generate(n, seed, d_mean=D_MEAN, spread=SIZE_SPREAD, phi_target=PHI_TARGET, max_steps=MAX_STEPS,
             tau=TAU, alpha=ALPHA, phi_start=PHI_START, gap_tol=GAP_TOL, time_limit=None, log=None,
             beta=BETA):
    """Jodrey–Tory packing of ``n`` spheres in a triply periodic cube.

    Parameters
    ----------
    n : int
        Number of spheres.
    seed : int
        Seed of ``numpy.random.default_rng``.
    d_mean : float
        Mean diameter of the result [m].
    spread : float
        Relative half-width of the uniform diameter distribution.
    phi_target : float
        Stop when the (non-overlapping) periodic solid fraction reaches it.
    max_steps : int
        Step limit.
    tau : float
        Contraction time of the outer diameter [steps].
    alpha : float
        Under-relaxation of the simultaneous overlap removal.
    phi_start : float
        Nominal solid fraction of the initial outer diameters.
    gap_tol : float
        Jamming criterion on (s_out − s_in)/s_in.
    time_limit : float, optional
        Wall-clock limit [s]; stop (with the inner packing) when exceeded.
    log : callable, optional
        Called as ``log(step, phi_in, phi_out)`` every 200 steps.
    beta : float
        Heavy-ball memory of the previous displacement (0 ≤ β < 1).

    Returns
    -------
    centres : ndarray (n, 3)
        Centres in the periodic cell ``[0, L)³`` [m].
    radius : ndarray (n,)
        Radii [m] (mean diameter ``d_mean``).
    L : float
        Side of the periodic cell [m].
    info : dict
        ``steps``, ``phi`` (periodic), ``stop`` (reason), ``gap`` ((s_out − s_in)/s_in),
        ``time_s`` (wall clock), ``list_builds`` (Verlet list builds).
    """
    check_args(n, seed, d_mean, spread, phi_target, max_steps, tau, alpha, beta)
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    sig = 0.5 * rng.uniform(1 - spread, 1 + spread, size=n)       # radii at scale 1, mean diam ~1
    sig /= 2 * sig.mean()                                        # exactly unit mean diameter
    # solid volume at scale 1, σ³ by the C library's pow: numpy's ** 3 depends on the CPU
    # (AVX-512 or not) in the last bit (as in yade_scripts/packing/powell.py)
    vol1 = 4.0 / 3.0 * math.pi * np.sum([math.pow(v, 3) for v in sig])
    L = 1.0                                                      # work in a unit cube
    x = rng.uniform(0, L, size=(n, 3))
    s_out = _scale_at(phi_start, vol1, L)
    nb = _Neighbours(sig, L, s_out)
    knobs = _Knobs(max_steps, tau, alpha, beta, gap_tol, time_limit, t0,
                   _scale_at(0.74, vol1, L), _scale_at(phi_target, vol1, L))
    x, s_in, s_out, step, stop = _contract(x, nb, s_out, knobs, log, vol1, L)
    x = np.mod(x, L)
    x[x >= L] = 0.0
    # rescale: the inner packing (no overlap) with mean diameter d_mean
    scale = d_mean / (2 * sig.mean() * s_in)                   # physical length per unit length
    radius = sig * s_in * scale
    info = dict(steps=step, phi=float(_phi_at(s_in, vol1, L)), stop=stop, gap=float((s_out - s_in) / s_in),
                time_s=time.perf_counter() - t0, list_builds=nb.builds)
    return x * scale, radius, L * scale, info


def _scale_at(phi, vol1, L):
    """The scale at which spheres of solid volume ``vol1`` (at scale 1) fill ``phi`` of the cell ``L³``."""
    return (phi * L ** 3 / vol1) ** (1.0 / 3.0)


def _phi_at(s, vol1, L):
    """Solid fraction of the cell ``L³`` at scale ``s`` (inverse of :func:`_scale_at`)."""
    return vol1 * s ** 3 / L ** 3


@dataclass(frozen=True)
class _Knobs:
    """What drives and stops the contraction of :func:`_contract` (see :func:`generate`)."""

    max_steps: int
    tau: float
    alpha: float
    beta: float
    gap_tol: float
    time_limit: float | None
    t0: float                #: ``time.perf_counter()`` at the start (for ``time_limit``)
    s_max: float             #: inner scale when no pair is listed (φ = 0.74)
    s_target: float          #: inner scale of ``phi_target``


def _contract(x, nb, s_out, knobs, log, vol1, L):
    """The Jodrey–Tory steps: push overlapping pairs apart, contract the outer scale.

    Parameters
    ----------
    x : ndarray (n, 3)
        Initial centres (moved in place).
    nb : _Neighbours
        The Verlet list of the pairs.
    s_out : float
        Initial outer scale.
    knobs : _Knobs
    log : callable or None
        ``log(step, phi_in, phi_out)`` every 200 steps.
    vol1, L : float
        Solid volume at scale 1 and the cell's side (for the logged φ).

    Returns
    -------
    x : ndarray (n, 3)
        Final centres (not wrapped into the cell).
    s_in, s_out : float
        Final inner and outer scales.
    step : int
        Steps made.
    stop : str
        ``phi_target``, ``jammed``, ``time_limit`` or ``max_steps``.
    """
    v = np.zeros_like(x)
    s_in = 0.0
    stop = "max_steps"
    step = 0
    for step in range(1, knobs.max_steps + 1):
        if nb.stale(x, step, s_out):
            x = nb.build(x, step, s_out)
        d, dist, s_in = nb.inner_scale(x, knobs.s_max)
        reason = _stop_reason(s_in, s_out, knobs)
        if reason is not None:
            stop = reason
            break
        dx = nb.moves(d, dist, s_out, knobs.alpha)
        if knobs.beta:
            dx += knobs.beta * v                  # heavy-ball memory of the last move
        v = dx
        x += dx
        # Jodrey–Tory contraction of the outer diameter towards the inner one
        s_out = max(s_in, s_out - (s_out - s_in) / knobs.tau)
        if log is not None and step % 200 == 0:
            log(step, _phi_at(s_in, vol1, L), _phi_at(s_out, vol1, L))
    return x, s_in, s_out, step, stop


def _stop_reason(s_in, s_out, knobs):
    """Why the contraction stops before this step's move (None: it goes on)."""
    if s_in >= knobs.s_target:
        return "phi_target"
    if s_out - s_in < knobs.gap_tol * s_in:
        return "jammed"
    if knobs.time_limit is not None and time.perf_counter() - knobs.t0 > knobs.time_limit:
        return "time_limit"
    return None


class _Neighbours:
    """Verlet list of the pairs that may overlap, with a skin that adapts to the motion.

    Parameters
    ----------
    sig : ndarray (n,)
        Radii at scale 1.
    L : float
        Side of the periodic cell.
    s_out : float
        Initial outer scale (sets the initial, widest skin).
    """

    def __init__(self, sig, L, s_out):
        self.sig = sig
        self.L = L
        self.dmax = 2 * sig.max()                                # largest diameter at scale 1
        self.skin = SKIN_MAX * self.dmax * s_out                 # Verlet skin [scaled length]
        self.built = None                                        # step of the last list build
        self.builds = 0
        self.moved = 0.0                                         # largest move since the build

    def stale(self, x, step, s_out):
        """Whether the list must be rebuilt before ``step`` (then with a new skin)."""
        if self.built is None:
            return True
        dd = x - self.x_ref
        self.moved = math.sqrt(float(np.max(np.einsum("ij,ij->i", dd, dd))))
        age = step - self.built
        # skin the recent motion needs for the list to last LIST_LIFE steps
        want = min(SKIN_MAX * self.dmax * s_out,
                   max(SKIN_MIN * self.dmax * s_out, 2 * self.moved / age * LIST_LIFE))
        # a pair not listed may now overlap, or the list is much wider than the motion
        if 2 * self.moved > self.skin or (age % LIST_CHECK == 0 and want < 0.5 * self.skin):
            self.skin = want
            return True
        return False

    def build(self, x, step, s_out):
        """Rebuild the list at scale ``s_out``; returns ``x`` wrapped into the cell."""
        # x is never wrapped between builds: each listed pair carries its image shift
        x = np.mod(x, self.L)
        x[x >= self.L] = 0.0
        self.s_list = s_out
        _, _, self.shift, self.ssum, self.BT, self.B = _verlet_list(x, self.sig, self.L, s_out, self.skin)
        self.inv_ssum = 1.0 / self.ssum
        self.x_ref = x.copy()
        self.built, self.moved = step, 0.0
        self.builds += 1
        return x

    def inner_scale(self, x, s_max):
        """Branch vectors ``d`` and lengths ``dist`` of the listed pairs, and the inner scale
        ``s_in`` (``s_max`` if no pair is listed)."""
        d = self.BT @ x                           # branch vectors x_j − x_i of the listed pairs
        d += self.shift
        dist = np.sqrt(np.einsum("ij,ij->i", d, d))
        ratio = dist * self.inv_ssum
        s_in = float(ratio.min()) if len(ratio) else s_max
        # an unlisted pair was farther than s_list (σ_i + σ_j) + skin at the build and each of
        # its spheres has moved at most `moved` since
        return d, dist, min(s_in, self.s_list + (self.skin - 2 * self.moved) / self.dmax)

    def moves(self, d, dist, s_out, alpha):
        """Jacobi overlap removal: the displacement of every sphere (``d`` is overwritten).

        Each sphere of a pair overlapping at ``s_out`` moves half the overlap away from the
        other: move_ij = w_ij (x_j − x_i), w = α/2 (s_out (σ_i + σ_j) − dist)/dist, 0 if no
        overlap; the moves are summed over the pairs of each sphere, signed.
        """
        w = s_out * self.ssum
        w /= dist
        w -= 1.0
        np.maximum(w, 0.0, out=w)
        w *= 0.5 * alpha
        d *= w[:, None]
        return self.B @ d


def _verlet_list(x, sig, L, s, skin):
    """Pairs that may overlap at scale ``s`` before a sphere moves more than ``skin/2``.

    Parameters
    ----------
    x : ndarray (n, 3)
        Centres in the periodic cell ``[0, L)³``.
    sig : ndarray (n,)
        Radii at scale 1.
    L : float
        Side of the periodic cell.
    s : float
        Current outer scale.
    skin : float
        Verlet skin [scaled length].

    Returns
    -------
    i, j : ndarray (m,)
        The pairs (i < j) with ``|x_j − x_i| < s (σ_i + σ_j) + skin`` (minimum image).
    shift : ndarray (m, 3)
        Periodic image shift: ``x_j − x_i + shift`` is the minimum-image branch vector.
    ssum : ndarray (m,)
        ``σ_i + σ_j``.
    BT, B : scipy.sparse.csr_matrix
        Pair–sphere incidence (``BT`` is m × n with +1 at j and −1 at i, ``B`` its transpose):
        ``BT @ x`` are the branch vectors and ``B @ m`` sums the pair moves ``m_ij`` onto the
        spheres (+ on j, − on i), in a fixed order (deterministic).
    """
    n = len(x)
    tree = cKDTree(x, boxsize=L)
    # one radius for the tree (the largest pair), then each pair's own contact distance: with a
    # 5 % size spread this drops ~1/5 of the candidates
    pairs = tree.query_pairs(2 * sig.max() * s + skin, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    d = x[j] - x[i]
    shift = -L * np.round(d / L)
    d += shift
    ssum = sig[i] + sig[j]
    keep = np.einsum("ij,ij->i", d, d) < (s * ssum + skin) ** 2
    i, j, shift, ssum = i[keep], j[keep], shift[keep], ssum[keep]
    m = len(i)
    BT = sp.csr_matrix((np.tile([1.0, -1.0], m), np.column_stack([j, i]).ravel(), np.arange(0, 2 * m + 1, 2)),
                       shape=(m, n))
    return i, j, shift, ssum, BT, BT.T.tocsr()


def unwrap_to_walls(centres, radius, L):
    """Cube of walls just touching the outermost spheres of the periodic cell.

    Centres are taken in ``[0, L)³`` (each sphere once, not its images); the walls are
    at ``min(x − r)`` and ``max(x + r)`` on each axis.

    Returns
    -------
    lo, hi : ndarray (3,) [m]
    """
    c = np.asarray(centres, float)
    r = np.asarray(radius, float)
    return np.min(c - r[:, None], axis=0), np.max(c + r[:, None], axis=0)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.packing.jodrey_tory", description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=16000, help=f"number of spheres (>= {N_MIN})")
    ap.add_argument("--seed", type=int, default=1, help="random seed (>= 0)")
    ap.add_argument("--out", required=True, help="output product (.h5)")
    ap.add_argument("--phi", type=float, default=PHI_TARGET, help="target periodic solid fraction")
    ap.add_argument("--max-steps", type=int, default=MAX_STEPS, help="step limit")
    ap.add_argument("--tau", type=float, default=TAU, help="contraction time of the outer diameter [steps]")
    ap.add_argument("--d-mean", type=float, default=D_MEAN, help="mean diameter [m]")
    ap.add_argument("--spread", type=float, default=SIZE_SPREAD, help="relative half-width of diameters")
    ap.add_argument("--time-limit", type=float, default=None, help="wall-clock limit [s]")
    ap.add_argument("--tol", type=float, default=None, help="contact gap tolerance / mean diameter")
    a = ap.parse_args(argv)
    tol = TOL_JT if a.tol is None else a.tol
    try:
        check_args(a.n, a.seed, a.d_mean, a.spread, a.phi, a.max_steps, a.tau)
        if not a.out.endswith(".h5"):
            raise ValueError(f"out={a.out!r}: the product must end in .h5")
        if not (0 <= tol < 0.5):
            raise ValueError(f"tol={tol!r}: the contact tolerance must be in [0, 0.5)")
        if a.time_limit is not None and a.time_limit <= 0:
            raise ValueError(f"time_limit={a.time_limit!r}: must be > 0 [s]")
    except ValueError as e:
        ap.error(str(e))
    t0 = time.process_time()
    centres, radius, L, info = generate(a.n, a.seed, a.d_mean, a.spread, a.phi, a.max_steps, a.tau,
                                        time_limit=a.time_limit)
    cpu = time.process_time() - t0
    lo, hi = unwrap_to_walls(centres, radius, L)
    summ = ms.packing_summary(centres, radius, lo, hi, periodic=(False, False, False), tol=tol)
    per = ms.packing_summary(centres, radius, np.zeros(3), np.full(3, L), periodic=(True, True, True), tol=tol)
    for k in ("phi_box", "k", "k_nonrattler", "eps", "n_contacts", "rattler_fraction"):
        summ["periodic_" + k] = per[k]
    summ.update(generation_time_s=info["time_s"], generation_cpu_s=cpu, steps=info["steps"],
                stop=info["stop"], gap=info["gap"])
    prm = dict(algorithm="jodrey-tory-inner-outer", N=a.n, D_mean=a.d_mean, size_spread=a.spread,
               size_distribution="diameter uniform in D_mean*[1-size_spread, 1+size_spread]",
               seed=a.seed, phi_target=a.phi, max_steps=a.max_steps, tau=a.tau, alpha=ALPHA, beta=BETA,
               phi_start=PHI_START, gap_tol=GAP_TOL, tolerance=tol, L_periodic=L,
               time_limit="None" if a.time_limit is None else a.time_limit)
    write_product(a.out, centres, radius, lo, hi, (False, False, False), prm, summ)
    print(f"jodrey_tory: N={a.n} seed={a.seed} steps={info['steps']} ({info['stop']}) "
          f"time={info['time_s']:.1f} s  phi_periodic={per['phi_box']:.4f} phi_box={summ['phi_box']:.4f} "
          f"k={summ['k']:.3f} k_periodic={per['k']:.3f} eps={summ['eps']:.4f} -> {a.out}")
    return 0

if __name__ == "__main__":
    sys.exit(main())
