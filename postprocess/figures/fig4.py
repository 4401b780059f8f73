"""Fig. 4: fabric anisotropy ε during the isotropic compression (compress products).

"Evolution of ε as a measure of the fabric tensor for the compression of the
anisotropic packing up to the packing fraction equal to 0.64." One line per compress
product: ``fabric_eps`` against ``solid_fraction`` (default) or the volumetric strain.

    python -m postprocess.figures.fig4 [PRODUCTS...] [--x solid_fraction|strain] [--out figures/fig4]
"""
from __future__ import annotations

import sys

import numpy as np

from postprocess import conventions as C
from postprocess.h5md import Product

from . import style
from ._common import MissingInput, parser, products_of_kind, run_main


def read_compress(path):
    """``(label, solid_fraction, volumetric strain, fabric_eps)`` of a compress product."""
    with Product(path) as pr:
        if pr.kind != "compress":
            raise ValueError(f"{path}: kind {pr.kind!r}, expected 'compress'")
        prm = pr.parameters
        s_eps, _, feps = pr.series("fabric_eps")
        phi = eps_v = None
        if pr.has("solid_fraction"):
            s, _, v = pr.series("solid_fraction")
            phi = np.interp(s_eps, s, v) if not np.array_equal(s, s_eps) else v
        if pr.has("strain"):
            s, _, v = pr.series("strain")
            ev = C.volumetric_strain(v)
            eps_v = np.interp(s_eps, s, ev) if not np.array_equal(s, s_eps) else ev
    label = f"{prm.get('packing', '?')} N={prm.get('N', prm.get('n_particles', '?'))} s{prm.get('seed', '?')}"
    return label, phi, eps_v, feps


def make_figure(paths, x="solid_fraction"):
    """ε against φ (or ε_v) for each compress product; returns the figure.

    Line gids: ``fabric_eps:<path>``.
    """
    fig, ax = style.figure()
    for path in paths:
        label, phi, eps_v, feps = read_compress(path)
        xs = phi if x == "solid_fraction" else eps_v
        if xs is None:
            raise MissingInput(f"{path} has no {'solid_fraction' if x == 'solid_fraction' else 'strain'} series")
        st = style.packing_style(label.split()[0])
        (ln,) = ax.plot(xs, feps, color=st["color"], label=label)
        ln.set_gid(f"fabric_eps:{path}")
    ax.set_xlabel(style.SOLID_FRACTION_LABEL if x == "solid_fraction" else "volumetric strain ε_v")
    ax.set_ylabel(style.FABRIC_EPS_LABEL)
    if len(paths) > 1:
        ax.legend()
    return fig


def main(argv=None):
    ap = parser("python -m postprocess.figures.fig4", __doc__.splitlines()[0], "fig4")
    ap.add_argument("products", nargs="*", help="compress products (default: runs/**/*.h5 of kind compress)")
    ap.add_argument("--x", choices=("solid_fraction", "strain"), default="solid_fraction")
    ap.add_argument("--packing", default="aniso", help="packing shown when searching runs/ (default aniso; 'all')")
    ns = ap.parse_args(argv)

    def build(ns):
        paths = products_of_kind("compress", ns.products or None)
        if not ns.products and ns.packing != "all":
            keep = []
            for p in paths:
                with Product(p) as pr:
                    if str(pr.parameters.get("packing")) == ns.packing:
                        keep.append(p)
            paths = keep
        if not paths:
            raise MissingInput("no compress product (run `make triaxial` or `make batch` first)")
        return make_figure(paths, ns.x)
    return run_main("fig4", build, ns)


if __name__ == "__main__":
    sys.exit(main())
