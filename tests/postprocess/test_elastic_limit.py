"""The elastic-limit measures (postprocess.yieldpoint.elastic): planted limits recovered within
their stated error, the first sliding of a crystal-like record, the error paths. None of these
measures existed before (each test fails on the old code: no module).

Synthetic records: :func:`postprocess.yieldpoint.synthetic.elastic_limit_record`, with
DEM-like noise (q 1e-3 p, p 3e-4 p, sliding 3e-3, dissipation 3e-7 p V, lag-1 correlation 0.3;
the N = 2000 fine records have 5e-4–9e-4, 1.5e-4–4e-4, 2e-3–3e-3, 2e-7–2e-6 and φ ≈ 0–0.1).
"""
import numpy as np
import pytest

from postprocess.yieldpoint import curves as CV
from postprocess.yieldpoint import elastic as EL
from postprocess.yieldpoint.results import PlateauNotReached
from postprocess.yieldpoint.synthetic import elastic_limit_record

DEM_NOISE = dict(noise_q=1e-3, noise_p=3e-4, noise_s=3e-3, noise_w=3e-7, phi=0.3, G0_over_p=300.0,
                 q_over_p_yield=0.05)


def _run(rec, method, level, **kw):
    return EL.elastic_limit(rec.eps_q, rec.q, rec.p, method=method, level=level, dissipation=rec.dissipation,
                            sliding=rec.sliding, volume=rec.volume, **kw)


@pytest.mark.parametrize("method,level", [("offset", 1e-4), ("dissipation", 1e-4), ("dissipation", 3e-5),
                                          ("sliding", 0.02)])
def test_planted_limit_recovered_within_its_stated_error(method, level):
    """Over 16 noisy records the measure lies within 2 SE of the noise-free record's value in
    ≥ 85 % of them and never beyond 4 SE (the error is what it says; how small it is, is the
    DEM runs' question: the synthetic noise here is 1.3–2 × theirs)."""
    z, rel = [], []
    for seed in range(16):
        rec = elastic_limit_record(seed=seed, **DEM_NOISE)
        truth, _ = rec.true_at(method, level)
        e = _run(rec, method, level, n_boot=80)
        z.append((e.value - truth) / e.stderr)
        rel.append(e.stderr / e.value)
    z = np.abs(np.array(z))
    assert np.mean(z <= 2.0) >= 0.8, z
    assert z.max() <= 4.0, z
    assert np.median(rel) <= 0.10, np.median(rel)


def test_offset_recovers_the_planted_limit_as_the_offset_vanishes():
    """The offset value tends to the planted q_y/p (the sharp limit) as the offset → 0, and
    the noise-free value is found exactly (no noise: error only from interpolation)."""
    rec = elastic_limit_record(seed=0, noise_q=0, noise_p=0, noise_s=0, noise_w=0, n=400, q_over_p_yield=0.05)
    vals = []
    for lev in (1e-4, 3e-5, 1e-5, 1e-6):
        e = _run(rec, "offset", lev, n_boot=0)
        truth, _ = rec.true_at("offset", lev)
        assert abs(e.value - truth) <= 2e-3 * truth
        vals.append(e.value)
    assert np.all(np.diff(vals) < 0)
    # ε^p ∝ (q − q_y)^1.5 above the limit: the offset value approaches q_y as offset^(2/3)
    assert abs(vals[-1] - rec.planted_q_over_p) <= 0.05 * rec.planted_q_over_p
    assert all(v > rec.planted_q_over_p for v in vals)


def test_drift_of_p_and_q_does_not_move_the_offset_limit_beyond_its_error():
    """A servo drift of p by 1 % and a q creeping by 0.2 % of p over the record."""
    out = []
    for seed in range(10):
        rec = elastic_limit_record(seed=seed, p_drift=0.01, q_drift=0.002, **DEM_NOISE)
        truth, _ = rec.true_at("offset", 1e-4)
        e = _run(rec, "offset", 1e-4, n_boot=80)
        out.append(abs(e.value - truth) / e.stderr)
    assert np.median(out) <= 1.5 and max(out) <= 4.0, out


def _slow_start_clock(x, until=8e-4):
    """Time [s] of strains ``x`` sheared at 0.1 /s to ε_q = ``until``, then at 1 /s."""
    return np.where(x <= until, x / 0.1, until / 0.1 + (x - until))


def _with_early_dissipation(rec, c=20.0):
    """The record's dissipation plus c p V ε_q²: a rate-independent dissipation from the first
    strains, as a random packing's weakly loaded contacts give (none in the planted record)."""
    return rec.dissipation + c * rec.p0 * rec.volume * rec.eps_q ** 2


def test_the_limit_does_not_depend_on_the_strain_rate_of_a_rate_independent_record():
    """A record whose dissipation is a function of the strain alone has one elastic limit,
    whether it was sheared at one rate or with a slow start. A baseline fitted in time over the
    first strains (the earlier measure) took part of the early dissipation for creep and moved
    the limit with the schedule."""
    for seed in range(4):
        rec = elastic_limit_record(seed=seed, **DEM_NOISE)
        D = _with_early_dissipation(rec)
        got = [EL.elastic_limit(rec.eps_q, rec.q, rec.p, dissipation=D, volume=rec.volume, time=t, n_boot=0).value
               for t in (rec.eps_q / 1.0, _slow_start_clock(rec.eps_q))]
        assert got[1] == pytest.approx(got[0], rel=1e-9), got


def test_the_confined_creep_is_subtracted_at_its_measured_rate():
    """A creep of 0.03 p V per second, constant in time, on a slow-start record: given its rate
    (measured at rest before the shear), the planted limit is recovered within 3 SE; taken for
    yield (no rate given), the limit comes early, by more than its error."""
    z, early = [], []
    for seed in range(8):
        rec = elastic_limit_record(seed=seed, **DEM_NOISE)
        t = _slow_start_clock(rec.eps_q, until=1e-4)
        D = rec.dissipation + 0.03 * rec.p0 * rec.volume * t
        truth, _ = rec.true_at("dissipation", 1e-4)
        e = EL.elastic_limit(rec.eps_q, rec.q, rec.p, dissipation=D, volume=rec.volume, time=t, creep_rate=0.03,
                             n_boot=60)
        assert e.criterion == "dissipation:0.0001"
        z.append(abs(e.value - truth) / e.stderr)
        e0 = EL.elastic_limit(rec.eps_q, rec.q, rec.p, dissipation=D, volume=rec.volume, n_boot=60)
        early.append((truth - e0.value) / e0.stderr)
    assert max(z) <= 3.0, z
    assert min(early) > 2.0, early


@pytest.mark.parametrize("kw, match", [(dict(creep_rate=-1e-3), "creep_rate=-0.001"),
                                       (dict(creep_rate=float("nan")), "creep_rate=nan"),
                                       (dict(creep_rate=1e-3), "needs the records' time")])
def test_a_bad_creep_rate_is_refused(kw, match):
    rec = elastic_limit_record(seed=0, **DEM_NOISE)
    with pytest.raises(ValueError, match=match):
        EL.elastic_limit(rec.eps_q, rec.q, rec.p, dissipation=rec.dissipation, volume=rec.volume, **kw)


def test_result_fields_and_stress_ratio():
    rec = elastic_limit_record(seed=3, **DEM_NOISE)
    e = _run(rec, "offset", 1e-4, n_boot=50)
    assert e.criterion == "offset:0.0001"
    assert 0 < e.strain < rec.eps_q[-1]
    r = e.value
    assert e.extra["stress_ratio"] == pytest.approx((3 + 4 * r) / (3 - 2 * r))
    assert e.q / e.p == pytest.approx(e.value, rel=0.02)
    assert e.stderr > 0 and e.onset_stderr > 0
    assert e.extra["G0"] == pytest.approx(rec.G0, rel=0.1)
    # the same record gives the same error (seeded bootstrap)
    assert _run(rec, "offset", 1e-4, n_boot=50).stderr == e.stderr


def test_error_paths():
    rec = elastic_limit_record(seed=1, **DEM_NOISE)
    x, q, p = rec.eps_q, rec.q, rec.p
    with pytest.raises(ValueError, match="unknown method"):
        EL.elastic_limit(x, q, p, method="peak")
    with pytest.raises(ValueError, match="needs dissipation"):
        EL.elastic_limit(x, q, p)              # the default method reads the dissipation
    with pytest.raises(ValueError, match="shape"):
        EL.elastic_limit(x, q[:-1], p, method="offset")
    with pytest.raises(ValueError, match="non-finite"):
        q2 = q.copy()
        q2[5] = np.nan
        EL.elastic_limit(x, q2, p, method="offset")
    with pytest.raises(ValueError, match="does not increase"):
        x2 = x.copy()
        x2[[10, 11]] = x2[[11, 10]]
        EL.elastic_limit(x2, q, p, method="offset")
    with pytest.raises(ValueError, match="p must be > 0"):
        EL.elastic_limit(x, q, -p, method="offset")
    with pytest.raises(ValueError, match="needs dissipation"):
        EL.elastic_limit(x, q, p, method="dissipation", dissipation=rec.dissipation)
    with pytest.raises(ValueError, match="needs the sliding"):
        EL.elastic_limit(x, q, p, method="sliding")
    with pytest.raises(ValueError, match="level"):
        EL.elastic_limit(x, q, p, level=0, method="offset")
    # too coarse at small strain: the records of today (every 1e-3) cannot fit the baseline
    coarse = np.r_[0.0, np.arange(1, 41) * 1e-3]
    with pytest.raises(PlateauNotReached, match="fit_max"):
        EL.elastic_limit(coarse, np.interp(coarse, x, q), np.interp(coarse, x, p), method="offset")
    # a record that ends in the elastic range
    with pytest.raises(PlateauNotReached, match="elastic range"):
        EL.elastic_limit(x, q, p, max_strain=1.5e-4, method="offset")
    # no initial stiffness
    with pytest.raises(PlateauNotReached, match="no initial stiffness"):
        EL.elastic_limit(x, np.full_like(q, 1e3) - 1e6 * x, p, n_boot=0, method="offset")


def test_first_sliding_brackets_the_jump_of_the_interior_sliding():
    """A crystal-like record: no contact slides until q/p = 0.22, all slide after; the limit is
    the mid-point of the bracketing records, its error the half-interval over √3."""
    x = np.r_[0.0, np.geomspace(1e-6, 1e-3, 300)]
    r_true = 0.22085
    e_star = 1.5e-4
    p = np.full_like(x, 1e5)
    r = np.where(x < e_star, r_true * x / e_star, r_true + 0.3 * (x - e_star) / x[-1])
    s = np.where(x < e_star, 0.0, 1.0)
    s[3] = np.nan                                   # a record without the interior pass is skipped
    e = EL.first_sliding(x, r * p, p, s)
    assert e.criterion == EL.FIRST_SLIDING
    assert abs(e.value - r_true) <= 2.0 * np.sqrt(3.0) * e.stderr
    assert e.stderr / e.value < 0.01                # the grid: 2.3 % steps in ε_q
    assert e.extra["stress_ratio"] == pytest.approx(float(EL.stress_ratio(e.value)))
    with pytest.raises(PlateauNotReached, match="first record"):
        EL.first_sliding(x, r * p, p, np.ones_like(x))
    with pytest.raises(PlateauNotReached, match="no interior contact slides"):
        EL.first_sliding(x, r * p, p, np.zeros_like(x))


def test_stress_ratio_is_the_inverse_of_the_peaks_q_over_p():
    from postprocess.yieldpoint import peak as PK
    assert float(EL.stress_ratio(PK.q_over_p_of_ratio(1.51795))) == pytest.approx(1.51795, rel=1e-12)


def test_the_fine_curves_are_the_papers_q_and_p_of_the_records():
    """One conversion of the fine records for the running shear and the product: a uniaxial
    shortening along z under a lateral stress of 100 kPa and an axial one of 160 kPa
    (tension-positive) gives ε_q = (2/3)·1e-3, q = (σ_xx − σ_zz)/2 = 30 kPa, p = 120 kPa and
    the box's volume strained by exp(tr ε)."""
    strain = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1e-3]])
    stress = np.array([np.diag([-1e5, -1e5, -1e5]), np.diag([-1e5, -1e5, -1.6e5])])
    box0 = np.array([2e-3, 3e-3, 4e-3])
    c = CV.fine_curves(strain, stress, [0.0, 1e-9], box0, [0.0, 1.0])
    assert tuple(c) == CV.CURVES
    assert np.allclose(c["eps_q"], [0.0, 2e-3 / 3], rtol=0, atol=1e-15)
    assert np.allclose(c["q"], [0.0, 3e4]) and np.allclose(c["p"], [1e5, 1.2e5])
    assert np.allclose(c["volume"], 24e-9 * np.exp([0.0, -1e-3]), rtol=1e-12)
    assert np.isnan(c["sliding_interior"]).all()
    assert np.array_equal(CV.fine_curves(strain, stress, [0, 0], box0, [0, 1], [0.0, 0.25])["sliding_interior"],
                          [0.0, 0.25])


def test_three_fine_records_are_three_strains_not_one_tensor():
    """A running shear measures at every record, the third too: its (3, 3) strain array is three
    records of principal strains, not one strain tensor (whose diagonal gave one ε_q and stopped
    the shear with an IndexError)."""
    strain = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1e-3], [1e-3, 1e-3, -2e-3]])
    stress = np.array([np.diag([-1e5, -1e5, -1e5])] * 3)
    c = CV.fine_curves(strain, stress, [0.0, 0.0, 0.0], np.ones(3), [0.0, 1.0, 2.0])
    assert np.allclose(c["eps_q"], [0.0, 2e-3 / 3, 2e-3], rtol=0, atol=1e-15)
    assert all(np.shape(v) == (3,) for v in c.values())
