"""The shear's softening stop, pure numpy: a run that has peaked and keeps softening, with no
q_T plateau in sight, stops with that verdict instead of running to ``max_strain``.

A small stiff sample (a crystal: docs/own-packing.md, "A crystal check") peaks at the elastic strain
of its contacts (ε_q ≈ 2·10⁻³) and then softens geometrically, steadily, for as long as it is
sheared; the q_T plateau detector may never call that a plateau (at the default record
strain it does not), and the run went on to ε_q = 0.3 (40 minutes at I = 10⁻⁵). So, at the
records where the plateau detector looked and found none, :func:`verdict` stops the shear if

* the peak of q/p (over the records) is at least ``strain`` of deviatoric strain behind, and
* over the last ``strain`` the straight line through q/p falls, ends at least ``drop`` below
  the peak, and falls by at least ``steady`` times the scatter of the records about it (a
  steady fall, not a random packing's fluctuations, which at N = 300 swing q/p by ±50 %
  around a flat mean).

The defaults (:data:`SOFTEN_DROP`, :data:`SOFTEN_STRAIN`, :data:`SOFTEN_STEADY`): the fcc crystal
of ``make crystal`` at P = 800 kPa (I = 10⁻⁵, free rotations, a record every 10⁻³) falls by 70
to 100 times its scatter and stops at its first check, ε_q ≈ 0.035 (q/p 0.581 → 0.52); a q/p
fluctuating by ±30 % about a flat mean with a correlation of 5 to 10 records (the N = 300
runs') stopped in 0 of 300 trials (at 5 times the scatter: 76 and 240 of 300;
``tests/test_softening.py``).
"""
from __future__ import annotations

import numpy as np

#: q/p must end at least this fraction below its peak
SOFTEN_DROP = 0.05
#: ... over this deviatoric strain after the peak (the window of the straight line)
SOFTEN_STRAIN = 0.02
#: ... falling by at least this many times the records' scatter about the line
SOFTEN_STEADY = 20.0
#: fewest records in the window
MIN_WINDOW_RECORDS = 5


def verdict(eq, q_over_p, drop=SOFTEN_DROP, strain=SOFTEN_STRAIN, steady=SOFTEN_STEADY):
    """The stop reason if q/p has peaked and keeps softening steadily (module docstring), else None.

    Parameters
    ----------
    eq, q_over_p : array_like
        Deviatoric strain and q/p of the records so far, in order.
    drop, strain, steady : float
        The stated fraction below the peak, the strain window after it, and the fall in units
        of the records' scatter about the window's straight line.

    Returns
    -------
    str or None
    """
    eq = np.asarray(eq, float)
    r = np.asarray(q_over_p, float)
    ok = np.isfinite(eq) & np.isfinite(r)
    eq, r = eq[ok], r[ok]
    if eq.size < MIN_WINDOW_RECORDS:
        return None
    k = int(np.argmax(r))
    peak, e_peak, now = float(r[k]), float(eq[k]), float(eq[-1])
    win = eq >= now - strain
    if peak <= 0 or now - e_peak < strain or int(win.sum()) < MIN_WINDOW_RECORDS:
        return None
    slope, icpt = np.polyfit(eq[win], r[win], 1)
    scatter = float(np.std(r[win] - (icpt + slope * eq[win])))
    end, fall = float(icpt + slope * now), float(-slope * strain)
    if slope >= 0 or end > (1.0 - drop) * peak or fall < steady * scatter:
        return None
    return (f"softening after the peak at ε_q = {e_peak:.4f}: q/p fell from {peak:.4f} to {end:.4f} "
            f"({100 * (end / peak - 1):+.1f} %, at least {drop:.0%} stated), steadily over the last Δε_q = "
            f"{strain:g} (by {fall / scatter if scatter > 0 else float('inf'):.0f}× the records' scatter, at least "
            f"{steady:g}); no q_T plateau")
