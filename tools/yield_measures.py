"""Three yield measures of triaxial products side by side: q_T plateau, q plateau, peak.

    PYTHONPATH=. /usr/bin/python3 tools/yield_measures.py <run>/hertz/triax_P800_I1e-3.h5 ...

Per product, from its records (q = (σ_xx − σ_zz)/2, the paper's; q_T the same of the
tangential contact stress; ε_q from the shear's start):

* ``qT`` — the paper's yield point: q/p where q_T levels off (the plateau detector,
  :func:`postprocess.plateau.detect_plateau`, as the triaxial stage uses it), its onset ε_q;
* ``q`` — the same detector on q itself: q/p where q levels off, its onset;
* ``peak`` — the largest q/p of the control ticks (:mod:`postprocess.peak`, from the summary),
  with its ε_q; ``end`` — where the record ends.

and q_T/p at ε_q = 0.002 and at the end (a q_T that starts at its level has no rise to level
off from), and q/p at ε_q = 0.03, 0.05, 0.1 (mean of the records within ±0.005; NaN past the
record's end): a fixed-strain strength, comparable between runs whatever stopped them. A
detector that finds no plateau prints ``none``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from postprocess import conventions as C  # noqa: E402
from postprocess import plateau  # noqa: E402


def curves(path):
    """``(eq, p, q, qT)`` of a triaxial product's records (ε_q from the first record)."""
    with h5py.File(path, "r") as h:
        o = h["observables"]
        s, t, e = o["stress/value"][()], o["stress_tangential/value"][()], o["strain/value"][()]
    eq = C.deviatoric_strain(e)
    return eq - eq[0], C.mean_pressure(s), C.deviator_q(s), C.deviator_q(t)


def at_strain(eq, p, q, x, half=plateau.FIXED_HALF_WIDTH):
    """Mean q/p of the records with |ε_q − x| ≤ ``half`` (NaN if the record ends before x):
    :func:`postprocess.plateau.strain_yield`."""
    try:
        return plateau.strain_yield(eq, q, p, at=x, half=half).q_over_p
    except plateau.PlateauNotReached:
        return float("nan")


def measure(eq, y, p, q):
    """``(q/p, stderr, onset)`` at the plateau of ``y``, or None."""
    keep = np.concatenate([[True], np.diff(eq) > 0])      # strictly increasing abscissa
    try:
        yp = plateau.detect_plateau(eq[keep], y[keep], p=p[keep], q=q[keep])
    except plateau.PlateauNotReached:
        return None
    return yp.q_over_p, yp.q_over_p_stderr, yp.strain


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("products", nargs="+")
    a = ap.parse_args(argv)
    print("product | qT plateau q/p ± err @onset | q plateau q/p ± err @onset | peak q/p @eq | end eq | "
          "qT/p at 0.002, at end | q/p at eq 0.03, 0.05, 0.1")
    for f in a.products:
        eq, p, q, qT = curves(f)
        s = json.load(open(f[:-3] + ".json"))["summary"]
        fmt = (lambda m: "none" if m is None else f"{m[0]:.4f} ± {m[1]:.4f} @{m[2]:.4f}")
        i = int(np.argmin(np.abs(eq - 2e-3)))
        print(f"{f} | {fmt(measure(eq, qT, p, q))} | {fmt(measure(eq, q, p, q))} | "
              f"{s['peak_q_over_p']:.4f} @{s['eps_q_peak']:.4f} | {eq[-1]:.4f} | "
              f"{qT[i] / p[i]:.4f}, {qT[-1] / p[-1]:.4f} | "
              + ", ".join(f"{at_strain(eq, p, q, x):.4f}" for x in (0.03, 0.05, 0.1)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
