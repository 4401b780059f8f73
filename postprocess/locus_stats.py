"""Statistics of a yield locus: 95 % intervals per point, weighted fits with parameter
intervals, and the tests of curvature and of its trend with the fabric anisotropy ε.

What is averaged
    A locus point is one sweep point (packing, P, model, N, I, ...) run with n seeds. Each
    run gives a value x_i (p or q at the q_T plateau onset) and its own, autocorrelation-aware
    standard error s_i (:func:`postprocess.yieldpoint.plateau.detect_plateau`). The point is the seed
    mean x̄.

How the interval combines seed scatter and within-run error (:func:`point_interval`)
    The sample variance of the x_i already contains both: its expectation is σ_seed² + mean(s_i²).
    With few seeds it can come out below the within-run part alone, which is known, so the
    standard error of x̄ is ``se = max(SD/√n, √(mean(s_i²)/n))`` and the 95 % interval is
    ``x̄ ± t_{0.975, n−1} se`` (Student's t with n − 1 degrees of freedom, for the SD is
    estimated from n values). One seed: ``x̄ ± z_{0.975} s_1``, marked as within-run only
    (the seed scatter is then unknown and the interval too short by it).

Weights of the fits
    Every fit weights a point by ``1/σ²`` with σ = (95 % half-width)/z_{0.975}: the standard
    error a normal variable with that interval would have, so a point of few seeds (wide t
    interval) weighs less. The error of p enters through the local slope (effective variance
    σ_q² + (dq/dp)² σ_p², the slope from a first unweighted pass).

Fits (:func:`fit_locus`, weighted least squares of ``statsmodels``)
    * ``origin``: Mohr–Coulomb through the origin, q = M p;
    * ``intercept``: q = M p + c;
    * ``power``: the curved alternative q = q_ref (p/p_ref)^b, fitted as
      log q = log q_ref + b log(p/p_ref) with p_ref the geometric mean of the points' p (so
      q_ref and b are uncorrelated). b = 1 is exactly the origin fit, so the power law nests
      Mohr–Coulomb and b − 1 measures the curvature with one extra parameter, which seven
      pressures can estimate. The theory's bent locus q = χ(p/p₁) p (Eq. 25) is not fitted:
      its p₁ and ω depend on the EMT's own ε, which is the unknown the comparison with the
      theory is to find, and a three-parameter nonlinear fit to seven points would not
      separate them.

    Parameter errors: when the reduced χ² of the fit exceeds 1 (scatter beyond the error
    bars) they are scaled by √χ²_red and the intervals use Student's t with the residual
    degrees of freedom; otherwise the error bars are taken as known (scale 1, normal
    intervals), so the scatter about a fit never shortens an interval below what the error
    bars allow.

Tests
    * curvature: the Wald t test of b = 1 in the power fit (:func:`curvature_verdict`); "the
      curvature is distinguishable from zero at 95 %" when its p-value is below 0.05, i.e.
      the 95 % interval of b excludes 1. A cohesion-like intercept also gives b ≠ 1: read b
      beside the intercept fit's c;
    * difference of two states (:func:`curvature_difference`): Δb = b_a − b_b of two power
      fits with the standard error √(σ_a² + σ_b²), Student's t with the Welch–Satterthwaite
      degrees of freedom of the two fits' own (a fit whose error bars were taken as known
      counts as infinitely many), the 95 % interval and the p-value of Δb = 0. The paper's
      claim at one density is b(anisotropic) < b(isotropic);
    * trend with ε (:func:`curvature_trend`): a weighted regression of b on the packings'
      ε (weights 1/σ_b²), the same scale rule; the slope db/dε with its interval and the
      p-value of db/dε = 0. The paper's claim (anisotropy bends the locus down as p grows)
      is db/dε < 0.

All stresses in Pa.
"""
from __future__ import annotations

import numpy as np
from scipy import stats

#: the confidence of every interval in the loci tables
CONFIDENCE = 0.95


def normal_quantile(confidence=CONFIDENCE):
    """z of a two-sided normal interval of ``confidence`` (1.96 at 95 %)."""
    return float(stats.norm.ppf(0.5 + confidence / 2))


# ------------------------------------------------------------------------------------------
# one locus point
# ------------------------------------------------------------------------------------------
def point_interval(values, within_se, confidence=CONFIDENCE):
    """Seed mean and its interval (combination rule in the module docstring).

    Parameters
    ----------
    values : array_like
        The per-seed values (e.g. q at yield) [Pa or 1].
    within_se : array_like
        Their within-run standard errors (same unit; NaN entries ignored).
    confidence : float
        Confidence of the interval, in (0, 1).

    Returns
    -------
    dict
        ``mean, se, dof`` (n − 1, or inf for one seed), ``half_width`` (of the interval),
        ``source`` ("seeds" or "within-run": one seed, seed scatter unknown).
    """
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence!r}")
    x = np.asarray(values, float)
    s = np.asarray(within_se, float)
    if x.size == 0:
        raise ValueError("values is empty: no seed to average")
    n = x.size
    s_fin = s[np.isfinite(s)]
    within = float(np.sqrt(np.mean(s_fin ** 2) / n)) if s_fin.size else 0.0
    if n >= 2:
        se = max(float(x.std(ddof=1) / np.sqrt(n)), within)
        dof = n - 1
        k = float(stats.t.ppf(0.5 + confidence / 2, dof))
        source = "seeds"
    else:
        se, dof, k, source = (within if s_fin.size else np.nan), np.inf, normal_quantile(confidence), "within-run"
    return {"mean": float(x.mean()), "se": se, "dof": dof, "half_width": k * se, "source": source}


# ------------------------------------------------------------------------------------------
# weighted fits
# ------------------------------------------------------------------------------------------
def _wls(y, X, sigma):
    """statsmodels WLS with the scale rule of the module docstring; returns (result, χ²_red)."""
    import statsmodels.api as sm

    model = sm.WLS(y, X, weights=1.0 / np.asarray(sigma, float) ** 2)
    res = model.fit()
    chi2 = float(res.scale) if res.df_resid > 0 else np.nan
    if not (res.df_resid > 0 and res.scale > 1.0):
        res = model.fit(cov_type="fixed scale", cov_kwds={"scale": 1.0})
    return res, chi2


def _check(p, q, p_sigma, q_sigma):
    arrs = [np.asarray(a, float) for a in (p, q, p_sigma, q_sigma)]
    n = arrs[0].size
    for name, a in zip(("p", "q", "p_sigma", "q_sigma"), arrs):
        if a.shape != (n,):
            raise ValueError(f"{name} must be 1-d of the length of p ({n}), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} has non-finite entries")
    if np.any(arrs[3] <= 0):
        raise ValueError("q_sigma must be > 0 (a point without error bar cannot be weighted)")
    if np.any(arrs[2] < 0):
        raise ValueError("p_sigma must be >= 0")
    return arrs


def _blank_fit(kind, n):
    return {"fit": kind, "n_points": n, "dof": np.nan, "M": np.nan, "M_err": np.nan, "M_lo": np.nan,
            "M_hi": np.nan, "c_Pa": 0.0, "c_err_Pa": 0.0, "c_lo_Pa": 0.0, "c_hi_Pa": 0.0,
            "p_ref_Pa": np.nan, "q_ref_Pa": np.nan, "b": np.nan, "b_err": np.nan, "b_lo": np.nan,
            "b_hi": np.nan, "b_pvalue": np.nan, "chi2_red": np.nan, "rms_resid_Pa": np.nan,
            "residuals": np.full(n, np.nan), "verdict": ""}


def fit_mc(p, q, p_sigma, q_sigma, intercept=False, confidence=CONFIDENCE):
    """Weighted Mohr–Coulomb line q = M p (+ c) [Pa] with intervals.

    Parameters
    ----------
    p, q : array_like
        Locus points [Pa].
    p_sigma, q_sigma : array_like
        Their standard errors [Pa] (q_sigma > 0).
    intercept : bool
        Fit c too.

    Returns
    -------
    dict
        ``M, M_err, M_lo, M_hi, c_Pa, c_err_Pa, c_lo_Pa, c_hi_Pa, chi2_red, dof, rms_resid_Pa,
        residuals`` (q − fit, input order); NaN where there are fewer points than parameters.
    """
    p, q, sp, sq = _check(p, q, p_sigma, q_sigma)
    k = 2 if intercept else 1
    out = _blank_fit("intercept" if intercept else "origin", p.size)
    if p.size < k:
        if intercept:
            out.update(c_Pa=np.nan, c_err_Pa=np.nan, c_lo_Pa=np.nan, c_hi_Pa=np.nan)
        return out
    X = np.column_stack([p, np.ones_like(p)]) if intercept else p[:, None]
    slope = np.linalg.lstsq(X, q, rcond=None)[0][0]      # first pass: the slope that carries σ_p
    res, chi2 = _wls(q, X, np.sqrt(sq ** 2 + (slope * sp) ** 2))
    ci = np.atleast_2d(res.conf_int(alpha=1 - confidence))
    resid = q - X @ res.params
    out.update(M=float(res.params[0]), M_err=float(res.bse[0]), M_lo=float(ci[0, 0]), M_hi=float(ci[0, 1]),
               chi2_red=chi2, dof=float(res.df_resid), residuals=resid,
               rms_resid_Pa=float(np.sqrt(np.mean(resid ** 2))))
    if intercept:
        out.update(c_Pa=float(res.params[1]), c_err_Pa=float(res.bse[1]), c_lo_Pa=float(ci[1, 0]),
                   c_hi_Pa=float(ci[1, 1]))
    return out


def fit_power(p, q, p_sigma, q_sigma, confidence=CONFIDENCE):
    """Weighted power law q = q_ref (p/p_ref)^b and the test of b = 1.

    Fitted as log q = log q_ref + b log(p/p_ref) with σ_log q = √((σ_q/q)² + (b₀ σ_p/p)²)
    (b₀ from an unweighted first pass), p_ref = exp(mean log p) [Pa].

    Returns
    -------
    dict
        ``p_ref_Pa, q_ref_Pa, b, b_err, b_lo, b_hi, b_pvalue`` (two-sided p-value of b = 1),
        ``chi2_red, dof, rms_resid_Pa, residuals`` (q − fit [Pa]), ``verdict`` (plain words);
        NaN and a verdict saying why when fewer than 3 points or a q ≤ 0.
    """
    p, q, sp, sq = _check(p, q, p_sigma, q_sigma)
    out = _blank_fit("power", p.size)
    if p.size < 3:
        out["verdict"] = f"not fitted: {p.size} points (the curvature needs at least 3)"
        return out
    if np.any(p <= 0) or np.any(q <= 0):
        out["verdict"] = "not fitted: a point has p <= 0 or q <= 0"
        return out
    p_ref = float(np.exp(np.mean(np.log(p))))
    x, y = np.log(p / p_ref), np.log(q)
    X = np.column_stack([np.ones_like(x), x])
    b0 = np.linalg.lstsq(X, y, rcond=None)[0][1]
    res, chi2 = _wls(y, X, np.sqrt((sq / q) ** 2 + (b0 * sp / p) ** 2))
    ci = res.conf_int(alpha=1 - confidence)
    tt = res.t_test((np.array([[0.0, 1.0]]), np.array([1.0])))
    fit_q = np.exp(X @ res.params)
    out.update(p_ref_Pa=p_ref, q_ref_Pa=float(np.exp(res.params[0])), b=float(res.params[1]),
               b_err=float(res.bse[1]), b_lo=float(ci[1, 0]), b_hi=float(ci[1, 1]),
               b_pvalue=float(np.squeeze(tt.pvalue)), chi2_red=chi2, dof=float(res.df_resid),
               residuals=q - fit_q, rms_resid_Pa=float(np.sqrt(np.mean((q - fit_q) ** 2))))
    out["verdict"] = curvature_verdict(out, confidence)
    return out


def curvature_verdict(fit, confidence=CONFIDENCE):
    """Plain words for the test of b = 1 of a :func:`fit_power` result."""
    pct = f"{100 * confidence:g} %"
    b, lo, hi, pv = fit["b"], fit["b_lo"], fit["b_hi"], fit["b_pvalue"]
    if not np.isfinite(b):
        return fit.get("verdict") or "not fitted"
    yes = pv < 1 - confidence
    return (f"the curvature is {'' if yes else 'not '}distinguishable from zero at {pct}: "
            f"b = {b:.3f} [{lo:.3f}, {hi:.3f}], p-value of b = 1: {pv:.3g}")


def fit_locus(p, q, p_sigma, q_sigma, confidence=CONFIDENCE):
    """The three fits of a locus: ``{"origin": ..., "intercept": ..., "power": ...}``."""
    return {"origin": fit_mc(p, q, p_sigma, q_sigma, False, confidence),
            "intercept": fit_mc(p, q, p_sigma, q_sigma, True, confidence),
            "power": fit_power(p, q, p_sigma, q_sigma, confidence)}


def curvature_over_seeds(seed_loci, confidence=CONFIDENCE):
    """The exponent b fitted to each seed's own locus, and the t interval of their mean.

    A seed's packing is tested at every pressure, so its deviation from the mean packing is
    shared by all the points of a locus: the points are not independent. A factor common to a
    seed's points cancels in its b, and the scatter of the per-seed b's measures what remains;
    this estimate is the cross-check of :func:`fit_power` on the seed means.

    Parameters
    ----------
    seed_loci : sequence of tuple
        One ``(p, q, p_se, q_se)`` per seed [Pa] (its runs' yield points and within-run errors).

    Returns
    -------
    dict
        ``n`` (seeds with a fitted b), ``mean``, ``half_width`` (95 % interval; the per-seed
        fit errors as the floor, :func:`point_interval`), ``b`` (the per-seed values).
    """
    bs, errs = [], []
    for p, q, sp, sq in seed_loci:
        f = fit_power(p, q, sp, sq, confidence)
        if np.isfinite(f["b"]):
            bs.append(f["b"])
            errs.append(f["b_err"])
    if not bs:
        return {"n": 0, "mean": np.nan, "half_width": np.nan, "b": []}
    r = point_interval(bs, errs, confidence)
    return {"n": len(bs), "mean": r["mean"], "half_width": r["half_width"], "b": bs}


# ------------------------------------------------------------------------------------------
# across packings
# ------------------------------------------------------------------------------------------
def _fit_dof(fit):
    """Degrees of freedom of a fit's parameter errors: its residual dof when the scatter scaled
    them (χ²_red > 1), else infinite (the error bars taken as known)."""
    return float(fit["dof"]) if float(fit.get("chi2_red", np.nan)) > 1 else np.inf


def curvature_difference(fit_a, fit_b, confidence=CONFIDENCE):
    """The difference Δb = b_a − b_b of two states' power-law exponents, and the test of Δb = 0.

    Parameters
    ----------
    fit_a, fit_b : dict
        :func:`fit_power` results of the two loci (independent: other packings, other runs).

    Returns
    -------
    dict
        ``delta_b, delta_b_err, dof`` (Welch–Satterthwaite; inf when both error bars were taken
        as known), ``delta_b_lo, delta_b_hi`` (the interval), ``pvalue`` (two-sided, Δb = 0),
        ``verdict``; NaN and a verdict saying why if either fit has no b.
    """
    out = {"delta_b": np.nan, "delta_b_err": np.nan, "dof": np.nan, "delta_b_lo": np.nan, "delta_b_hi": np.nan,
           "pvalue": np.nan}
    if not (np.isfinite(fit_a["b"]) and np.isfinite(fit_b["b"])):
        out["verdict"] = "no difference: a state has no fitted curvature"
        return out
    va, vb = float(fit_a["b_err"]) ** 2, float(fit_b["b_err"]) ** 2
    na, nb = _fit_dof(fit_a), _fit_dof(fit_b)
    terms = (va ** 2 / na if np.isfinite(na) else 0.0) + (vb ** 2 / nb if np.isfinite(nb) else 0.0)
    dof = (va + vb) ** 2 / terms if terms > 0 else np.inf
    se = float(np.sqrt(va + vb))
    d = float(fit_a["b"] - fit_b["b"])
    dist = stats.t(dof) if np.isfinite(dof) else stats.norm()
    half = float(dist.ppf(0.5 + confidence / 2)) * se
    pv = float(2 * dist.sf(abs(d) / se)) if se > 0 else (0.0 if d else 1.0)
    out.update(delta_b=d, delta_b_err=se, dof=dof, delta_b_lo=d - half, delta_b_hi=d + half, pvalue=pv)
    yes = pv < 1 - confidence
    out["verdict"] = (f"the two curvatures {'differ' if yes else 'do not differ distinguishably'} at "
                      f"{100 * confidence:g} %: Δb = {d:.3f} [{d - half:.3f}, {d + half:.3f}], p-value {pv:.3g}")
    return out


def curvature_trend(eps, b, b_err, confidence=CONFIDENCE):
    """Weighted regression b = b₀ + (db/dε) ε over packings, and the test of db/dε = 0.

    Parameters
    ----------
    eps : array_like
        The packings' fabric anisotropy ε at the start of the triaxial tests.
    b, b_err : array_like
        Their power-law exponents and standard errors (:func:`fit_power`).

    Returns
    -------
    dict
        ``n_packings, dof, b0, b0_err, slope, slope_err, slope_lo, slope_hi, slope_pvalue,
        chi2_red, verdict``; NaN and a verdict saying why with fewer than 2 packings or
        packings that all have the same ε.
    """
    e, bb, be = (np.asarray(a, float) for a in (eps, b, b_err))
    ok = np.isfinite(e) & np.isfinite(bb) & np.isfinite(be) & (be > 0)
    e, bb, be = e[ok], bb[ok], be[ok]
    out = {"n_packings": int(e.size), "dof": np.nan, "b0": np.nan, "b0_err": np.nan, "slope": np.nan,
           "slope_err": np.nan, "slope_lo": np.nan, "slope_hi": np.nan, "slope_pvalue": np.nan,
           "chi2_red": np.nan}
    if e.size < 2 or np.ptp(e) == 0:
        out["verdict"] = (f"no trend fitted: {e.size} packing(s) with a fitted curvature and a measured ε"
                          + ("" if e.size < 2 else ", all at the same ε"))
        return out
    X = np.column_stack([np.ones_like(e), e])
    res, chi2 = _wls(bb, X, be)
    ci = res.conf_int(alpha=1 - confidence)
    out.update(dof=float(res.df_resid), b0=float(res.params[0]), b0_err=float(res.bse[0]),
               slope=float(res.params[1]), slope_err=float(res.bse[1]), slope_lo=float(ci[1, 0]),
               slope_hi=float(ci[1, 1]), slope_pvalue=float(res.pvalues[1]), chi2_red=chi2)
    yes = out["slope_pvalue"] < 1 - confidence
    out["verdict"] = (f"the curvature {'changes' if yes else 'does not change distinguishably'} with ε at "
                      f"{100 * confidence:g} %: db/dε = {out['slope']:.3g} "
                      f"[{out['slope_lo']:.3g}, {out['slope_hi']:.3g}], p-value {out['slope_pvalue']:.3g}"
                      f" ({e.size} packings)")
    return out


def fit_line(p, q, q_err=None, intercept=False):
    """Weighted least-squares ``q = M p`` or ``q = M p + c`` [Pa]
    (:func:`fit_mc`, p taken as exact).

    Parameters
    ----------
    p, q : array_like
        Locus points [Pa].
    q_err : array_like, optional
        Error bars of q [Pa]; used as weights 1/q_err² if all are finite and > 0.
    intercept : bool
        Fit the intercept c too.

    Returns
    -------
    dict
        ``M, M_err, M_lo, M_hi, c_Pa, c_err_Pa, c_lo_Pa, c_hi_Pa, phi_deg, rms_resid_Pa, chi2_red,
        dof, n_points, residuals`` (residuals q − fit [Pa], in the input order). Parameter errors
        are scaled by sqrt(χ²_red) when χ²_red > 1 (scatter beyond the error bars); without
        error bars the points weigh equally and the errors come from the residuals
        (ordinary least squares; χ²_red is then NaN).
    """
    p = np.asarray(p, float)
    q = np.asarray(q, float)
    weighted = q_err is not None and np.all(np.isfinite(q_err)) and np.all(np.asarray(q_err) > 0)
    if weighted:
        sigma = np.asarray(q_err, float)
    else:
        # equal weights so small that any residual scatter exceeds them: the errors are the residuals'
        sigma = np.full(p.size, 1e-12 * max(float(np.max(np.abs(q), initial=0.0)), 1.0))
    out = fit_mc(p, q, np.zeros_like(p), sigma, intercept=intercept)
    if not weighted:
        out["chi2_red"] = np.nan
    out["phi_deg"] = friction_angle_deg(out["M"])
    return out


def friction_angle_deg(M):
    """Mohr–Coulomb friction angle [deg] of the slope M of the paper's q = M p: sin φ = 3M/(3 + M)
    (NaN outside |sin φ| ≤ 1)."""
    s = 3.0 * M / (3.0 + M)
    return float(np.degrees(np.arcsin(s))) if -1 <= s <= 1 else np.nan
