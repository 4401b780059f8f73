"""Synthetic loading records with known yield onsets (tests, benchmarks, fixtures).

A record is a noise-free curve ``f(x)`` plus stationary AR(1) noise. The *true onset*
is the settling strain of ``f``: the first strain after which
``|f − f_∞| ≤ tol · |f_∞ − f(0)|`` for good — the definition
:func:`postprocess.plateau.detect_plateau` estimates.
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
    """

    x: np.ndarray
    f: np.ndarray
    y: np.ndarray
    plateau: float
    onset_index: int | None
    onset_strain: float | None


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


def curve(kind, x, amplitude=100e3, x_c=0.005, overshoot=0.25, x_peak=None):
    """Noise-free curve: ``"rise"`` A(1 − e^{−x/x_c}); ``"overshoot"`` adds a decaying bump.

    The bump ``B (x/x_p)² e^{2(1 − x/x_p)}`` peaks at x_p (default 2 x_c) with height
    B = ``overshoot`` × A above the rising curve, and has decayed to 1 % of B by 4 x_p.
    """
    f = amplitude * (1.0 - np.exp(-x / x_c))
    if kind == "overshoot":
        xp = x_peak if x_peak is not None else 2.0 * x_c
        f = f + overshoot * amplitude * (x / xp) ** 2 * np.exp(2.0 * (1.0 - x / xp))
    elif kind != "rise":
        raise ValueError(f"unknown curve kind {kind!r}")
    return f


def make(kind="rise", n=1000, x_max=0.1, amplitude=100e3, x_c=0.005, phi=0.9, noise=0.03,
         overshoot=0.25, tol=0.02, seed=0, offset=0.0):
    """A synthetic record with AR(1) noise.

    Parameters
    ----------
    kind : {"rise", "overshoot", "short"}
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
    """
    rng = np.random.default_rng(seed)
    if kind == "short":
        x_max = 0.5 * x_c * np.log(1.0 / tol)
        kind_f = "rise"
    else:
        kind_f = kind
    x = np.linspace(0.0, x_max, n)
    f = offset + curve(kind_f, x, amplitude, x_c, overshoot)
    plateau = offset + amplitude
    i = settling_index(f, plateau, tol)
    y = f + ar1(n, phi, noise * amplitude, rng)
    return Synthetic(x=x, f=f, y=y, plateau=plateau, onset_index=i,
                     onset_strain=None if i is None else float(x[i]))
