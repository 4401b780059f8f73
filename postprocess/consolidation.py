"""The consolidation of triaxial products compared: the state at P and the strength, ramp against step.

One row per triaxial product: how it was consolidated (``consolidation``, its ramp's steps and
rate), the confined state at P (the last record of the confinement path: sliding fraction, mean
mobilised friction, φ_box, Z, ε; φ_bulk and Z without rattlers from the shear's first record),
and the yield and strength of the shear when it has them (the elastic limit, measured on the
fine records as ``make loci`` does, the peak q/p of the control ticks, q/p at the fixed strain
ε_q = 0.03, the q_T-plateau yield point). Rows of one preparation, P, consolidation
and ramp rate are averaged over their seeds (mean ± standard error), which is the convergence
check of docs/consolidation.md: a state at P that moves by less than its seed
scatter when the ramp is doubled.

Usage::

    python -m postprocess.consolidation runs/aniso-N2000-s*/hertz/triax_P*.h5 [--csv out.csv]
    python -m postprocess.consolidation --runs runs --csv results/figures/consolidation.csv   # make loci
"""
from __future__ import annotations

import argparse
import csv
import io
import os
import sys

import numpy as np

from postprocess.carried import carry
from postprocess.contract import conventions as C
from postprocess.contract.atomic import atomic_write_text
from postprocess.contract.h5md import Product
from postprocess.contract.units import kPa
from postprocess.loci_measures import state_name
from postprocess.mobilisation import confinement_path
from postprocess.runs import elastic_summary, find_triaxial, fine_records
from postprocess.yieldpoint.measures import strain_yield
from postprocess.yieldpoint.results import PlateauNotReached

#: the state at P and the strength, in the order of the table
STATE = ("sliding_fraction", "mobilisation_mean", "above_090", "phi_box", "phi_bulk", "Z", "Z_nonrattler", "eps")
STRENGTH = ("elastic_q_over_p", "peak_q_over_p", "q_over_p_fixed", "yield_q_over_p")
KEYS = ("preparation", "model", "N", "seed", "P_Pa", "consolidation", "ramp_steps", "ramp_steps_per_decade",
        "confine_steps") + STATE + STRENGTH + ("path",)


def row(path):
    """The table row of one triaxial product (NaN where it has no such record)."""
    c = confinement_path(path)
    with Product(path) as p:
        prm, s = dict(p.parameters), dict(p.summary)
        first = {k: float(p.series(k)[2][0]) for k in ("solid_fraction_bulk", "coordination_nonrattler")}
        eq, q, pm = _shear(p)
        limit = elastic_summary(fine_records(p), s)
    ramp = int(prm.get("confine_ramp_steps", 0))
    out = {"preparation": state_of(prm), "model": prm.get("model", ""), "N": int(prm.get("N", -1)),
           "seed": int(prm.get("seed", -1)), "P_Pa": float(prm["P"]),
           "consolidation": prm.get("consolidation", "ramp" if ramp else "step"), "ramp_steps": ramp,
           "ramp_steps_per_decade": int(prm.get("ramp_steps_per_decade", 0)) if ramp else 0,
           "confine_steps": int(s.get("confine_steps") or -1),
           "sliding_fraction": float(c.sliding_fraction[-1]), "mobilisation_mean": float(c.mobilisation_mean[-1]),
           "above_090": float(c.above_090[-1]), "phi_box": float(c.solid_fraction[-1]),
           "phi_bulk": first["solid_fraction_bulk"], "Z": float(c.coordination[-1]),
           "Z_nonrattler": first["coordination_nonrattler"], "eps": float(c.fabric_eps[-1]),
           "elastic_q_over_p": float(limit.get("elastic_limit_q_over_p", np.nan)),
           "peak_q_over_p": float(s.get("peak_q_over_p", np.nan)),
           "yield_q_over_p": float(s["yield_q_over_p"]) if s.get("yield_reached") else np.nan, "path": path}
    try:
        out["q_over_p_fixed"] = strain_yield(eq, q, pm).q_over_p
    except PlateauNotReached:
        out["q_over_p_fixed"] = np.nan
    return out


#: a row's run: what a rebuild's run at hand supersedes (postprocess/carried.py)
RUN_KEY = ("preparation", "model", "N", "seed", "P_Pa", "consolidation", "ramp_steps", "ramp_steps_per_decade")
_INTS = ("N", "seed", "ramp_steps", "ramp_steps_per_decade", "confine_steps")
_TEXT = ("preparation", "model", "consolidation", "path")


def read_csv(path):
    """The rows of a table written by ``--csv``, typed as :func:`row` makes them.

    Raises
    ------
    ValueError
        If its columns are not :data:`KEYS`.
    """
    with open(path, newline="") as fh:
        rd = csv.DictReader(fh)
        if rd.fieldnames != list(KEYS):
            raise ValueError(f"{path}: columns {rd.fieldnames} != {list(KEYS)}")
        return [{k: (v if k in _TEXT else int(v) if k in _INTS else float(v)) for k, v in r.items()} for r in rd]


def run_key(r):
    """A row's run (:data:`RUN_KEY`)."""
    return tuple(r[k] for k in RUN_KEY)


def state_of(parameters):
    """The prepared state a product's ``parameters`` name: the ``PREPARATION=`` name of its
    packing and compaction end (the hand-over is aniso-loose on one packing, iso-dense on the other)."""
    return state_name(parameters.get("packing", ""), parameters.get("compaction_end", ""))


def _shear(p):
    """Deviatoric strain (from the confined box), the paper's q and p of the shear records [1, Pa, Pa]."""
    sig = p.series("stress")[2]
    return C.deviatoric_strain(p.series("strain")[2]), C.deviator_q(sig), C.mean_pressure(sig)


def groups(rows):
    """Rows grouped by (preparation, model, N, P, consolidation, rate): {key: [rows]} in first-seen order.

    A ramp's rate is its steps per decade of p; a ramp of a fixed length (no steps per decade
    recorded) is known by its length, so two such ramps of different lengths stay apart."""
    out = {}
    for r in rows:
        fixed = r["ramp_steps"] if not r["ramp_steps_per_decade"] else 0
        key = (r["preparation"], r["model"], r["N"], r["P_Pa"], r["consolidation"], r["ramp_steps_per_decade"], fixed)
        out.setdefault(key, []).append(r)
    return out


def mean_se(values):
    """Mean and standard error of the finite ``values`` (SE NaN for fewer than two)."""
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    if not v.size:
        return np.nan, np.nan
    return float(v.mean()), float(v.std(ddof=1) / np.sqrt(v.size)) if v.size > 1 else np.nan


def text(rows):
    """The seed means of every group as aligned lines (P in kPa)."""
    cols = STATE + STRENGTH
    out = [f"{'prep':<12} {'P':>5} {'consol':<6} {'/dec':>8} {'n':>2} " + " ".join(f"{c[:12]:>15}" for c in cols)]
    for (prep, model, N, P, cons, rate, fixed), rs in groups(rows).items():
        rate = rate or (f"{fixed} st" if fixed else 0)
        cells = []
        for c in cols:
            m, se = mean_se([r[c] for r in rs])
            cells.append(f"{m:>8.4f}±{se:<6.4f}" if np.isfinite(se) else f"{m:>15.4f}")
        out.append(f"{prep:<12} {kPa(P):>5.0f} {cons:<6} {rate:>8} {len(rs):>2} " + " ".join(cells))
    return "\n".join(out)


def main(argv=None):
    """``python -m postprocess.consolidation <triaxial products>``: print the seed means (and write the rows)."""
    ap = argparse.ArgumentParser(prog="python -m postprocess.consolidation", description=__doc__.split("\n")[0])
    ap.add_argument("products", nargs="*")
    ap.add_argument("--runs", help="every finished triaxial product under this folder, beside the ones named")
    ap.add_argument("--csv", help="write every row to this CSV")
    ap.add_argument("--keep", metavar="CSV", help="an earlier --csv table: its rows of the runs not found here "
                                                  "are kept (a campaign's tables grown part by part)")
    a = ap.parse_args(argv)
    if not a.products and not a.runs:
        ap.error("name the triaxial products, or --runs FOLDER")
    if a.keep and not os.path.isfile(a.keep):
        ap.error(f"--keep {a.keep}: no such table (an earlier --csv of this command)")
    rows = []
    for path in a.products + (find_triaxial(a.runs) if a.runs else []):
        try:
            rows.append(row(path))
        except (KeyError, OSError, ValueError) as e:
            print(f"consolidation: {path}: skipped ({e})", file=sys.stderr)
    if a.keep:
        rows = carry(rows, read_csv(a.keep), run_key)
    rows.sort(key=lambda r: (r["preparation"], r["P_Pa"], r["consolidation"], r["ramp_steps_per_decade"], r["seed"]))
    print(text(rows))
    if a.csv:                     # whole or not at all
        buf = io.StringIO(newline="")
        w = csv.DictWriter(buf, fieldnames=KEYS)
        w.writeheader()
        w.writerows(rows)
        atomic_write_text(a.csv, buf.getvalue())
    # a folder may hold none yet (make loci on products made before the confinement records)
    return 0 if rows or not a.products else 1


if __name__ == "__main__":
    sys.exit(main())
