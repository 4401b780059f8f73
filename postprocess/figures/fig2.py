"""Fig. 2 of La Ragione & Oger (2012): volume strain Δ̂ vs pressure p in consolidation at q = 0.

The curves of the several ε lie within a few per cent of one another, so a lower panel gives
each relative to the isotropic one, Δ̂(ε)/Δ̂(0) − 1 in per cent.

    python -m postprocess.figures.fig2 --out figures/fig2     # figures/fig2.pdf, .png
"""
from __future__ import annotations

import sys

from postprocess.figures import fig1, style

YLABEL = r"volume strain $\hat{\Delta} = -(2E_{xx} + E_{zz})$"


def draw(axes, data):
    """Δ̂(p) per ε (top) and Δ̂(ε)/Δ̂(0) − 1 [%] (bottom, gids ``rel:<ε>``)."""
    ax, axr = axes
    handles, labels = fig1.plot(ax, data, "Delta")
    ax.set_ylabel(YLABEL)
    ax.set_ylim(0, None)
    ax.set_xlabel("")
    base = next(c for c in data["curves"] if c["eps"] == 0.0)["Delta"]
    p_kpa = style.kpa(data["p"])
    for i, c in enumerate(data["curves"]):
        star = c["eps"] == data["eps_star"] and c["sliding"].any()
        axr.plot(p_kpa, 100.0 * (c["Delta"] / base - 1.0), color=f"C{i}", ls="--" if star else "-",
                 gid=f"rel:{c['eps']:g}")
    axr.set_xlabel(style.P_LABEL)
    axr.set_ylabel(r"$\hat{\Delta}/\hat{\Delta}(\varepsilon{=}0) - 1$ [%]")
    axr.set_xlim(0, p_kpa.max())
    fig1.legend(ax, handles, labels, under=axr)


def main(argv=None):
    return fig1.emt_figure_main(argv, __doc__, "figures/fig2", draw, nrows=2)


if __name__ == "__main__":
    sys.exit(main())
