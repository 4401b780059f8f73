"""One triaxial run: q/p, q_N/p and q_T/p against deviatoric strain (the run's Figs. 5–7 panel).

    python -m postprocess.figures.fig_run runs/aniso-N2000-s1/hertz/triax_P800_I1e-3.h5 \\
        [--out PREFIX] [--print]

Writes ``PREFIX.png`` (default: the product path without ``.h5``); the yield point of the
product's ``/summary`` (the q_T plateau onset found by :mod:`postprocess.yieldpoint.plateau`) is
marked. ``--print`` prints the yield point, the elastic limit (q/p with its standard error, the ε_q
where it lies and the method: :mod:`postprocess.yieldpoint.elastic`), the q_T plateau and the
peak of the control ticks (:mod:`postprocess.yieldpoint.peak`) beside it, and the p-holding
accuracy of the run, from the summary; a run outside the tested ranges gets one warning line
under its path (:func:`postprocess.contract.schema.untested_warning`) and its reasons in the title.
"""
from __future__ import annotations

import argparse
import sys
import textwrap

import numpy as np

from postprocess.yieldpoint import elastic as EL
from postprocess.yieldpoint import peak as PK
from postprocess.yieldpoint.plateau import FIXED_STRAIN, PlateauNotReached, strain_yield
from postprocess.contract import schema, units
from postprocess.contract.h5md import Product
from postprocess.runs import load_triaxial

from postprocess.figures import style
from postprocess.figures.fig8 import CONTACT_LAWS


def make_figure(path):
    """The figure of one triaxial product (lines with gids ``q/p``, ``q_N/p``, ``q_T/p``, the
    yield marker ``yield``).

    The y axis is the stress ratio: q/p and its normal and tangential parts q_N/p and q_T/p,
    q the paper's (σ_xx − σ_zz)/2; the x axis ε_q with its definition; a caption line under
    the legend defines q_N and q_T. The legend goes where it covers no curve (else below).
    """
    c = load_triaxial(path)
    with Product(path) as pr:
        s = pr.summary
    fig, ax = style.figure()
    ax.axhline(0, color="0.8", lw=0.5)
    ax.plot(c.eps_q, c.q_over_p, "-", color="k", label=style.Q_OVER_P_LABEL, gid="q/p")
    if c.q_N is not None:
        ax.plot(c.eps_q, c.qN_over_p, "--", color="C0", label=style.QN_OVER_P_LABEL, gid="q_N/p")
    if c.q_T is not None:
        ax.plot(c.eps_q, c.qT_over_p, "-", color="C3", label=style.QT_OVER_P_LABEL, gid="q_T/p")
    note = style.PARTITION_NOTE + "."
    if "yield_eps_q" in s:
        ax.axvline(s["yield_eps_q"], color="0.5", lw=0.6, ls=":", gid="yield_eps_q")
        tag = "" if s.get("yield_reached") else ", partial"
        ax.plot([s["yield_eps_q"]], [s["yield_q_over_p"]], "o", mfc="none", color="k", gid="yield",
                label=rf"yield ($q_T$-plateau onset{tag}): $q/p$ = {s['yield_q_over_p']:.3f}")
        note += r" Dotted line: the $\varepsilon_q$ of the yield point."
    if "elastic_limit_q_over_p" in s:
        ax.plot([s["elastic_limit_eps_q"]], [s["elastic_limit_q_over_p"]], "s", mfc="none", color="C2",
                label=rf"elastic limit: $q/p$ = {s['elastic_limit_q_over_p']:.3f}", gid="elastic limit")
        note += " Square: the elastic limit (docs/yield.md)."
    prm = c.parameters
    ax.set_xlabel(style.EPS_Q_LABEL)
    ax.set_ylabel(r"$q/p$, $q_N/p$, $q_T/p$" + "\n" + style.Q_DEF)
    ax.set_xlim(min(0.0, float(np.nanmin(c.eps_q))), float(np.nanmax(c.eps_q)))
    law = CONTACT_LAWS.get(str(prm.get("model")), prm.get("model", "?"))
    title = (f"{style.packing_style(prm.get('packing', '?'))['label']}, N = {prm.get('N', '?')}, {law}, "
             f"P = {units.kPa(float(prm['P'])):g} kPa, I = {float(prm['inertial_number']):g}")
    outside = schema.untested_reasons(s)
    if outside:
        # one reason a line, wrapped to the axes' width: a reason is a sentence
        title += "\n" + "\n".join(textwrap.fill(f"outside the tested range: {r}", 95) for r in outside)
    ax.set_title(title, fontsize=7)
    style.place_legend(ax, ncol=2, fontsize=6.5, handlelength=1.8, columnspacing=1.0)
    style.add_note(fig, note)
    return fig


def fixed_strain_text(path):
    """The fixed-strain yield measure of a product's records in words (``""`` if the record
    ends before it): q/p at ε_q = 0.03 (:func:`postprocess.yieldpoint.plateau.strain_yield`, docs/loci.md)."""
    try:
        c = load_triaxial(path)
        y = strain_yield(c.eps_q, c.q, c.p)
    except (PlateauNotReached, KeyError, ValueError, OSError):
        return ""
    return f"\n  q/p at ε_q = {FIXED_STRAIN:g} = {y.q / y.p:.4f} (fixed-strain measure, comparable between runs)"


def resumed_text(s):
    """Whether the run or what it was built on was resumed after an interruption (``/summary``
    ``resumed_at_steps``, ``upstream_resumed``), in words (``""`` if neither was)."""
    own = [int(x) for x in np.atleast_1d(s.get("resumed_at_steps", []))]
    up = s.get("upstream_resumed", "")
    said = ([f"this run at steps {own}"] if own else []) + ([str(up)] if isinstance(up, str) and up else [])
    if not said:
        return ""
    return (f"\n  resumed: {'; '.join(said)} (another realisation than an uninterrupted run, within the "
            f"resume tolerances of docs/reliability.md, \"Checkpoints and resume\")")


def yield_text(path):
    """The result block of a product's summary: the elastic limit (the yield point), the q_T
    plateau and the peak beside it, the fixed-strain measure, how well p was held."""
    with Product(path) as pr:
        s, prm = pr.summary, pr.parameters
    lines = [str(path)]
    warning = schema.untested_warning(s)
    if warning:
        lines.append(f"  {warning}")
    lines.append("  " + (EL.text(s, detailed=True)
                         or "elastic limit: none recorded (a product made before the fine records)"))
    if "yield_p" in s:
        tag = "" if s.get("yield_reached") else " [PLATEAU NOT REACHED: partial estimate]"
        lines.append(f"  q_T plateau (the paper's): q/p = {s['yield_q_over_p']:.4f} ± {s['yield_q_over_p_stderr']:.4f}, "
                     f"p = {units.kPa(s['yield_p']):.1f} kPa, from ε_q = {s['yield_eps_q']:.4f} "
                     f"({s['yield_criterion']}){tag}")
    else:
        lines.append(f"  q_T plateau: none ({s.get('yield_not_reached_reason', s.get('stop_reason', '?'))})")
    peak = PK.text(s)
    if peak:
        lines.append(f"  {peak}")
    for extra in (fixed_strain_text(path), resumed_text(s)):
        if extra:
            lines.append(extra.lstrip("\n"))
    lines.append(f"  p held at P = {units.kPa(float(prm['P'])):g} kPa within max {s['p_dev_max']:.2%}, "
                 f"rms {s['p_dev_rms']:.2%} (every {prm.get('control_every', '?')} steps); "
                 f"stop: {s.get('stop_reason', '?')}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.figures.fig_run", description=__doc__.split("\n")[0])
    ap.add_argument("product", help="triaxial product .h5")
    ap.add_argument("--out", help="output prefix (default: product path without .h5)")
    ap.add_argument("--print", dest="print_", action="store_true", help="print the yield point")
    ap.add_argument("--no-figure", action="store_true")
    ap.add_argument("--quiet", action="store_true", help="do not say which files were written")
    a = ap.parse_args(argv)
    if not a.no_figure:
        fig = make_figure(a.product)
        prefix = a.out or (a.product[:-3] if a.product.endswith(".h5") else a.product)
        for p in style.save(fig, prefix, formats=("png",), close=True):
            if not a.quiet:
                print(f"wrote {p}", file=sys.stderr)
    if a.print_:
        print(yield_text(a.product))
    return 0


if __name__ == "__main__":
    sys.exit(main())
