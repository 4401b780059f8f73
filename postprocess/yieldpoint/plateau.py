"""Where a noisy q_T(strain) record stops increasing: the paper's yield point.

La Ragione & Oger (2012), Sec. III D: "When q_T becomes constant, we record the pair
p and q." This module turns that sentence into a reproducible estimator,
:func:`detect_plateau`, a pipeline of named steps (``docs/plateau.md`` for the method
comparison behind the defaults):

1. **clean** — records with a non-finite value or an isolated outlier (a spike) in y, p or
   q are dropped (:mod:`postprocess.yieldpoint.clean`); a record too short, whose strain
   does not increase, or constant is refused.
2. **onset** — the first record after which the series stays at its plateau value, by
   one of :data:`METHODS` (:mod:`postprocess.yieldpoint.onset`; MSER-5 by default); on a
   noise-free curve, the *settling strain*: the first strain after which
   ``|f(x) − f_∞| ≤ tol · |f_∞ − f(x_0)|`` for good (tol = 2 % by default).
3. **judge** — the record after the onset is a plateau unless it is shorter than
   ``min_points``/``min_fraction``/``min_neff``, drifts significantly, or the level where
   an exponential approach fitted before and after the onset levels off is not the plateau
   mean (a relaxation that has not finished) (:mod:`postprocess.yieldpoint.judge`). If
   MSER's onset proves too early the search moves on through the rest of the record.
4. **interval** — surrogate records of the same shape and noise show where the method lands
   against their shape's settling strain; an onset that lands early is moved later by that
   offset, the plateau value is averaged over the surrogates' onsets, and the onset's
   interval and error include the remaining offset (:mod:`postprocess.yieldpoint.surrogates`).
5. **yield point** — (p, q) at the onset: window means whose errors, and that of q/p,
   include the slope in strain (with its own error) × the onset's error (q keeps rising
   after the q_T onset) (:mod:`postprocess.yieldpoint.at_onset`); indices mapped back to
   the input's records.

The **plateau value**'s standard error accounts for autocorrelation through the statistical
inefficiency ``g = 1 + 2 Σ_t (1 − t/n) C(t)`` (Chodera et al., JCTC 3, 26 (2007)):
``SE = sqrt(g · var / n)`` (:mod:`postprocess.yieldpoint.stats`), combined with the value's
sensitivity to the onset and never below the estimator's rms error on the surrogates. A
refusal is :class:`PlateauNotReached`, its ``reason`` naming the cause.

The knobs are one frozen :class:`PlateauSettings` (``detect_plateau(..., settings=...)``),
or its fields as keyword arguments. The other yield criteria (:func:`peak_yield`,
:func:`strain_yield`, :func:`sliding_yield`) live in :mod:`postprocess.yieldpoint.measures`
and the statistics in :mod:`postprocess.yieldpoint.stats`; both are importable from here too.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from postprocess.yieldpoint.at_onset import at_onset
from postprocess.yieldpoint.clean import clean_records, isolated_outliers, to_input_indices
from postprocess.yieldpoint.judge import approach_fit, judge
from postprocess.yieldpoint.measures import FIXED_HALF_WIDTH, FIXED_STRAIN, peak_yield, sliding_yield, strain_yield
from postprocess.yieldpoint.onset import (DEFAULT_METHOD, METHODS, SLOW_METHODS, SLOW_N_BOOT, OnsetFinder,
                                          first_mser_onset)
from postprocess.yieldpoint.results import PlateauNotReached, YieldPoint
from postprocess.yieldpoint.stats import (autocorrelation, batch_means_stderr, default_window,
                                          integrated_autocorrelation_time, mean_stderr, mser_onset,
                                          mser_truncation, smooth, statistical_inefficiency)
from postprocess.yieldpoint.surrogates import onset_interval, plateau_shape

#: the names importers use from here (this module's own, and those it gathers from its parts)
__all__ = ["DEFAULT_METHOD", "FIXED_HALF_WIDTH", "FIXED_STRAIN", "METHODS", "PlateauNotReached",
           "PlateauSettings", "YieldPoint", "approach_fit", "autocorrelation", "batch_means_stderr",
           "detect_plateau", "integrated_autocorrelation_time", "isolated_outliers", "mean_stderr",
           "mser_onset", "mser_truncation", "peak_yield", "sliding_yield", "smooth",
           "statistical_inefficiency", "strain_yield"]


@dataclass(frozen=True)
class PlateauSettings:
    """The knobs of :func:`detect_plateau`, with the defaults of ``docs/plateau.md``.

    Attributes
    ----------
    method : {"mser", "settle", "pwlin", "slope", "pelt"}
        Onset estimator (:mod:`postprocess.yieldpoint.onset`).
    tol : float
        Settling band as a fraction of the rise |value − y[0]|: the onset's definition
        (the 2 % settling strain), ``settle``'s band, the approach test's margin.
    k_sigma : float
        Minimum band half-width in units of the smoothed series' noise (``settle``).
    window : int, optional
        Smoothing window [records]; default ~3 % of the record.
    slope_tol : float
        Threshold for ``slope``, as a fraction of the largest smoothed slope.
    min_points : int
        Fewest records a plateau may have; a record needs at least that many.
    min_fraction : float
        Smallest fraction of the record a plateau may cover.
    drift_tol : float
        Largest change across the plateau (linear trend × plateau span), as a fraction
        of the rise, that still counts as flat (the settling tolerance) ...
    drift_t : float
        ... unless the trend is not significant at ``drift_t`` standard errors (g-corrected).
    at_onset_window : int, optional
        Half-window [records] for the (p, q) means; default half the smoothing window.
    mser_max_fraction : float
        MSER searches truncation points in the first ``mser_max_fraction`` of the record
        (then of the rest, for late onsets: :func:`postprocess.yieldpoint.stats.mser_onset`).
    outlier_k : float
        Records whose y, p or q is an isolated outlier at this many robust standard
        deviations (:func:`postprocess.yieldpoint.clean.isolated_outliers`) are dropped;
        0 keeps every record.
    n_boot : int
        Surrogate records for the onset interval (0: none, the onset error is then the
        record spacing only); at most 8 for the slow ``pwlin`` and ``pelt``.
    approach_z : float
        The plateau mean must lie within this many standard errors (or ``tol`` × rise) of
        the level where an exponential approach fitted before and after the onset levels
        off (:func:`postprocess.yieldpoint.judge.approach_fit`); 0 skips the test.
    min_neff : float
        Fewest independent samples (records / statistical inefficiency) a plateau may have.
    late_fraction : float
        Smallest fraction of the record a plateau may cover if MSER's first onset was too
        early and the search moved on (``mser``).
    misfit_ratio : float
        An exponential approach whose mean squared residual exceeds this many times the
        plateau's noise variance is not the record's shape (a straight rise to a sharp knee):
        it is set aside, for the asymptote test and the surrogates' shape alike
        (:func:`postprocess.yieldpoint.judge.judge`; docs/plateau.md).
    """

    method: str = DEFAULT_METHOD
    tol: float = 0.02
    k_sigma: float = 2.0
    window: int | None = None
    slope_tol: float = 0.02
    min_points: int = 30
    min_fraction: float = 0.15
    drift_tol: float = 0.02
    drift_t: float = 3.5
    at_onset_window: int | None = None
    mser_max_fraction: float = 0.5
    outlier_k: float = 12.0
    n_boot: int = 30
    approach_z: float = 2.0
    min_neff: float = 5.0
    late_fraction: float = 0.25
    misfit_ratio: float = 2.0


_KNOBS = tuple(f.name for f in dataclasses.fields(PlateauSettings))


@dataclass
class _Record:
    """The cleaned record the steps share (indices are those of the kept records)."""

    x: np.ndarray
    y: np.ndarray
    p: np.ndarray | None
    q: np.ndarray | None
    kept: np.ndarray | None   # input indices of the kept records (None: all kept)
    extra: dict               # the diagnostics, shared by every result
    dropped: str              # what cleaning dropped, for a refusal's reason
    window: int = 0
    ys: np.ndarray | None = None

    @property
    def n(self):
        return self.y.size


@dataclass
class _Search:
    """Where the onset search is: the candidate onset, MSER's (index, at_limit), its limits."""

    onset: int | None
    mser: tuple
    min_len: int
    start: int = 0                 # MSER's search starts here; moved on when an onset proves early
    first_reason: str | None = None


def detect_plateau(x, y, p=None, q=None, *, settings=None, **knobs):
    """Find where ``y(x)`` (e.g. q_T against deviatoric strain) becomes constant.

    Parameters
    ----------
    x : array_like, shape (n,)
        Abscissa, strictly increasing (deviatoric strain, dimensionless).
    y : array_like, shape (n,)
        The series that rises to a plateau (q_T [Pa]).
    p, q : array_like, shape (n,), optional
        Mean pressure and the paper's q [Pa], averaged around the onset for the locus.
    settings : PlateauSettings, optional
        The detector's knobs (default ``PlateauSettings()``).
    **knobs
        Any field of :class:`PlateauSettings` (``method``, ``tol``, ``min_points``, ...),
        replacing that of ``settings``.

    Returns
    -------
    YieldPoint
        ``criterion = "plateau:<method>"``, with the onset interval and error bars that
        include the onset's uncertainty (:class:`YieldPoint`).

    Raises
    ------
    PlateauNotReached
        If the plateau is too short, or drifts (still rising or falling) beyond
        ``drift_tol`` and significantly, or MSER finds no steady part; the exception
        carries the partial estimate. Also, with ``partial = None``, if the record has
        fewer than ``min_points`` usable records, its strain does not increase, or its
        series is constant. Every reason names its cause.
    ValueError
        If the arrays are not 1-d of one length, or ``method`` is unknown.
    TypeError
        For a keyword that is not a field of :class:`PlateauSettings`.
    ImportError
        For ``method="pelt"`` without the ``ruptures`` package.

    Notes
    -----
    Records with a non-finite x, y, p or q, and isolated outliers of y, p or q, are dropped
    first; the indices returned are those of the input, and ``extra`` lists what was dropped.
    """
    cfg = _settings(settings, knobs)
    rec = _clean_step(x, y, p, q, cfg)
    search = _onset_step(rec, cfg)
    verdict = _judge_step(rec, search, cfg)
    if verdict.reason is not None:
        raise _refusal(rec, verdict.result, verdict.reason, cfg)
    _interval_step(rec, search, verdict, cfg)
    return _yield_point_step(rec, verdict.result, cfg)


def _settings(settings, knobs):
    """``settings`` (default ``PlateauSettings()``) with the keyword arguments' fields replaced."""
    for k in knobs:
        if k not in _KNOBS:
            raise TypeError(f"detect_plateau() got an unexpected keyword argument {k!r}")
    base = PlateauSettings() if settings is None else settings
    return dataclasses.replace(base, **knobs) if knobs else base


# ------------------------------------------------------------------------------------------
# 1. clean
# ------------------------------------------------------------------------------------------
def _clean_step(x, y, p, q, cfg):
    """The checked, cleaned record, refused if unusable; its smoothing window and smoothed y."""
    x, y, p, q = _checked_arrays(x, y, p, q, cfg.method)
    n_in = x.size
    x, y, p, q, kept, extra = clean_records(x, y, p, q, cfg.outlier_k)
    n = y.size
    dropped = "" if n == n_in else f" ({n_in - n} of {n_in} dropped as non-finite or outliers)"
    _refuse_unusable(x, y, kept, dropped, cfg.min_points)
    w = cfg.window or default_window(n)
    extra["window"] = int(w)
    return _Record(x, y, p, q, kept, extra, dropped, window=w, ys=smooth(y, w))


def _checked_arrays(x, y, p, q, method):
    """The inputs as float arrays; ValueError unless 1-d of one length and ``method`` known."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"x and y must be 1-d of equal length, got {x.shape} and {y.shape}")
    p = None if p is None else np.asarray(p, dtype=float)
    q = None if q is None else np.asarray(q, dtype=float)
    for name, a in (("p", p), ("q", q)):
        if a is not None and a.shape != x.shape:
            raise ValueError(f"{name} must have the shape of x, {x.shape}, got {a.shape}")
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {METHODS}")
    return x, y, p, q


def _refuse_unusable(x, y, kept, dropped, min_points):
    """PlateauNotReached (no partial) for too few records, a strain that does not increase, a constant y."""
    n = y.size
    if n < max(min_points, 10):
        raise PlateauNotReached(f"only {n} records{dropped}: too few to tell a plateau "
                                f"(need ≥ {max(min_points, 10)})", None)
    dx = np.diff(x)
    if (dx <= 0).any():
        i = int(np.nonzero(dx <= 0)[0][0]) + 1
        i_in = i if kept is None else int(kept[i])
        raise PlateauNotReached(f"strain does not increase at record {i_in}: x = {x[i]:.6g} after "
                                f"{x[i - 1]:.6g} (records out of order or written twice?)", None)
    if np.ptp(y) == 0:
        raise PlateauNotReached(f"constant record: y = {y[0]:.6g} at every record, no rise to a plateau "
                                f"and no noise to estimate an error from (was the sample loaded?)", None)


# ------------------------------------------------------------------------------------------
# 2. onset
# ------------------------------------------------------------------------------------------
def _onset_step(rec, cfg):
    """MSER's onset on the whole record, and the method's first candidate onset."""
    min_len = int(max(cfg.min_points, np.ceil(cfg.min_fraction * rec.n)))
    mser = first_mser_onset(rec.y, rec.ys, rec.window, cfg.tol, cfg.mser_max_fraction, min_len, rec.extra)
    search = _Search(onset=None, mser=mser, min_len=min_len)
    search.onset = mser[0] if cfg.method == "mser" else _finder(rec, search, cfg)(rec.y)
    return search


def _finder(rec, search, cfg):
    """The method's onset finder where the search is (its start and plateau length)."""
    return OnsetFinder(method=cfg.method, x=rec.x, window=rec.window, tol=cfg.tol, k_sigma=cfg.k_sigma,
                       slope_tol=cfg.slope_tol, mser_max_fraction=cfg.mser_max_fraction,
                       min_len=search.min_len, start=search.start, extra=rec.extra)


# ------------------------------------------------------------------------------------------
# 3. judge (MSER's search moving on while its onset proves too early)
# ------------------------------------------------------------------------------------------
def _judge_step(rec, search, cfg):
    """The verdict on the candidate onset; for ``mser``, on later ones while the series still moves."""
    n = rec.n
    while True:
        search.onset = n - 1 if search.onset is None else min(int(search.onset), n - 1)
        verdict = judge(rec.x, rec.y, rec.ys, search.onset, window=rec.window, min_len=search.min_len,
                        mser=search.mser, settings=cfg, extra=rec.extra)
        if verdict.reason is None or cfg.method != "mser" or not verdict.moving:
            if verdict.reason is not None and rec.extra.get("searches"):
                # the later onsets ran out of record: the cause is the earlier movement
                verdict.reason = f"{search.first_reason}; later onsets: {verdict.reason}"
            return verdict
        give_up = _move_on(rec, search, verdict.reason, cfg)
        if give_up is not None:
            verdict.reason = give_up
            return verdict


def _move_on(rec, search, reason, cfg):
    """Search again in the rest of the record, past an onset that proved too early.

    Returns None if the search moved on (``search`` has the new candidate onset), else the
    reason to refuse the record with: no later onset can leave a plateau long enough.
    """
    n, extra = rec.n, rec.extra
    search.first_reason = extra.get("first_reason") or reason
    extra["first_reason"] = search.first_reason
    # from a quarter of the way to the end, while the rest can hold a plateau
    done = max(search.onset, search.start)
    nxt = done + max(5, (n - done) // 4)
    # a plateau found only after the search moved on must fill a quarter of the record:
    # each new try is a new chance for noise to hide what is still moving
    search.min_len = max(search.min_len, int(np.ceil(cfg.late_fraction * n)))
    if n - nxt < search.min_len:
        if extra.get("searches"):
            return f"{search.first_reason}; no later onset leaves {search.min_len} records"
        return reason
    search.start = nxt
    extra.setdefault("searches", []).append(int(search.start))
    onset, at_limit = mser_onset(rec.y[search.start:], max_fraction=cfg.mser_max_fraction,
                                 min_length=search.min_len)
    search.onset = onset + search.start
    search.mser = (search.onset, at_limit)
    return None


def _refusal(rec, res, reason, cfg):
    """PlateauNotReached with the partial estimate: the onset guess, the mean of the last tenth."""
    n = rec.n
    tail = rec.y[-max(5, n // 10):]
    cur, cur_se, cur_g = mean_stderr(tail)
    partial = YieldPoint(criterion=res.criterion + ":partial", index=res.index, strain=res.strain,
                         value=cur, stderr=cur_se, end_index=n, g=float(cur_g),
                         n_eff=float(tail.size / cur_g), extra=rec.extra)
    return PlateauNotReached(reason + rec.dropped, _yield_point_step(rec, partial, cfg))


# ------------------------------------------------------------------------------------------
# 4. interval
# ------------------------------------------------------------------------------------------
def _interval_step(rec, search, verdict, cfg):
    """The onset interval and errors from surrogate records (:mod:`postprocess.yieldpoint.surrogates`)."""
    n_boot = min(cfg.n_boot, SLOW_N_BOOT) if cfg.method in SLOW_METHODS else cfg.n_boot
    shape, level = plateau_shape(rec.ys, search.onset, verdict.result.value, verdict.fit, rec.extra)
    onset_interval(verdict.result, rec.x, rec.y, search.onset, finder=_finder(rec, search, cfg),
                   shape=shape, level=level, tol=cfg.tol, n_boot=n_boot, min_len=search.min_len)


# ------------------------------------------------------------------------------------------
# 5. yield point
# ------------------------------------------------------------------------------------------
def _yield_point_step(rec, res, cfg):
    """``res`` with (p, q) and q/p at its onset, its indices those of the input's records."""
    half = cfg.at_onset_window or max(2, rec.window // 2)
    at_onset(res, rec.x, rec.p, rec.q, half)
    to_input_indices(res, rec.kept)
    return res
