"""Speed against accuracy of the DEM yield point: one panel per pressure (``make study``).

x: cost of the shear stage in particle-steps (wall time on a shared core varies 2x between runs;
the tables give it too); y: |deviation| of q/p (paper's q at the q_T
plateau) from the converged value of the knob varied, with its error bar; one marker
per knob; the Pareto front as a line; the accuracy target as a horizontal line.

    python -m postprocess.figures.fig_study [--study docs/study/study.json] [--out docs/figures/study]
"""
from __future__ import annotations

import json
import os
import sys

import numpy as np

from postprocess.figures import style
from postprocess.study import pareto_front
from postprocess.figures.cli import MissingInput, parser, run_main

MARKERS = {"inertial_number": "o", "N": "s", "dt_safety": "^", "record_strain": "v"}
LABELS = {"inertial_number": "inertial number I", "N": "spheres N", "dt_safety": r"$\Delta t/\Delta t_\mathrm{crit}$",
          "record_strain": "record interval"}


def make_figure(study):
    """Figure from the ``study.json`` of :func:`postprocess.study.main` (loaded dict).

    Line gids: ``knob:<knob>:<P kPa>`` (x = particle-steps, y = |deviation| in %),
    ``front:<P kPa>``, ``tol:<P kPa>``.
    """
    analysis = study.get("analysis", {})
    if not analysis:
        raise MissingInput("the study has no analysed pressure")
    tol = float(study.get("tol", 0.02))
    fig, axes = style.figure(width=style.DOUBLE_WIDTH, aspect=0.4, ncols=len(analysis), squeeze=False)
    labels = {}
    for ax, (P, res) in zip(axes[0], sorted(analysis.items(), key=lambda kv: float(kv[0]))):
        pk = f"{style.kpa(float(P)):g}"
        pts = []
        for knob, rows in res["knobs"].items():
            if knob not in MARKERS:
                continue
            x = np.array([r["particle_steps"] for r in rows], float)
            y = 100 * np.abs([r["deviation"] for r in rows])
            e = 100 * np.array([r["deviation_err"] for r in rows], float)
            ln, = ax.plot(x, y, MARKERS[knob], ms=4, label=LABELS[knob], gid=f"knob:{knob}:{pk}")
            ax.errorbar(x, y, yerr=e, fmt="none", ecolor=ln.get_color(), capsize=2, lw=0.8)
            labels.setdefault(ax, []).extend((xi, yi, f"{r['value']:g}") for xi, yi, r in zip(x, y, rows))
            pts += [(xi, yi + ei) for xi, yi, ei in zip(x, y, e)]
        front = pareto_front(pts)
        fx, fy = [pts[i][0] for i in front], [pts[i][1] for i in front]
        ax.plot(fx, fy, "-", color="0.5", lw=0.8, label="Pareto front", gid=f"front:{pk}")
        ax.axhline(100 * tol, ls=":", color="k", lw=0.8, gid=f"tol:{pk}", label=f"accuracy target {100 * tol:g} %")
        ax.set_xscale("log")
        ax.set_xlabel("shear-stage cost [particle-steps]")
        ax.set_ylabel(r"$|q/p - \mathrm{converged}|$ / converged [%]" + "\n" + style.Q_DEF)
        ax.set_title(f"P = {pk} kPa", fontsize=8)
    fig.tight_layout()
    # point labels (the knob's value) only where they cover no marker and no other label
    for ax, lab in labels.items():
        ax.set_xlim(ax.get_xlim())
        ax.set_ylim(ax.get_ylim())
        _, skipped = style.label_points(ax, *zip(*lab))
        if skipped:
            ax.set_title(ax.get_title() + f"  ({skipped} crowded labels left out; values in the study table)",
                         fontsize=7)
    # below the panels, not over the points
    h, lbl = axes[0][0].get_legend_handles_labels()
    style.legend_below(fig, list(axes[0]), h, lbl, ncol=len(h), fontsize=6)
    style.add_note(fig, "Each marker: one setting of one knob, the others at the baseline, labelled with the "
                        "knob's value; its deviation is from q/p at that knob's most accurate setting (the converged "
                        "value), bars one standard error (over seeds, or the run's own). q/p at the onset of the "
                        r"$q_T$ plateau. Pareto front: the cheapest settings for each accuracy (docs/study.md).")
    return fig


def main(argv=None):
    ap = parser("python -m postprocess.figures.fig_study", __doc__.split("\n\n")[0],
                os.path.join("..", "docs", "figures", "study"))
    ap.add_argument("--study", default=os.path.join("docs", "study", "study.json"))
    ns = ap.parse_args(argv)

    def build(ns):
        if not os.path.exists(ns.study):
            raise MissingInput(f"{ns.study} does not exist (run `make study`)")
        with open(ns.study) as fh:
            return make_figure(json.load(fh))
    return run_main("fig_study", build, ns)


if __name__ == "__main__":
    sys.exit(main())
