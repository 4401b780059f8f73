"""Drawing of a packing: a vertical slice coloured by height, and the contact-normal density.

    /usr/bin/python3 -m postprocess.figures.fig_packing runs/packings/aniso-N2000-s1.h5 [--out PREFIX]

Left: the spheres cut by the vertical plane y = y_mid (discs of the cut radius
sqrt(r² − (y − y_mid)²)), coloured by the height of their centre. Right: the measured
density of |cos θ| = |n_z| of the particle–particle contact normals (walls excluded, as the
fabric; a density per unit |cos θ|, so 1 for isotropic normals: dΩ = dφ d(cos θ)) against the
paper's a(θ) = (1 − ε) + 3ε cos²θ with the measured ε (and the paper's Table I ε), and the
normals' own density, their Legendre series to order :data:`SERIES_ORDER`.

Why the histogram and the a(θ) curve can differ (issue 31): neither is wrong. a(θ) =
1 + 2ε P₂(cos θ) is the density truncated after its second moment; with ε from the measured
A_zz = ⟨cos²θ⟩ it has the histogram's ⟨cos²θ⟩ exactly, whatever the shape of the histogram.
A Powell deposit's normals are not of that form: each sphere rests in a pocket on three
spheres below, its support normals on a cone around the vertical, so the density peaks at
|cos θ| ≈ 0.5–0.8 (a large P₄ term, which a(θ) has not) while A_zz stays near 1/3
(docs/packings.md). The Legendre series of the same normals follows the histogram; the
caption under the figure states the moments. Table I's ε = 0.107 is the paper's settled
packing's, not the deposit's.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.patches import Circle, Rectangle
from numpy.polynomial import legendre as L

from postprocess.contract import measures as ms
from postprocess.contract.h5md import Product
from postprocess.figures import style

PAPER_EPS = {"aniso": 0.107, "iso": 0.002}


def draw(path, prefix, bins=12):
    """Draw the packing product ``path``; write ``prefix.pdf`` and ``prefix.png``."""
    return style.save(make_figure(path, bins), prefix, close=True)


def make_figure(path, bins=12):
    """The drawing of the packing product ``path`` (the figure, not saved)."""
    with Product(path) as p:
        c, edges, periodic = p.last_positions()
        _, r = p.particles()
        prm = p.parameters
        summ = p.summary
    tol = float(prm.get("tolerance", ms.CONTACT_TOL))
    lo, hi = edges[:, 0], edges[:, 1]
    pairs, nrm = ms.contacts_from_geometry(c, r, lo, hi, periodic=tuple(bool(x) for x in periodic), tol=tol)
    alg = str(prm.get("algorithm", ""))
    case = "aniso" if alg.startswith("powell") else "iso" if alg.startswith("jodrey") else "user"
    fig, (ax, bx) = style.figure(width=style.DOUBLE_WIDTH, aspect=0.42, ncols=2)
    D = 2 * float(np.mean(r))
    ymid = 0.5 * (lo[1] + hi[1])
    cut = np.abs(c[:, 1] - ymid) < r
    rc = np.sqrt(np.maximum(r[cut] ** 2 - (c[cut, 1] - ymid) ** 2, 0.0))
    patches = [Circle((x / D, z / D), rr / D) for x, z, rr in zip(c[cut, 0], c[cut, 2], rc)]
    pc = PatchCollection(patches, cmap="viridis", edgecolor="k", linewidth=0.15)
    pc.set_array(c[cut, 2] / D)
    ax.add_collection(pc)
    ax.add_patch(Rectangle((lo[0] / D, lo[2] / D), (hi[0] - lo[0]) / D, (hi[2] - lo[2]) / D,
                               fill=False, lw=0.6, ls="--" if periodic[0] else "-"))
    ax.set_xlim(lo[0] / D - 0.5, hi[0] / D + 0.5)
    ax.set_ylim(lo[2] / D - 0.5, hi[2] / D + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x / D")
    ax.set_ylabel("z / D")
    ax.set_title(f"{alg or 'packing'}, N = {len(r)}: slice y = {ymid / D:.1f} D")
    fig.colorbar(pc, ax=ax, label="centre z / D", fraction=0.04, pad=0.02)
    fig.subplots_adjust(wspace=0.45)

    note = normals_panel(bx, nrm, case, bins)
    k = summ.get("k_walls", summ.get("k", float("nan")))
    bx.set_title(rf"$\phi_\mathrm{{box}}$ = {summ.get('phi_box', float('nan')):.3f}, k = {k:.2f}, "
                 f"contact tolerance {tol:g} D")
    style.add_note(fig, note, width_in=style.DOUBLE_WIDTH * 0.95)
    return fig


#: highest order of the Legendre series of the normals' own density
SERIES_ORDER = 8


def legendre_density(u, normals, order=SERIES_ORDER):
    """The density of ``|cos θ|`` of ``normals`` as its Legendre series to ``order`` (even terms):
    1 + Σ_l (2l + 1) ⟨P_l(cos θ)⟩ P_l(u), on [0, 1] per unit |cos θ|; and the coefficients."""
    n = np.asarray(normals, float).reshape(-1, 3)
    c = n[:, 2] / np.linalg.norm(n, axis=1)
    coef = np.zeros(order + 1)
    coef[0] = 1.0
    for l in range(2, order + 1, 2):
        e = np.zeros(l + 1)
        e[l] = 1.0
        coef[l] = (2 * l + 1) * float(np.mean(L.legval(c, e)))
    return L.legval(np.asarray(u, float), coef), coef


def _signed(v, digits):
    """``+0.24`` / ``−1.12`` (a typographic minus)."""
    return f"{v:+.{digits}f}".replace("-", "−")


def normals_panel(bx, nrm, case="user", bins=12):
    """The contact-normal panel: the measured density of |cos θ| (gid ``density``), a(θ) at the
    measured ε (``a_theta:measured``) and at Table I's (``a_theta:paper``), the normals' own
    Legendre series (``series``) and the isotropic density 1 (``isotropic``); returns the caption."""
    A = ms.fabric_tensor(nrm)
    eps = float(ms.fabric_eps(A))
    cen, dens = ms.normal_histogram(nrm, bins=bins)
    # standard error of a histogram bin: sqrt(count) / (M · width)
    counts = dens * len(nrm) / bins
    err = np.sqrt(np.maximum(counts, 1)) * bins / max(len(nrm), 1)
    u = np.linspace(0, 1, 201)
    bx.axhline(1.0, color="0.6", lw=0.6, gid="isotropic", label="isotropic normals")
    cont = bx.errorbar(cen, dens, yerr=err, fmt="o", ms=3, color="k", elinewidth=0.8, capsize=1.5, zorder=3,
                       label=f"measured: {len(nrm)} particle–particle contacts, ±1 SE")
    cont.lines[0].set_gid("density")
    bx.plot(u, ms.a_theta(u, eps), "-", color="C1", gid="a_theta:measured",
            label=rf"$a(\theta)$, ε = {eps:.3f} (the measured $A_{{zz}}$)")
    if case in PAPER_EPS:
        which = "the paper's settled packing" if case == "aniso" else "the paper's"
        bx.plot(u, ms.a_theta(u, PAPER_EPS[case]), "--", color="C2", gid="a_theta:paper",
                label=rf"$a(\theta)$, ε = {PAPER_EPS[case]} (Table I: {which})")
    series, coef = legendre_density(u, nrm)
    bx.plot(u, series, "-", color="C0", lw=0.8, gid="series",
            label=f"the same normals' density to order {SERIES_ORDER} (Legendre series)")
    bx.set_xlabel(r"$|\cos\theta| = |n_z|$ ($\theta$: angle from the vertical z)")
    bx.set_ylabel(r"normals' density per unit $|\cos\theta|$")
    bx.set_xlim(0, 1)
    h, lab = bx.get_legend_handles_labels()
    order = sorted(range(len(h)), key=lambda i: not lab[i].startswith("measured"))   # the data first
    style.place_legend(bx, [h[i] for i in order], [lab[i] for i in order], fontsize=6, handlelength=1.8)
    peak = float(cen[int(np.argmax(dens))])
    note = (rf"$a(\theta) = (1 - \varepsilon) + 3\varepsilon\cos^2\theta = 1 + 2\varepsilon P_2(\cos\theta)$ "
            rf"keeps only the second moment of the normals: with ε from the measured $A_{{zz}} = "
            rf"\langle\cos^2\theta\rangle$ = {A[2, 2]:.4f} it has the histogram's second moment exactly, "
            rf"whatever the histogram's shape. The normals' fourth-order term is "
            rf"$9\langle P_4\rangle$ = {_signed(coef[4], 2)}" + (f", sixth {_signed(coef[6], 2)}" if len(coef) > 6 else "")
            + rf" (a(θ) has none; the second is $2\varepsilon$ = {_signed(coef[2], 3)}).")
    if case == "aniso":
        note += (f" On this deposit the density peaks at |cos θ| ≈ {peak:.2f}: each sphere rests in a pocket on "
                 "three spheres below, its support normals on a cone around the vertical, a shape no a(θ) "
                 "has. Table I's ε = 0.107 is the paper's packing after settling under gravity, not this "
                 "deposit's.")
    return note


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.figures.fig_packing", description=__doc__.split("\n")[0])
    ap.add_argument("packing", help="packing product (.h5)")
    ap.add_argument("--out", help="output prefix (default: the product without .h5)")
    a = ap.parse_args(argv)
    for f in draw(a.packing, a.out or a.packing[:-3]):
        print(f"-> {f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
