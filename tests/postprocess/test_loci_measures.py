"""The curvature test under each yield measure (postprocess.loci_measures) on synthetic runs."""
import numpy as np
import pytest

from postprocess import loci

from postprocess import loci_io
from postprocess.contract import tables as TBL
from postprocess import loci_measures as LM

PRESSURES = np.array([100, 200, 400, 800, 1600, 3000, 5000]) * 1e3


def runs(b_plateau=1.0, b_peak=0.9, seeds=3, scatter=0.03, low_boost=0.0, rng=None):
    """LOCI_RUNS rows: q = 0.3 p (p/800 kPa)^(b-1) per measure, a seed factor shared by all
    pressures, independent noise, and optionally the 100 kPa point raised by ``low_boost``."""
    rng = rng or np.random.default_rng(1)
    rows = []
    for s in range(1, seeds + 1):
        f_seed = 1 + scatter * rng.standard_normal()
        for P in PRESSURES:
            r = loci._blank(TBL.LOCI_RUNS)
            r.update(packing="aniso", P_Pa=P, model="hertz", N=2000, inertial_number=1e-3,
                     compaction_end="handover", preparation="settle+compress", packing_id="",
                     rotations="free", boundary="walls", seed=s, status="ok", fabric_eps0=0.04)
            boost = 1 + (low_boost if P == PRESSURES[0] else 0.0)
            noise = 1 + 0.01 * rng.standard_normal(2)
            r.update(p_Pa=P, p_err_Pa=1e-4 * P, q_Pa=0.3 * P * (P / 8e5) ** (b_plateau - 1) * f_seed * noise[0] * boost,
                     q_err_Pa=0.01 * 0.3 * P)
            r.update(p_peak_Pa=P, q_peak_Pa=0.35 * P * (P / 8e5) ** (b_peak - 1) * f_seed * noise[1] * boost)
            r.update(p_fixed_Pa=P, q_fixed_Pa=0.33 * P * f_seed * noise[1] * boost)   # always straight
            rows.append(r)
    return rows


def by_measure(rows):
    return {r["measure"]: r for r in rows}


def test_each_measure_recovers_its_own_curvature():
    out = by_measure(LM.summarise(runs(b_plateau=1.0, b_peak=0.9)))
    assert set(out) == {"plateau", "peak", "fixed"}
    pl, pk, fx = out["plateau"], out["peak"], out["fixed"]
    assert fx["b_lo"] <= 1.0 <= fx["b_hi"] and abs(fx["M"] - 0.33) < 0.02
    assert pl["b_lo"] <= 1.0 <= pl["b_hi"] and pl["curved"] == 0
    assert pk["b_lo"] <= 0.9 <= pk["b_hi"] and pk["curved"] == 1, pk["verdict"]
    assert pk["n_points"] == 7 and pk["seeds_min"] == pk["seeds_max"] == 3
    # the peak measure has no within-run error: its per-seed b's still get an interval
    assert np.isfinite(pk["b_seeds_ci95"]) and abs(pk["b_seeds"] - 0.9) < pk["b_seeds_ci95"] + 0.02


def test_min_pressure_removes_an_overconsolidated_point():
    rows = runs(b_plateau=1.0, b_peak=1.0, low_boost=0.35)   # the 100 kPa point 35 % high
    all7 = by_measure(LM.summarise(rows))["peak"]
    nc = by_measure(LM.summarise(rows, min_P_Pa=200e3))["peak"]
    assert all7["b"] < nc["b"] - 0.02   # the high low-P point bends the fitted locus
    assert nc["n_points"] == 6 and nc["P_min_Pa"] == 200e3
    assert nc["b_lo"] <= 1.0 <= nc["b_hi"]


def test_a_plateau_not_reached_is_not_a_point_but_its_peak_is():
    rows = runs()
    for r in rows:
        if r["P_Pa"] == 5000e3:
            r["status"] = "not_reached"
    out = by_measure(LM.summarise(rows))
    assert out["plateau"]["P_max_Pa"] == 3000e3 and out["peak"]["P_max_Pa"] == 5000e3


def test_unknown_measure_is_refused():
    with pytest.raises(ValueError, match="measure='sliding'"):
        LM.measure_rows(runs(seeds=1), "sliding")


def test_csv_round_trip(tmp_path):
    rows = LM.summarise(runs())
    path = LM.write_csv(rows, str(tmp_path / "m.csv"))
    back = loci_io.read_csv_table(path, TBL.LOCI_MEASURES)
    assert list(back["measure"]) == [r["measure"] for r in rows]
    assert np.allclose(back["b"], [r["b"] for r in rows])


def test_strain_yield_is_the_window_mean_and_refuses_a_short_record():
    from postprocess.yieldpoint import plateau
    x = np.linspace(0, 0.05, 101)
    q, p = 1e5 * (1 + 10 * x), np.full(x.size, 8e5)
    y = plateau.strain_yield(x, q, p, at=0.03, half=0.005)
    m = np.abs(x - 0.03) <= 0.005
    assert y.q == pytest.approx(q[m].mean()) and y.p == pytest.approx(8e5) and y.strain == pytest.approx(0.03, abs=5e-4)
    with pytest.raises(plateau.PlateauNotReached, match="before the fixed strain 0.03"):
        plateau.strain_yield(x[x < 0.02], q[x < 0.02], p[x < 0.02])


def test_seed_trend_recovers_a_planted_fabric_dependence():
    """Each seed's b = 1 − 2 ε_seed on the peak measure, ε_seed spread over 0…0.05: the
    regression over the seed loci finds db/dε = −2 within its interval; the fixed measure (straight
    for every seed) gives an interval containing 0; per packing the seeds are regressed apart."""
    rng = np.random.default_rng(3)
    rows = []
    for packing, eps_seeds in (("aniso", [0.01, 0.02, 0.03, 0.04, 0.05]), ("iso", [-0.01, 0.0, 0.01])):
        for s, e in enumerate(eps_seeds, start=1):
            f = 1 + 0.03 * rng.standard_normal()
            for r in runs(b_plateau=1.0, b_peak=1 - 2 * e, seeds=1, rng=rng):
                r.update(packing=packing, seed=s, fabric_eps0=e)
                r["q_peak_Pa"] *= f
                rows.append(r)
    trend = {t["measure"]: t for t in LM.seed_trend(rows)}
    pk, fx = trend["peak"], trend["fixed"]
    assert pk["n_seed_loci"] == 8 and pk["packings"] == "aniso;iso"
    assert pk["slope_lo"] <= -2 <= pk["slope_hi"] and pk["slope_hi"] < 0, pk["verdict"]
    assert fx["slope_lo"] <= 0 <= fx["slope_hi"], fx["verdict"]
    apart = [t for t in LM.seed_trend(rows, per_packing=True) if t["measure"] == "peak"]
    assert [t["packings"] for t in apart] == ["aniso", "iso"] and [t["n_seed_loci"] for t in apart] == [5, 3]


def test_seed_trend_needs_three_seed_loci():
    rows = [r for r in runs(seeds=2)]
    for r in rows:
        r["fabric_eps0"] = 0.01 * r["seed"]
    for t in LM.seed_trend(rows):
        assert t["n_seed_loci"] == 2 and np.isnan(t["slope"]) and t["verdict"].startswith("not fitted: 2 seed loci")


@pytest.mark.parametrize("status", ["untested", "duplicate"])
def test_a_run_the_runs_table_left_out_is_no_point_of_any_measure(status):
    """The peak, fixed and elastic measures took every run back whatever its status: a run left out
    (made outside the tested ranges, or a copy of another) moved their loci."""
    rows = runs(seeds=3)
    odd = dict(rows[3], seed=4, status=status, reason="left out")
    odd.update(q_peak_Pa=10 * odd["q_peak_Pa"], q_fixed_Pa=10 * odd["q_fixed_Pa"])
    want = by_measure(LM.summarise(rows))
    got = by_measure(LM.summarise(rows + [odd]))
    for m in ("plateau", "peak", "fixed"):
        assert got[m]["seeds_max"] == 3, m
        assert got[m]["b"] == want[m]["b"] and got[m]["M"] == want[m]["M"], m
    assert all(r["status"] == "not_used" for r in LM.measure_rows([odd], "peak"))


def test_make_loci_prints_each_verdict_once_and_counts_the_unfitted(tmp_path, capsys):
    """A campaign from 200 kPa up printed each measure's line twice (the 0 and 200 kPa cuts leave the
    same points) and each trend line four times (one packing pooled is that packing apart), among rows of
    "ε nan…nan: not fitted"; now each once, and one line counts the rows not fitted and says why."""
    rows = [dict(r, fabric_eps0=0.03 + 0.01 * r["seed"]) for r in runs(seeds=3) if r["P_Pa"] >= 200e3]
    few = [dict(r, packing="iso", fabric_eps0=0.0) for r in runs(seeds=2) if r["P_Pa"] in (200e3, 400e3)]
    stem = str(tmp_path / "loci")
    loci_io.write_csv({t: loci.table_columns(rows + few if t == "runs" else [], spec)
                    for t, spec in TBL.LOCI_TABLES.items()}, stem)
    assert LM.main(["--loci", stem, "--min-P-kPa", "0", "200", "--out", str(tmp_path / "m.csv")]) == 0
    out = capsys.readouterr().out.splitlines()
    measures = [ln for ln in out if ln.startswith("  aniso [handover] hertz N=2000 walls, ")]
    assert len(measures) == len(set(measures)) and {ln.split(",")[1].split(":")[0] for ln in measures} == {
        " plateau", " peak", " fixed"}, out
    trend = [ln for ln in out if "P ≥ 200 kPa, ε" in ln]
    assert len(trend) == len(set(trend)) and trend, out
    assert not [ln for ln in out if "nan…nan" in ln or ": not fitted" in ln], out
    unfitted = [ln for ln in out if "not fitted, not listed" in ln]
    assert len(unfitted) == 2, out              # one for the measures, one for the trend
    assert "× 2 points (the curvature needs at least 3)" in unfitted[0]
    assert "seed loci (a trend over seeds needs 3 or more)" in unfitted[1]
    # the table keeps every row (a figure reads it by its cut)
    assert len(loci_io.read_csv_table(str(tmp_path / "m.csv"), TBL.LOCI_MEASURES)["measure"]) == 12


def _state(packing, end, b_elastic, eps, phi, rng, seeds=3):
    """Runs of one prepared state whose elastic-limit locus is q = 0.1 p (p/800 kPa)^(b − 1)."""
    rows = []
    for r in runs(seeds=seeds, rng=rng):
        P = r["P_Pa"]
        q = 0.1 * P * (P / 8e5) ** (b_elastic - 1) * (1 + 0.01 * rng.standard_normal())
        r.update(packing=packing, compaction_end=end, fabric_eps0=eps, phi_bulk_state=phi, p_elastic_Pa=P,
                 p_elastic_err_Pa=1e-4 * P, q_elastic_Pa=q, q_elastic_err_Pa=0.005 * q)
        rows.append(r)
    return rows


def test_the_claim_sets_the_anisotropic_dense_locus_against_the_isotropic_dense_one():
    """A planted Δb = −0.15 under the elastic limit between aniso/aniso-dense and iso/handover is
    found inside its interval and told apart from 0; a third state (the loose one) is not a side;
    a model with only one of the two states has no row."""
    rng = np.random.default_rng(5)
    rows = (_state("aniso", "aniso-dense", 0.85, 0.028, 0.636, rng) + _state("iso", "handover", 1.0, 0.002, 0.639, rng)
            + _state("aniso", "handover", 0.7, 0.03, 0.615, rng))
    lone = _state("aniso", "aniso-dense", 0.85, 0.028, 0.636, rng)
    for r in lone:
        r["model"] = "linear"
    got = {r["measure"]: r for r in LM.claim(rows + lone)}
    e = got["elastic"]
    assert (e["state_a"], e["state_b"], e["model"]) == ("aniso-dense", "iso-dense", "hertz")
    assert e["delta_b_lo"] <= -0.15 <= e["delta_b_hi"] and e["delta_b_hi"] < 0 and e["pvalue"] < 0.05
    assert e["delta_b"] == pytest.approx(e["b_a"] - e["b_b"]) and e["b_b"] == pytest.approx(1.0, abs=0.03)
    assert (e["phi_bulk_a"], e["phi_bulk_b"], e["fabric_eps_a"]) == pytest.approx((0.636, 0.639, 0.028))
    assert e["verdict"].startswith("the two curvatures differ at 95 %")
    # the other measures of these runs are straight in both states: no difference found there
    assert got["fixed"]["pvalue"] > 0.05
    assert [r["model"] for r in LM.claim(rows + lone)] == ["hertz"] * len(got)
    cols = loci.table_columns(LM.claim(rows), TBL.LOCI_CLAIM)
    assert list(cols) == [c.name for c in TBL.LOCI_CLAIM] and len(cols["measure"]) == len(got)


def _series_state(end, eps, pressures_kPa, rng, slope=3.0, b0=0.9):
    """Seeds 1-3 of one state of the fabric series at ``pressures_kPa``, elastic b = b0 + slope ε_seed."""
    rows = []
    for s in (1, 2, 3):
        e = eps + 0.002 * rng.standard_normal()
        for r in _state("aniso", end, b0 + slope * e, e, 0.636, rng, seeds=1):
            if r["P_Pa"] / 1e3 in pressures_kPa:
                rows.append(dict(r, seed=s))
    return rows


def test_the_fabric_series_pools_its_preparations_and_finds_a_planted_slope():
    """Four preparations at one density, ε −0.03…+0.03, 3 seeds each, b = 0.9 + 3 ε: the pooled
    trend has 12 seed loci (seed 1 of one preparation is not seed 1 of another), finds db/dε = 3
    inside its interval and away from 0, and leaves the states outside the series out."""
    rng = np.random.default_rng(11)
    four = (100, 400, 1600, 5000)
    rows = (_series_state("aniso-dense", 0.028, PRESSURES / 1e3, rng)
            + _series_state("series-r0", 0.017, four, rng) + _series_state("series-r3", -0.001, four, rng)
            + _series_state("series-r-1", -0.028, four, rng)
            + _state("aniso", "handover", 0.5, 0.03, 0.615, rng) + _state("iso", "handover", 1.0, 0.0, 0.639, rng))
    got = {t["measure"]: t for t in LM.fabric_series_trend(rows)}
    e = got["elastic"]
    assert e["compaction_end"] == LM.FABRIC_SERIES and e["packings"] == "aniso"
    assert e["n_seed_loci"] == 12 and "series-r0:1" in e["seed_loci"] and "aniso-dense:1" in e["seed_loci"]
    assert e["slope_lo"] <= 3.0 <= e["slope_hi"] and e["slope_lo"] > 0, e["verdict"]
    assert e["P_min_Pa"] == 1e5 and e["eps_min"] < -0.02 and e["eps_max"] > 0.02
    # one preparation is no series
    assert LM.fabric_series_trend([r for r in rows if r["compaction_end"] == "series-r0"]) == []


def test_state_names_are_the_preparations_names():
    """The corner and series names of the loci tables are the PREPARATION= names that made them."""
    from yade_scripts.core import preparations as PR
    for name in PR.CORNERS + PR.SERIES:
        p = PR.PREPARATIONS[name]
        got = LM.state_name(p.packing, p.product)
        assert got == (name if p.product != "aniso-dense" else "aniso-dense"), name
        assert LM.in_fabric_series(p.packing, p.product) == (name in PR.SERIES or name == "aniso-dense"), name
    assert LM.state_name("iso", "dense") == "iso/dense"


def test_the_claim_table_holds_every_corner_comparison(tmp_path):
    """Corners planted with elastic-limit b's 0.9 (aniso-loose), 0.8 (aniso-dense), 0.95 (iso-loose)
    and 1.0 (iso-dense): make loci's claim table has each comparison's Δb inside its interval."""
    rng = np.random.default_rng(21)
    planted = {("aniso", "handover"): 0.9, ("aniso", "aniso-dense"): 0.8, ("iso", "iso-loose"): 0.95,
               ("iso", "handover"): 1.0}
    rows = [r for (pk, end), b in planted.items() for r in _state(pk, end, b, 0.02, 0.63, rng)]
    stem = str(tmp_path / "loci")
    loci_io.write_csv({t: loci.table_columns(rows if t == "runs" else [], spec) for t, spec in TBL.LOCI_TABLES.items()},
                      stem)
    assert LM.main(["--loci", stem, "--out", str(tmp_path / "m.csv")]) == 0
    t = loci_io.read_csv_table(str(tmp_path / "m_claim.csv"), TBL.LOCI_CLAIM)
    got = {c: i for i, (c, m) in enumerate(zip(t["comparison"], t["measure"])) if m == "elastic"}
    assert set(got) == set(LM.COMPARISONS)
    for name, (a, b) in LM.COMPARISONS.items():
        i = got[name]
        assert (t["state_a"][i], t["state_b"][i]) == (LM.state_name(*a), LM.state_name(*b))
        assert t["delta_b_lo"][i] <= planted[a] - planted[b] <= t["delta_b_hi"][i], name


def test_the_law_and_size_effects_set_a_dense_state_against_itself_at_the_reference():
    """aniso-dense planted b 0.8 (Hertz, N = 2000), 0.7 at N = 8000, 0.75 under the linear law: Δb
    −0.1 (size) and −0.05 (law) inside their intervals; iso-dense has no N = 8000 run: no size row."""
    rng = np.random.default_rng(22)
    rows = (_state("aniso", "aniso-dense", 0.8, 0.03, 0.636, rng) + _state("iso", "handover", 1.0, 0.0, 0.638, rng)
            + [dict(r, N=8000) for r in _state("aniso", "aniso-dense", 0.7, 0.03, 0.636, rng)]
            + [dict(r, model="linear") for r in _state("aniso", "aniso-dense", 0.75, 0.03, 0.636, rng)])
    got = {(r["comparison"], r["state_a"]): r for r in LM.setting_effects(rows) if r["measure"] == "elastic"}
    assert set(got) == {("size", "aniso-dense, N 8000"), ("law", "aniso-dense, model linear")}
    size, law = got[("size", "aniso-dense, N 8000")], got[("law", "aniso-dense, model linear")]
    assert size["state_b"] == "aniso-dense, N 2000" and size["N"] == 8000 and size["model"] == "hertz"
    assert size["delta_b_lo"] <= -0.1 <= size["delta_b_hi"] and size["delta_b_hi"] < 0
    assert law["delta_b_lo"] <= -0.05 <= law["delta_b_hi"] and law["model"] == "linear"
