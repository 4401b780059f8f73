"""House style for the paper's figures: rcParams, deterministic atomic saving, labels.

Usage::

    from postprocess.figures import style
    style.apply()
    fig, ax = style.figure()            # PRE single column, 3.4 in wide
    ax.set_ylabel(style.Q_LABEL)
    style.save(fig, "figures/fig8")     # figures/fig8.pdf and figures/fig8.png

Conventions in labels (see :mod:`postprocess.contract.conventions`): ``q`` is always the
paper's q = (σ_xx − σ_zz)/2 with tension-positive σ (half the soil-mechanics
deviator), ``p`` = −tr σ/3; stresses are plotted in kPa (SI inside files).
"""
from __future__ import annotations

import os
import re

import matplotlib
import numpy as np
from matplotlib.collections import LineCollection, PathCollection
from matplotlib.transforms import Bbox

from postprocess.contract.atomic import atomic_write
from postprocess.contract.units import kPa

# Agg before pyplot is imported anywhere: no display on the lab machines, and the
# raster output must not depend on a GUI backend.
matplotlib.use("Agg")

#: width of a PRE single column [in]
COLUMN_WIDTH = 3.4
#: width of a PRE double column [in]
DOUBLE_WIDTH = 7.0
#: default aspect (height / width)
ASPECT = 0.75
#: raster resolution for the PNG companions [dots per inch]
DPI = 300

# --- labels that name the conventions (paper's q, compression-positive p) ---
# mathtext ($...$) for sub- and superscripts: a literal underscore is never printed
#: the paper's q, named in every label that shows a q
Q_DEF = r"$q = (\sigma_{xx} - \sigma_{zz})/2$"
P_LABEL = r"$p = -\mathrm{tr}\,\sigma/3$ [kPa]"
Q_LABEL = Q_DEF + " [kPa]"
Q_OVER_P_LABEL = r"$q/p$"
#: an axis of q/p: the short label and the q it divides
Q_OVER_P_AXIS = r"$q/p$, " + Q_DEF
QN_OVER_P_LABEL = r"$q_N/p$"
QT_OVER_P_LABEL = r"$q_T/p$"
#: the deviatoric strain and its definition (log box strains, tension-positive; docs/conventions.md)
EPS_Q_DEF = r"$\varepsilon_q = -(2/3)\,[\varepsilon_{zz} - (\varepsilon_{xx} + \varepsilon_{yy})/2]$"
EPS_Q_LABEL = (r"deviatoric strain $\varepsilon_q$ = "
               r"$-(2/3)\,[\varepsilon_{zz} - (\varepsilon_{xx} + \varepsilon_{yy})/2]$")
FABRIC_EPS_LABEL = r"fabric anisotropy $\varepsilon = (15/4)\,(A_{zz} - 1/3)$"
#: what q_N and q_T are, for the figures that plot them (Thornton & Antony 1998)
PARTITION_NOTE = (r"$q_N$, $q_T$: the parts of $q$ carried by the normal and by the tangential contact "
                  r"forces, $q = q_N + q_T$")

#: rcParams of the house style (serif fonts shipped with Debian/matplotlib, no LaTeX)
RC = {
    "backend": "Agg",
    "text.usetex": False,
    "font.family": "serif",
    "font.serif": ["DejaVu Serif", "STIXGeneral", "cmr10", "serif"],
    "mathtext.fontset": "dejavuserif",
    "axes.formatter.use_mathtext": True,
    "font.size": 8.0,
    "axes.labelsize": 8.0,
    "axes.titlesize": 8.0,
    "legend.fontsize": 7.0,
    "xtick.labelsize": 7.0,
    "ytick.labelsize": 7.0,
    "lines.linewidth": 1.0,
    "lines.markersize": 3.5,
    "axes.linewidth": 0.6,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "legend.frameon": False,
    "figure.figsize": (COLUMN_WIDTH, COLUMN_WIDTH * ASPECT),
    "figure.dpi": 100,
    "savefig.dpi": DPI,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.02,
    # deterministic vector output: fixed SVG ids, no embedded timestamps
    "svg.hashsalt": "granular-virtual-lab",
    "svg.fonttype": "path",
    "pdf.fonttype": 42,   # TrueType fonts embedded whole (journals refuse Type 3)
    "ps.fonttype": 42,
    "pdf.compression": 6,
}

#: per-format metadata that keeps files byte-identical between runs
METADATA = {
    "pdf": {"CreationDate": None, "ModDate": None, "Producer": None, "Creator": None},
    "png": {"Software": None},
    "svg": {"Date": None, "Creator": None},
}


def apply(extra=None):
    """Set the house rcParams (idempotent).

    Parameters
    ----------
    extra : dict, optional
        rcParams overriding the house ones for this process.
    """
    matplotlib.rcParams.update(RC)
    if extra:
        matplotlib.rcParams.update(extra)


def pyplot():
    """``matplotlib.pyplot``, imported at the first figure drawn: 1.2 s that a figure module
    imported to write or read its table (``make paper-tables``), which draws nothing, must not pay."""
    import matplotlib.pyplot as plt
    return plt


def figure(width=COLUMN_WIDTH, aspect=ASPECT, nrows=1, ncols=1, **kw):
    """New figure with the house style applied, ``width`` [in], height = width × aspect.

    Returns
    -------
    (matplotlib.figure.Figure, Axes or ndarray of Axes)
    """
    apply()
    kw.setdefault("squeeze", True)
    return pyplot().subplots(nrows, ncols, figsize=(width, width * aspect), **kw)


def stacked(heights, gaps, width=2.75, left=0.55, right=0.1, top=0.4, bottom=0.45, sharex=False):
    """Panels stacked in one column [in]: ``heights`` of the panels, ``gaps`` between them (room
    for a legend or a title under a panel), the column ``width`` with its ``left`` margin for
    the y labels. With ``sharex`` the panels share the x axis and only the lowest shows its
    tick labels. Returns ``(fig, [axes])``."""
    apply()
    h_all = top + sum(heights) + sum(gaps) + bottom
    fig = pyplot().figure(figsize=(left + width + right, h_all))
    w_all = fig.get_figwidth()
    axes, y = [], h_all - top
    for i, h in enumerate(heights):
        y -= h
        axes.append(fig.add_axes([left / w_all, y / h_all, width / w_all, h / h_all],
                                 sharex=axes[0] if (sharex and axes) else None))
        if i < len(gaps):
            y -= gaps[i]
    if sharex:
        for ax in axes[:-1]:
            ax.tick_params(labelbottom=False)
    return fig, axes


def save(fig, prefix, formats=("pdf", "png"), close=False):
    """Write ``prefix.pdf`` and ``prefix.png`` atomically and deterministically.

    Each file is rendered to a temporary file in the destination directory and then
    moved with :func:`os.replace`, so a reader (or ``make``) never sees a half-written
    figure and an interrupted run leaves the previous figure intact.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    prefix : str or os.PathLike
        Output path without extension; parent directories are created.
    formats : sequence of str
        File formats (extensions) to write.
    close : bool
        Close the figure afterwards (frees memory in batch scripts).

    Returns
    -------
    list of str
        The paths written.
    """
    prefix = os.fspath(prefix)
    for ext in formats:  # a prefix given with an extension is tolerated
        if prefix.endswith("." + ext):
            prefix = prefix[: -len(ext) - 1]
    out_dir = os.path.dirname(os.path.abspath(prefix))
    os.makedirs(out_dir, exist_ok=True)
    written = []
    for ext in formats:
        final = f"{prefix}.{ext}"
        atomic_write(final, lambda tmp, ext=ext: fig.savefig(tmp, format=ext, metadata=METADATA.get(ext)),
                     suffix="." + ext)
        written.append(final)
    if close:
        pyplot().close(fig)
    return written


def kpa(values_pa):
    """Pa → kPa for plotting (through :mod:`postprocess.contract.units`)."""
    return kPa(np.asarray(values_pa, dtype=float))


#: marker / colour per packing, shared by all figures so a packing looks the same everywhere
PACKING_STYLE = {
    "aniso": {"color": "C0", "marker": "o", "label": "anisotropic"},
    "iso": {"color": "C3", "marker": "s", "label": "isotropic"},
}


def packing_style(packing):
    """Plot kwargs (color, marker, label) for a packing name; other names get a neutral style."""
    return dict(PACKING_STYLE.get(str(packing), {"color": "0.3", "marker": "^", "label": str(packing)}))


#: offsets tried for a point label [points], with their horizontal alignment: right, above,
#: left, below, then further out
_LABEL_OFFSETS = ((4, 2, "left"), (4, -8, "left"), (-4, 2, "right"), (-4, -8, "right"), (0, 6, "center"),
                  (0, -13, "center"), (10, 8, "left"), (-10, 8, "right"), (10, -14, "left"), (-10, -14, "right"))


def label_points(ax, x, y, texts, fontsize=6, marker_px=4.0):
    """Label points without writing over the data or over each other.

    Each label tries the offsets of ``_LABEL_OFFSETS`` in turn and takes the first whose box
    overlaps no marker (a square of ``marker_px`` half-width around every point of the axes'
    lines), no label placed before it and stays inside the axes; a label that fits nowhere is
    left out. Call it once the axes' limits and the figure's layout are final.

    Returns
    -------
    (list of matplotlib.text.Annotation, int)
        The labels placed, and how many were left out.
    """
    fig = ax.figure
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    obstacles = []
    for ln in ax.get_lines():
        xy = np.column_stack([np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)])
        if ln.get_marker() in (None, "None", "", " ") or not len(xy):
            continue
        for px, py in ax.transData.transform(xy[np.isfinite(xy).all(axis=1)]):
            obstacles.append(Bbox.from_extents(px - marker_px, py - marker_px, px + marker_px, py + marker_px))
    inside = ax.get_window_extent(renderer)
    placed, skipped = [], 0
    for xi, yi, t in zip(x, y, texts):
        for dx, dy, ha in _LABEL_OFFSETS:
            a = ax.annotate(t, (xi, yi), xytext=(dx, dy), textcoords="offset points", ha=ha, fontsize=fontsize)
            bb = a.get_window_extent(renderer)
            ok = (inside.x0 <= bb.x0 and bb.x1 <= inside.x1 and inside.y0 <= bb.y0 and bb.y1 <= inside.y1
                  and not any(bb.overlaps(o) for o in obstacles))
            if ok:
                obstacles.append(bb)
                placed.append(a)
                break
            a.remove()
        else:
            skipped += 1
    return placed, skipped


# --- legends that cover no data, notes that define the symbols -------------------------------
#: where a legend is tried inside a panel, in order, before it goes below the panel
INSIDE_LOCS = ("upper left", "upper right", "lower right", "lower left", "upper center", "lower center",
               "center left", "center right")


def _densify(xy, step):
    """Points along the polyline ``xy`` [display px] at most ``step`` px apart (NaN breaks it)."""
    out = [xy]
    a, b = xy[:-1], xy[1:]
    ok = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)
    a, b = a[ok], b[ok]
    n = np.ceil(np.hypot(*(b - a).T) / step).astype(int) if len(a) else []
    for p, q, k in zip(a, b, n):
        if k > 1:
            out.append(p + np.linspace(0.0, 1.0, k + 1)[1:-1, None] * (q - p))
    return np.concatenate(out)


def drawn_points(ax, step=1.5):
    """Display coordinates [px] of what ``ax`` draws, inside its box: every visible line's
    vertices and the points along its segments (``step`` px apart), markers, error-bar
    segments and scatter points."""
    pts = []
    for ln in ax.get_lines():
        xy = np.asarray(ln.get_xydata(), float).reshape(-1, 2)
        styled = ln.get_linestyle() not in ("None", "none", "", " ")
        marked = ln.get_marker() not in (None, "None", "none", "", " ")
        if ln.get_visible() and len(xy) and (styled or marked):
            d = ln.get_transform().transform(xy)
            pts.append(_densify(d, step) if styled else d)
    for c in ax.collections:
        if not c.get_visible():
            continue
        if isinstance(c, LineCollection):
            pts += [_densify(c.get_transform().transform(np.asarray(s, float)), step) for s in c.get_segments() if len(s)]
        elif isinstance(c, PathCollection) and len(c.get_offsets()):
            pts.append(c.get_offset_transform().transform(np.asarray(c.get_offsets(), float)))
    if not pts:
        return np.zeros((0, 2))
    pts = np.concatenate(pts)
    b = ax.bbox
    pts = pts[np.isfinite(pts).all(axis=1)]
    return pts[(pts[:, 0] >= b.x0) & (pts[:, 0] <= b.x1) & (pts[:, 1] >= b.y0) & (pts[:, 1] <= b.y1)]


def _covers(box, pts, pad):
    return bool(((pts[:, 0] >= box.x0 - pad) & (pts[:, 0] <= box.x1 + pad)
                 & (pts[:, 1] >= box.y0 - pad) & (pts[:, 1] <= box.y1 + pad)).any())


def place_legend(ax, handles=None, labels=None, inside=INSIDE_LOCS, pad_px=3.0, below=None, under=None, **kw):
    """A legend of ``ax`` where it covers none of the panel's data, else below the panel.

    The locations of ``inside`` are tried in turn (matplotlib's ``loc="best"`` avoids only the
    vertices of the lines, not their segments); the first whose box, widened by ``pad_px``,
    holds no point of :func:`drawn_points` is kept. If none is free the legend goes under
    the x label of the panel ``under`` (default ``ax``; the lowest of stacked panels), with
    ``below`` (dict) updating ``kw`` there (e.g. more columns). Call it once the panel's limits
    are final.
    """
    fig = ax.figure
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    elif labels is None:
        labels = [h.get_label() for h in handles]
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    pts = drawn_points(ax)
    for loc in inside:
        leg = ax.legend(handles, labels, loc=loc, **kw)
        box = leg.get_window_extent(r)
        if not _covers(box, pts, pad_px) and ax.bbox.x0 <= box.x0 and box.x1 <= ax.bbox.x1:
            return leg
        leg.remove()
    under = under or ax
    tb = under.get_tightbbox(r)
    y = (tb.y0 - under.bbox.y0) / under.bbox.height - 0.02
    kw = dict(kw, **(below or {}))
    return under.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, y), **kw)


def legend_below(fig, axes, handles, labels, gap=0.02, **kw):
    """One figure legend for ``axes`` (side by side), centred under their x labels."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    y0 = min(ax.get_tightbbox(r).y0 for ax in axes)          # display px
    x0 = min(ax.bbox.x0 for ax in axes)
    x1 = max(ax.bbox.x1 for ax in axes)
    fx, fy = fig.transFigure.inverted().transform(((x0 + x1) / 2, y0))
    return fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(fx, fy - gap), **kw)


def _shown_len(token):
    """About how many characters ``token`` shows once its mathtext is set."""
    t = re.sub(r"\\[a-zA-Z]+", "x", token.replace("$", ""))
    return len(re.sub(r"[{}_^]", "", t))


def wrap_math(text, chars):
    """``text`` broken into lines of at most ``chars`` shown characters, never inside ``$…$``."""
    lines = []
    for para in text.split("\n"):
        tokens = re.findall(r"(?:\$[^$]*\$|[^\s$])+", para)
        line, n = [], 0
        for tok in tokens:
            k = _shown_len(tok)
            if line and n + 1 + k > chars:
                lines.append(" ".join(line))
                line, n = [], 0
            line.append(tok)
            n += k + (1 if n else 0)
        lines.append(" ".join(line))
    return "\n".join(lines)


def add_note(fig, text, fontsize=6.0, gap_in=0.04, width_in=None):
    """A caption (wrapped) under everything ``fig`` draws: the definitions of its symbols.

    Returns the Text (gid ``note``)."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    bb = fig.get_tightbbox(r)                      # [in]
    width_in = width_in or bb.width
    chars = max(30, int(width_in * 72.0 / (0.52 * fontsize)))
    w, h = fig.get_size_inches()
    return fig.text(bb.x0 / w, (bb.y0 - gap_in) / h, wrap_math(text, chars), ha="left", va="top",
                    fontsize=fontsize, gid="note")
