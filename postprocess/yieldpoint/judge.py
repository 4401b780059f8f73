"""The judge: is the record after a candidate onset a plateau, and if not, why not?

Contract: :func:`judge` takes a record and a candidate onset and returns a :class:`Verdict`:
the plateau's mean from that onset (a :class:`~postprocess.yieldpoint.results.YieldPoint`)
and either no reason (it is a plateau) or the reason it is not, naming the cause, with
whether the series still *moves* after the onset (then a later onset may hold). The tests,
in order: MSER found a steady part; the plateau is long enough in records; it has no
significant drift beyond ``drift_tol`` of the rise; the level where an exponential approach
fitted before and after the onset levels off (:func:`approach_fit`) is the plateau mean;
it holds enough independent samples. Each test writes its numbers into ``extra``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from postprocess.yieldpoint.results import YieldPoint
from postprocess.yieldpoint.stats import detrended, mean_stderr, statistical_inefficiency


@dataclass
class Verdict:
    """What :func:`judge` found at one candidate onset.

    Attributes
    ----------
    result : YieldPoint
        The plateau from the onset: its mean, g-corrected standard error, g and n_eff.
    reason : str or None
        Why it is not a plateau (None if it is one).
    fit : tuple or None
        :func:`approach_fit`'s ``(v, v_stderr, a, lam, model)`` from the start of the
        approach, if one was fitted.
    moving : bool
        The reason is that the series still moves after the onset (a later onset may hold).
    """

    result: YieldPoint
    reason: str | None
    fit: tuple | None
    moving: bool


def judge(x, y, ys, onset, *, window, min_len, mser, settings, extra):
    """The plateau from ``onset`` and the reason it is not one (None if it is).

    Parameters
    ----------
    x, y, ys : ndarray, shape (n,)
        Strain, q_T and the smoothed q_T.
    onset : int
        The candidate onset index.
    window : int
        Smoothing window [records] (the rise is measured from the median of the first half).
    min_len : int
        Fewest records a plateau may have.
    mser : (int, bool)
        MSER's truncation index and whether it sat at its search limit (no steady part).
    settings : PlateauSettings
        ``method``, ``tol``, ``drift_tol``, ``drift_t``, ``approach_z``, ``min_neff``
        (:class:`postprocess.yieldpoint.plateau.PlateauSettings`).
    extra : dict
        Diagnostics, shared with the result and updated by the tests.

    Returns
    -------
    Verdict
    """
    n = y.size
    res, seg, rise = _plateau_from(x, y, onset, window, settings.method, extra)
    d_mser, at_limit = mser
    if at_limit:
        return Verdict(res, (f"no steady part: the MSER truncation point sits at its search limit "
                             f"(index {d_mser} of {n}), the series still moves to the end of the record"),
                       None, True)
    if seg.size < min_len:
        return Verdict(res, f"plateau too short: {seg.size} of {n} records after the onset (need ≥ {min_len})",
                       None, False)
    start = _approach_start(ys, onset, res.value, rise, settings.tol)
    fit = approach_fit(x, y, start) if n - start >= 10 else None
    extra["approach_start"] = int(start)
    if fit is not None and _misfits(x, y, onset, start, fit, seg, extra) > settings.misfit_ratio:
        fit = None    # not the record's shape: neither the asymptote test nor the surrogates use it
    reason = _drift_reason(x, seg, onset, res.value, rise, settings.drift_tol, settings.drift_t, extra)
    if reason is None and settings.approach_z and fit is not None:
        reason = _asymptote_reason(x, start, fit, res.value, res.stderr_stat, rise, settings.tol,
                                   settings.approach_z, extra)
    if reason is not None:
        return Verdict(res, reason, fit, True)
    if res.n_eff < settings.min_neff:
        return Verdict(res, (f"plateau too short: {res.n_eff:.1f} independent samples after the onset "
                             f"({seg.size} records, statistical inefficiency g = {res.g:.1f}; "
                             f"need ≥ {settings.min_neff:g})"), fit, False)
    return Verdict(res, None, fit, False)


def _plateau_from(x, y, onset, window, method, extra):
    """The plateau mean from ``onset`` as a YieldPoint, the segment, and the rise to it."""
    n = y.size
    seg = y[onset:]
    # g of the segment about its linear trend: a residual drift (tested below) must not
    # pass for correlation and blow up the error bar of a plateau that is accepted
    g = statistical_inefficiency(detrended(x[onset:], seg)) if seg.size > 3 else 1.0
    val, se_stat, g = mean_stderr(seg, g)
    rise = abs(val - np.median(y[: max(3, window // 2)]))
    res = YieldPoint(criterion=f"plateau:{method}", index=int(onset), strain=float(x[onset]),
                     value=val, stderr=se_stat, end_index=n, g=float(g),
                     n_eff=float(seg.size / g) if g else 0.0, stderr_stat=se_stat, extra=extra)
    return res, seg, rise


def _drift_reason(x, seg, onset, val, rise, drift_tol, drift_t, extra):
    """Why the plateau is not flat (None if it is): a significant trend beyond ``drift_tol``."""
    xs = x[onset:] - x[onset:].mean()
    sxx = float(np.sum(xs * xs))
    if sxx <= 0 or seg.size <= 2:
        return None
    b = float(np.sum(xs * (seg - val)) / sxx)
    r = seg - val - b * xs
    g_r = statistical_inefficiency(r)
    se_b = float(np.sqrt(g_r * np.var(r, ddof=2) / sxx))
    change = b * (x[-1] - x[onset])
    t = b / se_b if se_b > 0 else np.inf
    extra.update(drift_slope=b, drift_change=change, drift_t=t)
    if rise > 0 and abs(change) > drift_tol * rise and abs(t) > drift_t:
        direction = "rising" if b > 0 else "falling"
        return (f"still {direction} after the onset: change {change:.4g} across the plateau = "
                f"{abs(change) / rise:.1%} of the rise (> {drift_tol:.0%}, |t| = {abs(t):.1f} > {drift_t:g})")
    return None


def approach_fit(x, y, start):
    """Least-squares exponential approach ``v + a e^{−(x − x_s)/λ}`` to records ``start`` … end.

    λ is profiled on a logarithmic grid from the record spacing to 3 × the fitted span;
    v and a are linear (solved in closed form for every λ at once). The standard error of
    v is that of the three-parameter least-squares problem (λ's uncertainty included),
    g-corrected with the residuals' statistical inefficiency.

    Parameters
    ----------
    x, y : ndarray, shape (n,)
    start : int
        The first record fitted (the start of the approach, :func:`judge`).

    Returns
    -------
    (v, v_stderr, a, lam, model)
        ``model`` is the fitted curve on ``x[start:]``.
    """
    xs, ys = x[start:] - x[start], y[start:]
    spacing = float(np.median(np.diff(xs)))
    lams = np.geomspace(spacing, 3.0 * max(xs[-1], spacing), 50)
    E = np.exp(-xs[None, :] / lams[:, None])
    Ec = E - E.mean(axis=1, keepdims=True)
    yc = ys - ys.mean()
    see = np.einsum("ij,ij->i", Ec, Ec)
    sey = Ec @ yc
    ok = see > 1e-300
    gain = np.where(ok, sey * sey / np.where(ok, see, 1.0), -np.inf)  # SSE = Σyc² − gain
    k = int(np.argmax(gain))
    a = float(sey[k] / see[k]) if ok[k] else 0.0
    v = float(ys.mean() - a * E[k].mean())
    model = v + a * E[k]
    r = ys - model
    lam = float(lams[k])
    # Jacobian of the model in (v, a, λ): v's error includes λ's, through their correlation
    J = np.column_stack([np.ones_like(xs), E[k], a * E[k] * xs / (lam * lam)])
    cov = np.linalg.pinv(J.T @ J) * np.var(r, ddof=3) * statistical_inefficiency(r)
    return v, float(np.sqrt(max(cov[0, 0], 0.0))), a, lam, model


def _misfits(x, y, onset, start, fit, seg, extra):
    """How badly the exponential approach ``fit`` describes the record from ``start``: the
    mean squared residual about it over the plateau's (detrended) noise variance.

    A straight rise to a sharp knee is no exponential approach: the residuals about the fit
    are then well above the plateau's own noise (ratios of 20–35 on the knees of
    :func:`postprocess.yieldpoint.synthetic.knee`, ~1 on an exponential rise), and the fitted
    level's error is the misfit's, not the record's. Written to ``extra["approach_misfit"]``.
    """
    if seg.size <= 3:
        return 0.0
    r = y[start:] - fit[4]
    ratio = float(np.mean(r * r)) / max(float(np.var(detrended(x[onset:], seg))), 1e-300)
    extra["approach_misfit"] = ratio
    return ratio


def _approach_start(ys, onset, val, rise, tol):
    """Where the approach to the plateau starts: the later of the highest and the lowest
    smoothed record before the onset that lies more than 3 tol × rise and 5 σ of the
    smoothed plateau from the plateau (a peak the series relaxes from, or the start it
    rises from, not an excursion of the noise); 0 if neither does."""
    tail = ys[onset:]
    # the noise about a line: a segment still drifting must not widen the threshold
    sigma_s = (float(np.std(tail - np.polyval(np.polyfit(np.arange(tail.size), tail, 1), np.arange(tail.size))))
               if tail.size > 2 else 0.0)
    cands = [i for i in (int(np.argmax(ys[: onset + 1])), int(np.argmin(ys[: onset + 1])))
             if abs(ys[i] - val) > max(3.0 * tol * rise, 5.0 * sigma_s)]
    return max(cands) if cands else 0


def _asymptote_reason(x, start, fit, val, se, rise, tol, z_max, extra, pin=2.0):
    """Why the plateau mean is not where the approach levels off (None if it is).

    A record that ends while it still approaches its plateau (relaxing after the early peak,
    or a slow rise) has a segment after the onset that looks flat: its trend is of the
    order of the remaining excess × plateau length / relaxation length, too small to test.
    The records *before* the onset show the approach: an exponential fitted from the start
    of the approach to the end of the record levels off at v; a plateau mean more than
    ``z_max`` combined standard errors and ``tol`` × rise from v is not the plateau. A
    level known ``pin`` times less well than the plateau mean (and to worse than ``tol`` ×
    rise) means the record ends before the approach levels off: refused too.
    """
    v, v_se, a, lam, _ = fit
    z = (v - val) / np.hypot(v_se, se) if np.hypot(v_se, se) > 0 else 0.0
    extra.update(approach_start=int(start), approach_level=v, approach_level_stderr=v_se,
                 approach_length=lam, approach_z=float(z))
    direction = "falling" if v < val else "rising"
    if rise > 0 and abs(v - val) > tol * rise and abs(z) > z_max:
        return (f"still {direction} towards its plateau: an exponential approach fitted from "
                f"x = {x[start]:.4g} (relaxation length {lam:.3g}) levels off at {v:.4g} ± {v_se:.2g}, "
                f"{abs(z):.1f} SE from the plateau mean {val:.4g} (> {z_max:g} SE and {tol:.0%} of the rise)")
    if v_se > pin * se and v_se > tol * rise:
        return (f"still {direction} towards its plateau, or cannot tell: the record ends before the "
                f"approach fitted from x = {x[start]:.4g} (relaxation length {lam:.3g}) levels off; its "
                f"level {v:.4g} ± {v_se:.2g} is {v_se / se:.1f} × less certain than the plateau mean "
                f"{val:.4g} ± {se:.2g} (> {pin:g} × and > {tol:.0%} of the rise)")
    return None
