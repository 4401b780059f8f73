"""The elastic limit of a constant-p triaxial record: the stress ratio where irreversibility starts.

Pure numpy (no scipy, no YADE), SI. The paper (Sec. II B) calls the elastic limit the state at
which contacts first slide in an average, homogeneous deformation; its DEM records "the pair p
and q when q_T becomes constant" (Sec. III). In a random packing some contacts slide from the
start (1–31 % after today's confinement), so the first sliding is not a usable number, and the
q_T plateau is ill-conditioned (14 % median error on the fine records, docs/yield.md). Each
measure here is instead the paper's q/p (q = (σ_xx − σ_zz)/2, tension-positive σ, lateral
mean; p = −tr σ/3) at which an *irreversibility indicator* first reaches a stated level for
good:

``"dissipation"`` (the default, level 1e-4)
    The excess frictional dissipation W_ex = (D − D_0)/(p V) − w_c (t − t_0) reaches ``level``:
    D the energy dissipated by contact sliding since the shear started [J], V the sample's
    volume, w_c the confined state's creep rate measured at rest before the shear
    (``creep_rate`` [1/s], the confinement's hold: yade_scripts/stages/triaxial/creep.py).
    An integral of the dissipation rate, zero for an elastic response, with no stiffness to
    fit. No baseline is fitted on the shear's own first records: such a fit takes part of
    the shear's dissipation for creep, by an amount that depends on the strain rate there
    (docs/yield.md, "Error and rate").
``"offset"``
    Offset yield, as for metals: ε_q^p = ε_q − (q − q_0)/G_0 reaches ``level`` (default 1e-4),
    G_0 the least-squares initial tangent dq/dε_q over ε_q ≤ ``fit_max`` (the records' first
    strains; no unload–reload probes: Kuhn & Daouadji 2018 found no elastic domain larger
    than a probe increment).
``"sliding"``
    The fraction of sliding contacts rises by ``level`` (default 0.05) above its confined
    value (the mean over ε_q ≤ ``fit_max``).

and, where a product records the sliding of its interior contacts (a crystal,
:func:`first_sliding`), the first sliding itself, the paper's definition, which the crystal's
closed form gives by hand (docs/yield.md, "A known answer").

The standard error is a parametric bootstrap over the record noise (:func:`bootstrap`): every
series the measure reads is split into a smooth part (a running quadratic over ``window``
records, in record index) and residuals; surrogate records are the smooth parts plus AR(1)
noise of each residual's robust standard deviation and lag-1 correlation; ``stderr`` is the
larger of the surrogates' standard deviation and their rms offset from the smooth record's own
value (a bias of the crossing under noise is in the error).
"""
from __future__ import annotations

import functools

import numpy as np

from postprocess.yieldpoint.results import PlateauNotReached, YieldPoint

METHODS = ("dissipation", "offset", "sliding")
DEFAULT_METHOD = "dissipation"
#: the indicators' default levels: a work over p V, a strain, a fraction
DEFAULT_LEVEL = {"dissipation": 1e-4, "offset": 1e-4, "sliding": 0.05}
#: the first-sliding variant's criterion (interior contacts: docs/yield.md)
FIRST_SLIDING = "first_sliding:interior"


def stress_ratio(q_over_p):
    """σ'_zz/σ'_lat of an axisymmetric state (σ_xx = σ_yy) with the paper's q/p: (3 + 4 r)/(3 − 2 r)."""
    r = np.asarray(q_over_p, float)
    return (3.0 + 4.0 * r) / (3.0 - 2.0 * r)


# ------------------------------------------------------------------------------------------
# building blocks
# ------------------------------------------------------------------------------------------
def smooth_local(y, window=9):
    """Running least-squares quadratic over ``window`` records (odd, ≥ 5), in record index; the
    ends take the first and last full window's fit (a Savitzky–Golay filter with polynomial ends)."""
    y = np.asarray(y, float)
    n = y.size
    w = min(int(window) | 1, n if n % 2 else n - 1)
    if w < 5:
        return y.copy()
    h = w // 2
    P = quadratic_fit(w)
    out = np.empty(n)
    out[h:n - h] = np.lib.stride_tricks.sliding_window_view(y, w) @ P[2]
    out[:h] = np.polyval(P @ y[:w], np.arange(w) - h)[:h]
    out[n - h:] = np.polyval(P @ y[n - w:], np.arange(w) - h)[w - h:]
    return out


@functools.lru_cache(maxsize=None)
def quadratic_fit(w):
    """(3, w) read-only: the least-squares quadratic's coefficients of ``w`` records at −w//2 … w//2
    (kept: the bootstrap and the live measure smooth thousands of series of one window)."""
    h = w // 2
    P = np.linalg.pinv(np.vander(np.arange(-h, h + 1, dtype=float), 3))
    P.flags.writeable = False
    return P


def noise_model(y, window=9):
    """(smooth part, residual standard deviation, lag-1 correlation φ ∈ [0, 0.95]) of a series.

    Robust: 1.4826 × the residuals' MAD (a start-up transient or a kink the running quadratic
    cannot follow is not noise); φ from the residuals about a 3× wider running fit (the narrow
    fit absorbs the correlated part of the noise); the standard deviation is corrected for the
    ~3 g/w of the noise's variance a quadratic over w records absorbs, g = (1 + φ)/(1 − φ).
    """
    y = np.asarray(y, float)
    s = smooth_local(y, window)
    r = y - s
    sd = float(1.4826 * np.median(np.abs(r - np.median(r)))) if r.size > 2 else 0.0
    phi = 0.0
    w = max(5, int(window) | 1)
    if r.size > 4 and sd > 0:
        rw = y - smooth_local(y, 3 * w) if r.size >= 3 * w else r
        sw = float(1.4826 * np.median(np.abs(rw - np.median(rw))))
        rc = np.clip(rw, -3.0 * sw, 3.0 * sw) if sw > 0 else rw
        if np.var(rc) > 0:
            phi = float(np.clip(np.corrcoef(rc[:-1], rc[1:])[0, 1], 0.0, 0.95))
    g = (1.0 + phi) / (1.0 - phi)
    return s, sd / np.sqrt(max(0.3, 1.0 - 3.0 * g / w)), phi


def ar1(n, phi, sd, rng, size):
    """``size`` stationary AR(1) series of length ``n``, standard deviation ``sd``, lag-1 ``phi``."""
    e = rng.standard_normal((size, n)) * sd * np.sqrt(1.0 - phi * phi)
    out = np.empty((size, n))
    out[:, 0] = rng.standard_normal(size) * sd
    for i in range(1, n):
        out[:, i] = phi * out[:, i - 1] + e[:, i]
    return out


def crossing(x, ind, level):
    """x where ``ind`` reaches ``level`` for good (interpolated), and the first record at or
    above it; (None, None) if the last record is below the level."""
    below = np.nonzero(ind < level)[0]
    if below.size == 0:
        return float(x[0]), 0
    k = int(below[-1])
    if k == ind.size - 1:
        return None, None
    d = ind[k + 1] - ind[k]
    t = (level - ind[k]) / d if d > 0 else 0.0
    return float(x[k] + t * (x[k + 1] - x[k])), k + 1


def linfit(x, y):
    """Least-squares line y = a + b x: (a, b)."""
    xc = x - x.mean()
    b = float(np.sum(xc * (y - y.mean())) / np.sum(xc * xc))
    return float(y.mean() - b * x.mean()), b


# ------------------------------------------------------------------------------------------
# one measurement
# ------------------------------------------------------------------------------------------
def indicator(method, rec, fit):
    """The indicator series of ``method`` on the record ``rec`` (dict of arrays) and its
    baseline's numbers (dict); (None, baseline) if the record has no elastic tangent."""
    x, q, p = rec["x"], rec["q"], rec["p"]
    if method == "offset":
        a, G0 = linfit(x[fit], q[fit])
        return (x - (q - a) / G0 if G0 > 0 else None), {"G0": G0, "q0": a}
    if method == "dissipation":
        w = (rec["dissipation"] - rec["dissipation"][0]) / (p * rec["volume"])
        return w - rec.get("creep", 0.0), {}
    s0 = float(np.mean(rec["sliding"][fit]))
    return rec["sliding"] - s0, {"s0": s0}


def measure(method, rec, fit, level, window=9):
    """The measure on one record: {eps_q, value (q/p), q, p, index, baseline...} or None if the
    indicator does not reach ``level``. The crossing and the value are read on the locally
    smoothed record (q, p and the indicator's series; the baseline fit reads the raw records)."""
    r = dict(rec)
    if window:
        for k in ("q", "p", "dissipation", "sliding"):
            if rec.get(k) is not None:
                s = smooth_local(rec[k], window)
                s[fit] = rec[k][fit]
                r[k] = s
    ind, base = indicator(method, r, fit)
    if ind is None:
        return None
    xs, i = crossing(r["x"], ind, level)
    if xs is None:
        return None
    x = r["x"]
    q, p = float(np.interp(xs, x, r["q"])), float(np.interp(xs, x, r["p"]))
    return {"eps_q": xs, "value": float(np.interp(xs, x, r["q"] / r["p"])), "q": q, "p": p, "index": i, **base}


def bootstrap(method, rec, fit, level, window, n_boot, seed):
    """The surrogates' values and strains of the measure, and the smooth record's own value.

    Returns
    -------
    (values, strains, centre, noise)
        ``noise`` maps each series to its (standard deviation, lag-1 correlation).
    """
    rng = np.random.default_rng(seed)
    series = [k for k in ("q", "p", "dissipation", "sliding") if rec.get(k) is not None]
    smooth, draws, noise = {}, {}, {}
    for k in series:
        s, sd, phi = noise_model(rec[k], window)
        smooth[k] = s
        draws[k] = ar1(s.size, phi, sd, rng, n_boot) if sd > 0 else np.zeros((n_boot, s.size))
        noise[k] = (sd, phi)
    ref = measure(method, {**rec, **smooth}, fit, level, window)
    vals, eps = [], []
    for b in range(n_boot):
        sur = {**rec, **{k: smooth[k] + draws[k][b] for k in series}}
        if np.any(sur["p"] <= 0):
            continue
        m = measure(method, sur, fit, level, window)
        if m is not None:
            vals.append(m["value"])
            eps.append(m["eps_q"])
    return np.asarray(vals), np.asarray(eps), (ref["value"] if ref is not None else None), noise


# ------------------------------------------------------------------------------------------
# the measure
# ------------------------------------------------------------------------------------------
def creep_term(creep_rate, time):
    """The confined creep's dissipation over p V since the first record: w_c (t − t₀) [1]
    (``creep_rate`` w_c [1/s], ``time`` [s]); what :func:`indicator` takes off the shear's."""
    t = np.asarray(time, float)
    return creep_rate * (t - (t[0] if t.size else 0.0))


def checked_record(eps_q, q, p, method, dissipation, sliding, volume, time, creep_rate, max_strain):
    """The record as a dict of float arrays, checked and cut at ``max_strain`` (see :func:`elastic_limit`)."""
    x = np.asarray(eps_q, float)
    if x.ndim != 1:
        raise ValueError(f"eps_q must be 1-d, got shape {x.shape}")
    rec = {"x": x, "q": np.asarray(q, float), "p": np.asarray(p, float)}
    if method == "dissipation":
        if dissipation is None or volume is None:
            raise ValueError("method 'dissipation' needs dissipation [J] and volume [m³]")
        rec["dissipation"] = np.asarray(dissipation, float)
        rec["volume"] = np.broadcast_to(np.asarray(volume, float), x.shape).astype(float)
        if not (np.isfinite(creep_rate) and creep_rate >= 0):
            raise ValueError(f"creep_rate={creep_rate!r} [1/s]: must be finite and ≥ 0 (0: no creep)")
        if creep_rate:
            if time is None:
                raise ValueError("creep_rate > 0 needs the records' time [s]")
            rec["creep"] = creep_term(creep_rate, time)
    if method == "sliding":
        if sliding is None:
            raise ValueError("method 'sliding' needs the sliding fraction")
        rec["sliding"] = np.asarray(sliding, float)
    for k, a in rec.items():
        if a.shape != x.shape:
            raise ValueError(f"{k} must have the shape of eps_q {x.shape}, got {a.shape}")
    if max_strain is not None:
        rec = {k: a[x <= max_strain] for k, a in rec.items()}
        x = rec["x"]
    for k, a in rec.items():
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{k} has non-finite values at records {np.nonzero(~np.isfinite(a))[0][:5].tolist()}")
    if x.size > 1 and np.any(np.diff(x) <= 0):
        i = int(np.nonzero(np.diff(x) <= 0)[0][0]) + 1
        raise ValueError(f"eps_q does not increase at record {i}: {x[i]:.6g} after {x[i - 1]:.6g}")
    if not np.all(rec["p"] > 0):
        raise ValueError("p must be > 0 (compression-positive mean pressure)")
    if "volume" in rec and not np.all(rec["volume"] > 0):
        raise ValueError("volume must be > 0")
    return rec


def elastic_limit(eps_q, q, p, method=DEFAULT_METHOD, level=None, dissipation=None, sliding=None, volume=None,
                  time=None, creep_rate=0.0, fit_max=1e-4, min_fit=4, window=9, n_boot=200, seed=0, max_strain=None):
    """The elastic limit of a shear record: q/p where its irreversibility indicator reaches ``level``.

    Parameters
    ----------
    eps_q : array_like, shape (n,)
        Deviatoric strain of the records, increasing, from 0 (dimensionless).
    q, p : array_like, shape (n,)
        The paper's q and the mean pressure, p > 0 [Pa].
    method : {"dissipation", "offset", "sliding"}
        The indicator (module docstring).
    level : float, optional
        Its level: work / (p V) (default 1e-4), offset strain (1e-4), rise of the sliding fraction (0.05).
    dissipation : array_like, shape (n,), optional
        Cumulative frictional dissipation since the shear started [J] (``dissipation``).
    sliding : array_like, shape (n,), optional
        Fraction of sliding particle contacts (``sliding``).
    volume : float or array_like, optional
        Sample volume [m³] (``dissipation``).
    time : array_like, shape (n,), optional
        Time of the records [s] (``dissipation`` with a ``creep_rate``).
    creep_rate : float
        The confined state's creep w_c [1/s]: its dissipation rate over p V, measured at rest
        before the shear (``dissipation``; 0: none). Subtracted in time, whatever the strain rate.
    fit_max : float
        The baseline (G_0; s_0) is fitted over the records at ε_q ≤ ``fit_max``; the records
        there are the shear's first strains, which every method needs.
    min_fit : int
        Fewest records the baseline may be fitted on.
    window : int
        Records of the running quadratic that separates the smooth record from its noise.
    n_boot : int
        Surrogate records of the bootstrap (0: no error, ``stderr`` NaN).
    seed : int
        Seed of the bootstrap (the same record gives the same error).
    max_strain : float, optional
        Use only the records at ε_q ≤ ``max_strain``.

    Returns
    -------
    YieldPoint
        ``criterion = "<method>:<level>"``; ``value`` and ``q_over_p`` the q/p there, ``stderr`` and
        ``q_over_p_stderr`` its bootstrap error, ``strain`` the ε_q and ``onset_stderr`` its
        spread, ``p``, ``q`` [Pa]; ``extra``: ``stress_ratio`` σ'_zz/σ'_lat, the baseline, the noise.

    Raises
    ------
    PlateauNotReached
        Too few records to fit the baseline, no initial stiffness, the indicator never reaches
        ``level`` within the record (shear further) or not on half the surrogates (the reason says which).
    ValueError
        Arrays of different shapes, non-finite values, a strain that does not increase, p ≤ 0,
        an unknown method or level, a missing series.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose from {METHODS}")
    level = DEFAULT_LEVEL[method] if level is None else float(level)
    if not level > 0:
        raise ValueError(f"level={level!r}: must be > 0")
    rec = checked_record(eps_q, q, p, method, dissipation, sliding, volume, time, creep_rate, max_strain)
    x, tag = rec["x"], f"{method}:{level:g}"
    fit = np.nonzero(x <= fit_max)[0]
    if fit.size < min_fit:
        raise PlateauNotReached(f"{tag}: only {fit.size} records at ε_q ≤ fit_max = {fit_max:g} to fit the "
                                f"baseline (need ≥ {min_fit}): record the shear's first strains finer")
    if x.size < fit.size + 5:
        raise PlateauNotReached(f"{tag}: only {x.size} records, too few past the baseline's {fit.size}")
    res = measure(method, rec, fit, level, window)
    if res is None:
        raise not_reached(tag, method, rec, fit, level, fit_max)
    extra = {k: v for k, v in res.items() if k not in ("eps_q", "value", "q", "p", "index")}
    se = se_e = float("nan")
    if n_boot:
        se, se_e = bootstrap_error(tag, method, rec, fit, level, window, n_boot, seed, res["value"], extra)
    return result(tag, res["index"], res["eps_q"], res["value"], se, res["q"], res["p"], se_e, x.size, extra)


def not_reached(tag, method, rec, fit, level, fit_max):
    """The :class:`PlateauNotReached` of a record whose indicator does not reach ``level``: no
    initial stiffness, or the record ends inside the elastic range."""
    ind, base = indicator(method, rec, fit)
    if ind is None:
        return PlateauNotReached(f"{tag}: no initial stiffness, dq/dε_q = {base['G0']:.4g} Pa over "
                                 f"ε_q ≤ {fit_max:g}")
    return PlateauNotReached(f"{tag}: the indicator ends at {ind[-1]:.4g} < {level:g} at ε_q = {rec['x'][-1]:.4g}, "
                             f"inside the elastic range (shear further)")


def bootstrap_error(tag, method, rec, fit, level, window, n_boot, seed, value, extra):
    """The bootstrap's (standard error of q/p, spread of ε_q) of the measure whose q/p is ``value``;
    its noise, bias and count of good surrogates go into ``extra``.

    Raises
    ------
    PlateauNotReached
        If fewer than half the surrogates (and fewer than 10) reach ``level``.
    """
    vals, eps, centre, noise = bootstrap(method, rec, fit, level, window, n_boot, seed)
    extra.update({f"noise_{k}": v for k, v in noise.items()}, n_boot_ok=int(vals.size))
    if vals.size < max(10, n_boot // 2):
        raise PlateauNotReached(f"{tag}: the indicator reaches {level:g} on only {vals.size} of {n_boot} "
                                f"surrogate records: the limit is not resolved at this noise")
    centre = value if centre is None else centre
    extra["bootstrap_bias"] = float(np.mean(vals) - centre)
    se = float(max(np.std(vals, ddof=1), np.sqrt(np.mean((vals - centre) ** 2))))
    return se, float(np.std(eps, ddof=1))


def result(criterion, index, eps_q, value, stderr, q, p, eps_q_stderr, n, extra):
    """The elastic limit as a :class:`~postprocess.yieldpoint.results.YieldPoint` (q/p as its value)."""
    extra = dict(extra, stress_ratio=float(stress_ratio(value)))
    return YieldPoint(criterion=criterion, index=int(index), strain=float(eps_q), value=float(value),
                      stderr=float(stderr), p=float(p), q=float(q), end_index=int(n), onset_stderr=float(eps_q_stderr),
                      q_over_p=float(value), q_over_p_stderr=float(stderr), extra=extra)


def first_sliding(eps_q, q, p, sliding):
    """The first sliding of a record's (interior) contacts: q/p where the sliding fraction leaves 0.

    The elastic limit as the paper defines it (Sec. II B), for a record whose contacts carry no
    tangential force after confinement and all slide at once (the fcc crystal; its closed form
    and why only the interior contacts: docs/yield.md). The limit lies between the last record
    with no sliding contact and the first with one: its value is their mid-point, its error the
    half-interval over √3 (uniform within the bracket).

    Parameters
    ----------
    eps_q, q, p : array_like, shape (n,)
        As :func:`elastic_limit`'s [Pa].
    sliding : array_like, shape (n,)
        Fraction of (interior) contacts at the Coulomb limit; NaN records are skipped.

    Returns
    -------
    YieldPoint
        ``criterion = "first_sliding:interior"``; ``extra["stress_ratio"]`` σ'_zz/σ'_lat at the mid-point.

    Raises
    ------
    PlateauNotReached
        If a contact slides at the first record (a confinement that left tangential forces at the
        limit) or none by the last.
    """
    x, q, p, s = (np.asarray(a, float) for a in (eps_q, q, p, sliding))
    ok = np.isfinite(s) & np.isfinite(q) & np.isfinite(p) & (p > 0)
    x, q, p, s = x[ok], q[ok], p[ok], s[ok]
    hit = np.nonzero(s > 0)[0]
    if hit.size == 0:
        raise PlateauNotReached(f"{FIRST_SLIDING}: no interior contact slides by ε_q = {x[-1] if x.size else 0:.4g}")
    i = int(hit[0])
    if i == 0:
        raise PlateauNotReached(f"{FIRST_SLIDING}: interior contacts slide at the first record ({s[0]:.3g}): "
                                f"the confinement left tangential forces at the Coulomb limit")
    r = q / p
    lo, hi = r[i - 1], r[i]
    value = 0.5 * (lo + hi)
    extra = {"bracket_q_over_p": (float(lo), float(hi)), "bracket_eps_q": (float(x[i - 1]), float(x[i])),
             "sliding_at_first": float(s[i])}
    return result(FIRST_SLIDING, i, 0.5 * (x[i - 1] + x[i]), value, abs(hi - lo) / (2.0 * np.sqrt(3.0)),
                  0.5 * (q[i - 1] + q[i]), 0.5 * (p[i - 1] + p[i]), (x[i] - x[i - 1]) / (2.0 * np.sqrt(3.0)),
                  x.size, extra)


# ------------------------------------------------------------------------------------------
# what a product reports
# ------------------------------------------------------------------------------------------
#: the ``/summary`` keys of the elastic limit (the triaxial product's and its JSON)
SUMMARY_KEYS = ("elastic_limit_q_over_p", "elastic_limit_q_over_p_stderr", "elastic_limit_eps_q",
                "elastic_limit_eps_q_stderr", "elastic_limit_stress_ratio", "elastic_limit_method",
                "elastic_limit_p", "elastic_limit_q")


def product_limit(eps_q, q, p, time, dissipation, volume, sliding_interior=None, n_boot=200, creep_rate=0.0,
                  level=None):
    """The elastic limit a triaxial product reports from its fine records.

    The first sliding of the interior contacts (:func:`first_sliding`) where the product
    records it (a crystal: ``fine_sliding_interior`` finite), else the default measure
    (:func:`elastic_limit`, ``dissipation:1e-4`` net of the confined creep ``creep_rate``) on
    the records whose dissipation was counted (to ``energy_to``) and whose strain increases.

    Parameters
    ----------
    eps_q, q, p, time, dissipation, volume : array_like, shape (n,)
        The fine records' deviatoric strain, the paper's q and p [Pa], time [s], frictional
        dissipation since the shear started [J] and box volume [m³].
    sliding_interior : array_like, shape (n,), optional
        Their interior contacts' sliding fraction (NaN where not recorded).
    n_boot : int
        Surrogate records of the bootstrap.
    creep_rate : float
        The confined state's creep [1/s] (:func:`elastic_limit`; the stage's hold measures it).
    level : float, optional
        The default measure's level W* (:func:`elastic_limit`; default 1e-4).

    Returns
    -------
    YieldPoint

    Raises
    ------
    PlateauNotReached, ValueError
        As :func:`elastic_limit` and :func:`first_sliding`.
    """
    x, q, p, t, D, V = (np.asarray(a, float) for a in (eps_q, q, p, time, dissipation, volume))
    si = np.asarray(sliding_interior, float) if sliding_interior is not None else np.full(x.shape, np.nan)
    if np.any(np.isfinite(si)):
        return first_sliding(x, q, p, si)
    k = product_rows(x, D)
    return elastic_limit(x[k], q[k], p[k], level=level, dissipation=D[k], volume=V[k], time=t[k],
                         creep_rate=creep_rate, n_boot=n_boot)


def hold_creep_rate(share, t_ref, level=DEFAULT_LEVEL["dissipation"]):
    """The confined creep w_c [1/s] from the confinement hold's last reading: its ``share`` of
    ``level`` over the reference time ``t_ref`` [s] (yade_scripts/stages/triaxial/creep.py
    writes both, ``confine_creep_share`` and ``confine_creep_t_ref``); 0 if either is missing."""
    if share is None or t_ref is None or not np.isfinite(float(share)) or not float(t_ref) > 0:
        return 0.0
    return float(share) * float(level) / float(t_ref)


def summary_creep_rate(summary):
    """:func:`hold_creep_rate` of a product's ``/summary``."""
    return hold_creep_rate(summary.get("confine_creep_share"), summary.get("confine_creep_t_ref"))


def product_rows(eps_q, dissipation):
    """Indices of the fine records the default measure reads: dissipation counted (finite) and
    the strain increasing (a strain that does not, a servo's first ticks, is dropped)."""
    x, D = np.asarray(eps_q, float), np.asarray(dissipation, float)
    idx = np.nonzero(np.isfinite(D) & np.isfinite(x))[0]
    # a record is kept if it beats every earlier one (the largest kept so far is the largest of them)
    before = np.maximum.accumulate(np.r_[-np.inf, x[idx][:-1]]) if idx.size else idx
    return idx[x[idx] > before]


def product_passed(eps_q, q, p, time, dissipation, volume, sliding_interior=None, fit_max=1e-4, min_fit=4,
                   creep_rate=0.0):
    """Whether the indicator :func:`product_limit` reads has reached its level at some record, unsmoothed.

    The first sliding: some interior contact slides. The excess dissipation: its raw value (no
    running quadratic; net of the confined creep as :func:`indicator` takes it) reaches
    ``DEFAULT_LEVEL["dissipation"]``. A few array operations, where :func:`product_limit` smooths
    and bootstraps: a running shear asks this at every fine record and measures the limit every
    few records once it is True (yade_scripts/stages/triaxial/fine_records.py).

    Parameters
    ----------
    eps_q, q, p, time, dissipation, volume : array_like, shape (n,)
        As :func:`product_limit` (ε_q [1], q and p [Pa], time [s], dissipation [J], volume [m³]).
    sliding_interior : array_like, shape (n,), optional
        As :func:`product_limit`.
    fit_max : float
        The shear's first records: ε_q ≤ ``fit_max`` [1].
    min_fit : int
        Fewest of them :func:`elastic_limit` accepts (fewer: False).
    creep_rate : float
        As :func:`product_limit` [1/s].

    Returns
    -------
    bool
    """
    si = np.asarray(sliding_interior, float) if sliding_interior is not None else None
    if si is not None and np.any(np.isfinite(si)):
        return bool(np.nanmax(si) > 0)
    x, q, p, t, D, V = (np.asarray(a, float) for a in (eps_q, q, p, time, dissipation, volume))
    k = product_rows(x, D)
    rec = {"x": x[k], "q": q[k], "p": p[k], "dissipation": D[k], "volume": V[k]}
    if creep_rate:
        rec["creep"] = creep_term(creep_rate, t[k])
    fit = np.nonzero(rec["x"] <= fit_max)[0]
    if fit.size < min_fit or k.size <= fit.size or not np.all(rec["p"] > 0):
        return False
    ind, _ = indicator("dissipation", rec, fit)
    return bool(np.max(ind) >= DEFAULT_LEVEL["dissipation"])


def summary_entries(yp, why=None):
    """The ``/summary`` entries (:data:`SUMMARY_KEYS`) of an elastic limit ``yp`` (None: not found, ``why``)."""
    if yp is None:
        tag = f"{DEFAULT_METHOD}:{DEFAULT_LEVEL[DEFAULT_METHOD]:g}"
        return {"elastic_limit_method": tag, "elastic_limit_not_reached_reason": why or "no fine records"}
    return {"elastic_limit_q_over_p": yp.value, "elastic_limit_q_over_p_stderr": yp.stderr,
            "elastic_limit_eps_q": yp.strain, "elastic_limit_eps_q_stderr": yp.onset_stderr,
            "elastic_limit_stress_ratio": yp.extra["stress_ratio"], "elastic_limit_method": yp.criterion,
            "elastic_limit_p": yp.p, "elastic_limit_q": yp.q}


#: what each criterion means, for the printout
MEANING = {"dissipation": "excess frictional dissipation {level} p V over the confined creep",
           "offset": "irreversible ε_q {level}", "sliding": "sliding fraction +{level}",
           "first_sliding": "first sliding of an interior contact"}


def text(summary, detailed=False):
    """The elastic limit of a product's ``/summary`` in words (``""`` if it has no entry).

    One line (the stage's report), or with ``detailed`` three: the limit as the run's yield
    point, its criterion in words, and what its ± is (``make triaxial``'s print).
    """
    method = summary.get("elastic_limit_method")
    if method is None:
        return ""
    kind, _, level = str(method).partition(":")
    meaning = MEANING.get(kind, kind).format(level=level)
    if "elastic_limit_q_over_p" not in summary:
        return f"elastic limit: not found ({method}: {summary.get('elastic_limit_not_reached_reason', '?')})"
    qp = (f"q/p = {float(summary['elastic_limit_q_over_p']):.4f} ± "
          f"{float(summary['elastic_limit_q_over_p_stderr']):.4f}")
    ratio = f"σ'_zz/σ'_lat = {float(summary['elastic_limit_stress_ratio']):.4f}"
    eps = f"ε_q = {float(summary['elastic_limit_eps_q']):.2e}"
    if detailed:
        return (f"elastic limit (the yield point): {qp} at {eps} ({ratio})\n"
                f"    method {method}: {meaning}\n"
                f"    ± is this run's record noise; the seed-to-seed scatter is larger (docs/yield.md, \"Error and rate\")")
    return f"elastic limit {qp} ({ratio}) at {eps} [{method}: {meaning}]"
