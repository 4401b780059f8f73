"""What a referee checks, on every figure module, drawn from the committed tables.

For each figure module of :mod:`postprocess.figures` the figure is built from the tables in
``docs/figures`` (or from small synthetic inputs where it needs products: a run figure from a
synthetic triaxial product, the packing drawing from a 200-sphere Powell deposit, Figs. 1–3
from the theory on a coarse pressure grid) and checked, from matplotlib's own geometry (window
extents in display coordinates, not pixels):

* no legend box overlaps what is plotted: every Line2D's points and the segments between them,
  every marker, every error bar and scatter point of every panel;
* ≤ 6 entries per legend, no text below 5.5 pt (readable at column width);
* every axis label names the quantity plotted (``q/p``, ``kPa``, ``ε_q`` …, per figure below);
* nothing plotted is cut off by the axis ranges, and the data fill the ranges (≥ 60 % of
  each axis; a theory curve drawn over a chosen range does not count as data where the
  figure says so);
* the error bars are visible (line width ≥ 0.4 pt, opacity ≥ 0.5);

and, per figure, the defects a referee found (issue 31): the run figure's q/p axis and its
definitions, Fig. 8's top panel showing the measures the README's claim rests on, the plateau
measure labelled ill-conditioned, Fig. 1's ε = 0 curve above the axis and its p₁ dot in the
legend, the packing drawing's density and its a(θ) curves explained.
"""
from __future__ import annotations

import contextlib
import csv
import json
import os
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import LineCollection, PathCollection  # noqa: E402

from postprocess.figures import style  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TABLES = os.path.join(REPO, "docs", "figures")
#: the paper campaign's committed tables (docs/loci.md, "At the paper's conditions")
PAPER_TABLES = os.path.join(REPO, "docs", "figures", "paper")

#: smallest font a column-width figure may carry [pt]
MIN_FONT_PT = 5.5
#: most entries in one legend
MAX_ENTRIES = 6
#: least share of each axis the data must fill
MIN_FILL = 0.6


# -------------------------------------------------------------------------------------------
# building the figures
# -------------------------------------------------------------------------------------------
@contextlib.contextmanager
def _captured():
    """Figures a ``main`` would save, kept instead of written."""
    made = []
    save = style.save
    style.save = lambda fig, prefix, **kw: made.append(fig) or []
    try:
        yield made
    finally:
        style.save = save


def _emt(name):
    import importlib
    mod = importlib.import_module(f"postprocess.figures.{name}")
    with _captured() as made:
        assert mod.main(["--out", "unused", "--n-p", "24"]) == 0
    return made[0]


def _partition(packing, P):
    from postprocess.figures import fig_partition
    loaded = fig_partition.read_table(os.path.join(TABLES, fig_partition.TABLE))
    return fig_partition.paper_figure(packing, P, loaded=loaded)


def _fig4():
    from postprocess.figures import fig4
    return fig4.make_figure(fig4.read_table(os.path.join(TABLES, "fig4_data.csv")))


def _fig8():
    from postprocess.figures import fig8
    return fig8.make_figure(fig8.load_tables(TABLES))


def _corners():
    from postprocess.figures import fig8, fig_corners
    return fig_corners.make_figure(fig8.load_tables(PAPER_TABLES))


def series_tables(slope=3.0, seed=11):
    """Loci tables of a synthetic fabric series: four states at one density, ε −0.03…+0.03,
    3 seeds each, elastic-limit b = 0.9 + ``slope`` ε (tests/postprocess/test_loci_measures.py)."""
    from postprocess import loci
    from postprocess.contract import tables as TBL
    from tests.postprocess.test_loci_measures import PRESSURES, _series_state
    rng = np.random.default_rng(seed)
    four = (100, 400, 1600, 5000)
    rows = (_series_state("aniso-dense", 0.028, PRESSURES / 1e3, rng, slope=slope)
            + _series_state("series-r0", 0.017, four, rng, slope=slope)
            + _series_state("series-r3", -0.001, four, rng, slope=slope)
            + _series_state("series-r-1", -0.028, four, rng, slope=slope))
    return {"runs": loci.table_columns(rows, TBL.LOCI_RUNS)}


def _fabric():
    from postprocess.figures import fig_fabric
    return fig_fabric.make_figure(series_tables())


def _checks():
    from postprocess.figures import fig_checks
    from tests.postprocess.test_fig_paper_conditions import check_tables
    return fig_checks.make_figure(check_tables())


def _dem_vs_emt():
    from postprocess.figures import fig_dem_vs_emt
    return fig_dem_vs_emt.make_figure(fig_dem_vs_emt.load_table(TABLES))


def _sliding():
    from postprocess import mobilisation
    from postprocess.figures import fig_sliding
    return fig_sliding.make_figure(mobilisation.read_csv(os.path.join(TABLES, "fig_sliding.csv")))


def _study():
    from postprocess.figures import fig_study
    with open(os.path.join(REPO, "docs", "study", "study.json")) as f:
        return fig_study.make_figure(json.load(f))


def write_run_like(path, packing="aniso", P=800e3, seed=1):
    """A triaxial product whose records are one committed run's curves (``partition.csv``:
    q/p, q_N/p, q_T/p against ε_q at p = P held), its q_T-plateau onset in the summary."""
    from postprocess.contract.writer import RunWriter
    from postprocess.figures import fig_partition
    from tests.postprocess.fixtures import _diag3, _write_all
    c = [c for c in fig_partition.read_table(os.path.join(TABLES, fig_partition.TABLE))
         if c.packing == packing and c.P == P and c.seed == seed][0]
    eps, n = c.eps_q, len(c.eps_q)
    q, qT = c.q_over_p * P, c.qT_over_p * P
    prm = {"P": float(P), "packing": packing, "N": c.N, "seed": seed, "model": c.model, "inertial_number": 1e-3}
    w = RunWriter(path, "triaxial", prm, creator="tests/postprocess/test_figures.py")
    sig = _diag3(-P + 2 * q / 3, -P + 2 * q / 3, -P - 4 * q / 3)      # p = P, paper's q = q
    sig_T = _diag3(2 * qT / 3, 2 * qT / 3, -4 * qT / 3)
    _write_all(w, np.arange(n) * 100, np.arange(n) * 1e-4, {
        "strain": np.stack([0.5 * eps, 0.5 * eps, -eps], axis=1), "stress": sig, "stress_contact": sig,
        "stress_normal": sig - sig_T, "stress_tangential": sig_T, "mean_pressure": np.full(n, P)})
    i = int(np.searchsorted(eps, c.onset))
    w.summary(P_Pa=float(P), yield_eps_q=float(eps[i]), yield_q_over_p=float(c.q_over_p[i]), yield_reached=True)
    w.finish()
    return path


def _run(tmp):
    from postprocess.figures import fig_run
    # aniso 5000 kPa seed 1: a run whose curves leave no corner free ("best" put the legend on q_N/p)
    return fig_run.make_figure(write_run_like(os.path.join(str(tmp), "triax_P5000.h5"), "aniso", 5000e3, 1))


def _packing(tmp):
    from postprocess.figures import fig_packing
    from yade_scripts.packing import powell
    path = os.path.join(str(tmp), "aniso-N200.h5")
    assert powell.main(["--n", "200", "--seed", "1", "--out", path]) == 0
    return fig_packing.make_figure(path)


BUILDERS = {
    "fig1": lambda tmp: _emt("fig1"),
    "fig2": lambda tmp: _emt("fig2"),
    "fig3": lambda tmp: _emt("fig3"),
    "fig4": lambda tmp: _fig4(),
    "fig5": lambda tmp: _partition("iso", 800.0),
    "fig6": lambda tmp: _partition("aniso", 800.0),
    "fig7": lambda tmp: _partition("aniso", 5000.0),
    "fig8": lambda tmp: _fig8(),
    "fig_corners": lambda tmp: _corners(),
    "fig_fabric": lambda tmp: _fabric(),
    "fig_checks": lambda tmp: _checks(),
    "fig_dem_vs_emt": lambda tmp: _dem_vs_emt(),
    "fig_sliding": lambda tmp: _sliding(),
    "fig_study": lambda tmp: _study(),
    "fig_run": _run,
    "fig_packing": _packing,
}


def test_every_figure_module_is_checked():
    """A new figure module gets a builder here (fig_partition is Figs. 5–7's module)."""
    here = os.path.join(REPO, "postprocess", "figures")
    mods = {f[:-3] for f in os.listdir(here) if re.fullmatch(r"fig\w*\.py", f)}
    assert mods - {"fig_partition"} <= set(BUILDERS), sorted(mods - set(BUILDERS))


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = BUILDERS[name](tmp_path_factory.mktemp(name))
            cache[name].canvas.draw()
        return cache[name]
    yield get
    plt.close("all")


# -------------------------------------------------------------------------------------------
# geometry: what is plotted, in display coordinates
# -------------------------------------------------------------------------------------------
def _panels(fig):
    """The data axes of ``fig`` (colour bars left out)."""
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


def _densify(xy, step=1.5):
    """Points along the polyline ``xy`` (display coordinates) at most ``step`` px apart
    (a NaN breaks the line)."""
    out = [xy]
    a, b = xy[:-1], xy[1:]
    ok = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)
    a, b = a[ok], b[ok]
    n = np.ceil(np.hypot(*(b - a).T) / step).astype(int)
    for p, q, k in zip(a, b, n):
        if k > 1:
            t = np.linspace(0.0, 1.0, k + 1)[1:-1, None]
            out.append(p + t * (q - p))
    return np.concatenate(out)


def _has_line(ln):
    return ln.get_linestyle() not in ("None", "none", "", " ") and ln.get_linewidth() > 0


def _has_marker(ln):
    return ln.get_marker() not in (None, "None", "none", "", " ")


def plotted(ax, data_only=False, skip=()):
    """Display coordinates of everything drawn in ``ax``: the vertices of each visible Line2D and
    the points along its segments, its markers, error-bar segments, scatter points.

    ``data_only``: only what is placed in data coordinates (no axhline/axvline, whose other
    coordinate is the axes'); ``skip``: gid prefixes left out.
    """
    pts = []
    for ln in ax.get_lines():
        gid = ln.get_gid() or ""
        if not ln.get_visible() or (skip and gid.startswith(tuple(skip))):
            continue
        if data_only and ln.get_transform() != ax.transData:
            continue
        xy = np.asarray(ln.get_xydata(), float).reshape(-1, 2)
        if not len(xy) or not (_has_line(ln) or _has_marker(ln)):
            continue
        d = ln.get_transform().transform(xy)
        pts.append(_densify(d) if _has_line(ln) else d)
    for c in ax.collections:
        gid = c.get_gid() or ""
        if not c.get_visible() or (skip and gid.startswith(tuple(skip))):
            continue
        if isinstance(c, LineCollection):
            tr = c.get_transform()
            if data_only and tr != ax.transData:
                continue
            for seg in c.get_segments():
                if len(seg):
                    pts.append(_densify(tr.transform(np.asarray(seg, float))))
        elif isinstance(c, PathCollection):
            off = np.asarray(c.get_offsets(), float).reshape(-1, 2)
            if len(off):
                pts.append(c.get_offset_transform().transform(off))
    pts = np.concatenate(pts) if pts else np.zeros((0, 2))
    return pts[np.isfinite(pts).all(axis=1)]


def _inside(pts, bbox, pad=0.0):
    return ((pts[:, 0] >= bbox.x0 - pad) & (pts[:, 0] <= bbox.x1 + pad)
            & (pts[:, 1] >= bbox.y0 - pad) & (pts[:, 1] <= bbox.y1 + pad))


def _legends(fig):
    out = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    return out + list(fig.legends)


def _texts(fig):
    import matplotlib.text
    return [t for t in fig.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text().strip()]


_MATH = ((r"\varepsilon", "ε"), (r"\epsilon", "ε"), (r"\sigma", "σ"), (r"\gamma", "γ"), (r"\Delta", "Δ"),
         (r"\theta", "θ"), (r"\phi", "φ"), (r"\mu", "μ"), (r"\omega", "ω"), (r"\chi", "χ"), (r"\propto", "∝"),
         (r"\cos", "cos "), (r"\mathrm", ""), (r"\hat", "^"), (r"\tilde", "~"), (r"\frac", ""), (r"\,", " "),
         (r"\;", " "), (r"\left", ""), (r"\right", ""), ("−", "-"), ("$", ""), ("{", ""), ("}", ""))


def plain(s):
    """A label as a reader reads it: mathtext commands replaced by their letters, no braces."""
    for a, b in _MATH:
        s = s.replace(a, b)
    return re.sub(r"\s+", " ", s)


def all_text(fig):
    return "\n".join(plain(t.get_text()) for t in _texts(fig))


# -------------------------------------------------------------------------------------------
# the checks every figure passes
# -------------------------------------------------------------------------------------------
NAMES = sorted(BUILDERS)


def legend_hits(fig):
    """``[(legend's first entry, panel's y label, points covered)]`` for every legend of ``fig``
    that covers a plotted point of any panel (empty: no legend covers data)."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    out = []
    for leg in _legends(fig):
        box = leg.get_window_extent(r)
        for ax in _panels(fig):
            pts = plotted(ax)
            pts = pts[_inside(pts, ax.bbox)]          # what is drawn (the axes clip the rest)
            hit = pts[_inside(pts, box, pad=1.0)]
            if len(hit):
                first = leg.get_texts()[0].get_text() if leg.get_texts() else ""
                out.append((first, plain(ax.get_ylabel()), len(hit)))
    return out


@pytest.mark.parametrize("name", NAMES)
def test_no_legend_covers_data(figures, name):
    hits = legend_hits(figures(name))
    assert not hits, f"{name}: legends covering plotted points (first entry, panel, points): {hits}"


@pytest.mark.parametrize("name", NAMES)
def test_at_most_six_legend_entries(figures, name):
    for leg in _legends(figures(name)):
        n = len(leg.get_texts())
        assert n <= MAX_ENTRIES, f"{name}: a legend with {n} entries"


@pytest.mark.parametrize("name", NAMES)
def test_readable_at_column_width(figures, name):
    for t in _texts(figures(name)):
        assert t.get_fontsize() >= MIN_FONT_PT, f"{name}: {t.get_text()!r} at {t.get_fontsize():.1f} pt"


@pytest.mark.parametrize("name", NAMES)
def test_axis_ranges_fit_the_data(figures, name):
    fig = figures(name)
    skip = NOT_DATA.get(name, ())
    for ax in _panels(fig):
        every = plotted(ax, data_only=True)
        cut = every[~_inside(every, ax.bbox, pad=0.01 * max(ax.bbox.width, ax.bbox.height))]
        assert not len(cut), f"{name}: {len(cut)} plotted points outside the ranges of '{plain(ax.get_ylabel())[:40]}'"
        pts = plotted(ax, data_only=True, skip=skip)
        if len(pts) < 2:
            continue
        for k, (lo, hi) in enumerate(((ax.bbox.x0, ax.bbox.x1), (ax.bbox.y0, ax.bbox.y1))):
            fill = (pts[:, k].max() - pts[:, k].min()) / (hi - lo)
            assert fill >= MIN_FILL, (f"{name}: the data fill {fill:.0%} of the {'xy'[k]} axis of "
                                      f"'{plain(ax.get_ylabel())[:40]}'")


@pytest.mark.parametrize("name", NAMES)
def test_error_bars_visible(figures, name):
    for ax in _panels(figures(name)):
        for c in ax.collections:
            if isinstance(c, LineCollection) and len(c.get_segments()):
                assert min(c.get_linewidths()) >= 0.4, f"{name}: error bars {c.get_linewidths()} pt wide"
                assert (c.get_alpha() is None) or c.get_alpha() >= 0.5, f"{name}: error bars at alpha {c.get_alpha()}"


#: per figure: (panel index, axis, what its label must name); a label is read through plain()
LABELS = {
    "fig1": [(0, "y", ["^γ", "E_xx - E_zz"]), (0, "x", ["p = -tr σ/3", "kPa"])],
    "fig2": [(0, "y", ["^Δ", "E_xx", "E_zz"]), (-1, "x", ["p = -tr σ/3", "kPa"]), (-1, "y", ["^Δ/^Δ(ε=0) - 1", "%"])],
    "fig3": [(0, "y", ["q = (σ_xx - σ_zz)/2", "kPa"]), (0, "x", ["p = -tr σ/3", "kPa"])],
    "fig4": [(0, "y", ["ε", "A_zz"]), (0, "x", ["φ"]), (1, "y", ["coordination k"])],
    "fig8": [(0, "y", ["q = (σ_xx - σ_zz)/2", "kPa"]), (-1, "x", ["p = -tr σ/3", "kPa"]), (1, "y", ["q/p"])],
    "fig_corners": [(0, "y", ["q = (σ_xx - σ_zz)/2", "kPa"]), (0, "x", ["p = -tr σ/3", "kPa"]),
                    (1, "y", ["q/p", "elastic limit"]), (2, "y", ["q/p", "peak"]), (-1, "x", ["p = -tr σ/3", "kPa"])],
    "fig_fabric": [(0, "y", ["b", "q ∝ p^b", "elastic limit"]), (1, "y", ["q/p", "elastic limit"]),
                   (1, "x", ["ε", "A_zz"])],
    "fig_checks": [(0, "y", ["q/p", "q = (σ_xx - σ_zz)/2", "elastic limit"]), (-1, "x", ["p = -tr σ/3", "kPa"])],
    "fig_dem_vs_emt": [(0, "y", ["q = (σ_xx - σ_zz)/2", "kPa"]), (0, "x", ["p = -tr σ/3", "kPa"]),
                       (1, "y", ["q/p", "q = (σ_xx - σ_zz)/2"]), (1, "x", ["ε", "A_zz"])],
    "fig_sliding": [(0, "y", ["sliding fraction"]), (0, "x", ["kPa"]), (1, "y", ["m = |f_t|/(μ f_n)"]),
                    (1, "x", ["kPa"])],
    "fig_study": [(0, "y", ["q/p", "%"]), (0, "x", ["particle-steps"])],
    "fig_run": [(0, "y", ["q/p", "q_N/p", "q_T/p", "q = (σ_xx - σ_zz)/2"]), (0, "x", ["ε_q = ", "ε_zz"])],
    "fig_packing": [(1, "x", ["cos θ", "n_z"]), (1, "y", ["density", "per unit", "cos θ"])],
}
for _n in ("fig5", "fig6", "fig7"):
    LABELS[_n] = [(0, "y", ["q/p", "q_N/p", "q_T/p", "q = (σ_xx - σ_zz)/2"]), (0, "x", ["ε_q = ", "ε_zz"])]

#: gid prefixes of curves that are theory drawn over a chosen range, not data (axis fill)
NOT_DATA = {"fig_dem_vs_emt": ("omega", "emt"), "fig3": (), "fig1": (), "fig_fabric": ("emt_b", "trend")}


@pytest.mark.parametrize("name", NAMES)
def test_axis_labels_name_what_is_plotted(figures, name):
    panels = _panels(figures(name))
    for i, axis, must in LABELS[name]:
        label = plain(getattr(panels[i], f"get_{axis}label")())
        for m in must:
            assert m in label, f"{name}: panel {i} {axis} label {label!r} does not name {m!r}"


@pytest.mark.parametrize("name", ["fig_run", "fig5", "fig6", "fig7"])
def test_partition_symbols_defined(figures, name):
    """q_N and q_T (and ε_q, in the x label) are defined on the figure."""
    text = all_text(figures(name))
    assert re.search(r"q_N[^\n]*normal", text) and re.search(r"q_T[^\n]*tangential", text), text


# -------------------------------------------------------------------------------------------
# the defects of issue 31, one by one
# -------------------------------------------------------------------------------------------
def _measures():
    """README's numbers: b and its interval of each (packing, measure) over all pressures."""
    out = {}
    with open(os.path.join(TABLES, "loci_measures.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    pmin = min(float(r["P_Pa"]) for r in csv.DictReader(open(os.path.join(TABLES, "loci_points.csv"))))
    for r in rows:
        if float(r["P_min_Pa"]) == pmin:
            out[(r["packing"], r["measure"])] = tuple(float(r[k]) for k in ("b", "b_lo", "b_hi"))
    return out


def _two(x):
    """A README number: two decimals, a typographic minus."""
    return f"{float(x):.2f}".replace("-", "−")


def test_readme_headline_numbers_are_the_tables():
    """The README states the paper's claim as the committed claim table has it: the elastic-limit b
    of the dense pair and their Δb with its interval (Hertz–Mindlin, N = 2000, every pressure)."""
    with open(os.path.join(PAPER_TABLES, "loci_measures_claim.csv"), newline="") as f:
        row = next(r for r in csv.DictReader(f) if (r["comparison"], r["measure"], r["model"], r["N"]) ==
                   ("claim", "elastic", "hertz", "2000") and float(r["P_min_Pa"]) == 0)
    readme = open(os.path.join(REPO, "README.md")).read()
    assert f"b = {_two(row['b_a'])} and {_two(row['b_b'])}" in readme, (row["b_a"], row["b_b"])
    want = f"Δb = {_two(row['delta_b'])} [{_two(row['delta_b_lo'])}, {_two(row['delta_b_hi'])}]"
    assert want in readme, want


def test_fig8_top_panel_shows_the_headline_measures(figures):
    fig = figures("fig8")
    top = _panels(fig)[0]
    legend_text = "\n".join(t.get_text() for leg in _legends(fig) for t in leg.get_texts())
    for (packing, measure), (b, lo, hi) in _measures().items():
        if measure in ("peak", "fixed"):
            assert f"{b:.3f} [{lo:.3f}, {hi:.3f}]" in legend_text, (packing, measure)
            gids = {ln.get_gid() for ln in top.get_lines()}
            assert f"{measure}:{packing}" in gids, (measure, packing, sorted(g for g in gids if g))
    # the paper's form: squares for the anisotropic packing, diamonds for the isotropic one
    marks = {ln.get_gid(): ln.get_marker() for ln in top.get_lines() if ln.get_gid()}
    assert marks["peak:aniso"] == "s" and marks["peak:iso"] == "D"
    # the plateau measure, wherever shown, is labelled ill-conditioned; its b is not the headline
    text = all_text(fig)
    b, lo, hi = _measures()[("aniso", "plateau")]
    for line in text.splitlines():
        if f"{b:.3f}" in line:
            assert "ill-conditioned" in text
    assert "plateau" not in plain(top.get_title()).lower() or "ill-conditioned" in plain(top.get_title())


def test_fig8_panels_share_one_p_axis_and_define_their_symbols(figures):
    fig = figures("fig8")
    panels = _panels(fig)
    assert len({ax.get_xscale() for ax in panels}) == 1, [ax.get_xscale() for ax in panels]
    text = all_text(fig)
    for ax in panels:
        if re.search(r"\bM\b", plain(ax.get_ylabel())):
            assert re.search(r"\bM = ", text), "M is plotted but not defined"


def test_dem_vs_emt_panel_b_fits_its_data(figures):
    """Panel (b): the DEM points, their error bars and their match lines fill the ε axis."""
    axe = _panels(figures("fig_dem_vs_emt"))[1]
    pts = plotted(axe, data_only=True, skip=("omega",))
    span = (pts[:, 0].max() - pts[:, 0].min()) / axe.bbox.width
    assert span >= 0.8, f"panel (b)'s data fill {span:.0%} of its ε axis"


def test_fig1_eps0_curve_above_the_axis_and_p1_in_the_legend(figures):
    fig = figures("fig1")
    ax = _panels(fig)[0]
    zero = [ln for ln in ax.get_lines() if re.fullmatch(r"ε=0(\D.*)?", plain(ln.get_label()).replace(" ", ""))]
    assert zero, [ln.get_label() for ln in ax.get_lines()]
    y = zero[0].get_transform().transform(zero[0].get_xydata())[:, 1]
    assert np.all(y >= ax.bbox.y0 + 2.0), "the ε = 0 curve lies on the x axis"
    legend_text = "\n".join(t.get_text() for leg in _legends(fig) for t in leg.get_texts())
    dots = [ln for ln in ax.get_lines() if _has_marker(ln) and not _has_line(ln)]
    assert dots and all(ln.get_label() in legend_text for ln in dots), "the p₁ dot has no legend entry"
    assert "p₁" in legend_text or "p_1" in plain(legend_text)


def test_packing_density_and_its_curves_explained(figures):
    """The measured density of |cos θ| and the a(θ) curve share their second moment ⟨cos²θ⟩ =
    A_zz (the curve's ε is the measured one); the figure says why their shapes differ."""
    fig = figures("fig_packing")
    bx = _panels(fig)[1]
    hist = [ln for ln in bx.get_lines() if (ln.get_gid() or "") == "density"]
    curve = [ln for ln in bx.get_lines() if (ln.get_gid() or "") == "a_theta:measured"]
    assert hist and curve, [ln.get_gid() for ln in bx.get_lines()]
    u, d = (np.asarray(v, float) for v in hist[0].get_data())
    cu, ca = (np.asarray(v, float) for v in curve[0].get_data())
    width = 1.0 / len(u)
    assert np.sum(d) * width == pytest.approx(1.0, abs=1e-9)           # a density per unit |cos θ|
    m2_hist = np.sum(d * u ** 2) * width
    m2_curve = np.trapz(ca * cu ** 2, cu)
    assert m2_curve == pytest.approx(m2_hist, abs=0.01)                 # same ⟨cos²θ⟩ = A_zz
    text = all_text(fig)
    assert "A_zz" in text and "second moment" in text, text
