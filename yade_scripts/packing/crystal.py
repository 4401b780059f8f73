"""Cubic crystals of equal spheres between six walls: a packing product whose answer is known.

A block of ``cells`` × ``cells`` × ``cells`` cubic unit cells (simple, body-centred or
face-centred cubic), every lattice site of the block occupied (corners, edges and faces
included), its cube axes along x, y, z (z = the loading axis of the triaxial stage, a
``[001]`` direction of the crystal). Nearest neighbours are ``D (1 + gap)`` apart
(``gap = 0``: touching), so the lattice constant is

* sc:  ``a = D (1 + gap)``,          6 neighbours along ⟨100⟩;
* bcc: ``a = 2 D (1 + gap)/√3``,     8 neighbours along ⟨111⟩;
* fcc: ``a = √2 D (1 + gap)``,      12 neighbours along ⟨110⟩.

The product's box edges are the walls' faces: tangent to the outermost spheres, moved out by
``gap · D / 2`` (half a sphere–sphere gap), on every axis, none periodic — so
:func:`yade_scripts.scene.assemble.wall_faces` puts the walls exactly there and the triaxial stage
sees the lattice as it is. The fcc block of ``cells = 3`` has
``(n+1)³ + 3 n² (n+1) = 172`` spheres, box edge ``(3√2 + 1) D = 5.24 D``, φ = 0.625.

Why a crystal: for fcc loaded along a cube axis with the spheres' rotations blocked,
the peak stress ratio is a closed form of μ alone (Thornton 1979; derived in docs/own-packing.md,
"A crystal check"), σ_zz/σ_lat = 2 (1 + μ)/(1 − μ) — a test of the whole confine-and-shear
path against a number that does not come from this code.

Command line (``make crystal LATTICE=fcc CELLS=3``)::

    /usr/bin/python3 -m yade_scripts.packing.crystal --lattice fcc --cells 3 --out runs/packings/crystal-fcc-c3.h5
"""
from __future__ import annotations

import argparse
import itertools
import math
import sys

import numpy as np

from postprocess.contract import measures as ms
from yade_scripts.packing.product import write_product

D_DEFAULT = 0.3e-3     #: sphere diameter [m], the glass beads' mean diameter of the other packings
#: lattice -> (lattice constant / nearest-neighbour distance, basis in units of a)
LATTICES = {
    "sc": (1.0, ((0.0, 0.0, 0.0),)),
    "bcc": (2.0 / math.sqrt(3.0), ((0.0, 0.0, 0.0), (0.5, 0.5, 0.5))),
    "fcc": (math.sqrt(2.0), ((0.0, 0.0, 0.0), (0.5, 0.5, 0.0), (0.5, 0.0, 0.5), (0.0, 0.5, 0.5))),
}
CELLS_RANGE = (1, 20)  #: unit cells per edge (20 fcc cells: 37 241 spheres)
GAP_RANGE = (0.0, 1e-2)  #: relative sphere–sphere gap: a crystal, not a gas


def check_args(lattice, cells, d=D_DEFAULT, gap=0.0):
    """Raise ``ValueError`` naming the parameter (as make spells it) and its allowed range."""
    if lattice not in LATTICES:
        raise ValueError(f"LATTICE={lattice!r} is unknown; allowed: {', '.join(LATTICES)}")
    lo, hi = CELLS_RANGE
    if not isinstance(cells, (int, np.integer)) or not lo <= cells <= hi:
        raise ValueError(f"CELLS={cells!r}: unit cells per edge must be an integer in [{lo}, {hi}]")
    if not (math.isfinite(d) and d > 0):
        raise ValueError(f"D={d!r}: the sphere diameter must be > 0 [m]")
    lo, hi = GAP_RANGE
    if not (math.isfinite(gap) and lo <= gap <= hi):
        raise ValueError(f"GAP={gap!r}: the relative sphere-sphere gap must be in [{lo:g}, {hi:g}]")


def lattice_constant(lattice, d=D_DEFAULT, gap=0.0):
    """Cube edge ``a`` of the unit cell [m] for nearest neighbours ``d (1 + gap)`` apart."""
    return LATTICES[lattice][0] * d * (1.0 + gap)


def sites(lattice, cells):
    """Lattice sites of a ``cells³`` block, boundary sites included, in units of ``a``.

    Returns
    -------
    ndarray (n, 3)
        Sorted by (z, y, x), every coordinate in ``[0, cells]``.
    """
    basis = np.array(LATTICES[lattice][1])
    ijk = np.array(list(itertools.product(range(cells + 1), repeat=3)), float)
    pts = (ijk[:, None, :] + basis[None, :, :]).reshape(-1, 3)
    keep = np.all(pts <= cells + 1e-9, axis=1)
    pts = pts[keep]
    return pts[np.lexsort((pts[:, 0], pts[:, 1], pts[:, 2]))]


def generate(lattice="fcc", cells=3, d=D_DEFAULT, gap=0.0):
    """Centres, radii and wall faces of a crystal block (see the module docstring).

    Parameters
    ----------
    lattice : {"sc", "bcc", "fcc"}
    cells : int
        Unit cells per edge.
    d : float
        Sphere diameter [m].
    gap : float
        Sphere–sphere gap of nearest neighbours / ``d`` (0: touching).

    Returns
    -------
    centres : ndarray (n, 3) [m]
    radius : ndarray (n,) [m]
    lo, hi : ndarray (3,) [m]
        Wall faces: tangent to the outer spheres, out by ``gap d / 2``.
    """
    check_args(lattice, cells, d, gap)
    a = lattice_constant(lattice, d, gap)
    c = sites(lattice, cells) * a
    r = np.full(len(c), 0.5 * d)
    off = 0.5 * d * (1.0 + gap)
    return c, r, np.full(3, -off), np.full(3, cells * a + off)


def expected_count(lattice, cells):
    """Number of spheres of a ``cells³`` block with its boundary sites (closed form)."""
    n = cells
    return {"sc": (n + 1) ** 3, "bcc": (n + 1) ** 3 + n ** 3,
            "fcc": (n + 1) ** 3 + 3 * n ** 2 * (n + 1)}[lattice]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.packing.crystal", description=__doc__.split("\n")[0])
    ap.add_argument("--lattice", default="fcc", help=f"{' | '.join(LATTICES)} (default fcc)")
    ap.add_argument("--cells", type=int, default=3, help="unit cells per edge (default 3)")
    ap.add_argument("--d", type=float, default=D_DEFAULT, help="sphere diameter [m] (default 3e-4)")
    ap.add_argument("--gap", type=float, default=0.0, help="nearest-neighbour gap / diameter (default 0)")
    ap.add_argument("--out", required=True, help="output packing product (.h5)")
    a = ap.parse_args(argv)
    try:
        check_args(a.lattice, a.cells, a.d, a.gap)
        if not a.out.endswith(".h5"):
            raise ValueError(f"out={a.out!r}: the product must end in .h5")
    except ValueError as e:
        ap.error(str(e))
    centres, radius, lo, hi = generate(a.lattice, a.cells, a.d, a.gap)
    # contacts: neighbours within the gap plus a hair of rounding
    tol = a.gap + 1e-6
    periodic = (False, False, False)
    summ = ms.packing_summary(centres, radius, lo, hi, periodic=periodic, tol=tol)
    prm = dict(algorithm=f"crystal-{a.lattice}", lattice=a.lattice, cells=a.cells, N=len(radius),
               D_mean=a.d, size_spread=0.0, gap=a.gap, lattice_constant=lattice_constant(a.lattice, a.d, a.gap),
               orientation="cube axes along x, y, z", tolerance=tol, seed=0)
    write_product(a.out, centres, radius, lo, hi, periodic, prm, summ)
    L = hi - lo
    print(f"crystal: {a.lattice} {a.cells}^3 cells, N={len(radius)}, box edge {L[0] / a.d:.4f} D, "
          f"phi={summ['phi_box']:.4f}, k={summ['k']:.3f} -> {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
