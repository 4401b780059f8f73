"""postprocess.locus_stats on synthetic loci of known shape: the intervals cover the truth at
(at least) their stated rate, a straight locus is called straight, a planted ε-trend is found.

Each synthetic campaign mimics the DEM's: seven pressures 100–5000 kPa, three seeds per point,
a seed-to-seed scatter of 3 % in q (the packing-to-packing scatter measured on one seed at
N = 2000 is about 5 %), a within-run standard error of 0.5 %, and a 1 % scatter of p at yield.
"""
import numpy as np
import pytest
from scipy import stats

from postprocess import loci

from postprocess import loci_io
from postprocess import locus_stats as LS

PRESSURES = np.array([100, 200, 400, 800, 1600, 3200, 5000]) * 1e3
N_REAL = 200       # realisations per coverage check
MIN_COVERAGE = 0.90  # of nominal 95 % intervals; the binomial 5 % quantile at 0.95 is ≈ 0.925
SEEDS = 3
P_REF = 1e6


def campaign(rng, b=1.0, m=0.3, c=0.0, seeds=SEEDS, rel_seed=0.03, rel_within=0.005, rel_p=0.01):
    """Per-seed yield points of q = c + m P_REF (p/P_REF)^b, averaged as ``make loci`` does.

    Returns p, q and their standard errors for the fits (σ = 95 % half-width / z), as
    postprocess.loci.fit_points passes them.
    """
    z = LS.normal_quantile()
    out = []
    for P in PRESSURES:
        p = P * (1 + rel_p * rng.standard_normal(seeds))
        q_true = c + m * P_REF * (p / P_REF) ** b
        q = q_true * (1 + rel_seed * rng.standard_normal(seeds)) + rel_within * q_true * rng.standard_normal(seeds)
        ip = LS.point_interval(p, np.full(seeds, 0.2 * rel_within * P))
        iq = LS.point_interval(q, rel_within * q_true)
        out.append((ip["mean"], iq["mean"], ip["half_width"] / z, iq["half_width"] / z))
    return tuple(np.array(v) for v in zip(*out))


# -- one point ---------------------------------------------------------------------------------
def test_point_interval_is_a_t_interval_with_the_within_run_floor():
    x = np.array([10.0, 12.0, 14.0])
    r = LS.point_interval(x, [0.1, 0.1, 0.1])
    se = np.std(x, ddof=1) / np.sqrt(3)
    assert r["mean"] == 12.0 and r["dof"] == 2 and r["source"] == "seeds"
    assert r["half_width"] == pytest.approx(stats.t.ppf(0.975, 2) * se)
    # seeds that agree by chance better than their own noise: the within-run error is the floor
    r2 = LS.point_interval([10.0, 10.0, 10.0], [3.0, 3.0, 3.0])
    assert r2["se"] == pytest.approx(3.0 / np.sqrt(3)) and r2["half_width"] > 0
    # one seed: within-run only, normal quantile, said so
    r1 = LS.point_interval([5.0], [0.5])
    assert r1["source"] == "within-run" and r1["half_width"] == pytest.approx(1.959964 * 0.5, rel=1e-6)
    with pytest.raises(ValueError, match="values"):
        LS.point_interval([], [])
    with pytest.raises(ValueError, match="confidence"):
        LS.point_interval([1.0, 2.0], [0.1, 0.1], confidence=95)


def test_point_interval_coverage_over_seed_and_within_run_noise():
    """The interval of a 3-seed mean covers the true mean at ≥ 95 % nominal (t, 2 dof)."""
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(N_REAL):
        x = 100 + 3 * rng.standard_normal(3) + 0.5 * rng.standard_normal(3)
        r = LS.point_interval(x, np.full(3, 0.5))
        hits += abs(r["mean"] - 100) <= r["half_width"]
    assert hits / N_REAL >= MIN_COVERAGE


# -- fits --------------------------------------------------------------------------------------
def test_curved_locus_b_recovered_within_its_interval_at_the_stated_coverage():
    b_true = 0.92
    rng = np.random.default_rng(11)
    fits = [LS.fit_power(*campaign(rng, b=b_true)) for _ in range(N_REAL)]
    b = np.array([f["b"] for f in fits])
    cover = np.mean([f["b_lo"] <= b_true <= f["b_hi"] for f in fits])
    assert cover >= MIN_COVERAGE
    assert np.median(b) == pytest.approx(b_true, abs=0.01)  # unbiased to well within one σ_b
    # and the test has the power to see this curvature in most campaigns
    curved = np.mean([f["b_pvalue"] < 0.05 for f in fits])
    assert curved >= 0.8
    assert fits[0]["verdict"].startswith("the curvature is")


def test_straight_locus_curvature_interval_contains_zero_at_the_stated_coverage():
    rng = np.random.default_rng(12)
    fits = [LS.fit_power(*campaign(rng, b=1.0)) for _ in range(N_REAL)]
    contains = np.mean([f["b_lo"] <= 1.0 <= f["b_hi"] for f in fits])
    assert contains >= MIN_COVERAGE
    not_dist = [f for f in fits if f["b_pvalue"] >= 0.05]
    assert len(not_dist) / N_REAL >= MIN_COVERAGE
    assert "is not distinguishable from zero at 95 %" in not_dist[0]["verdict"]


def test_mohr_coulomb_slope_through_the_origin_recovered_at_the_stated_coverage():
    m = 0.323
    rng = np.random.default_rng(13)
    fits = [LS.fit_mc(*campaign(rng, b=1.0, m=m)) for _ in range(N_REAL)]
    assert np.mean([f["M_lo"] <= m <= f["M_hi"] for f in fits]) >= MIN_COVERAGE
    assert np.median([f["M"] for f in fits]) == pytest.approx(m, rel=0.005)
    # an intercept of 20 kPa on a straight locus: the intercept fit finds it, inside its interval
    fi = [LS.fit_mc(*campaign(rng, b=1.0, m=m, c=20e3), intercept=True) for _ in range(N_REAL)]
    assert np.mean([f["c_lo_Pa"] <= 20e3 <= f["c_hi_Pa"] for f in fi]) >= MIN_COVERAGE
    assert np.mean([f["M_lo"] <= m <= f["M_hi"] for f in fi]) >= MIN_COVERAGE


def test_a_planted_difference_in_curvature_between_two_states_is_found_at_the_stated_coverage():
    """The paper's claim as a test: two independent states, b = 0.90 and 1.00 (a bent and a straight
    locus at one density); the interval of Δb covers −0.10 at its rate and excludes 0 in most
    campaigns; two straight states differ falsely at most at the test's size."""
    rng = np.random.default_rng(21)
    diffs = [LS.curvature_difference(LS.fit_power(*campaign(rng, b=0.90)), LS.fit_power(*campaign(rng, b=1.00)))
             for _ in range(N_REAL)]
    assert np.mean([d["delta_b_lo"] <= -0.10 <= d["delta_b_hi"] for d in diffs]) >= MIN_COVERAGE
    assert np.median([d["delta_b"] for d in diffs]) == pytest.approx(-0.10, abs=0.01)
    assert np.mean([d["pvalue"] < 0.05 for d in diffs]) >= 0.8
    assert diffs[0]["verdict"].startswith("the two curvatures differ at 95 %: Δb = -0.")
    null = [LS.curvature_difference(LS.fit_power(*campaign(rng)), LS.fit_power(*campaign(rng)))
            for _ in range(N_REAL)]
    assert np.mean([d["pvalue"] < 0.05 for d in null]) <= 1 - MIN_COVERAGE
    assert np.mean([d["delta_b_lo"] <= 0 <= d["delta_b_hi"] for d in null]) >= MIN_COVERAGE


def test_curvature_difference_closed_form_and_a_missing_fit():
    """Two fits with known error bars (χ²_red ≤ 1): a normal interval of √(σ_a² + σ_b²); one fit
    scaled by its scatter: Student's t with its residual dof alone; no b: said, not a number."""
    a = {"b": 0.9, "b_err": 0.03, "dof": 5.0, "chi2_red": 0.5}
    b = {"b": 1.0, "b_err": 0.04, "dof": 5.0, "chi2_red": 0.8}
    d = LS.curvature_difference(a, b)
    assert d["delta_b"] == pytest.approx(-0.1) and d["delta_b_err"] == pytest.approx(0.05) and d["dof"] == np.inf
    assert d["delta_b_hi"] == pytest.approx(-0.1 + stats.norm.ppf(0.975) * 0.05)
    assert d["pvalue"] == pytest.approx(2 * stats.norm.sf(2.0))
    d = LS.curvature_difference(dict(a, chi2_red=2.0), dict(b, b_err=0.0))
    assert d["dof"] == pytest.approx(5.0) and d["pvalue"] == pytest.approx(2 * stats.t(5).sf(0.1 / 0.03))
    none = LS.curvature_difference(a, {"b": np.nan, "b_err": np.nan, "dof": np.nan})
    assert np.isnan(none["delta_b"]) and "no fitted curvature" in none["verdict"]


def test_exact_locus_and_bad_input():
    p = PRESSURES
    f = LS.fit_power(p, 0.3 * P_REF * (p / P_REF) ** 0.9, np.zeros(7), np.full(7, 1.0))
    assert f["b"] == pytest.approx(0.9, abs=1e-9) and f["b_pvalue"] < 1e-6
    assert f["q_ref_Pa"] == pytest.approx(0.3 * P_REF * (f["p_ref_Pa"] / P_REF) ** 0.9, rel=1e-9)
    g = LS.fit_mc(p, 0.4 * p, np.zeros(7), np.full(7, 1e3))
    assert g["M"] == pytest.approx(0.4) and g["c_Pa"] == 0.0
    two = LS.fit_power(p[:2], 0.4 * p[:2], np.zeros(2), np.ones(2))
    assert np.isnan(two["b"]) and "at least 3" in two["verdict"]
    with pytest.raises(ValueError, match="q_sigma"):
        LS.fit_mc(p, 0.4 * p, np.zeros(7), np.zeros(7))
    with pytest.raises(ValueError, match="q must be 1-d"):
        LS.fit_mc(p, 0.4 * p[:3], np.zeros(7), np.ones(7))


def test_per_seed_curvature_survives_a_seed_effect_common_to_all_pressures():
    """Each seed's packing is tested at every pressure: a 10 % seed factor shared by all its
    points cancels in the per-seed b, whose t interval over 3 seeds covers the truth."""
    b_true = 0.92
    rng = np.random.default_rng(31)
    hits, widths = 0, []
    for _ in range(N_REAL):
        loci_ = []
        for _s in range(SEEDS):
            f = 1 + 0.10 * rng.standard_normal()          # the seed's packing, at every pressure
            q_true = f * 0.3 * P_REF * (PRESSURES / P_REF) ** b_true
            q = q_true * (1 + 0.01 * rng.standard_normal(PRESSURES.size))
            loci_.append((PRESSURES, q, np.zeros(PRESSURES.size), 0.01 * q_true))
        r = LS.curvature_over_seeds(loci_)
        assert r["n"] == SEEDS
        hits += abs(r["mean"] - b_true) <= r["half_width"]
        widths.append(r["half_width"])
    assert hits / N_REAL >= MIN_COVERAGE
    assert np.median(widths) < 0.05   # the common factor did not leak into b
    assert LS.curvature_over_seeds([(PRESSURES[:2], PRESSURES[:2], np.zeros(2), np.ones(2))])["n"] == 0


# -- the trend with ε across packings ------------------------------------------------------
EPS = np.array([0.0, 0.01, 0.02, 0.03, 0.04])


def _packings(rng, slope):
    """Power-law exponents of five packings with b = 1 + slope ε, each from its own campaign."""
    fits = [LS.fit_power(*campaign(rng, b=1.0 + slope * e)) for e in EPS]
    return np.array([f["b"] for f in fits]), np.array([f["b_err"] for f in fits])


def test_trend_finds_a_planted_trend_and_not_a_null_one():
    rng = np.random.default_rng(21)
    planted, null = [], []
    for _ in range(60):  # each realisation is five campaigns: 60 keep the test short
        b, be = _packings(rng, -3.0)  # b from 1 at ε = 0 to 0.88 at ε = 0.04
        planted.append(LS.curvature_trend(EPS, b, be))
        b, be = _packings(rng, 0.0)
        null.append(LS.curvature_trend(EPS, b, be))
    assert np.mean([t["slope_lo"] <= -3.0 <= t["slope_hi"] for t in planted]) >= MIN_COVERAGE
    assert np.mean([t["slope_pvalue"] < 0.05 for t in planted]) >= 0.8
    assert np.mean([t["slope_pvalue"] >= 0.05 for t in null]) >= MIN_COVERAGE
    assert "changes with ε" in planted[0]["verdict"] or planted[0]["slope_pvalue"] >= 0.05
    quiet = next(t for t in null if t["slope_pvalue"] >= 0.05)
    assert "does not change distinguishably with ε at 95 %" in quiet["verdict"]
    one = LS.curvature_trend([0.01], [0.9], [0.01])
    assert np.isnan(one["slope"]) and "1 packing" in one["verdict"]


# -- wired into make loci ----------------------------------------------------------------------
def test_loci_tables_carry_the_intervals_curvature_and_trend(tmp_path):
    """Synthetic products of two packings (ε 0.002 and 0.05), three pressures, two seeds each:
    the points carry 95 % intervals from the seed scatter, the curvature and trend tables are
    filled and survive the HDF5 and CSV round trips."""
    from tests.postprocess.fixtures import triax_path, write_triaxial
    root = tmp_path / "runs"
    for packing, eps in (("iso", 0.002), ("aniso", 0.05)):
        for P in (100e3, 800e3, 5000e3):
            for s in (1, 2):
                qT = 0.15 * P
                write_triaxial(triax_path(root, packing, P, seed=s), P=P, packing=packing, seed=s,
                               qT_inf=qT, qN_inf=0.4 * P / (1 - 0.8 / 3) - qT, x_n=0.002, noise=0.02,
                               noise_seed=s, n=300, fabric_eps0=eps)
    t = loci.build(loci.find_triaxial(str(root)))
    pts, cur, tr = t["points"], t["curvature"], t["trend"]
    assert list(pts["ci_source"]) == ["seeds"] * 6 and list(pts["ci_dof"]) == [1.0] * 6
    # with two seeds the interval is t_{0.975,1} = 12.7 times the standard error (or its floor)
    assert (pts["q_ci95_Pa"] >= stats.t.ppf(0.975, 1) * pts["q_err_Pa"] * (1 - 1e-12)).all()
    np.testing.assert_allclose(sorted(cur["fabric_eps0"]), [0.002, 0.05])
    assert (cur["n_points"] == 3).all() and set(cur["curved"]) <= {0, 1}
    assert list(cur["n_seed_loci"]) == [2, 2] and np.isfinite(cur["b_seeds_ci95"]).all()
    assert all(v.startswith("the curvature is") for v in cur["verdict"])
    assert list(tr["n_packings"]) == [2] and np.isfinite(tr["slope"]).all()
    fits = t["fits"]
    assert ((fits["M_lo"] <= fits["M"]) & (fits["M"] <= fits["M_hi"])).all()
    h5 = loci_io.write_hdf5(t, str(tmp_path / "loci.h5"))
    back, _ = loci_io.read_hdf5(h5)
    loci_io.write_csv(t, str(tmp_path / "loci"))
    back_csv = loci_io.read_csv(str(tmp_path / "loci"))
    for b in (back, back_csv):
        for name in ("curvature", "trend"):
            for col, v in t[name].items():
                if v.dtype == object:
                    assert list(b[name][col]) == list(v), (name, col)
                else:
                    np.testing.assert_array_equal(b[name][col], v)
    assert "curvature against ε" in loci.format_table(t)
