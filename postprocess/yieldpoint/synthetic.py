"""Synthetic loading records with known yield onsets (tests, benchmarks, fixtures).

A record is a noise-free curve ``f(x)`` (q_T) plus stationary AR(1) noise, with a mean
pressure p and a paper's q beside it (:func:`make`). The *true onset* is the settling
strain of ``f``: the first strain after which ``|f − f_∞| ≤ tol · |f_∞ − f(0)|`` for
good — the definition :func:`postprocess.yieldpoint.plateau.detect_plateau` estimates.

:func:`adversarial` builds the records on which a detector can go wrong (unfinished
relaxation, isolated outliers, late onsets, too few records, non-finite values,
non-monotone strain, a constant record), each with the verdict a correct detector gives.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Synthetic:
    """A synthetic record.

    Attributes
    ----------
    x : ndarray
        Strain grid (dimensionless).
    f : ndarray
        Noise-free curve [Pa].
    y : ndarray
        ``f`` + noise [Pa].
    plateau : float
        f_∞ [Pa].
    onset_index : int or None
        True settling index (None if the record ends before settling).
    onset_strain : float or None
    p, q : ndarray, optional
        Mean pressure and the paper's q with noise [Pa].
    q_true : ndarray, optional
        Noise-free q [Pa]: it keeps rising slowly after the q_T onset, as the DEM's q_N does.
    p0 : float
        Noise-free mean pressure [Pa].
    kind : str
        Scenario name.
    cause : str or None
        If set, no plateau value can be right (or none can be told from the record): a
        correct detector raises ``PlateauNotReached`` with a reason matching this regular
        expression. If None, a correct detector either finds the plateau within 3 SE of
        ``plateau`` or refuses.
    """

    x: np.ndarray
    f: np.ndarray
    y: np.ndarray
    plateau: float
    onset_index: int | None
    onset_strain: float | None
    p: np.ndarray | None = None
    q: np.ndarray | None = None
    q_true: np.ndarray | None = None
    p0: float = 0.0
    kind: str = ""
    cause: str | None = None

    @property
    def q_over_p_true(self):
        """Noise-free q/p at the true onset (None if the record does not settle)."""
        if self.onset_index is None or self.q_true is None:
            return None
        return float(self.q_true[self.onset_index] / self.p0)


def ar1(n, phi, sigma, rng):
    """Stationary AR(1) noise with lag-1 correlation ``phi`` and standard deviation ``sigma``.

    Its statistical inefficiency is g = (1 + φ)/(1 − φ).
    """
    e = rng.standard_normal(n) * sigma * np.sqrt(1.0 - phi * phi)
    out = np.empty(n)
    out[0] = rng.standard_normal() * sigma
    for i in range(1, n):
        out[i] = phi * out[i - 1] + e[i]
    return out


def settling_index(f, plateau, tol=0.02):
    """First index after which ``|f − plateau| ≤ tol |plateau − f[0]|`` for good (None if never)."""
    out = np.abs(f - plateau) > tol * abs(plateau - f[0])
    if not out.any():
        return 0
    last = int(np.nonzero(out)[0][-1])
    return last + 1 if last + 1 < f.size else None


def curve(kind, x, amplitude=100e3, x_c=0.005, overshoot=0.25, x_peak=None, x_relax=0.01):
    """Noise-free curve: ``"rise"`` A(1 − e^{−x/x_c}); ``"overshoot"`` adds a decaying bump;
    ``"relax"`` rises fast to an early peak and relaxes to its plateau (the DEM's q_T).

    The overshoot bump ``B (x/x_p)² e^{2(1 − x/x_p)}`` peaks at x_p (default 2 x_c) with
    height B = ``overshoot`` × A above the rising curve, and has decayed to 1 % of B by 4 x_p.
    The relaxation is ``(A + B e^{−x/x_r}) (1 − e^{−x/x_c})``: a peak of about A + B soon
    after x_c, then an exponential approach to A on the strain scale x_r = ``x_relax``.
    """
    rise = 1.0 - np.exp(-x / x_c)
    f = amplitude * rise
    if kind == "overshoot":
        xp = x_peak if x_peak is not None else 2.0 * x_c
        f = f + overshoot * amplitude * (x / xp) ** 2 * np.exp(2.0 * (1.0 - x / xp))
    elif kind == "relax":
        f = f + overshoot * amplitude * np.exp(-x / x_relax) * rise
    elif kind != "rise":
        raise ValueError(f"unknown curve kind {kind!r}")
    return f


def make(kind="rise", n=1000, x_max=0.1, amplitude=100e3, x_c=0.005, phi=0.9, noise=0.03,
         overshoot=0.25, tol=0.02, seed=0, offset=0.0, x_relax=0.01, p0=800e3, q_creep=0.5,
         p_noise=0.005):
    """A synthetic record with AR(1) noise.

    Parameters
    ----------
    kind : {"rise", "overshoot", "relax", "short"}
        ``"short"`` is a rise whose record ends at half its settling strain.
    n : int
        Records.
    x_max : float
        Last strain.
    amplitude : float
        Plateau height above the start [Pa].
    x_c : float
        Strain scale of the rise; the 2 % settling strain of a pure rise is x_c ln 50.
    phi : float
        Lag-1 autocorrelation of the noise.
    noise : float
        Noise standard deviation as a fraction of ``amplitude``.
    offset : float
        Value at x = 0 [Pa].
    x_relax : float
        Relaxation strain scale of ``"relax"``.
    p0 : float
        Mean pressure [Pa] (held constant, as by the stress servo), with AR(1) noise of
        ``p_noise`` × p0.
    q_creep : float
        The paper's q is ``0.3 p0 (f − offset)/A + q_creep p0 x``: it follows q_T and keeps
        rising after the onset, d(q/p)/dx = ``q_creep`` (about 0.5 in the DEM at 800 kPa).
    """
    rng = np.random.default_rng(seed)
    if kind == "short":
        x_max = 0.5 * x_c * np.log(1.0 / tol)
        kind_f = "rise"
    else:
        kind_f = kind
    x = np.linspace(0.0, x_max, n)
    f = offset + curve(kind_f, x, amplitude, x_c, overshoot, x_relax=x_relax)
    plateau = offset + amplitude
    i = settling_index(f, plateau, tol)
    y = f + ar1(n, phi, noise * amplitude, rng)
    q_true = 0.3 * p0 * (f - offset) / amplitude + q_creep * p0 * x
    q = q_true + ar1(n, phi, noise * 0.3 * p0, rng)
    p = p0 + ar1(n, phi, p_noise * p0, rng)
    return Synthetic(x=x, f=f, y=y, plateau=plateau, onset_index=i,
                     onset_strain=None if i is None else float(x[i]), p=p, q=q, q_true=q_true,
                     p0=p0, kind=kind)


#: adversarial kinds of :func:`adversarial`
ADVERSARIAL = ("relax_unfinished", "outlier", "outlier_huge", "late", "few", "nonfinite",
               "nonmonotone", "constant")


def adversarial(kind, seed=0, phi=0.9, noise=0.03, n=1000, x_max=0.1):
    """A record of the kinds that make a plateau detector go wrong, with its correct verdict.

    Parameters
    ----------
    kind : str
        One of :data:`ADVERSARIAL`:

        ``"relax_unfinished"``
            The DEM shape (:func:`curve` ``"relax"``, 30 % peak) cut while q_T is still
            7 % above its plateau and falling: ``cause`` = still falling / no steady part.
        ``"outlier"``, ``"outlier_huge"``
            An ordinary rise with one spike of ±(20–100) × the plateau level (``"huge"``:
            ±1e300) at a random record of the second half: the plateau is still there.
        ``"late"``
            A rise whose settling strain is at 70–75 % of the record (hundreds of records
            past it): find it, or refuse because the plateau is short.
        ``"few"``
            10–29 records: ``cause`` = too few records.
        ``"nonfinite"``
            An ordinary rise with NaN or ±inf at three random records each of q_T, p and q.
        ``"nonmonotone"``
            An ordinary rise whose strain steps back once in the second half (records
            appended twice or out of order): ``cause`` = the strain.
        ``"constant"``
            q_T, p and q exactly constant: ``cause`` = constant record.
    seed, phi, noise, n, x_max
        As in :func:`make`.

    Returns
    -------
    Synthetic
        ``kind`` and ``cause`` set.
    """
    rng = np.random.default_rng(10_000 + seed)
    if kind == "relax_unfinished":
        B, excess = 0.3, 0.07
        s = make("relax", n=n, x_max=x_max, x_c=0.0005, overshoot=B,
                 x_relax=x_max / np.log(B / excess), phi=phi, noise=noise, seed=seed)
        s.cause = "falling|steady"
    elif kind in ("outlier", "outlier_huge"):
        s = make("rise", n=n, x_max=x_max, phi=phi, noise=noise, seed=seed)
        i = int(rng.integers(n // 2, n))
        size = 1e300 if kind == "outlier_huge" else rng.uniform(20.0, 100.0) * s.plateau
        s.y[i] = s.y[i] + rng.choice([-1.0, 1.0]) * size
    elif kind == "late":
        frac = rng.uniform(0.70, 0.75)
        s = make("rise", n=n, x_max=x_max, x_c=frac * x_max / np.log(50.0), phi=phi, noise=noise,
                 seed=seed)
    elif kind == "few":
        s = make("rise", n=int(rng.integers(10, 30)), x_max=x_max, phi=phi, noise=noise, seed=seed)
        s.cause = "records"
    elif kind == "nonfinite":
        s = make("rise", n=n, x_max=x_max, phi=phi, noise=noise, seed=seed)
        for arr in (s.y, s.p, s.q):
            idx = rng.choice(n, 3, replace=False)
            arr[idx] = rng.choice([np.nan, np.inf, -np.inf], 3)
    elif kind == "nonmonotone":
        s = make("rise", n=n, x_max=x_max, phi=phi, noise=noise, seed=seed)
        i = int(rng.integers(n // 2, n - 1))
        s.x[i], s.x[i + 1] = s.x[i + 1], s.x[i]
        s.cause = "strain"
    elif kind == "constant":
        s = make("rise", n=n, x_max=x_max, phi=0.0, noise=0.0, seed=seed)
        s.y[:] = s.plateau
        s.p[:] = s.p0
        s.q[:] = 0.3 * s.p0
        s.cause = "constant"
    else:
        raise ValueError(f"unknown adversarial kind {kind!r}; choose from {ADVERSARIAL}")
    s.kind = kind
    return s


#: kinds of :func:`knee`
KNEES = ("sharp", "smooth")


def knee(kind="sharp", plateau_fraction=0.6, noise=0.02, phi=0.5, n=200, seed=0, amplitude=100e3,
         x_max=0.1, p0=800e3):
    """A rise to a plateau that covers ``plateau_fraction`` of the record.

    ``"sharp"``: a straight rise A x/x_k that stops at the knee x_k = (1 − fraction) x_max;
    ``"smooth"``: A (1 − e^{−x ln 50/x_k}), whose 2 % settling strain is x_k. AR(1) noise of
    ``noise`` × A (lag-1 correlation ``phi``) on q_T; p and q beside it as in :func:`make`.
    A straight rise is not an exponential approach: a detector must still find its plateau.

    Returns
    -------
    Synthetic
        ``kind = "knee-<kind>"``.
    """
    if kind not in KNEES:
        raise ValueError(f"unknown knee kind {kind!r}; choose from {KNEES}")
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, x_max, n)
    xk = (1.0 - plateau_fraction) * x_max
    f = amplitude * (np.minimum(x / xk, 1.0) if kind == "sharp" else 1.0 - np.exp(-x * np.log(50.0) / xk))
    y = f + ar1(n, phi, noise * amplitude, rng)
    q_true = 0.3 * p0 * f / amplitude + 0.5 * p0 * x
    q = q_true + ar1(n, phi, noise * 0.3 * p0, rng)
    p = p0 + ar1(n, phi, 0.005 * p0, rng)
    i = settling_index(f, amplitude)
    return Synthetic(x=x, f=f, y=y, plateau=amplitude, onset_index=i, onset_strain=float(x[i]), p=p, q=q,
                     q_true=q_true, p0=p0, kind=f"knee-{kind}")


# ------------------------------------------------------------------------------------------
# records with a planted elastic limit
# ------------------------------------------------------------------------------------------
@dataclass
class ElasticRecord:
    """A small-strain shear record with a planted elastic limit.

    Attributes
    ----------
    eps_q : ndarray
        Deviatoric strain of the records (0, then geometric).
    q, p : ndarray
        The paper's q and the mean pressure with noise [Pa].
    q_true, p_true : ndarray
        Noise-free q and p [Pa].
    dissipation, sliding : ndarray
        Cumulative frictional dissipation [J] and sliding fraction, with noise.
    eps_p_true : ndarray
        Noise-free irreversible deviatoric strain.
    volume : float
        Sample volume [m³].
    q_yield : float
        The planted elastic limit [Pa]: ε_q^p = 0 below it.
    G0 : float
        The elastic tangent dq/dε_q [Pa].
    p0 : float
        Noise-free p at ε_q = 0 [Pa].
    """

    eps_q: np.ndarray
    q: np.ndarray
    p: np.ndarray
    q_true: np.ndarray
    p_true: np.ndarray
    dissipation: np.ndarray
    sliding: np.ndarray
    eps_p_true: np.ndarray
    volume: float
    q_yield: float
    G0: float
    p0: float
    params: dict

    @property
    def planted_q_over_p(self):
        """q/p at the planted limit (p there from the noise-free p)."""
        return float(self.q_yield / np.interp(self.q_yield, self.q_true, self.p_true))

    def true_at(self, kind="offset", level=1e-4):
        """Noise-free q/p where the noise-free indicator reaches ``level``: the value a
        measure defined by that indicator estimates (ε_q^p for ``offset``, the excess
        dissipation / (p V) for ``dissipation``, the rise of the sliding fraction for ``sliding``)."""
        if kind == "offset":
            ind = self.eps_p_true
        elif kind == "dissipation":
            ind = self.params["w_plastic_true"]
        elif kind == "sliding":
            ind = self.params["s_true"] - self.params["s0"]
        else:
            raise ValueError(kind)
        k = int(np.nonzero(ind < level)[0][-1])
        t = (level - ind[k]) / (ind[k + 1] - ind[k])
        e = self.eps_q[k] + t * (self.eps_q[k + 1] - self.eps_q[k])
        return float(np.interp(e, self.eps_q, self.q_true / self.p_true)), float(e)


def elastic_limit_record(q_over_p_yield=0.08, p0=800e3, G0_over_p=150.0, q_over_p_max=0.3,
                         hardening=2e-3, m=1.5, n=130, eps_first=1e-5, eps_max=0.01, noise_q=0.002,
                         noise_p=0.001, phi=0.5, p_drift=0.0, q_drift=0.0, s0=0.15, s_gain=0.5,
                         s_scale=2e-3, noise_s=0.003, r0=0.0, noise_w=0.0, volume=1e-8, seed=0):
    """A shear record with a planted elastic limit q_y = ``q_over_p_yield`` × p0.

    The strain is elastic below q_y and elastic plus irreversible above:

        ε_q = q/G_0 + ε_q^p(q),   ε_q^p = h ((q − q_y)₊ / (q_max − q))^m,

    (h = ``hardening`` [strain], q_max the strength it tends to), inverted on the record
    grid: 0, then ``n − 1`` records geometric from ``eps_first`` to ``eps_max``. Beside it:

    * p = p0 (1 + ``p_drift`` ε_q/ε_max) and q + ``q_drift`` p0 ε_q/ε_max (the servo's slow drift,
      a q creeping with the record), each with AR(1) noise (``noise_q``, ``noise_p`` × p0,
      lag-1 correlation ``phi`` between records);
    * the dissipation D = V ∫ 2 q dε_q^p + ``r0`` p V ε_q (all irreversible work dissipated by
      sliding, plus the confined baseline rate r0), with AR(1) noise ``noise_w`` p V;
    * the sliding fraction s0 + ``s_gain`` (1 − e^{−ε_q^p/``s_scale``}) with noise ``noise_s``.

    Returns
    -------
    ElasticRecord
    """
    rng = np.random.default_rng(seed)
    x = np.r_[0.0, np.geomspace(eps_first, eps_max, n - 1)]
    qy, qm, G0 = q_over_p_yield * p0, q_over_p_max * p0, G0_over_p * p0

    def eps_of(qq):
        ep = hardening * (np.maximum(qq - qy, 0.0) / (qm - qq)) ** m
        return qq / G0 + ep

    # invert ε(q) (monotone) by bisection on every record at once
    lo, hi = np.zeros_like(x), np.full_like(x, qm * (1 - 1e-12))
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        big = eps_of(mid) > x
        hi = np.where(big, mid, hi)
        lo = np.where(big, lo, mid)
    qt = 0.5 * (lo + hi)
    ep = np.maximum(x - qt / G0, 0.0)
    ep[qt <= qy] = 0.0
    pt = p0 * (1.0 + p_drift * x / eps_max)
    qt_obs = qt + q_drift * p0 * x / eps_max
    # plastic work per unit volume: ∫ 2 q dε^p (trapezoid on the grid)
    dw = np.r_[0.0, np.cumsum(0.5 * (qt[1:] + qt[:-1]) * 2.0 * np.diff(ep))]
    w_pl = dw / pt                      # W / (p V)
    D = volume * dw + r0 * pt * volume * x + (ar1(n, phi, noise_w * p0 * volume, rng) if noise_w else 0.0)
    s_true = s0 + s_gain * (1.0 - np.exp(-ep / s_scale))
    s = s_true + ar1(n, phi, noise_s, rng)
    q = qt_obs + ar1(n, phi, noise_q * p0, rng)
    p = pt + ar1(n, phi, noise_p * p0, rng)
    prm = dict(q_over_p_yield=q_over_p_yield, p0=p0, G0_over_p=G0_over_p, q_over_p_max=q_over_p_max,
               hardening=hardening, m=m, n=n, noise_q=noise_q, noise_p=noise_p, phi=phi, p_drift=p_drift,
               q_drift=q_drift, s0=s0, r0=r0, seed=seed, w_plastic_true=w_pl, s_true=s_true)
    return ElasticRecord(eps_q=x, q=q, p=p, q_true=qt_obs, p_true=pt, dissipation=D, sliding=s,
                         eps_p_true=ep, volume=volume, q_yield=qy, G0=G0, p0=p0, params=prm)


