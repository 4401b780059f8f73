"""The figures of the paper's conditions (fig_corners, fig_fabric) draw what the tables say."""
import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from postprocess import dem_vs_emt, loci  # noqa: E402
from postprocess import loci_measures as LM  # noqa: E402
from postprocess.contract import tables as TBL  # noqa: E402
from postprocess.figures import fig_corners, fig_fabric  # noqa: E402
from postprocess.figures.cli import MissingInput, lines_by_gid  # noqa: E402
from tests.postprocess.test_figures import series_tables  # noqa: E402
from tests.postprocess.test_loci_measures import _state  # noqa: E402

#: the corners and their planted elastic-limit exponents
PLANTED = {("aniso", "handover"): 0.9, ("aniso", "aniso-dense"): 0.8, ("iso", "iso-loose"): 0.95,
           ("iso", "handover"): 1.0}


def corner_tables(extra=()):
    rng = np.random.default_rng(7)
    rows = [r for (pk, end), b in PLANTED.items() for r in _state(pk, end, b, 0.02, 0.636, rng)] + list(extra)
    return {"runs": loci.table_columns(rows, TBL.LOCI_RUNS)}, rows


def test_corners_draw_the_dense_pair_in_a_and_all_four_in_b_and_c():
    tables, rows = corner_tables()
    fig = fig_corners.make_figure(tables)
    g = lines_by_gid(fig)
    assert {k for k in g if k.startswith("elastic:")} == {"elastic:aniso-dense", "elastic:iso-dense"}
    for m in ("elastic", "peak"):
        assert {k.split(":")[1] for k in g if k.startswith(f"qp_{m}:")} == set(fig_corners.CORNERS)
    # (a): the points are the seed means of q at the elastic limit [kPa]; the fit recovers the planted b
    pts, _, cur = LM.measure_loci(rows, "elastic")
    dense = sorted((pt for pt in pts if (pt["packing"], pt["compaction_end"]) == ("aniso", "aniso-dense")),
                   key=lambda pt: pt["P_Pa"])
    assert np.allclose(g["elastic:aniso-dense"][1], [pt["q_Pa"] / 1e3 for pt in dense])
    x, y = g["fit_elastic:aniso-dense"]
    slope = np.polyfit(np.log(x), np.log(y), 1)[0]
    assert slope == pytest.approx(0.8, abs=0.02)
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    c = next(c for c in cur if (c["packing"], c["compaction_end"]) == ("aniso", "aniso-dense"))
    assert any(t.startswith("aniso-dense") and f"b = {c['b']:.3f}" in t for t in legend), legend
    plt.close(fig)


def test_corners_take_the_setting_with_most_points_and_refuse_tables_without_them():
    rng = np.random.default_rng(8)
    big = [dict(r, N=8000) for r in _state("aniso", "aniso-dense", 0.7, 0.02, 0.636, rng, seeds=1)
           if r["P_Pa"] in (1e5, 8e5, 5e6)]
    tables, _ = corner_tables(big)
    fig = fig_corners.make_figure(tables)
    assert len(lines_by_gid(fig)["elastic:aniso-dense"][0]) == 7      # N = 2000's seven, not N = 8000's three
    assert "N = 2000" in fig.axes[0].get_title()
    plt.close(fig)
    series = {"runs": loci.table_columns(_state("aniso", "series-r0", 0.9, 0.0, 0.636, rng), TBL.LOCI_RUNS)}
    with pytest.raises(MissingInput, match="no corner state"):
        fig_corners.make_figure(series)


def test_fabric_draws_the_seed_loci_the_trend_and_the_emt():
    tables = series_tables(slope=3.0)
    fig = fig_fabric.make_figure(tables)
    g = lines_by_gid(fig)
    rows = LM.fabric_series_rows(fig_fabric.fig8.runs_rows(tables["runs"]))
    seeds = next(iter(LM.seed_exponents(rows, "elastic", pooled=LM.FABRIC_SERIES).values()))["seeds"]
    assert len(g["seed_b"][0]) == 12 and np.allclose(sorted(g["seed_b"][1]), sorted(s[2] for s in seeds))
    trend = next(t for t in LM.fabric_series_trend(rows) if t["measure"] == "elastic")
    x, y = g["trend_b"]
    assert np.polyfit(x, y, 1)[0] == pytest.approx(trend["slope"]) and trend["slope_lo"] <= 3.0 <= trend["slope_hi"]
    assert np.all(g["emt_b"][1] == 1.0)
    x, y = g["emt_omega"]
    assert np.allclose(y, [dem_vs_emt.omega(e) for e in x])
    assert {k for k in g if k.startswith("qp:")} == {"qp:100", "qp:400", "qp:1600", "qp:5000"}
    plt.close(fig)


def test_fabric_needs_two_states_of_the_series():
    tables, _ = corner_tables()          # aniso-dense is the series' only state here
    with pytest.raises(MissingInput, match="fewer than two states"):
        fig_fabric.make_figure(tables)


def check_tables(with_size=True, with_law=True, size_seeds=2):
    """The corners, plus the dense pair at N = 8000 (three pressures, b 0.7 and 0.9; ``size_seeds``
    seeds) and under the linear law (b 0.75 and 0.95)."""
    rng = np.random.default_rng(9)
    extra = []
    for (pk, end), b8, bl in ((("aniso", "aniso-dense"), 0.7, 0.75), (("iso", "handover"), 0.9, 0.95)):
        if with_size:
            extra += [dict(r, N=8000) for r in _state(pk, end, b8, 0.02, 0.636, rng, seeds=size_seeds)
                      if r["P_Pa"] in (1e5, 8e5, 5e6)]
        if with_law:
            extra += [dict(r, model="linear") for r in _state(pk, end, bl, 0.02, 0.636, rng)]
    return corner_tables(extra)[0]


def test_checks_set_each_dense_state_against_its_other_size_and_law():
    from postprocess.figures import fig_checks
    fig = fig_checks.make_figure(check_tables())
    g = lines_by_gid(fig)
    assert {k for k in g if k.startswith("qp:")} == {
        f"qp:{s}:{v}" for s in ("aniso-dense", "iso-dense") for v in ("N = 2000", "N = 8000")} | {
        f"qp:{s}:{v}" for s in ("aniso-dense", "iso-dense") for v in ("Hertz–Mindlin", "linear spring")}
    assert len(g["qp:aniso-dense:N = 8000"][0]) == 3
    for gid, b in (("fit:aniso-dense:N = 8000", 0.7), ("fit:iso-dense:linear spring", 0.95),
                   ("fit:aniso-dense:N = 2000", 0.8)):
        x, y = g[gid]
        assert np.polyfit(np.log(x), np.log(y), 1)[0] + 1 == pytest.approx(b, abs=0.03), gid
    plt.close(fig)
    one = fig_checks.make_figure(check_tables(with_law=False))
    assert len([a for a in one.axes if a.get_ylabel()]) == 1 and "size" in one.axes[0].get_title(loc="left")
    assert "one seed" not in one.axes[0].get_title(loc="left")
    plt.close(one)
    # N = 8000 on one seed: its intervals hold no seed scatter, and the panel says so
    single = fig_checks.make_figure(check_tables(with_law=False, size_seeds=1))
    assert "aniso-dense, iso-dense on one seed: within-run intervals" in single.axes[0].get_title(loc="left")
    plt.close(single)
    # one linear run at one pressure is no locus to set beside the Hertz one
    tables, rows = corner_tables()
    lone = [dict(r, model="linear") for r in rows if r["P_Pa"] == 8e5 and r["compaction_end"] == "aniso-dense"]
    with pytest.raises(MissingInput):
        fig_checks.make_figure({"runs": loci.table_columns(rows + lone, TBL.LOCI_RUNS)})
    with pytest.raises(MissingInput, match="two sizes or under two contact laws"):
        fig_checks.make_figure(corner_tables()[0])


def test_fig8_leaves_the_corner_states_to_fig_corners():
    from postprocess.figures import fig8
    _, rows = corner_tables()
    pts, fits, cur = LM.measure_loci(rows, "plateau")
    tables = {"runs": loci.table_columns(rows, TBL.LOCI_RUNS), "points": loci.table_columns(pts, TBL.LOCI_POINTS),
              "fits": loci.table_columns(fits, TBL.LOCI_FITS), "curvature": loci.table_columns(cur, TBL.LOCI_CURVATURE)}
    with pytest.raises(MissingInput, match="fig_corners"):
        fig8.make_figure(tables)
