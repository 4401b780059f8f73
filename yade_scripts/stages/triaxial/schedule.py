"""The shear's small-strain schedule, pure numpy: when the next fine record is due, the slow
start's strain rate, and how long the shear takes to reach a strain (the creep criterion's time).

The fine records (:class:`yade_scripts.scene.fine.FineProbe`) are geometric in ε_q, each
``1 + fine_ratio`` times the last from ``fine_from`` on, taken at the control ticks (so one per
tick where the ticks are coarser), until the regular record spacing ``record_strain`` is the
finer (ε_q ≥ record_strain/fine_ratio). The slow start (docs/yield.md, "Error and rate") runs
the shear at ``start_factor`` × its target rate up to ε_q = ``start_from`` and speeds up
geometrically in ε_q (log ε̇ linear in log ε_q) to the target rate at ``start_to``: past the
start-up transient and the elastic limit, the rest of the shear at the default rate.
"""
from __future__ import annotations

import math

import numpy as np


def next_fine_strain(eq, step, ratio, start=1e-5):
    """Deviatoric strain of the next fine record after one at ``eq``.

    Parameters
    ----------
    eq : float
        Deviatoric strain of the last fine record (0: the shear's first record).
    step : float
        The regular records' spacing in ε_q.
    ratio : float
        Geometric spacing: the next is ``max(start, eq (1 + ratio))`` (0: no fine records).
    start : float
        The first fine record's ε_q after the one at 0.

    Returns
    -------
    float or None
        None once the regular spacing is the finer (``eq ratio ≥ step``), or if ``ratio`` is 0.
    """
    if not ratio:
        return None
    nxt = max(start, eq * (1.0 + ratio)) if eq > 0 else start
    return nxt if nxt - eq < step else None


def rate_factor(eq, start_factor=1.0, start_from=8e-4, start_to=2e-3):
    """The shear's strain rate at ε_q = ``eq`` over its target rate (the slow start).

    ``start_factor`` (≤ 1; 1: no slow start) up to ``start_from``, 1 from ``start_to`` on, and
    geometric in ε_q in between: ``start_factor^(1 − x)``, x = ln(eq/start_from)/ln(start_to/start_from).
    """
    if start_factor >= 1.0 or eq >= start_to:
        return 1.0
    if eq <= start_from:
        return float(start_factor)
    x = math.log(eq / start_from) / math.log(start_to / start_from)
    return float(start_factor ** (1.0 - x))


def time_to_strain(eps, rate, start_factor=1.0, start_from=8e-4, start_to=2e-3, n=400):
    """Time [s] the shear takes from ε_q = 0 to ``eps`` at the target ``rate`` [1/s] with the slow start.

    ∫₀^eps dε / (rate × :func:`rate_factor`), the first stretch exactly, the rest by the
    trapezoid rule on ``n`` logarithmically spaced strains (the factor is smooth there).
    The strain rate is d ε_q/dt: the stage drives ε_zz at the rate and ε_q = −(2/3)(ε_zz − ε_xx)
    is about ε_zz at constant volume, which the criterion's order of magnitude does not need.
    """
    if not eps > 0 or not rate > 0:
        raise ValueError(f"eps={eps!r}, rate={rate!r}: both must be > 0")
    f0 = min(1.0, float(start_factor))
    first = min(eps, start_from) if f0 < 1.0 else eps
    t = first / (rate * f0)
    if eps <= first:
        return t
    e = np.geomspace(first, eps, n)
    g = 1.0 / (rate * np.array([rate_factor(x, f0, start_from, start_to) for x in e]))
    return float(t + np.sum(0.5 * (g[1:] + g[:-1]) * np.diff(e)))


def creep_share(rate_J_per_s, p, volume, seconds, level):
    """The creep's share of an elastic-limit level: the work a dissipation rate ``rate_J_per_s``
    [J/s] does in ``seconds`` [s] over ``level`` × p V (p [Pa], V [m³]; the dissipation measure's
    level, :data:`postprocess.yieldpoint.elastic.DEFAULT_LEVEL`)."""
    return float(rate_J_per_s * seconds / (level * p * volume))
