"""Fig. 3 of La Ragione & Oger (2012): first-yield loci q vs p in triaxial compression at constant p.

Straight lines q = ω(ε)p (Eq. 19) where consolidation did not slide; for the ε* curve
the bent locus q = χp (Eq. 25, B1) beyond p₁, with the straight continuation dotted.
q = (σ_xx − σ_zz)/2, tension-positive σ (half the soil-mechanics deviator).

    python -m postprocess.figures.fig3 --out figures/fig3     # figures/fig3.pdf, .png
"""
from __future__ import annotations

import sys

import numpy as np

from postprocess.contract.units import kPa
from postprocess.figures import fig1, style


def draw(ax, data):
    """The loci of ``emt.figure_data`` (q in kPa) and the straight continuation of the ε* one."""
    handles, labels = fig1.plot(ax, data, "q", scale=kPa(1.0))  # q in kPa
    p_kpa = style.kpa(data["p"])
    star = data["curves"][-1]
    (ln,) = ax.plot(p_kpa, star["omega"] * p_kpa, ":", color=f"C{len(data['curves']) - 1}", lw=0.8,
                    label=r"$q = \omega(\varepsilon^*)\,p$ (no sliding)", gid="straight")
    # ≤ 6 entries: the ε* locus, its p₁ dot and its straight continuation in one
    i = next(j for j, h in enumerate(handles) if isinstance(h, tuple))
    handles[i] = handles[i] + (ln,)
    labels[i] = labels[i].replace(" (dot)", " (dot): bent beyond it,") + "\nnot the straight " + ln.get_label()
    ax.set_ylabel(style.Q_LABEL)
    ax.set_xlim(0, p_kpa.max())
    ax.set_ylim(0, 1.03 * max(float(np.nanmax(kPa(c["q"]))) for c in data["curves"]))
    fig1.legend(ax, handles, labels)


def main(argv=None):
    return fig1.emt_figure_main(argv, __doc__, "figures/fig3", draw)


if __name__ == "__main__":
    sys.exit(main())
