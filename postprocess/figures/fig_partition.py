"""Figs. 5–7: the normalised deviatoric stress partition q/p, q_N/p, q_T/p against ε_q.

Shared by :mod:`.fig5` (isotropic, 800 kPa), :mod:`.fig6` (anisotropic, 800 kPa) and
:mod:`.fig7` (anisotropic, 5000 kPa). The q_T plateau onset found by
:func:`postprocess.yieldpoint.plateau.detect_plateau` is marked with a dotted vertical line. So that
800 and 5000 kPa can be compared, the three figures share their q/p range (computed from
the runs of all three; the ε_q axis of each ends with its own curves) and each draws, dashed,
the same packing at the other pressure (800 ↔ 5000 kPa) when that run exists. A caption line
under the figure defines q_N and q_T; the legend sits where it covers no curve.

The curves come from the triaxial products, or from the table they are written to
(``partition.csv``, columns :data:`postprocess.contract.tables.PARTITION_CURVES`: ``make loci`` writes it
from the runs, ``make figures`` draws from it without them). Where runs of several
preparations exist, the figures draw the default one's (``handover``) when it is there.

    python -m postprocess.figures.fig_partition --packing aniso --P 800 [PRODUCTS...] [--out ...]
    python -m postprocess.figures.fig_partition --packing aniso --P 800 --tables docs/figures
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass

import numpy as np


from postprocess.contract import tables as TBL
from postprocess.contract.units import from_kPa
from postprocess.loci_io import read_csv_table, write_csv_table
from postprocess.yieldpoint.plateau import PlateauNotReached, detect_plateau
from postprocess.runs import find_triaxial, load_triaxial, select

from postprocess.figures import style
from postprocess.figures.cli import MissingInput, parser, run_main
from postprocess.figures.fig8 import CONTACT_LAWS

#: (series attribute, label, colour)
SERIES = (("q_over_p", style.Q_OVER_P_LABEL, "k"),
          ("qN_over_p", style.QN_OVER_P_LABEL, "C0"),
          ("qT_over_p", style.QT_OVER_P_LABEL, "C3"))

#: the paper's partition figures: (packing, confining pressure [kPa]); they share their axes
PAPER_FIGURES = {"fig5": ("iso", 800.0), "fig6": ("aniso", 800.0), "fig7": ("aniso", 5000.0)}
#: the pressure drawn dashed beside each one [kPa]
COMPARE_P_KPA = {800.0: 5000.0, 5000.0: 800.0}
YLABEL = r"$q/p$, $q_N/p$, $q_T/p$" + "\n" + style.Q_DEF
#: the file of the curves in a tables folder
TABLE = "partition.csv"
#: the preparation drawn when runs of several exist
DEFAULT_PREPARATION = "handover"


@dataclass
class Curve:
    """One run's partition curves, from a product or from the table (SI, the paper's q).

    ``onset`` is the ε_q of the q_T plateau onset (NaN if none).
    """

    packing: str
    P: float
    model: str
    N: int
    compaction_end: str
    seed: int
    eps_q: np.ndarray
    q_over_p: np.ndarray
    qN_over_p: np.ndarray
    qT_over_p: np.ndarray
    onset: float = np.nan

    @classmethod
    def of(cls, c):
        """The Curve of a :class:`postprocess.runs.TriaxialCurves` (a Curve is returned as is)."""
        if isinstance(c, cls):
            return c
        prm = c.parameters
        onset = np.nan
        if c.q_T is not None:
            try:
                onset = float(detect_plateau(c.eps_q, c.q_T).strain)
            except PlateauNotReached:
                pass
        nan = np.full(np.shape(c.eps_q), np.nan)
        return cls(str(prm.get("packing")), float(prm.get("P", np.nan)), str(prm.get("model", "")),
                   int(prm.get("N", -1)), str(prm.get("compaction_end", "walls")), int(prm.get("seed", -1)),
                   np.asarray(c.eps_q, float), np.asarray(c.q_over_p, float),
                   nan if c.q_N is None else np.asarray(c.qN_over_p, float),
                   nan if c.q_T is None else np.asarray(c.qT_over_p, float), onset)


def write_table(curves, path):
    """Write the curves (Curves or TriaxialCurves) to ``path`` whole, one row per record."""
    cols = {c.name: [] for c in TBL.PARTITION_CURVES}
    for c in map(Curve.of, curves):
        n = len(c.eps_q)
        for name, v in (("packing", c.packing), ("P_Pa", c.P), ("model", c.model), ("N", c.N),
                        ("compaction_end", c.compaction_end), ("seed", c.seed), ("onset_eps_q", c.onset)):
            cols[name] += [v] * n
        for name in ("eps_q", "q_over_p", "qN_over_p", "qT_over_p"):
            cols[name] += list(getattr(c, name))
    kinds = {c.name: c.dtype for c in TBL.PARTITION_CURVES}
    arrays = {k: np.array(v, dtype={"f": float, "i": np.int64, "s": object}[kinds[k]]) for k, v in cols.items()}
    return write_csv_table(arrays, TBL.PARTITION_CURVES, path)


def read_table(path):
    """The Curves of a table written by :func:`write_table`, in file order."""
    if not os.path.exists(path):
        raise MissingInput(f"no table {path} (run `make loci` to write it from the runs)")
    t = read_csv_table(path, TBL.PARTITION_CURVES)
    keys = list(zip(t["packing"], t["P_Pa"], t["model"], t["N"], t["compaction_end"], t["seed"]))
    out = []
    for key in dict.fromkeys(keys):
        sel = np.array([k == key for k in keys])
        out.append(Curve(str(key[0]), float(key[1]), str(key[2]), int(key[3]), str(key[4]), int(key[5]),
                         *(t[n][sel] for n in ("eps_q", "q_over_p", "qN_over_p", "qT_over_p")),
                         float(t["onset_eps_q"][sel][0])))
    return out


def limits(curves):
    """Shared axis ranges ``(xmax, ymin, ymax)`` of the partition curves of ``curves``."""
    xs, ys = [], []
    for c in map(Curve.of, curves):
        xs.append(np.nanmax(c.eps_q))
        for attr, _, _ in SERIES:
            y = getattr(c, attr)
            if y is not None and np.isfinite(y).any():
                ys += [np.nanmin(y), np.nanmax(y)]
    if not xs or not ys:
        return None
    lo, hi = min(ys), max(ys)
    pad = 0.05 * (hi - lo or 1.0)
    return float(max(xs)), float(min(lo - pad, 0.0)), float(hi + pad)


def _draw(ax, c, i, ls, lw, alpha, gid_prefix, labels):
    for attr, label, color in SERIES:
        y = getattr(c, attr)
        if y is None or not np.isfinite(y).any():
            continue
        (ln,) = ax.plot(c.eps_q, y, color=color, ls=ls, lw=lw, alpha=alpha, label=label if labels else None)
        ln.set_gid(f"{gid_prefix}{attr}:{i}")


def make_figure(curves, title=None, mark_yield=True, compare=(), compare_label=None, lims=None):
    """Plot q/p, q_N/p and q_T/p of each run (:class:`postprocess.runs.TriaxialCurves`).

    Parameters
    ----------
    curves : list of Curve or TriaxialCurves
        The runs of the figure (solid).
    compare : list of Curve or TriaxialCurves
        Runs drawn dashed for comparison (the other pressure); ``compare_label`` names them.
    lims : tuple, optional
        ``(xmax, ymin, ymax)`` shared with the other partition figures (:func:`limits`): their
        q/p range is shared (the levels compare across figures); the ε_q axis ends where this
        figure's curves end.

    Line gids: ``q_over_p:<i>``, ``qN_over_p:<i>``, ``qT_over_p:<i>`` for run i,
    ``onset:<i>`` for the plateau marker (x = onset strain), ``compare_<series>:<i>`` for
    the comparison runs.
    """
    if not curves:
        raise MissingInput("no triaxial run to plot")
    curves, compare = [Curve.of(c) for c in curves], [Curve.of(c) for c in compare]
    fig, ax = style.figure()
    for i, c in enumerate(curves):
        _draw(ax, c, i, "-", 0.8 if len(curves) > 1 else 1.0, 1.0 if i == 0 else 0.6, "", i == 0)
        if mark_yield and np.isfinite(c.onset):
            ln = ax.axvline(c.onset, color="0.5", ls=":", lw=0.8, label=r"$q_T$ plateau onset" if i == 0 else None)
            ln.set_gid(f"onset:{i}")
    for i, c in enumerate(compare):
        _draw(ax, c, i, "--", 0.6, 0.7, "compare_", False)
    if compare:
        ax.plot([], [], "--", color="0.4", lw=0.6, label=compare_label or "comparison")
    ax.set_xlabel(style.EPS_Q_LABEL)
    ax.set_ylabel(YLABEL)
    # ε_q: the range of this figure's curves; q/p: the range shared by Figs. 5–7 (``lims``)
    own = limits(curves + compare)
    ax.set_xlim(0, own[0] if own else None)
    if lims is not None:
        ax.set_ylim(lims[1], lims[2])
    if title:
        ax.set_title(title, fontsize=7)
    # inside where a corner is free of every curve, else below the axes
    style.place_legend(ax, fontsize=6, ncol=2, columnspacing=1.0, handlelength=1.8, below={"ncol": 3})
    style.add_note(fig, style.PARTITION_NOTE + ".")
    return fig


def select_runs(packing, P_pa, products=None, root="runs", loaded=None):
    """Curves of the triaxial runs of a packing at confining pressure P [Pa]
    (``loaded``: curves already read, TriaxialCurves or Curves, instead of ``products``)."""
    if loaded is None:
        paths = list(products) if products else find_triaxial(root)
        loaded = [load_triaxial(p) for p in paths]
    if loaded and all(isinstance(c, Curve) for c in loaded):
        return [c for c in loaded if c.packing == packing and np.isclose(c.P, P_pa, rtol=1e-6)]
    return select(loaded, packing=packing, P=P_pa)


def curve_key(c):
    """A Curve's run: what a table holds once (packing, P, model, N, compaction end, seed)."""
    return (c.packing, c.P, c.model, c.N, c.compaction_end, c.seed)


def paper_curves(loaded):
    """The Curves Figs. 5–7 draw (their packing at their pressure and at the compared one) of
    ``loaded``, of the default preparation where runs of several exist: what the table holds."""
    out = []
    for pk, P in sorted(set(PAPER_FIGURES.values())):
        for PP in (P, COMPARE_P_KPA.get(P)):
            if PP is not None:
                out += [Curve.of(c) for c in select_runs(pk, from_kPa(PP), loaded=loaded)]
    out = list({curve_key(c): c for c in out}.values())
    if len({c.compaction_end for c in out}) > 1 and any(c.compaction_end == DEFAULT_PREPARATION for c in out):
        out = [c for c in out if c.compaction_end == DEFAULT_PREPARATION]
    return sorted(out, key=lambda c: (c.packing, c.P, c.model, c.N, c.compaction_end, c.seed))


def figure_main(name, packing, P_kpa, argv=None, doc=None):
    """CLI of one partition figure (defaults: the paper's packing and pressure)."""
    ap = parser(f"python -m postprocess.figures.{name}", (doc or __doc__).splitlines()[0], name)
    ap.add_argument("products", nargs="*", help="triaxial products (default: runs/**/triax_P*.h5)")
    ap.add_argument("--packing", default=packing, help=f"packing (default {packing})")
    ap.add_argument("--P", type=float, default=P_kpa, help=f"confining pressure [kPa] (default {P_kpa:g})")
    ap.add_argument("--tables", help=f"draw from TABLES/{TABLE} instead of the runs (make figures)")
    ns = ap.parse_args(argv)

    def build(ns):
        loaded = read_table(os.path.join(ns.tables, TABLE)) if ns.tables else None
        return paper_figure(ns.packing, ns.P, ns.products or None, loaded=loaded)
    return run_main(name, build, ns)


def paper_figure(packing, P_kpa, products=None, root="runs", loaded=None):
    """The partition figure of a packing at P [kPa] from ``products`` (default: every triaxial
    product under ``root``; ``loaded``: Curves of a table instead), on the axes shared by
    Figs. 5–7, with the other pressure dashed."""
    if loaded is None:
        loaded = [load_triaxial(p) for p in (list(products) if products else find_triaxial(root))]
    paper = (packing, float(P_kpa)) in PAPER_FIGURES.values()
    loaded = paper_curves(loaded) if paper else [Curve.of(c) for c in loaded]
    curves = select_runs(packing, from_kPa(P_kpa), loaded=loaded)
    if not curves:
        raise MissingInput(f"no triaxial product with packing={packing} and P={P_kpa:g} kPa "
                           f"(run `make triaxial PACKING={packing} P={P_kpa:g}` or `make batch`)")
    other = COMPARE_P_KPA.get(float(P_kpa))
    compare = select_runs(packing, from_kPa(other), loaded=loaded) if other else []
    shared = list(curves) + list(compare)
    for pk, P in PAPER_FIGURES.values():
        shared += select_runs(pk, from_kPa(P), loaded=loaded)
    runs = ", ".join(sorted({f"N = {c.N}" for c in curves})) + f", {len(curves)} seed{'s' if len(curves) > 1 else ''}, " \
        + ", ".join(sorted({CONTACT_LAWS.get(c.model, c.model) for c in curves}))
    return make_figure(curves, title=f"{style.packing_style(packing)['label']}, P = {P_kpa:g} kPa\n{runs}",
                       compare=compare, compare_label=f"dashed: P = {other:g} kPa" if compare else None,
                       lims=limits(shared))


def main(argv=None):
    return figure_main("fig_partition", "aniso", 800.0, argv)


if __name__ == "__main__":
    sys.exit(main())
