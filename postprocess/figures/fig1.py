"""Fig. 1 of La Ragione & Oger (2012): shear strain γ̂ vs pressure p in consolidation at q = 0.

EMT curves for several fabric anisotropies ε (emt.figure_data); the sliding curve is
at ε = ε* (the anisotropy above which the consolidation slides, docs/emt.md §4) with an imposed
first-sliding pressure p₁, marked by a dot. The paper's "case ε = 0 corresponds to the x axis":
γ̂ ≡ 0 there, drawn just above the axis (the y range starts below 0) and labelled on the curve.

    python -m postprocess.figures.fig1 --out figures/fig1     # figures/fig1.pdf, .png
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
from matplotlib.legend_handler import HandlerTuple

import emt
from postprocess.figures import style

QUANTITY = "gamma"
YLABEL = r"shear strain $\hat{\gamma} = -(E_{xx} - E_{zz})/2$"
DEFAULT_OUT = "figures/fig1"
#: what ε* and p₁ are, under the EMT figures
NOTE = (r"$\varepsilon^*$: the fabric anisotropy above which contacts slide during the consolidation "
        r"(EMT, μ = 0.2); $p_1$: the pressure of first sliding, imposed on the $\varepsilon^*$ curve. "
        r"$E$: the strain, tension-positive; $\varepsilon$: the fabric anisotropy of "
        r"$a(\theta) = (1 - \varepsilon) + 3\varepsilon\cos^2\theta$.")


def plot(ax, data, quantity, scale=1.0):
    """One line per ε of ``data[curves][i][quantity] * scale`` vs p [kPa]; marks p₁ on the ε* curve.

    Gids: ``eps:<ε>`` per curve, ``p1`` the first-sliding dot. Returns the legend's
    ``(handles, labels)``: one entry per ε, the ε* curve and its dot in one (a tuple handle,
    :data:`HANDLER_MAP`).
    """
    p_kpa = style.kpa(data["p"])
    handles, labels = [], []
    for i, c in enumerate(data["curves"]):
        star = c["eps"] == data["eps_star"] and c["sliding"].any()
        label = (rf"$\varepsilon = \varepsilon^*$ = {c['eps']:.3f}" if star else rf"$\varepsilon$ = {c['eps']:g}")
        (ln,) = ax.plot(p_kpa, scale * c[quantity], color=f"C{i}", ls="-" if not star else "--", label=label,
                        gid=f"eps:{c['eps']:g}")
        if star:
            k = int(c["sliding"].argmax())
            (dot,) = ax.plot(p_kpa[k - 1], scale * c[quantity][k - 1], "o", color=f"C{i}", ms=3.5, gid="p1",
                             label=rf"first sliding at $p_1$ = {style.kpa(data['p1']):g} kPa")
            handles.append((ln, dot))
            labels.append(f"{label},\n{dot.get_label()} (dot)")
        else:
            handles.append(ln)
            labels.append(label)
    ax.set_xlabel(style.P_LABEL)
    ax.set_xlim(0, p_kpa.max())
    return handles, labels


def _handler_map():
    return {tuple: HandlerTuple(ndivide=None, pad=0.4)}


def floor_zero_curves(ax, data, quantity, scale=1.0, margin=0.04):
    """Start the y range a little below 0 so that a curve ≡ 0 shows above the x axis, and write
    its ε on it (the legend keeps it too)."""
    top = max(float(np.nanmax(scale * c[quantity])) for c in data["curves"])
    ax.set_ylim(-margin * top, 1.04 * top)
    for c in data["curves"]:
        if np.allclose(c[quantity], 0.0):
            ax.annotate(rf"$\varepsilon$ = {c['eps']:g}: $\hat{{\gamma}} \equiv 0$" if quantity == "gamma" else
                        rf"$\varepsilon$ = {c['eps']:g}", (0.98, 0.0), xycoords=("axes fraction", "data"),
                        xytext=(0, 3), textcoords="offset points", ha="right", va="bottom", fontsize=6.5,
                        color="C0")


def emt_figure_main(argv, doc, default_out, draw, nrows=1):
    """Command line of an EMT figure (Figs. 1–3): ``draw(ax, data)`` on ``emt.figure_data``."""
    ap = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    ap.add_argument("--out", default=default_out, help="output prefix: writes PREFIX.pdf and PREFIX.png")
    ap.add_argument("--n-p", type=int, default=60, help="pressures per curve (default 60)")
    a = ap.parse_args(argv)
    style.save(make_figure(draw, a.n_p, nrows), a.out, close=True)
    return 0


def make_figure(draw, n_p=60, nrows=1):
    """An EMT figure (not saved): ``draw(ax, data)`` on ``emt.figure_data`` at ``n_p`` pressures
    (``nrows`` = 2: ``draw(axes, data)`` on two panels sharing p)."""
    data = emt.figure_data(p=emt.paper_data.pressure_grid(n_p))
    if nrows == 1:
        fig, ax = style.figure()
    else:
        fig, ax = style.figure(aspect=1.1, nrows=2, sharex=True,
                               gridspec_kw={"height_ratios": [2, 1], "hspace": 0.08})
    draw(ax, data)
    style.add_note(fig, NOTE)
    return fig


def legend(ax, handles, labels, under=None):
    """The EMT figures' legend: inside where it covers no curve, else below (``under`` that panel)."""
    style.place_legend(ax, handles, labels, under=under, fontsize=6, ncol=1, handlelength=2.6, below={"ncol": 2},
                       handler_map=_handler_map())


def strain_draw(quantity, ylabel):
    """``draw(ax, data)`` of Fig. 1 or 2 (a consolidation strain against p)."""
    def draw(ax, data):
        handles, labels = plot(ax, data, quantity)
        ax.set_ylabel(ylabel)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
        floor_zero_curves(ax, data, quantity)
        legend(ax, handles, labels)
    return draw


def main(argv=None, quantity=QUANTITY, ylabel=YLABEL, default_out=DEFAULT_OUT, doc=__doc__):
    return emt_figure_main(argv, doc, default_out, strain_draw(quantity, ylabel))


if __name__ == "__main__":
    sys.exit(main())
