"""Where a noisy q_T(strain) record stops increasing: the paper's yield point.

La Ragione & Oger (2012), Sec. III D: "When q_T becomes constant, we record the pair
p and q." This module turns that sentence into a reproducible estimator.

Definitions (see ``docs/plateau.md`` for the method comparison behind the default):

* **onset** — the first record after which the series stays at its plateau value; on a
  noise-free curve, the *settling strain*: the first strain after which
  ``|f(x) − f_∞| ≤ tol · |f_∞ − f(x_0)|`` for good (tol = 2 % by default).
* **plateau value** — the mean of the series from the onset to the end of the record,
  with a standard error that accounts for autocorrelation through the statistical
  inefficiency ``g = 1 + 2 Σ_t (1 − t/n) C(t)`` (Chodera et al., JCTC 3, 26 (2007)):
  ``SE = sqrt(g · var / n)``. Batch means are available as a cross-check.
* **(p, q) at the onset** — window means of p and q around the onset, with the same
  autocorrelation-aware standard error.

Methods (``detect_plateau(..., method=...)``):

``"mser"`` (default)
    MSER-5 truncation point (White 1997): the start of the record's steady part, the
    truncation that minimises the standard error of the remaining mean. Most accurate
    on the synthetic benchmark, including an overshoot (``docs/plateau.md``).
``"settle"``
    MSER gives the reference value; the onset is the *last exit* of a Savitzky–Golay
    smoothed series from the band ``value ± max(tol · rise, k · σ_smooth)``, with k
    raised to the extreme-value scale of the plateau noise.
``"pwlin"``
    Least-squares rise + flat broken line; the breakpoint is the onset.
``"slope"``
    First point after which the Savitzky–Golay derivative of the series stays below
    ``slope_tol`` × the mean rising slope.

A record that never becomes flat raises :class:`PlateauNotReached`, which carries the
partial estimate (best onset guess, current value, reason).

Other yield criteria: :func:`peak_yield` (the peak of q) and :func:`sliding_yield`
(the strain at which a stated fraction of contacts slides).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

METHODS = ("settle", "mser", "pwlin", "slope")
DEFAULT_METHOD = "mser"


# ------------------------------------------------------------------------------------------
# results and errors
# ------------------------------------------------------------------------------------------
@dataclass
class YieldPoint:
    """A yield point found on a loading record.

    Attributes
    ----------
    criterion : str
        ``"plateau:<method>"``, ``"peak"`` or ``"sliding:<fraction>"``.
    index : int
        Record index of the yield point (onset of the plateau, peak, ...).
    strain : float
        Abscissa at ``index`` (deviatoric strain, dimensionless, or whatever ``x`` was).
    value : float
        Value of the detected series there: the plateau mean of q_T [Pa] for a plateau,
        the smoothed peak for ``peak``, the sliding fraction for ``sliding``.
    stderr : float
        Standard error of ``value`` (autocorrelation-aware) [unit of value].
    p, q : float or None
        Mean pressure and the paper's q at the yield point [Pa] (window means), if given.
    p_stderr, q_stderr : float or None
        Their standard errors [Pa].
    end_index : int
        Last index of the plateau (exclusive), i.e. the record length used.
    g : float
        Statistical inefficiency of the plateau segment (1 = uncorrelated).
    n_eff : float
        Effective number of independent samples in the plateau, ``(end − onset)/g``.
    extra : dict
        Method-specific diagnostics (truncation point, band width, slope, ...).
    """

    criterion: str
    index: int
    strain: float
    value: float
    stderr: float
    p: float | None = None
    q: float | None = None
    p_stderr: float | None = None
    q_stderr: float | None = None
    end_index: int = 0
    g: float = 1.0
    n_eff: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def onset_index(self) -> int:
        return self.index

    @property
    def onset_strain(self) -> float:
        return self.strain


class PlateauNotReached(RuntimeError):
    """The record ends before its series becomes constant.

    Attributes
    ----------
    partial : YieldPoint
        The best estimate anyway: onset guess, current value (mean of the last part of
        the record) and its standard error.
    reason : str
        Why the plateau was rejected.
    """

    def __init__(self, reason, partial=None):
        self.reason = reason
        self.partial = partial
        msg = reason
        if partial is not None:
            msg += (f" (best onset guess: index {partial.index}, strain {partial.strain:.4g}; "
                    f"current value {partial.value:.6g} ± {partial.stderr:.2g})")
        super().__init__(msg)

    @property
    def onset_index(self):
        return None if self.partial is None else self.partial.index

    @property
    def onset_strain(self):
        return None if self.partial is None else self.partial.strain

    @property
    def value(self):
        return None if self.partial is None else self.partial.value


# ------------------------------------------------------------------------------------------
# autocorrelation
# ------------------------------------------------------------------------------------------
def autocorrelation(y, max_lag=None):
    """Normalised autocorrelation function C(t), t = 0 … max_lag (FFT, biased estimator)."""
    y = np.asarray(y, dtype=float)
    n = y.size
    d = y - y.mean()
    nfft = 1 << int(np.ceil(np.log2(2 * n)))
    f = np.fft.rfft(d, nfft)
    acf = np.fft.irfft(f * np.conj(f), nfft)[:n]
    if acf[0] <= 0:
        return np.r_[1.0, np.zeros(n - 1)][: (max_lag or n - 1) + 1]
    # divide by the number of pairs at each lag: the unbiased covariance Chodera uses
    acf = acf / acf[0] * n / (n - np.arange(n))
    return acf[: (max_lag if max_lag is not None else n - 1) + 1]


def statistical_inefficiency(y, mintime=3):
    """Statistical inefficiency g = 1 + 2 Σ_{t≥1} (1 − t/n) C(t) of a series.

    The sum stops at the first non-positive C(t) after ``mintime`` lags (Chodera et
    al. 2007, as in pymbar's ``timeseries.statisticalInefficiency``), which keeps the
    estimate stable for short records. ``g = 2 τ_int`` in Sokal's convention, and the
    standard error of the mean is ``sqrt(g var / n)``.

    Parameters
    ----------
    y : array_like, shape (n,)
    mintime : int
        Lags always included before the truncation test.

    Returns
    -------
    float
        g ≥ 1 (1 for a constant or too-short series).
    """
    y = np.asarray(y, dtype=float)
    n = y.size
    if n < 4 or np.var(y) == 0:
        return 1.0
    c = autocorrelation(y)
    g = 1.0
    for t in range(1, n - 1):
        if c[t] <= 0 and t > mintime:
            break
        g += 2.0 * c[t] * (1.0 - t / n)
    return max(1.0, g)


def integrated_autocorrelation_time(y):
    """Sokal's τ_int = g / 2 [records] (τ_int = 1/2 for white noise)."""
    return 0.5 * statistical_inefficiency(y)


def mean_stderr(y, g=None):
    """Mean of ``y`` and its standard error sqrt(g · var/n), g from :func:`statistical_inefficiency`.

    Returns
    -------
    (mean, stderr, g)
    """
    y = np.asarray(y, dtype=float)
    n = y.size
    if n == 0:
        return np.nan, np.nan, np.nan
    if g is None:
        g = statistical_inefficiency(y)
    if n < 2:
        return float(y.mean()), np.nan, g
    return float(y.mean()), float(np.sqrt(g * y.var(ddof=1) / n)), g


def batch_means_stderr(y, n_batches=10):
    """Standard error of the mean by non-overlapping batch means (cross-check of g)."""
    y = np.asarray(y, dtype=float)
    m = y.size // n_batches
    if m < 1:
        return np.nan
    b = y[: m * n_batches].reshape(n_batches, m).mean(axis=1)
    return float(b.std(ddof=1) / np.sqrt(n_batches))


# ------------------------------------------------------------------------------------------
# building blocks
# ------------------------------------------------------------------------------------------
def mser_truncation(y, batch=5, max_fraction=0.5):
    """MSER-m truncation point: the start of the steady part (White 1997, MSER-5).

    Minimises ``MSER(d) = Σ_{i≥d} (z_i − z̄_d)² / (n_b − d)²`` over batch means
    ``z`` of ``batch`` records, for ``d ≤ max_fraction · n_b``.

    Returns
    -------
    (index, at_limit)
        Truncation index into ``y`` and whether the minimum sits at the search limit
        (a sign that the series is still moving).
    """
    y = np.asarray(y, dtype=float)
    nb = y.size // batch
    if nb < 4:
        return 0, True
    # batch from the end, so the last record is always used
    z = y[y.size - nb * batch:].reshape(nb, batch).mean(axis=1)
    off = y.size - nb * batch
    rs = np.cumsum(z[::-1])[::-1]          # Σ_{i≥d} z_i
    rs2 = np.cumsum((z * z)[::-1])[::-1]   # Σ_{i≥d} z_i²
    k = nb - np.arange(nb)
    sse = rs2 - rs * rs / k
    dmax = max(1, int(max_fraction * nb))
    crit = sse[: dmax + 1] / k[: dmax + 1] ** 2
    d = int(np.argmin(crit))
    return off + d * batch, d >= dmax - 1


def smooth(y, window):
    """Savitzky–Golay (order 2) smoothing with an odd ``window`` ≥ 5 records."""
    from scipy.signal import savgol_filter

    y = np.asarray(y, dtype=float)
    n_odd = y.size if y.size % 2 else y.size - 1  # largest odd window that fits
    w = min(max(5, int(window) | 1), n_odd)
    if w < 5:
        return y.copy()
    return savgol_filter(y, w, 2, mode="interp")


def _default_window(n):
    # ~3 % of the record: long enough to average AR(1) noise with τ ~ 10 records at
    # n ~ 1000, short enough not to round off a rise that takes ~ 10 % of the record
    return max(7, int(0.03 * n) | 1)


def _window_mean(y, i, half):
    lo, hi = max(0, i - half), min(len(y), i + half + 1)
    seg = np.asarray(y[lo:hi], dtype=float)
    m, se, _ = mean_stderr(seg)
    return m, se


def _pwlin_breakpoint(x, y, n_grid=200):
    """Breakpoint of the least-squares rise + flat broken line ``a + b·min(x − x0, 0)``."""
    n = x.size
    cand = np.unique(np.linspace(2, n - 3, min(n_grid, n - 4)).astype(int))
    best, best_i = np.inf, cand[0]
    for i in cand:
        h = np.minimum(x - x[i], 0.0)
        A = np.column_stack([np.ones(n), h])
        coef, res, *_ = np.linalg.lstsq(A, y, rcond=None)
        sse = float(res[0]) if res.size else float(np.sum((A @ coef - y) ** 2))
        if sse < best:
            best, best_i = sse, int(i)
    return best_i


def _slope_onset(x, y, window, slope_tol, k_sigma=3.0):
    """Last exit of the smoothed |dy/dx| from below ``slope_tol`` × its maximum.

    For an exponential rise the threshold ``slope_tol = tol`` puts the onset exactly at
    the ``tol`` settling strain. The threshold is raised to ``k_sigma`` × the noise of the
    derivative (its spread over the second half of the record), else noise alone would
    keep the slope "above" it for ever.
    """
    from scipy.signal import savgol_filter

    w = max(5, int(window) | 1)
    if w >= y.size:
        return None
    dx = np.gradient(x)
    dydx = savgol_filter(y, w, 2, deriv=1, mode="interp") / dx
    ref = float(np.max(np.abs(dydx)))
    noise = float(np.std(dydx[y.size // 2:]))
    thr = max(slope_tol * ref, k_sigma * noise)
    above = np.abs(dydx) > thr
    if not above.any():
        return 0
    last = int(np.nonzero(above)[0][-1])
    return last + 1 if last + 1 < y.size else None


# ------------------------------------------------------------------------------------------
# the detector
# ------------------------------------------------------------------------------------------
def detect_plateau(x, y, p=None, q=None, method=DEFAULT_METHOD, tol=0.02, k_sigma=2.0,
                   window=None, slope_tol=0.02, min_points=30, min_fraction=0.15,
                   drift_tol=0.10, drift_t=3.5, at_onset_window=None, mser_max_fraction=0.5):
    """Find where ``y(x)`` (e.g. q_T against deviatoric strain) becomes constant.

    Parameters
    ----------
    x : array_like, shape (n,)
        Abscissa, increasing (deviatoric strain, dimensionless).
    y : array_like, shape (n,)
        The series that rises to a plateau (q_T [Pa]).
    p, q : array_like, shape (n,), optional
        Mean pressure and the paper's q [Pa], averaged around the onset for the locus.
    method : {"settle", "mser", "pwlin", "slope"}
        Onset estimator (module docstring; comparison in ``docs/plateau.md``).
    tol : float
        Settling band as a fraction of the rise |value − y[0]| (``settle``).
    k_sigma : float
        Minimum band half-width in units of the smoothed series' noise (``settle``).
    window : int, optional
        Smoothing window [records]; default ~3 % of the record.
    slope_tol : float
        Threshold for ``slope``, as a fraction of the reference rising slope.
    min_points : int
        Fewest records a plateau may have.
    min_fraction : float
        Smallest fraction of the record a plateau may cover.
    drift_tol : float
        Largest change across the plateau (linear trend × plateau span), as a fraction
        of the rise, that still counts as flat ...
    drift_t : float
        ... unless the trend is not significant at ``drift_t`` standard errors (g-corrected).
    at_onset_window : int, optional
        Half-window [records] for the (p, q) means; default the smoothing window.
    mser_max_fraction : float
        MSER searches truncation points in the first ``mser_max_fraction`` of the record;
        a minimum at that limit means "no steady part" and raises (every method).

    Returns
    -------
    YieldPoint
        ``criterion = "plateau:<method>"``.

    Raises
    ------
    PlateauNotReached
        If the plateau is too short, or drifts (still rising or falling) beyond
        ``drift_tol`` and significantly. The exception carries the partial estimate.
    ValueError
        On bad input (lengths differ, too few records, unknown method).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"x and y must be 1-d of equal length, got {x.shape} and {y.shape}")
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {METHODS}")
    ok = np.isfinite(x) & np.isfinite(y)
    if not ok.all():  # drop NaN records (a crashed step), keep indices of the original
        idx_map = np.nonzero(ok)[0]
        x, y = x[ok], y[ok]
        p = None if p is None else np.asarray(p, float)[ok]
        q = None if q is None else np.asarray(q, float)[ok]
    else:
        idx_map = None
    n = y.size
    if n < 10:
        raise PlateauNotReached(f"only {n} records: too short to tell a plateau", None)
    w = window or _default_window(n)
    extra = {"window": int(w)}

    d_mser, at_limit = mser_truncation(y, max_fraction=mser_max_fraction)
    extra["mser_index"] = int(d_mser)
    extra["mser_at_limit"] = bool(at_limit)

    if at_limit:
        # MSER also runs to its limit on a (near) noise-free record, whose variance keeps
        # falling as the rise is truncated away. If the smoothed second half is flat to
        # within tol of the rise, it is a plateau below the noise: take the tol-band
        # settling point instead of giving up.
        ys = smooth(y, w)
        tail = ys[d_mser:]
        rise0 = abs(tail.mean() - np.median(y[: max(3, w // 2)]))
        if rise0 > 0 and np.ptp(tail) <= tol * rise0:
            outside = np.abs(ys - tail.mean()) > tol * rise0
            d_mser = int(np.nonzero(outside)[0][-1]) + 1 if outside.any() else 0
            at_limit = False
            extra["mser_fallback"] = "noise-free: tol-band settling point"
    if method == "mser":
        onset = d_mser
    elif method == "pwlin":
        onset = _pwlin_breakpoint(x, y)
    elif method == "slope":
        onset = _slope_onset(x, y, w, slope_tol)
        if onset is None:
            onset = n - 1
    else:  # settle
        ref, _, _ = mean_stderr(y[d_mser:])
        ys = smooth(y, w)
        rise = abs(ref - np.median(y[: max(3, w // 2)]))
        resid = ys[d_mser:] - ref
        sigma_s = float(np.std(resid)) if resid.size > 2 else 0.0
        # the last exit from a k·σ band of a long stationary record is set by its largest
        # excursion: widen the band to the extreme-value scale sqrt(2 ln n_eff) (+1 margin)
        n_eff_s = max(2.0, resid.size / statistical_inefficiency(resid)) if resid.size > 3 else 2.0
        k = max(k_sigma, np.sqrt(2.0 * np.log(n_eff_s)) + 1.0)
        band = max(tol * rise, k * sigma_s)
        outside = np.abs(ys - ref) > band
        extra.update(reference=float(ref), band=float(band), sigma_smooth=sigma_s)
        onset = int(np.nonzero(outside)[0][-1]) + 1 if outside.any() else 0
        onset = min(onset, n - 1)

    # --- the plateau estimate and its tests ---------------------------------------------
    seg = y[onset:]
    val, se, g = mean_stderr(seg)
    rise = abs(val - np.median(y[: max(3, w // 2)]))
    half = at_onset_window or max(2, w // 2)
    res = YieldPoint(criterion=f"plateau:{method}", index=int(onset), strain=float(x[onset]),
                     value=val, stderr=se, end_index=n, g=float(g),
                     n_eff=float(seg.size / g) if g else 0.0, extra=extra)
    for name, arr in (("p", p), ("q", q)):
        if arr is not None:
            m, s = _window_mean(np.asarray(arr, float), onset, half)
            setattr(res, name, m)
            setattr(res, name + "_stderr", s)

    reason = None
    if at_limit:
        reason = (f"no steady part: the MSER truncation point sits at its search limit "
                  f"(index {d_mser} of {n}), the series still moves over the first "
                  f"{mser_max_fraction:.0%} of the record")
    elif seg.size < max(min_points, min_fraction * n):
        reason = (f"plateau too short: {seg.size} of {n} records after the onset "
                  f"(need ≥ {max(min_points, int(np.ceil(min_fraction * n)))})")
    else:
        # linear trend over the plateau, with a g-corrected standard error of the slope
        xs = x[onset:] - x[onset:].mean()
        sxx = float(np.sum(xs * xs))
        if sxx > 0:
            b = float(np.sum(xs * (seg - val)) / sxx)
            r = seg - val - b * xs
            g_r = statistical_inefficiency(r)
            se_b = float(np.sqrt(g_r * np.var(r, ddof=2) / sxx)) if seg.size > 2 else np.inf
            change = b * (x[-1] - x[onset])
            extra.update(drift_slope=b, drift_change=change, drift_t=b / se_b if se_b > 0 else np.inf)
            if rise > 0 and abs(change) > drift_tol * rise and abs(b) > drift_t * se_b:
                direction = "rising" if b > 0 else "falling"
                reason = (f"still {direction} after the onset: change {change:.4g} across the "
                          f"plateau = {abs(change) / rise:.1%} of the rise "
                          f"(> {drift_tol:.0%}, t = {b / se_b:.1f})")
    if reason is not None:
        # the partial estimate: current value = mean of the last tenth of the record
        tail = y[-max(5, n // 10):]
        cur, cur_se, cur_g = mean_stderr(tail)
        partial = YieldPoint(criterion=res.criterion + ":partial", index=res.index,
                             strain=res.strain, value=cur, stderr=cur_se, p=res.p, q=res.q,
                             p_stderr=res.p_stderr, q_stderr=res.q_stderr, end_index=n,
                             g=float(cur_g), n_eff=float(tail.size / cur_g), extra=extra)
        _remap(partial, idx_map)
        raise PlateauNotReached(reason, partial)
    _remap(res, idx_map)
    return res


def _remap(res, idx_map):
    if idx_map is not None:
        res.extra["dropped_nonfinite"] = True
        res.index = int(idx_map[res.index])
        res.end_index = int(idx_map[-1]) + 1


# ------------------------------------------------------------------------------------------
# alternative yield points
# ------------------------------------------------------------------------------------------
def peak_yield(x, q, p=None, window=None, min_drop=0.02):
    """Yield at the peak of the (smoothed) paper's q.

    Parameters
    ----------
    x : array_like
        Deviatoric strain.
    q : array_like
        The paper's q [Pa].
    p : array_like, optional
        Mean pressure [Pa].
    window : int, optional
        Savitzky–Golay window [records] (smoothing keeps the noise maximum from biasing
        the peak upwards).
    min_drop : float
        The smoothed record must end at least this fraction below the peak: a
        maximum of the noise on a plateau is not a peak (default 2 %).

    Raises
    ------
    PlateauNotReached
        If q is still increasing at the end of the record.
    """
    x = np.asarray(x, float)
    q = np.asarray(q, float)
    n = q.size
    w = window or _default_window(n)
    qs = smooth(q, w)
    i = int(np.argmax(qs))
    half = max(2, w // 2)
    m, se = _window_mean(q, i, half)
    res = YieldPoint(criterion="peak", index=i, strain=float(x[i]), value=float(qs[i]), stderr=se,
                     q=float(qs[i]), q_stderr=se, end_index=n, extra={"window": w})
    if p is not None:
        res.p, res.p_stderr = _window_mean(np.asarray(p, float), i, half)
    drop = (qs[i] - qs[-1]) / abs(qs[i]) if qs[i] != 0 else 0.0
    if i >= n - half or drop < min_drop:
        raise PlateauNotReached(f"q still increasing or flat at the end of the record (maximum "
                                f"{n - i} records before the end, drop after it {drop:.1%} "
                                f"< {min_drop:.0%})", res)
    return res


def sliding_yield(x, sliding_fraction, fraction=0.1, p=None, q=None, window=None):
    """Yield where the (smoothed) fraction of sliding contacts first reaches ``fraction``.

    Parameters
    ----------
    x : array_like
        Deviatoric strain.
    sliding_fraction : array_like
        Fraction of contacts at the Coulomb limit (schema ``sliding_fraction``).
    fraction : float
        Threshold, e.g. 0.1 for 10 % of the contacts sliding.
    p, q : array_like, optional
        [Pa], interpolated linearly at the crossing.

    Raises
    ------
    PlateauNotReached
        If the threshold is never reached (the partial estimate holds the maximum).
    """
    x = np.asarray(x, float)
    s = smooth(np.asarray(sliding_fraction, float), window or _default_window(len(x)))
    above = np.nonzero(s >= fraction)[0]
    if above.size == 0:
        i = int(np.argmax(s))
        part = YieldPoint(criterion=f"sliding:{fraction:g}", index=i, strain=float(x[i]),
                          value=float(s[i]), stderr=np.nan, end_index=len(x))
        raise PlateauNotReached(f"sliding fraction never reaches {fraction:g} (max {s.max():.3g})", part)
    i = int(above[0])
    # linear interpolation of the crossing between records i-1 and i
    if i > 0 and s[i] != s[i - 1]:
        t = (fraction - s[i - 1]) / (s[i] - s[i - 1])
    else:
        t = 1.0
    j = max(i - 1, 0)

    def at(arr):
        arr = np.asarray(arr, float)
        return float(arr[j] + t * (arr[i] - arr[j]))

    res = YieldPoint(criterion=f"sliding:{fraction:g}", index=i, strain=at(x), value=fraction,
                     stderr=0.0, end_index=len(x))
    if p is not None:
        res.p = at(p)
    if q is not None:
        res.q = at(q)
    return res
