"""Every figure script on small fixture files; the plotted numbers are read back from
the Line2D objects (not pixels)."""
import os

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from postprocess import loci  # noqa: E402

from postprocess import loci_io
from postprocess.figures import all as all_figures  # noqa: E402
from postprocess.figures import fig4, fig5, fig6, fig7, fig8, fig_dem_vs_emt, fig_partition, style  # noqa: E402
from postprocess.figures.cli import lines_by_gid  # noqa: E402
from postprocess.runs import load_triaxial  # noqa: E402
from postprocess.contract.units import from_kPa, kPa  # noqa: E402
from tests.postprocess.fixtures import triax_path, write_compress, write_triaxial  # noqa: E402

PRESSURES = (100e3, 800e3, 5000e3)


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A tiny lab: runs/ with both packings at three pressures, a compress product, loci."""
    root = tmp_path_factory.mktemp("lab")
    runs = root / "runs"
    truths = {}
    for packing, M in (("aniso", 0.30), ("iso", 0.40)):
        for P in PRESSURES:
            qT = 0.15 * P
            qN = M * P / (1 - 2 * M / 3) - qT  # q/p = M at the plateau (p = P + 2q/3)
            truths[(packing, P)] = write_triaxial(triax_path(runs, packing, P), P=P, packing=packing,
                                                  qT_inf=qT, qN_inf=qN, x_n=0.002, noise=0.01, n=250)
    comp = write_compress(str(runs / "aniso-N500-s1" / "compress.h5"))
    # the settled heap beside the anisotropic runs: its last fabric_eps is 0.06 + 0.02 = 0.08
    write_compress(str(runs / "aniso-N500-s1" / "settled.h5"), eps0=0.12, eps_min=0.06)
    tables = loci.build(loci.find_triaxial(str(runs)))
    loci_h5 = loci_io.write_hdf5(tables, str(root / "results" / "loci.h5"))
    return {"root": root, "runs": runs, "truths": truths, "compress": comp, "loci": loci_h5,
            "tables": tables}


def test_style_apply_and_deterministic_save(tmp_path):
    fig, ax = style.figure()
    assert fig.get_figwidth() == pytest.approx(style.COLUMN_WIDTH)
    assert matplotlib.rcParams["svg.hashsalt"] and not matplotlib.rcParams["text.usetex"]
    ax.plot([0, 1], [0, 1])
    a = style.save(fig, tmp_path / "x")
    b1 = [open(p, "rb").read() for p in a]
    style.save(fig, tmp_path / "x")
    assert [open(p, "rb").read() for p in a] == b1  # byte-identical on a second save
    assert sorted(os.listdir(tmp_path)) == ["x.pdf", "x.png"]  # no temporary left behind
    assert style.Q_DEF in style.Q_LABEL and r"\sigma_{xx} - \sigma_{zz}" in style.Q_DEF
    pdf = open(a[0], "rb").read()
    assert b"/FontFile2" in pdf and b"/Type3" not in pdf  # TrueType fonts embedded, no Type 3
    plt.close(fig)


def test_fig4_fabric(lab):
    fig = fig4.make_figure([lab["compress"]["path"]])
    (x, y), = lines_by_gid(fig, "fabric_eps:").values()
    np.testing.assert_allclose(x, lab["compress"]["solid_fraction"])
    np.testing.assert_allclose(y, lab["compress"]["fabric_eps"])
    fig2 = fig4.make_figure([lab["compress"]["path"]], x="strain")
    (x2, _), = lines_by_gid(fig2, "fabric_eps:").values()
    np.testing.assert_allclose(x2, -3 * lab["compress"]["strain"])  # ε_v = −tr ε
    plt.close("all")


@pytest.mark.parametrize("mod,packing,P", [(fig5, "iso", 800e3), (fig6, "aniso", 800e3), (fig7, "aniso", 5000e3)])
def test_partition_figures(lab, mod, packing, P):
    assert (mod.PACKING, from_kPa(mod.P_KPA)) == (packing, P)
    curves = fig_partition.select_runs(packing, P, root=str(lab["runs"]))
    assert len(curves) == 1
    fig = mod.make_figure(curves)
    t = lab["truths"][(packing, P)]
    lines = lines_by_gid(fig)
    np.testing.assert_allclose(lines["q_over_p:0"][0], t["eps_q"])
    np.testing.assert_allclose(lines["q_over_p:0"][1], t["q"] / t["p"], rtol=1e-12)
    np.testing.assert_allclose(lines["qN_over_p:0"][1], t["q_N"] / t["p"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(lines["qT_over_p:0"][1], t["q_T"] / t["p"], rtol=1e-12)
    onset = lines["onset:0"][0][0]
    assert onset == pytest.approx(t["onset_strain"], abs=0.012)
    plt.close("all")


def test_fig8_points_fits_and_the_plateau_panel(lab):
    """(a): the fixed-strain measure's seed means and power law (the synthetic records have no
    peak); (c): q/p at the q_T plateau onset with its Mohr–Coulomb M."""
    from postprocess import loci_measures
    tables, _ = loci_io.read_hdf5(lab["loci"])
    fig = fig8.make_figure(tables)
    L = lines_by_gid(fig)
    pts = tables["points"]
    fixed = loci.aggregate(loci_measures.measure_rows(fig8.runs_rows(tables["runs"]), "fixed"))
    assert not any(g.startswith("peak:") for g in L)
    for packing, M in (("aniso", 0.30), ("iso", 0.40)):
        sel = pts["packing"] == packing
        px, qp = L[f"qp:{packing}"]
        np.testing.assert_allclose(px, kPa(pts["p_Pa"][sel]))
        np.testing.assert_allclose(qp, pts["q_over_p"][sel])
        # q/p at the q_T plateau onset (the detector estimates the 2 % settling strain of q_T)
        np.testing.assert_allclose(qp, M, rtol=0.05)
        ox, oy = L[f"qp_fit_origin:{packing}"]
        f = fig8.fit_row(tables["fits"], next(k for k in fig8.groups(pts) if k[0] == packing), "origin")
        np.testing.assert_allclose(oy, f["M"])
        assert oy[0] == pytest.approx(M, rel=0.03)
        assert f"qp_fit_power:{packing}" in L
        fx, fy = L[f"fixed:{packing}"]
        want = [r for r in fixed if r["packing"] == packing]
        np.testing.assert_allclose(fx, kPa(np.array([r["p_Pa"] for r in want])))
        np.testing.assert_allclose(fy, kPa(np.array([r["q_Pa"] for r in want])))
        lx, ly = L[f"fit_fixed:{packing}"]
        assert np.all(np.diff(ly) > 0) and f"qp_fit_fixed:{packing}" in L
    assert fig.axes[0].get_ylabel() == style.Q_LABEL
    assert "ill-conditioned" in fig.axes[2].get_title()
    plt.close("all")


def test_fig_dem_vs_emt(lab):
    from postprocess import dem_vs_emt
    tables, _ = loci_io.read_hdf5(lab["loci"])
    t = dem_vs_emt.build(tables)
    s = {k[0]: v for k, v in fig_dem_vs_emt.structure(t).items()}
    assert s["aniso"]["eps"] == pytest.approx(0.05, abs=1e-12) and s["iso"]["eps"] == pytest.approx(0.002, abs=1e-12)
    assert s["aniso"]["k"] == pytest.approx(5.0) and s["aniso"]["phi"] == pytest.approx(0.64)
    fig = fig_dem_vs_emt.make_figure(t)
    L = lines_by_gid(fig)
    for packing in ("aniso", "iso"):
        px, qy = L[f"emt:{packing}"]
        q_ref, used, _ = fig_dem_vs_emt.emt_locus(from_kPa(px), s[packing]["eps"], 5.0, 0.64)
        np.testing.assert_allclose(qy, kPa(q_ref))
        assert used["eps"] == pytest.approx(s[packing]["eps"])
        dx, _ = L[f"dem:{packing}"]
        np.testing.assert_allclose(np.sort(dx), np.sort(kPa(tables["points"]["p_Pa"][tables["points"]["packing"] == packing])))
        # (b): each point at its ε, joined to the ε where ω equals its q/p
        ex, ey = L[f"dem_qp:{packing}"]
        sel = t["packing"] == packing
        np.testing.assert_allclose(ex, t["fabric_eps0"][sel])
        np.testing.assert_allclose(ey, t["q_over_p"][sel])
        mx, my = L[f"match:{packing}:0"]
        assert dem_vs_emt.omega(mx[1]) == pytest.approx(my[1], rel=1e-8)
    ox, oy = L["omega"]
    assert np.all(np.diff(oy) > 0)       # ω grows with ε between the sliding thresholds
    plt.close("all")


#: the figures of the paper's conditions: the corner states' and the fabric series' elastic limit
NEEDS_THE_PAPER_CAMPAIGN = ("fig_corners", "fig_fabric", "fig_checks")


def test_mains_write_or_skip(lab, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(lab["root"])  # runs/ and results/loci.h5 where the defaults look
    assert all_figures.main(["--outdir", str(tmp_path / "figs")]) == 0
    err = capsys.readouterr().err
    for name in all_figures.FIGURES:
        if name in NEEDS_THE_PAPER_CAMPAIGN:      # this lab's runs have no elastic limit: skipped, said so
            assert f"{name}: skipped: " in err and not (tmp_path / "figs" / f"{name}.pdf").exists(), name
            continue
        assert (tmp_path / "figs" / f"{name}.pdf").exists(), name
        assert (tmp_path / "figs" / f"{name}.png").exists(), name
    empty = tmp_path / "empty"
    empty.mkdir()
    monkeypatch.chdir(empty)
    assert fig8.main(["--out", str(empty / "f8")]) == 0
    assert fig5.main(["--out", str(empty / "f5")]) == 0
    err = capsys.readouterr().err
    assert "fig8: skipped: no loci table" in err and "fig5: skipped: no triaxial product" in err
    assert not (empty / "f8.pdf").exists()


# -- what a referee checks: typography, the q definition, error bars, legends off the data ---------
# (every figure module from the committed tables: tests/postprocess/test_figures.py)
def _texts(fig):
    import matplotlib.text
    return [t.get_text() for t in fig.findobj(matplotlib.text.Text) if t.get_text()]


def _no_literal_underscore(fig):
    """Every text of ``fig`` outside $...$ (mathtext) is free of '_' (a subscript is typeset)."""
    import re
    for t in _texts(fig):
        plain = re.sub(r"\$[^$]*\$", "", t)
        assert "_" not in plain, t


@pytest.fixture(scope="module")
def seeded(tmp_path_factory):
    """Three seeds per point (so the 95 % intervals are the seed t intervals), two packings."""
    runs = tmp_path_factory.mktemp("seeded") / "runs"
    for packing, M in (("aniso", 0.30), ("iso", 0.40)):
        for P in PRESSURES:
            for s in (1, 2, 3):
                Ms = M * (1 + 0.02 * (s - 2))   # seed-to-seed scatter of 2 % in q/p
                qT = 0.15 * P
                write_triaxial(triax_path(runs, packing, P, seed=s), P=P, packing=packing, seed=s,
                               model="hertz", N=2000, qT_inf=qT, qN_inf=Ms * P / (1 - 2 * Ms / 3) - qT,
                               x_n=0.002, noise=0.01, noise_seed=s, n=200)
    return loci.build(loci.find_triaxial(str(runs)))


def test_fig8_error_bars_are_the_seed_interval(seeded):
    """(a)'s bars: the seed t interval of the fixed-strain q; (c)'s: the points table's q/p interval."""
    from scipy import stats
    fig = fig8.make_figure(seeded)
    pts, runs = seeded["points"], seeded["runs"]
    for packing in ("aniso", "iso"):
        sel = np.flatnonzero(pts["packing"] == packing)
        bars = [c for c in fig.axes[0].collections if c.get_gid() == f"fixedbar:{packing}"]
        assert len(bars) == 1
        lo_hi = np.array([[seg[:, 1].min(), seg[:, 1].max()] for seg in bars[0].get_segments()])
        for j, i in enumerate(sel):
            # the interval from the runs table itself: t(0.975, n − 1) × SD/√n (no within-run error)
            r = (runs["packing"] == packing) & (runs["P_Pa"] == pts["P_Pa"][i])
            q = runs["q_fixed_Pa"][r]
            n = q.size
            half = stats.t.ppf(0.975, n - 1) * q.std(ddof=1) / np.sqrt(n)
            assert n == 3
            np.testing.assert_allclose(lo_hi[j], kPa(np.array([q.mean() - half, q.mean() + half])), rtol=1e-6)
        cbars = [c for c in fig.axes[2].collections if c.get_gid() == f"qpbar:{packing}"]
        lo_hi = np.array([[seg[:, 1].min(), seg[:, 1].max()] for seg in cbars[0].get_segments()])
        np.testing.assert_allclose(lo_hi[:, 0], pts["q_over_p"][sel] - pts["q_over_p_ci95"][sel])
        np.testing.assert_allclose(lo_hi[:, 1], pts["q_over_p"][sel] + pts["q_over_p_ci95"][sel])
        assert all(pts["ci_source"][i] == "seeds" for i in sel)
    plt.close("all")


def test_fig8_labels_panels_and_legend(seeded):
    from tests.postprocess.test_figures import legend_hits
    fig = fig8.make_figure(seeded)
    ax, axq, axp = fig.axes[:3]
    _no_literal_underscore(fig)
    assert style.Q_DEF in ax.get_ylabel() and "kPa" in axp.get_xlabel()
    title = ax.get_title()
    assert "N = 2000" in title and "3 seeds per point" in title and "Hertz–Mindlin" in title
    assert "95 % intervals (seed scatter)" in title
    top = [t.get_text() for t in ax.get_legend().get_texts()]
    bottom = [t.get_text() for t in axp.get_legend().get_texts()]
    assert not any("+ -" in t or "+ −" in t for t in top + bottom)
    for packing in ("anisotropic", "isotropic"):
        assert sum(t.startswith(packing + ", q at") and "b = " in t for t in top) == 1    # the fixed strain
        assert sum(t.startswith(packing + ":") for t in bottom) == 2                   # M and b of (c)
    assert not legend_hits(fig)
    # one linear p axis under all three panels
    assert {a.get_xscale() for a in (ax, axq, axp)} == {"linear"}
    assert ax.get_xlim() == axp.get_xlim()
    plt.close("all")


def test_fit_label_signs():
    f = {"M": 0.318, "c_Pa": -3e3, "c_lo_Pa": -8e3, "c_hi_Pa": 2e3}
    assert fig8.fit_label("intercept", f, "anisotropic") == "anisotropic: q = 0.318 p − 3 ± 5 kPa"
    f["c_Pa"] = 3e3
    assert "q = 0.318 p + 3 ± 5 kPa" in fig8.fit_label("intercept", f, "x")


def test_partition_figures_share_axes_and_overlay_the_other_pressure(lab):
    from tests.postprocess.test_figures import legend_hits
    f6 = fig_partition.paper_figure("aniso", 800.0, root=str(lab["runs"]))
    f7 = fig_partition.paper_figure("aniso", 5000.0, root=str(lab["runs"]))
    f5 = fig_partition.paper_figure("iso", 800.0, root=str(lab["runs"]))
    a6, a7, a5 = f6.axes[0], f7.axes[0], f5.axes[0]
    assert a6.get_ylim() == a7.get_ylim() == a5.get_ylim()     # the levels compare across figures
    # each ε_q axis ends with its own curves (its runs and the other pressure's)
    assert a6.get_xlim()[1] == pytest.approx(max(np.nanmax(ln.get_xdata()) for ln in a6.get_lines()
                                                 if (ln.get_gid() or "").startswith(("q_", "qN", "qT", "compare"))))
    t800, t5000 = lab["truths"][("aniso", 800e3)], lab["truths"][("aniso", 5000e3)]
    y_lo, y_hi = a6.get_ylim()
    assert y_hi >= max((t800["q"] / t800["p"]).max(), (t5000["q"] / t5000["p"]).max())
    L7 = lines_by_gid(f7)
    np.testing.assert_allclose(L7["compare_q_over_p:0"][1], t800["q"] / t800["p"], rtol=1e-12)
    np.testing.assert_allclose(L7["q_over_p:0"][1], t5000["q"] / t5000["p"], rtol=1e-12)
    for f in (f5, f6, f7):
        _no_literal_underscore(f)
        assert style.Q_DEF in f.axes[0].get_ylabel()
        assert "\\varepsilon_q" in f.axes[0].get_xlabel()
        assert not legend_hits(f)
    plt.close("all")


def test_dem_vs_emt_theory_at_three_eps(lab):
    from postprocess import dem_vs_emt
    from postprocess.table1 import PAPER
    tables, _ = loci_io.read_hdf5(lab["loci"])
    t = dem_vs_emt.build(tables)
    s = {k[0]: v for k, v in fig_dem_vs_emt.structure(t).items()}
    assert s["aniso"]["eps_settled"] == pytest.approx(0.08) and np.isnan(s["iso"]["eps_settled"])
    fig = fig_dem_vs_emt.make_figure(t)
    L = lines_by_gid(fig)
    px, qy = L["emt_paper:aniso"]
    np.testing.assert_allclose(qy, kPa(fig_dem_vs_emt.emt_locus(from_kPa(px), PAPER["aniso"]["eps"], 5.0, 0.64)[0]))
    px, qy = L["emt_settled:aniso"]
    np.testing.assert_allclose(qy, kPa(fig_dem_vs_emt.emt_locus(from_kPa(px), 0.08, 5.0, 0.64)[0]))
    assert "emt_settled:iso" not in L and "emt_paper:iso" in L
    ax, axe = fig.axes[:2]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for packing in ("anisotropic", "isotropic"):
        assert any(t.startswith(f"DEM, {packing}") for t in labels), packing
    emt_aniso = next(t for t in labels if t.startswith("EMT, anisotropic"))
    for kind in ("tested", "settled", "Table I"):
        assert kind in emt_aniso, kind
    assert "settled" not in next(t for t in labels if t.startswith("EMT, isotropic"))
    assert style.Q_DEF in ax.get_ylabel() and style.Q_DEF in axe.get_ylabel()
    _no_literal_underscore(fig)
    from tests.postprocess.test_figures import legend_hits
    assert not legend_hits(fig)
    plt.close("all")


def test_fig3_legend_beside_the_loci():
    import emt
    from postprocess.figures import fig3
    fig, ax = style.figure()
    fig3.draw(ax, emt.figure_data(p=emt.paper_data.pressure_grid(12)))
    from tests.postprocess.test_figures import legend_hits
    assert not legend_hits(fig)
    assert style.Q_DEF in ax.get_ylabel()
    plt.close("all")


def test_point_labels_avoid_markers_and_each_other():
    """A crowded cluster: every label placed overlaps no marker and no other label; the ones
    that fit nowhere are counted, not drawn over the data."""
    fig, ax = style.figure()
    rng = np.random.default_rng(0)
    x = np.r_[rng.uniform(0, 1, 40), [0.5]]
    y = np.r_[rng.uniform(0, 0.1, 40), [0.9]]   # 40 points in a strip, one alone
    ax.plot(x, y, "o")
    ax.set_xlim(-0.1, 1.1)
    ax.set_ylim(-0.2, 1.1)
    placed, skipped = style.label_points(ax, x, y, [f"{v:.3f}" for v in x])
    assert len(placed) + skipped == 41 and skipped > 0 and len(placed) > 1
    r = fig.canvas.get_renderer()
    boxes = [a.get_window_extent(r) for a in placed]
    marks = ax.transData.transform(np.column_stack([x, y]))
    for i, b in enumerate(boxes):
        assert not any(b.overlaps(o) for o in boxes[i + 1:])
        assert not any(b.x0 - 4 < mx < b.x1 + 4 and b.y0 - 4 < my < b.y1 + 4 for mx, my in marks)
    assert any(a.get_text() == "0.500" for a in placed)   # the lone point is labelled
    plt.close("all")


def test_packing_drawing_legend_beside_the_histogram(tmp_path):
    """A 63-sphere fcc block (no YADE needed): the legend is off the histogram, no literal '_'."""
    from postprocess.figures import fig_packing
    from yade_scripts.packing import crystal
    path = str(tmp_path / "fcc.h5")
    assert crystal.main(["--lattice", "fcc", "--cells", "2", "--out", path]) == 0
    fig = fig_packing.make_figure(path)
    _no_literal_underscore(fig)
    from tests.postprocess.test_figures import legend_hits
    assert not legend_hits(fig)
    assert sorted(os.listdir(tmp_path)) == ["fcc.h5"]  # make_figure writes nothing
    assert [os.path.basename(f) for f in fig_packing.draw(path, str(tmp_path / "d"))] == ["d.pdf", "d.png"]
    plt.close("all")


def test_emt_figures_1_2_and_the_run_figure_typeset(lab, tmp_path, monkeypatch):
    """Figs. 1–2 (EMT) and a run's figure: subscripts typeset, the legend of 1–2 off the curves,
    the q definition on the run figure's q axis."""
    from postprocess.figures import fig1, fig2, fig_run
    made = []
    monkeypatch.setattr(style, "save", lambda fig, prefix, **kw: made.append(fig) or [])
    assert fig1.main(["--out", str(tmp_path / "f1"), "--n-p", "12"]) == 0
    assert fig2.main(["--out", str(tmp_path / "f2"), "--n-p", "12"]) == 0
    from tests.postprocess.test_figures import legend_hits
    for fig in made:
        _no_literal_underscore(fig)
        assert not legend_hits(fig)
    run = fig_run.make_figure(triax_path(lab["runs"], "aniso", 800e3))
    _no_literal_underscore(run)
    assert style.Q_DEF in run.axes[0].get_ylabel() and "$q/p$" in run.axes[0].get_ylabel()
    assert not legend_hits(run)
    plt.close("all")


def test_fig8_shows_the_peak_on_top(seeded):
    """With the peak of q in the runs table, (a) and (b) carry its seed means and its power law."""
    from postprocess import loci_measures
    tables = dict(seeded)
    runs = dict(seeded["runs"])
    runs["p_peak_Pa"] = runs["p_Pa"].copy()          # synthetic records have no peak: plant one
    runs["q_peak_Pa"] = 1.2 * runs["q_Pa"]
    tables["runs"] = runs
    fig = fig8.make_figure(tables)
    L = lines_by_gid(fig)
    peak = loci.aggregate(loci_measures.measure_rows(fig8.runs_rows(runs), "peak"))
    for packing in ("aniso", "iso"):
        want = [r for r in peak if r["packing"] == packing]
        px, qy = L[f"peak:{packing}"]
        np.testing.assert_allclose(px, kPa(np.array([r["p_Pa"] for r in want])))
        np.testing.assert_allclose(qy, kPa(np.array([r["q_Pa"] for r in want])))
        _, qp = L[f"qp_peak:{packing}"]
        np.testing.assert_allclose(qp, [r["q_Pa"] / r["p_Pa"] for r in want])
        assert f"fit_peak:{packing}" in L
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any(t.startswith("anisotropic, peak of q: b = ") for t in labels)
    assert "peak:aniso" not in lines_by_gid(fig8.make_figure(seeded))   # no peak recorded: none drawn
    plt.close("all")


def test_run_summary_prints_the_fixed_strain_measure(lab):
    """`make triaxial`'s printout carries q/p at ε_q = 0.03 from the records (window mean)."""
    from postprocess.figures import fig_run
    from postprocess.yieldpoint.plateau import strain_yield
    path = triax_path(lab["runs"], "aniso", 800e3)
    c = load_triaxial(path)
    y = strain_yield(c.eps_q, c.q, c.p)
    line = fig_run.fixed_strain_text(path)
    assert f"q/p at ε_q = 0.03 = {y.q / y.p:.4f}" in line
    short = triax_path(lab["runs"], "aniso", 800e3).replace(".h5", "_missing.h5")
    assert fig_run.fixed_strain_text(short) == ""   # no product: no line, no error


def test_run_summary_says_when_the_run_or_its_input_was_resumed():
    """A test on a resumed preparation said nothing of it (upstream_resumed, issue 28 item 8)."""
    from postprocess.figures import fig_run
    assert fig_run.resumed_text({"resumed_at_steps": np.array([]), "upstream_resumed": ""}) == ""
    up = "compress runs/x/compressed.h5 resumed at steps [1200]"
    line = fig_run.resumed_text({"resumed_at_steps": np.array([5000]), "upstream_resumed": up})
    assert "resumed: this run at steps [5000]; compress runs/x/compressed.h5 resumed at steps [1200]" in line
