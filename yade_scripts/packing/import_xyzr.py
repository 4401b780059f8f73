"""Convert a plain text ``x y z r`` file into a packing product — an example for bringing a packing.

Input: one sphere a line, four numbers (centre x, y, z and radius), separated by blanks or
commas; ``#`` starts a comment; blank lines are skipped. Lengths are in ``--unit`` (m or mm;
stored in SI). z is the gravity and loading axis of the laboratory: rotate the data first
if the packing's symmetry axis is another one.

The box (``--box``, six numbers ``xlo xhi ylo yhi zlo zhi`` in ``--unit``) is where the walls
go: the triaxial stage confines the packing between six walls at these faces. Without it,
the faces are tangent to the outermost spheres. ``--periodic`` marks axes of a periodic
cell (e.g. ``x y`` for a packing made with periodic lateral boundaries); such a packing is
only accepted with ``PERIODIC=walls`` (yade_scripts/packing/check.py), since walls cut the
contacts across those faces.

The product follows :mod:`postprocess.contract.schema` (kind ``packing``: ``/particles/spheres/radius``,
one ``position`` record, the box ``edges`` and ``periodic`` flags, ``/parameters`` with the
source file and its SHA-256) and gets the packing measures of Table I in ``/summary``
(:func:`postprocess.contract.measures.packing_summary`). The acceptance checks of a packing tested
as it is (:func:`yade_scripts.packing.check.faults`, periodic axes allowed) run first: a packing
that fails any is refused with every failed check, each naming the sphere (its index and its
line of the file) and the value, and nothing is written (exit status 2); so is a file with lines
that are not four numbers, every such line named.

Command line::

    /usr/bin/python3 -m yade_scripts.packing.import_xyzr spheres.txt --unit mm --out runs/packings/mine.h5
    make triaxial PACKING=runs/packings/mine.h5 PREP=none P=100
"""
from __future__ import annotations

import argparse
import hashlib
import sys

import numpy as np

from postprocess.contract import measures as ms
from postprocess.contract.units import convert as uconv
from yade_scripts.packing import check as PC
from yade_scripts.packing.product import write_product

UNITS = ("m", "mm")


#: bad lines a refusal quotes one by one (it counts them all)
BAD_LINES_SHOWN = 10


def read_xyzr(path, with_lines=False):
    """Centres ``(N, 3)`` and radii ``(N,)`` of a text file, in the file's unit (and with
    ``with_lines`` the file line of each sphere).

    Raises
    ------
    ValueError
        Naming the file and line of every line that is not four finite numbers with r > 0.
    """
    rows, where, bad = [], [], []
    with open(path) as fh:
        for n, line in enumerate(fh, 1):
            text = line.split("#", 1)[0].replace(",", " ").split()
            if not text:
                continue
            try:
                v = [float(x) for x in text]
            except ValueError:
                bad.append(f"{path}:{n}: {line.strip()!r} is not four numbers x y z r")
                continue
            if len(v) != 4:
                bad.append(f"{path}:{n}: {len(v)} numbers; expected four: x y z r")
            elif not all(np.isfinite(v)) or v[3] <= 0:
                bad.append(f"{path}:{n}: {line.strip()!r}: every value finite and r > 0 required")
            else:
                rows.append(v)
                where.append(n)
    if bad:
        more = f"\n  … and {len(bad) - BAD_LINES_SHOWN} more" if len(bad) > BAD_LINES_SHOWN else ""
        raise ValueError(f"{len(bad)} bad line(s), every one:\n  " + "\n  ".join(bad[:BAD_LINES_SHOWN]) + more)
    if not rows:
        raise ValueError(f"{path}: no sphere (expected lines of x y z r)")
    a = np.array(rows)
    return (a[:, :3], a[:, 3], np.array(where)) if with_lines else (a[:, :3], a[:, 3])


def convert(path, out, unit="m", box=None, periodic=(), tol=None):
    """Write the packing product of an ``x y z r`` file; return its path.

    The packing is checked first (:func:`yade_scripts.packing.check.faults`, periodic axes
    allowed): a packing that fails a check is refused and nothing is written.

    Parameters
    ----------
    path : str
        Text file.
    out : str
        Product path (``.h5``).
    unit : {"m", "mm"}
        Length unit of the file and of ``box``.
    box : sequence of 6 float, optional
        ``xlo xhi ylo yhi zlo zhi``; default tangent to the outermost spheres.
    periodic : iterable of {"x", "y", "z"}
        Periodic axes of the source's cell.
    tol : float, optional
        Contact gap tolerance of the summary measures / mean diameter
        (default :data:`postprocess.contract.measures.CONTACT_TOL`).

    Raises
    ------
    ValueError
        A bad argument or bad lines of the file (every one named).
    yade_scripts.packing.check.PackingError
        Every failed check of the packing, each naming the sphere and its line; nothing written.
    """
    if unit not in UNITS:
        raise ValueError(f"unit={unit!r}: allowed {', '.join(UNITS)}")
    per = tuple(ax in set(periodic) for ax in "xyz")
    bad = set(periodic) - set("xyz")
    if bad:
        raise ValueError(f"periodic={sorted(bad)}: allowed axes x, y, z")
    if not out.endswith(".h5"):
        raise ValueError(f"out={out!r}: the product must end in .h5")
    c, r, lines = read_xyzr(path, with_lines=True)
    s = uconv(1.0, unit, "m")
    c, r = c * s, r * s
    if box is None:
        lo, hi = np.min(c - r[:, None], axis=0), np.max(c + r[:, None], axis=0)
    else:
        b = np.asarray(box, float).reshape(3, 2) * s
        lo, hi = b[:, 0], b[:, 1]
        if np.any(hi <= lo):
            raise ValueError(f"box={list(box)}: every axis needs lo < hi")
    # before anything is written: a refused packing leaves no product (and no .part) to be taken for one
    failed = PC.faults(c, r, np.column_stack([lo, hi]), per, allow_periodic=True,
                       names=[f"sphere {i} (line {n})" for i, n in enumerate(lines)])
    if failed:
        raise PC.PackingError(f"{path}: refused for a test as it is, nothing written: {PC.refusal(failed)}")
    tol = ms.CONTACT_TOL if tol is None else tol
    summ = ms.packing_summary(c, r, lo, hi, periodic=per, tol=tol)
    with open(path, "rb") as fh:
        sha = hashlib.sha256(fh.read()).hexdigest()
    prm = dict(algorithm="import-xyzr", source=str(path), source_sha256=sha, source_unit=unit,
               N=len(r), D_mean=2.0 * float(r.mean()),
               size_spread=float((r.max() - r.min()) / (r.max() + r.min())), tolerance=tol, seed=0,
               box_given="tangent to the outermost spheres" if box is None else "from --box")
    return write_product(out, c, r, lo, hi, per, prm, summ)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.packing.import_xyzr", description=__doc__.split("\n")[0])
    ap.add_argument("xyzr", help="text file: x y z r per line")
    ap.add_argument("--out", required=True, help="packing product (.h5)")
    ap.add_argument("--unit", default="m", help="length unit of the file: m | mm (default m)")
    ap.add_argument("--box", default=None, help='wall faces "xlo xhi ylo yhi zlo zhi" in --unit '
                                                "(default: tangent to the outermost spheres)")
    ap.add_argument("--periodic", default="", help='periodic axes of the source, e.g. "x y" (default none)')
    a = ap.parse_args(argv)
    try:
        box = None if a.box is None else [float(x) for x in a.box.replace(",", " ").split()]
        if box is not None and len(box) != 6:
            raise ValueError(f"box={a.box!r}: six numbers xlo xhi ylo yhi zlo zhi")
        out = convert(a.xyzr, a.out, unit=a.unit, box=box, periodic=a.periodic.replace(",", " ").split())
    except PC.PackingError as e:
        print(f"import_xyzr: {e}", file=sys.stderr)
        return 2
    except (OSError, ValueError) as e:
        if "bad line" in str(e):   # the file, not the command line: every bad line, no usage text
            print(f"import_xyzr: {a.xyzr}: {e}", file=sys.stderr)
            return 2
        ap.error(str(e))
    m = PC.check(out, periodic="walls")   # the product as the stages will read it
    if any(m["periodic"]):
        print("import_xyzr: periodic axes: accepted only with PERIODIC=walls", file=sys.stderr)
    print(f"import_xyzr: {PC.describe(m)} -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
