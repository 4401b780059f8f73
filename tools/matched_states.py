"""The confined state and the yield point of triaxial products, side by side (matched states).

    PYTHONPATH=. /usr/bin/python3 tools/matched_states.py <run>/hertz/triax_P800_I1e-3.h5 ...

Per product: the boundary, its preparation (the compressed product's ``preparation``,
``mu_compaction``, ``lateral_ratio``), the state confined at P before the shear — φ, k and ε
of the bulk (:mod:`tools.bulk_state`: the overlapping pairs as contacts; a walled box's bulk
is 2 mean diameters from every wall, a cell is all bulk) — and the yield point: q/p at the q_T
plateau ± its standard error, with the plateau onset ε_q, and the peak q/p of the control
ticks with its ε_q (q = (σ_xx − σ_zz)/2, the paper's).
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import h5py

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from bulk_state import confined_state  # noqa: E402
from postprocess import measures as ms  # noqa: E402


def preparation(triax_h5):
    """``(preparation, mu_compaction, lateral_ratio)`` of the compressed product a run started from."""
    with h5py.File(triax_h5, "r") as h:
        src = str(h["/parameters"].attrs.get("input", ""))
    comp = src[:-len(".yade.gz")] + ".h5" if src.endswith(".yade.gz") else src
    if not os.path.exists(comp):
        return "?", float("nan"), float("nan")
    with h5py.File(comp, "r") as h:
        a = h["/parameters"].attrs
        if str(a.get("boundary", "walls")) != "periodic":   # the walled chain: its own knobs (docs/dem.md)
            return str(a.get("preparation", "?")), float("nan"), float("nan")
        # a cell product made before the knob existed was compacted isotropically (ratio 1)
        return (str(a.get("preparation", "?")), float(a.get("mu_compaction", float("nan"))),
                float(a.get("lateral_ratio", 1.0)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("products", nargs="+")
    a = ap.parse_args(argv)
    print("product boundary preparation mu_c lateral_ratio n phi_bulk k_bulk eps_bulk | q/p ± err onset | peak eps_q_peak")
    for f in a.products:
        pos, rad, lo, hi, per = confined_state(f)
        s = ms.packing_summary(pos, rad, lo, hi, periodic=per, tol=1e-9 * 2.0 * rad.mean())
        js = json.load(open(f[:-3] + ".json"))
        y, prm = js["summary"], js["parameters"]
        prep, mu_c, ratio = preparation(f)
        print(f"{f} {prm.get('boundary', 'walls')} {prep} {mu_c:g} {ratio:g} {len(rad)} {s['phi_bulk']:.4f} "
              f"{s['k_bulk']:.3f} {s['eps_bulk']:+.4f} | {y['yield_q_over_p']:.4f} ± {y['yield_q_over_p_stderr']:.4f} "
              f"{y['yield_eps_q']:.4f} | {y['peak_q_over_p']:.4f} {y['eps_q_peak']:.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
