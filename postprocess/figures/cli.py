"""Shared plumbing of the figure scripts: inputs, skipping, the CLI skeleton."""
from __future__ import annotations

import argparse
import glob
import os
import sys

import numpy as np

from postprocess.contract.h5md import Product
from postprocess.figures import style

FIG_DIR = "figures"
LOCI_FILE = os.path.join("results", "loci.h5")


class MissingInput(RuntimeError):
    """A figure's inputs do not exist (yet): the figure is skipped, not failed."""


def products_of_kind(kind, paths=None, root="runs"):
    """Finished products of a kind among ``paths`` (default: every ``root/**/*.h5``)."""
    cand = list(paths) if paths else sorted(glob.glob(os.path.join(root, "**", "*.h5"), recursive=True))
    out = []
    for p in cand:
        try:
            with Product(p) as pr:
                if pr.kind == kind:
                    out.append(p)
        except Exception:  # not a product, or not readable: not an input of this figure
            continue
    return out


def parser(prog, description, default_out):
    ap = argparse.ArgumentParser(prog=prog, description=description)
    ap.add_argument("--out", default=os.path.join(FIG_DIR, default_out),
                    help=f"output prefix: PREFIX.pdf and PREFIX.png (default {FIG_DIR}/{default_out})")
    return ap


def run_main(name, build, argv_ns):
    """Call ``build(ns) -> fig``, save it, report; a :class:`MissingInput` is a clear skip (exit 0)."""
    try:
        fig = build(argv_ns)
    except MissingInput as e:
        print(f"{name}: skipped: {e}", file=sys.stderr)
        return 0
    written = style.save(fig, argv_ns.out, close=True)
    print(f"{name}: wrote " + ", ".join(written))
    return 0


def lines_by_gid(fig, prefix=""):
    """``{gid: (xdata, ydata)}`` of every Line2D in ``fig`` whose gid starts with ``prefix``
    (what the tests read back instead of pixels)."""
    out = {}
    for ax in fig.axes:
        for ln in ax.get_lines():
            gid = ln.get_gid()
            if gid and gid.startswith(prefix):
                out[gid] = (np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float))
    return out
