"""The size and contact-law checks of the dense pair's elastic-limit loci.

The paper's claim is tested at N = 2000 with Hertz–Mindlin contacts (fig_corners); its DEM
used 16 000 spheres and spring–dashpot contacts. Panels, each q/p at the elastic limit
against p (log axis) of the two dense corner states, with the power law q = q_ref (p/p_ref)^b
fitted to the points and b with its 95 % interval in the legend. A panel with a setting of
one seed says so in its title: its intervals are the within-run errors, without seed scatter.

(a) the size: N = 2000 (filled, solid) against the largest other N (open, dashed);
(b) the law: Hertz–Mindlin (filled, solid) against the linear spring (open, dashed).

A panel whose second setting has no points is left out; the figure is skipped when both are.

    python -m postprocess.figures.fig_checks --tables docs/figures/paper [--out figures/fig_checks]
"""
from __future__ import annotations

import sys

import numpy as np

from postprocess import loci_measures as LM
from postprocess.figures import fig8, fig_corners, style
from postprocess.figures.cli import MissingInput

#: the pressures a locus needs to be set beside another (a power law with a residual)
MIN_POINTS = 3
#: the key's index of what each panel varies (fig8's key: packing, model, N, ...), its reference value
CHECKS = (("size", 2, 2000), ("law", 1, "hertz"))


def dense_groups(points):
    """``{(state, key without the state): (key, row indices)}`` of the dense pair's loci."""
    out = {}
    for key, idx in fig8.groups(points).items():
        name = LM.state_name(key[0], key[4])
        if name in fig_corners.DENSE_PAIR:
            out[(name, key[1:4] + key[5:])] = (key, idx)
    return out


def pairs(groups, where, reference):
    """``[(state, reference (key, idx), other (key, idx))]``: each dense state's locus at the
    reference setting beside the one that differs from it only at key index ``where`` and has
    at least :data:`MIN_POINTS` pressures."""
    out = []
    for (name, setting), ref in sorted(groups.items()):
        if ref[0][where] != reference:
            continue
        others = [g for (n, s), g in groups.items() if n == name and g[0][where] != reference and len(g[1]) >= MIN_POINTS
                  and all(a == b for i, (a, b) in enumerate(zip(s, setting)) if i + 1 != where)]
        if others:
            other = max(others, key=lambda g: (g[0][where] if where == 2 else 0, len(g[1])))
            out.append((name, ref, other))
    return out


def _panel(ax, pts, cur, found, where, pp):
    """One check: q/p of each dense state at the two settings, fits, b's in the legend."""
    handles, labels = [], []
    p_hw, q_hw, qp_hw, _ = fig8.interval_columns(pts)
    for name, *both in found:
        for k, (key, idx) in enumerate(both):
            st = fig_corners.corner_style(name)
            st.update(mfc=st["color"] if k == 0 else "white")
            value = f"N = {key[2]}" if where == 2 else fig8.CONTACT_LAWS.get(key[1], key[1])
            c = ax.errorbar(style.kpa(pts["p_Pa"][idx]), pts["q_over_p"][idx], yerr=qp_hw[idx], **st)
            c.lines[0].set_gid(f"qp:{name}:{value}")
            f = fig8.fit_row(cur, key)
            label, h = f"{name}, {value}", c.lines[0]
            if f is not None and np.isfinite(f["b"]):
                (ln,) = ax.plot(style.kpa(pp), fig8.power_law(f)(pp) / pp, "-" if k == 0 else "--", lw=0.8,
                                color=st["color"], gid=f"fit:{name}:{value}")
                label, h = label + f": b = {fig8.interval_text(f)}", (ln, c.lines[0])
            handles.append(h)
            labels.append(label)
    ax.set_xscale("log")
    ax.set_ylabel(f"{style.Q_OVER_P_AXIS}\nat the elastic limit")
    style.place_legend(ax, handles, labels, fontsize=5.5, handlelength=2.4, handler_map=fig8.HM, inside=())


def _one_seed(pts, found):
    """The panel title's warning naming the states with a setting of one seed: their intervals
    are within-run only."""
    names = [name for name, *both in found if min(max(int(pts["n_seeds"][i]) for i in idx) for _, idx in both) == 1]
    return f"; {', '.join(names)} on one seed: within-run intervals" if names else ""


def make_figure(tables):
    """The panels of the checks that have data, from loci tables (:func:`fig8.load_tables`).

    Line gids: ``qp:<state>:<setting>`` (points), ``fit:<state>:<setting>`` with ``<setting>``
    ``N = <N>`` (size) or the law's name (law).
    """
    got = fig8.measure_tables(tables, "elastic")
    if got is None:
        raise MissingInput("the runs table has no elastic limit (products made before the fine records)")
    pts, _, cur = got
    groups = dense_groups(pts)
    checks = [(name, where, found) for name, where, ref in CHECKS for found in [pairs(groups, where, ref)] if found]
    if not checks:
        raise MissingInput("no dense state has loci at two sizes or under two contact laws")
    pmax = 1.05 * float(np.nanmax(pts["p_Pa"]))
    pp = np.geomspace(pmax / 60.0, pmax, 120)
    fig, axes = style.stacked((1.3,) * len(checks), (0.95,) * (len(checks) - 1))
    axes[-1].set_xlabel(style.P_LABEL + " (log)")     # before the legends, which go under it
    for ax, (name, where, found), letter in zip(axes, checks, "ab"):
        _panel(ax, pts, cur, found, where, pp)
        ax.set_title(f"({letter}) {name}{_one_seed(pts, found)}", loc="left", fontsize=7, pad=2)
    style.add_note(fig, CAPTION)
    return fig


CAPTION = (r"$q/p$ at the elastic limit of the dense pair (squares anisotropic, diamonds isotropic), seed means "
           r"with 95 % intervals; lines: $q = q_\mathrm{ref}(p/p_\mathrm{ref})^b$ fitted to the points, $b$ with "
           r"its 95 % interval. Filled and solid: the reference (N = 2000, Hertz–Mindlin); open and dashed: the "
           r"larger sample or the linear spring.")


def main(argv=None):
    return fig8.loci_main("fig_checks", __doc__, make_figure, argv)


if __name__ == "__main__":
    sys.exit(main())
