"""What a campaign costs: particle-steps and seconds fitted on measured runs.

The measurements are a committed table, :data:`TABLE` (``cost_table.csv`` beside this
module; its header says where each row comes from):

* ``shear`` rows — the confinement and shear of one triaxial product at the default numerics
  (the study's products, ``make study``; ``make cost-table`` rewrites them from the study's
  report): particle-steps (N × steps, deterministic) and wall seconds on one core;
* ``prepare`` rows — settle + compress of one prepared state, as ``make prep-bench`` measured
  it (it rewrites its row).

On the shear rows this module fits, by least squares in logarithms,

    ln(particle-steps) = a + b ln N + c ln(P / 1 Pa) + d ln I + e [model = linear]
    ln(particle-steps per second) = r + s ln N + t [model = linear]

and predicts a shear's seconds as their ratio. The residual SD σ of the two fits together
(≈ 0.4: a factor 1.5, mostly the seed-to-seed scatter of the plateau onset) sets the margin
of a SLURM time limit: exp(3σ) times the prediction, at least :data:`MIN_LIMIT_S`. A
preparation is priced from the measured row of its model at the nearest N, scaled ∝ N^b.

Not measured, and said so wherever it is used (:meth:`CostModel.caveats`):

* the boundary: every row is walled; a periodic cell is priced like walls;
* a model without a ``prepare`` row: the measured model's row × exp(e), the shear fit's ratio
  of the linear to the Hertz particle-steps.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
from dataclasses import dataclass

import numpy as np

from postprocess.contract.atomic import atomic_write_text

#: the committed measurements (see the module docstring)
TABLE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "cost_table.csv")
#: shortest time limit given to a task [s] (start-up, imports, a slow node)
MIN_LIMIT_S = 600.0
#: margin of a time limit in residual SDs of the fit
MARGIN_SIGMAS = 3.0
COLUMNS = ("stage", "N", "P_Pa", "inertial_number", "model", "particle_steps", "wall_s", "command")


@dataclass
class CostModel:
    """The fitted model (see the module docstring). Coefficients in natural logarithms."""

    steps_coef: np.ndarray      # a, b, c, d, e
    rate_coef: np.ndarray       # r, s, t
    sigma: float                # residual SD of ln(seconds)
    n_records: int
    ranges: dict                # measured range of N, P [Pa], I
    prepare: tuple = ()         # the measured prepare rows: (N, model, seconds)

    def particle_steps(self, N, P, I, model="hertz"):
        """Predicted particle-steps of one shear stage."""
        a, b, c, d, e = self.steps_coef
        return math.exp(a + b * math.log(N) + c * math.log(P) + d * math.log(I) + e * (model == "linear"))

    def rate(self, N, model="hertz"):
        """Predicted particle-steps per second of one core."""
        r, s, t = self.rate_coef
        return math.exp(r + s * math.log(N) + t * (model == "linear"))

    def shear_seconds(self, N, P, I, model="hertz", boundary="walls"):
        """Predicted wall seconds of the confinement and shear of one line (one core)."""
        return self.particle_steps(N, P, I, model) / self.rate(N, model)

    def prep_seconds(self, N, model="hertz", boundary="walls"):
        """Settle + compress seconds: the measured row of ``model`` nearest in N, scaled ∝ N^b
        (another model's × exp(e) if ``model`` has none)."""
        rows = [r for r in self.prepare if r[1] == model] or list(self.prepare)
        if not rows:
            raise ValueError(f"cost model: no prepare row in {TABLE} (make prep-bench measures one)")
        n0, m0, s0 = min(rows, key=lambda r: abs(math.log(r[0] / N)))
        factor = 1.0 if m0 == model else math.exp(self.steps_coef[4] * ((model == "linear") - (m0 == "linear")))
        return s0 * factor * (N / n0) ** self.steps_coef[1]

    def limit(self, seconds):
        """A task's time limit [s] for a predicted duration: exp(3σ) margin, at least 10 min."""
        return max(MIN_LIMIT_S, seconds * math.exp(MARGIN_SIGMAS * self.sigma))

    def caveats(self, N, P, I, model="hertz", boundary="walls"):
        """Why a prediction is an extrapolation (empty list if it is inside the measurements)."""
        out = []
        for name, v in (("N", N), ("P", P), ("I", I)):
            lo, hi = self.ranges[name]
            if not lo <= v <= hi:
                out.append(f"{name}={v:g} outside the measured {lo:g} .. {hi:g}")
        if boundary != "walls":
            out.append(f"boundary={boundary} not measured (priced like walls)")
        if self.prepare and model not in {r[1] for r in self.prepare}:
            out.append(f"the preparation of model={model} not measured (priced from the "
                       f"{self.prepare[0][1]} preparation × the shear fit's model ratio)")
        return out


def _default_numerics(rec):
    end = {"hertz": "walls", "linear": "servo"}.get(rec.get("model"))
    return (rec.get("status") == "ok" and rec.get("dt_safety") == 0.5 and rec.get("record_strain") == 1e-3
            and rec.get("compaction_end") == end and rec.get("wall_s", 0) > 0)


def fit(records, prepare=()):
    """Fit :class:`CostModel` on shear records (dicts with N, P, inertial_number, model,
    particle_steps, wall_s) and keep the measured ``prepare`` rows ``(N, model, seconds)``."""
    if len(records) < 8:
        raise ValueError(f"cost model: {len(records)} shear records, at least 8 needed")
    N = np.array([r["N"] for r in records], float)
    P = np.array([r["P"] for r in records], float)
    I = np.array([r["inertial_number"] for r in records], float)
    lin = np.array([r["model"] == "linear" for r in records], float)
    ps = np.array([r["particle_steps"] for r in records], float)
    wall = np.array([r["wall_s"] for r in records], float)
    X = np.column_stack([np.ones_like(N), np.log(N), np.log(P), np.log(I), lin])
    cs, *_ = np.linalg.lstsq(X, np.log(ps), rcond=None)
    Xr = np.column_stack([np.ones_like(N), np.log(N), lin])
    cr, *_ = np.linalg.lstsq(Xr, np.log(ps / wall), rcond=None)
    resid = np.log(wall) - (X @ cs - Xr @ cr)
    sigma = float(np.sqrt(np.sum(resid ** 2) / (len(records) - X.shape[1] - Xr.shape[1])))
    ranges = {"N": (N.min(), N.max()), "P": (P.min(), P.max()), "I": (I.min(), I.max())}
    return CostModel(cs, cr, sigma, len(records), ranges, tuple(prepare))


def read_table(path=TABLE):
    """The rows of the cost table (``#`` lines are its documentation)."""
    with open(path) as fh:
        return list(csv.DictReader(ln for ln in fh if not ln.startswith("#")))


def load(path=TABLE):
    """The cost model fitted on the committed table at ``path``."""
    rows = read_table(path)
    shear = [{"N": float(r["N"]), "P": float(r["P_Pa"]), "inertial_number": float(r["inertial_number"]),
              "model": r["model"], "particle_steps": float(r["particle_steps"]), "wall_s": float(r["wall_s"])}
             for r in rows if r["stage"] == "shear"]
    prep = [(float(r["N"]), r["model"], float(r["wall_s"])) for r in rows if r["stage"] == "prepare"]
    return fit(shear, prep)


def write_table(rows, path=TABLE):
    """Rewrite the table with ``rows`` (dicts of :data:`COLUMNS`), keeping its documentation."""
    with open(path) as fh:
        doc = "".join(ln for ln in fh if ln.startswith("#"))
    body = [",".join(COLUMNS)] + [",".join(str(r.get(c, "")) for c in COLUMNS) for r in rows]
    atomic_write_text(path, doc + "\n".join(body) + "\n")


def shear_rows_from_study(study_json, command="make study (docs/study.md)"):
    """The ``shear`` rows of a study report (``docs/study/study.json``) at the default numerics."""
    with open(study_json) as fh:
        recs = [r for r in json.load(fh)["records"] if _default_numerics(r)]
    return [{"stage": "shear", "N": int(r["N"]), "P_Pa": f"{r['P']:g}", "inertial_number": f"{r['inertial_number']:g}",
             "model": r["model"], "particle_steps": int(r["particle_steps"]), "wall_s": f"{r['wall_s']:.2f}",
             "command": command} for r in recs]


def set_prepare_row(N, model, particle_steps, seconds, command, path=TABLE):
    """Replace the table's ``prepare`` row of (N, model) by a new measurement (``make prep-bench``)."""
    rows = [r for r in read_table(path) if not (r["stage"] == "prepare" and int(r["N"]) == N and r["model"] == model)]
    rows.append({"stage": "prepare", "N": N, "P_Pa": "", "inertial_number": "", "model": model,
                 "particle_steps": particle_steps, "wall_s": f"{seconds:.1f}", "command": command})
    write_table(rows, path)


def hms(seconds):
    """SLURM's time format, rounded up to the minute: ``[D-]HH:MM:00``."""
    m = int(math.ceil(seconds / 60.0))
    d, m = divmod(m, 24 * 60)
    h, m = divmod(m, 60)
    return (f"{d}-" if d else "") + f"{h:02d}:{m:02d}:00"


def duration(seconds, prefix=""):
    """A duration for people: ``"2.10 core-hours"`` from an hour up, ``"7 core-minutes"`` below
    (an estimate that rounds to 0.00 hours says nothing)."""
    if seconds >= 3600.0:
        return f"{seconds / 3600.0:.2f} {prefix}hours"
    minutes = max(1, round(seconds / 60.0))
    return f"{minutes:d} {prefix}minute{'s' if minutes != 1 else ''}"


def makespan(durations, slots):
    """Wall time of independent tasks on ``slots`` parallel slots (longest first, greedy)."""
    free = [0.0] * max(1, int(slots))
    for t in sorted(durations, reverse=True):
        i = free.index(min(free))
        free[i] += t
    return max(free) if durations else 0.0


def main(argv=None):
    """``--from-study docs/study/study.json``: rewrite the table's shear rows (``make cost-table``)."""
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.orchestration.cost", description=__doc__.splitlines()[0])
    ap.add_argument("--from-study", required=True, metavar="STUDY_JSON", help="the study's report")
    a = ap.parse_args(argv)
    keep = [r for r in read_table() if r["stage"] != "shear"]
    shear = shear_rows_from_study(a.from_study)
    write_table(shear + keep)
    m = load()
    print(f"cost: {len(shear)} shear rows from {a.from_study} into {TABLE}; residual SD {m.sigma:.2f} in ln(seconds)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
