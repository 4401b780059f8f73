"""What a campaign costs: particle-steps and seconds fitted on measured runs.

The measurements are a committed table, :data:`TABLE` (``cost_table.csv`` beside this
module; its header says where each row comes from):

* ``shear`` rows — the confinement and shear of one triaxial product at the default numerics:
  particle-steps (N × steps, deterministic) and wall seconds on one core. Their ``protocol``
  is ``study`` (the study's products, ``make study``: a step confinement, no slow start;
  ``make cost-table`` rewrites them from its report) or ``campaign`` (finished products of
  today's default protocol, the ramped consolidation and the slow start, found under a
  ``RUNS`` directory: ``make cost-table COST_RUNS=runs``, which replaces them, or beside
  them with ``--add``);
* ``prepare`` rows — settle + compress of one prepared state, named ``<packing>/<product>``
  (``aniso/handover``, ``aniso/aniso-dense``, ``iso/iso-loose``: the product a named
  preparation makes, :mod:`yade_scripts.core.preparations`), as ``make prep-bench`` measured
  it (protocol ``bench``, the default preparation) or as a product under ``RUNS`` recorded it
  (protocol ``campaign``).

On the shear rows this module fits, by least squares in logarithms,

    ln(particle-steps) = a + b ln N + c ln(P / 1 Pa) + d ln I + e [model = linear]
                         + (f + g ln(N / N_ref)) [campaign]
    ln(particle-steps per second) = r + s ln N + t [model = linear] + u [campaign]

with N_ref = :data:`N_REF`, and predicts a shear's seconds as their ratio, for the campaign
protocol once it has rows (the P and I exponents come from the study's wider range). The
campaign's particle-steps have their own N exponent, b + g, once it has rows at two N: its
steps hardly grow with N (its fitted exponent, about 1.1 over N = 2000–8000, is in
docs/campaigns.md), where the study's, a step confinement and a stop at the plateau, grow as
N^1.5. The residual SD σ of the two fits together sets the margin of a SLURM time limit:
exp(3σ) times the prediction, at least :data:`MIN_LIMIT_S`. A preparation is priced from the
mean of its measured rows of its model at the nearest N, scaled ∝ N^b.

Not measured, and said so wherever it is used (:meth:`CostModel.caveats`):

* the boundary: every row is walled; a periodic cell is priced like walls;
* a model without a ``prepare`` row: the measured model's row × exp(e), the shear fit's ratio
  of the linear to the Hertz particle-steps;
* a preparation without a row: priced as the other products of its route (the fabric series'
  members as one another), else as the default preparation (``aniso/handover``).
"""
from __future__ import annotations

import argparse
import csv
import glob
import io
import json
import math
import os
import sys
from dataclasses import dataclass

import numpy as np

from postprocess.contract.atomic import atomic_write_text
from postprocess.contract.h5md import Product
from yade_scripts.core import preparations
from yade_scripts.scene.params import RAMP_STEPS_PER_DECADE

#: the committed measurements (see the module docstring)
TABLE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "cost_table.csv")
#: shortest time limit given to a task [s] (start-up, imports, a slow node)
MIN_LIMIT_S = 600.0
#: margin of a time limit in residual SDs of the fit
MARGIN_SIGMAS = 3.0
COLUMNS = ("stage", "N", "P_Pa", "inertial_number", "model", "protocol", "preparation", "particle_steps", "wall_s",
           "command")
#: the shear rows' protocols: the study's (step confinement) and today's default (ramp, slow start)
PROTOCOLS = ("study", "campaign")
#: the N the campaign protocol's own terms are taken at (its rows' N; g vanishes there)
N_REF = 2000.0
#: the preparation a prepare row without one measured (``make prep-bench``: the default)
DEFAULT_PREPARATION = "aniso/handover"


def preparation_key(packing, preparation):
    """The prepare rows' name of the state ``PACKING=packing PREPARATION=preparation`` makes:
    ``<packing>/<product>`` (``aniso-loose`` and ``PACKING=aniso PREPARATION=handover`` are one)."""
    p = preparations.PREPARATIONS.get(preparation)
    return f"{(p.packing if p is not None and p.packing else packing)}/{p.product if p is not None else preparation}"


def _route(key):
    """The compression route of a prepare row's ``<packing>/<product>`` (None if no named preparation makes it)."""
    product = key.split("/", 1)[-1]
    return next((p.route for p in preparations.PREPARATIONS.values() if p.product == product), None)


@dataclass
class CostModel:
    """The fitted model (see the module docstring). Coefficients in natural logarithms."""

    steps_coef: np.ndarray      # a, b, c, d, e, f, g
    rate_coef: np.ndarray       # r, s, t, u
    sigma: float                # residual SD of ln(seconds)
    n_records: int
    ranges: dict                # measured range of N, P [Pa], I
    prepare: tuple = ()         # the measured prepare rows: (N, model, preparation, seconds)
    protocols: tuple = ("study",)   # the protocols with shear rows

    @property
    def protocol(self):
        """The protocol a line is priced at: today's (``campaign``) once measured."""
        return "campaign" if "campaign" in self.protocols else "study"

    def particle_steps(self, N, P, I, model="hertz", protocol=None):
        """Predicted particle-steps of one shear stage (at :attr:`protocol` unless given)."""
        a, b, c, d, e, f, g = self.steps_coef
        return math.exp(a + b * math.log(N) + c * math.log(P) + d * math.log(I) + e * (model == "linear")
                        + (f + g * math.log(N / N_REF)) * ((protocol or self.protocol) == "campaign"))

    def rate(self, N, model="hertz", protocol=None):
        """Predicted particle-steps per second of one core (at :attr:`protocol` unless given)."""
        r, s, t, u = self.rate_coef
        return math.exp(r + s * math.log(N) + t * (model == "linear") + u * ((protocol or self.protocol) == "campaign"))

    def shear_seconds(self, N, P, I, model="hertz", boundary="walls", protocol=None):
        """Predicted wall seconds of the confinement and shear of one line (one core)."""
        return self.particle_steps(N, P, I, model, protocol) / self.rate(N, model, protocol)

    def prep_rows(self, N, model="hertz", preparation=DEFAULT_PREPARATION):
        """The measured prepare rows a preparation is priced from: those of ``preparation``
        (else those of its route's other products, else the default preparation's), of ``model`` if it has any, at the N nearest ``N``."""
        rows = ([r for r in self.prepare if r[2] == preparation]
                or [r for r in self.prepare if _route(r[2]) == _route(preparation)]
                or [r for r in self.prepare if r[2] == DEFAULT_PREPARATION] or list(self.prepare))
        rows = [r for r in rows if r[1] == model] or rows
        if not rows:
            raise ValueError(f"cost model: no prepare row in {TABLE} (make prep-bench measures one)")
        n0 = min({r[0] for r in rows}, key=lambda n: abs(math.log(n / N)))
        return [r for r in rows if r[0] == n0]

    def prep_seconds(self, N, model="hertz", boundary="walls", preparation=DEFAULT_PREPARATION):
        """Settle + compress seconds of the state ``preparation`` (:func:`preparation_key`): the
        mean of :meth:`prep_rows`, scaled ∝ N^b, × exp(e) if they are another model's."""
        rows = self.prep_rows(N, model, preparation)
        n0, m0 = rows[0][0], rows[0][1]
        factor = 1.0 if m0 == model else math.exp(self.steps_coef[4] * ((model == "linear") - (m0 == "linear")))
        return float(np.mean([r[3] for r in rows])) * factor * (N / n0) ** self.steps_coef[1]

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
        if self.protocol != "campaign":
            out.append("today's protocol (ramped consolidation, slow start) not measured: priced as the study's "
                       "step confinement (make cost-table COST_RUNS=runs measures it)")
        return out


#: the numerics every shear row is at: the time-step safety and a record per 1e-3 of strain
DEFAULT_NUMERICS = {"dt_safety": 0.5, "record_strain": 1e-3}


def _at_default_numerics(values):
    """Whether a study record or a product's parameters have :data:`DEFAULT_NUMERICS`."""
    return all(values.get(k) == v for k, v in DEFAULT_NUMERICS.items())


def _default_numerics(rec):
    end = {"hertz": "walls", "linear": "servo"}.get(rec.get("model"))
    return (rec.get("status") == "ok" and _at_default_numerics(rec)
            and rec.get("compaction_end") == end and rec.get("wall_s", 0) > 0)


def fit(records, prepare=()):
    """Fit :class:`CostModel` on shear records (dicts with N, P, inertial_number, model,
    particle_steps, wall_s and optionally protocol, default ``study``) and keep the measured
    ``prepare`` rows ``(N, model, preparation, seconds)``."""
    if len(records) < 8:
        raise ValueError(f"cost model: {len(records)} shear records, at least 8 needed")
    N = np.array([r["N"] for r in records], float)
    P = np.array([r["P"] for r in records], float)
    I = np.array([r["inertial_number"] for r in records], float)
    lin = np.array([r["model"] == "linear" for r in records], float)
    camp = np.array([r.get("protocol", "study") == "campaign" for r in records], float)
    ps = np.array([r["particle_steps"] for r in records], float)
    wall = np.array([r["wall_s"] for r in records], float)
    X = np.column_stack([np.ones_like(N), np.log(N), np.log(P), np.log(I), lin, camp, camp * np.log(N / N_REF)])
    cs, *_ = np.linalg.lstsq(X, np.log(ps), rcond=None)     # a protocol without rows: f = g = u = 0; at one N, g = 0
    Xr = np.column_stack([np.ones_like(N), np.log(N), lin, camp])
    cr, *_ = np.linalg.lstsq(Xr, np.log(ps / wall), rcond=None)
    resid = np.log(wall) - (X @ cs - Xr @ cr)
    dof = len(records) - np.linalg.matrix_rank(X) - np.linalg.matrix_rank(Xr)
    sigma = float(np.sqrt(np.sum(resid ** 2) / max(1, dof)))
    ranges = {"N": (N.min(), N.max()), "P": (P.min(), P.max()), "I": (I.min(), I.max())}
    protocols = tuple(p for p in PROTOCOLS if p in {r.get("protocol", "study") for r in records})
    return CostModel(cs, cr, sigma, len(records), ranges, tuple(prepare), protocols)


def read_table(path=TABLE):
    """The rows of the cost table (``#`` lines are its documentation)."""
    with open(path) as fh:
        return list(csv.DictReader(ln for ln in fh if not ln.startswith("#")))


def load(path=TABLE):
    """The cost model fitted on the committed table at ``path``."""
    rows = read_table(path)
    shear = [{"N": float(r["N"]), "P": float(r["P_Pa"]), "inertial_number": float(r["inertial_number"]),
              "model": r["model"], "protocol": r.get("protocol") or "study",
              "particle_steps": float(r["particle_steps"]), "wall_s": float(r["wall_s"])}
             for r in rows if r["stage"] == "shear"]
    prep = [(float(r["N"]), r["model"], r.get("preparation") or DEFAULT_PREPARATION, float(r["wall_s"]))
            for r in rows if r["stage"] == "prepare"]
    return fit(shear, prep)


def write_table(rows, path=TABLE):
    """Rewrite the table with ``rows`` (dicts of :data:`COLUMNS`), keeping its documentation."""
    with open(path) as fh:
        doc = "".join(ln for ln in fh if ln.startswith("#"))
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")   # quotes a command with a comma
    w.writerow(COLUMNS)
    w.writerows([[r.get(c) if r.get(c) is not None else "" for c in COLUMNS] for r in rows])
    atomic_write_text(path, doc + out.getvalue())


def shear_rows_from_study(study_json, command="make study (docs/study.md)"):
    """The ``shear`` rows of a study report (``docs/study/study.json``) at the default numerics."""
    with open(study_json) as fh:
        recs = [r for r in json.load(fh)["records"] if _default_numerics(r)]
    return [{"stage": "shear", "N": int(r["N"]), "P_Pa": f"{r['P']:g}", "inertial_number": f"{r['inertial_number']:g}",
             "model": r["model"], "protocol": "study", "particle_steps": int(r["particle_steps"]),
             "wall_s": f"{r['wall_s']:.2f}", "command": command} for r in recs]


def _finished(path):
    """``(parameters, summary)`` of a finished product not resumed, else None (unreadable, partial, resumed)."""
    try:
        with Product(path) as pr:
            prm, summ = pr.parameters, pr.summary
    except Exception:  # noqa: BLE001 - a product that cannot be read measures nothing
        return None
    if not summ or len(summ.get("resumed_at_steps", ())) or not summ.get("wall_seconds_last_run"):
        return None
    return prm, summ


def _shear_row(prm, summ):
    """The ``campaign`` shear row of a finished triaxial product at today's default numerics, or None."""
    if (prm.get("kind") != "triaxial" or prm.get("consolidation") != "ramp" or prm.get("boundary", "walls") != "walls"
            or prm.get("ramp_steps_per_decade") != RAMP_STEPS_PER_DECADE or not _at_default_numerics(prm)
            or not summ.get("steps_total")):
        return None
    n = int(prm["n_particles"])
    return {"stage": "shear", "N": n, "P_Pa": f"{float(prm['P']):g}",
            "inertial_number": f"{float(prm['inertial_number']):g}", "model": prm["model"], "protocol": "campaign",
            "particle_steps": n * int(summ["steps_total"]), "wall_s": f"{float(summ['wall_seconds_last_run']):.2f}",
            "command": prm.get("command", "")}


def _prepare_row(path, prm, summ):
    """The ``campaign`` prepare row of a finished compressed product and its settled sibling, or None."""
    settled = _finished(os.path.join(os.path.dirname(path), "settled.h5"))
    if (prm.get("kind") != "compress" or "route" not in prm or settled is None or not summ.get("steps")
            or not summ.get("preparation")):
        return None
    n = int(prm["n_particles"])
    return {"stage": "prepare", "N": n, "P_Pa": "", "inertial_number": "", "model": prm["model"],
            "protocol": "campaign", "preparation": preparation_key(prm.get("packing"), summ["preparation"]),
            "particle_steps": n * (int(summ["steps"]) + int(settled[1].get("steps", 0))),
            "wall_s": f"{float(summ['wall_seconds_last_run']) + float(settled[1]['wall_seconds_last_run']):.1f}",
            "command": prm.get("command", "")}


def rows_from_runs(roots):
    """The ``campaign`` rows of every finished, un-resumed product under the directories ``roots``:
    a shear row per triaxial product of today's default protocol, a prepare row per compressed
    product (its settling included). Their wall seconds are as the products recorded them: on
    one core, beside whatever else the machine ran then."""
    rows = []
    for root in roots:
        for path in sorted(glob.glob(os.path.join(root, "**", "*.h5"), recursive=True)):
            base = os.path.basename(path)
            if not (base.startswith("triax_P") or base.startswith("compressed")):
                continue
            got = _finished(path)
            row = got and (_shear_row(*got) if base.startswith("triax_P") else _prepare_row(path, *got))
            if row:
                rows.append(row)
    return _new_measurements(rows)   # a copied product is one measurement


def with_campaign_rows(rows, new, add=False):
    """The table ``rows`` with the campaign rows ``new`` in place of its own (``add``: beside
    them, a row measured twice kept once). Runs do not outlive their machine while the table
    does, so a campaign measured in parts adds each part's rows."""
    kept = [r for r in rows if r.get("protocol") != "campaign" or add]
    return kept + _new_measurements(new, kept)


def _measurement(row):
    """A row's identity: every column but its command, as the table writes it."""
    return tuple(str(row.get(c) if row.get(c) is not None else "") for c in COLUMNS if c != "command")


def _new_measurements(rows, known=()):
    """``rows`` without those whose measurement (:func:`_measurement`) is in ``known`` or repeats
    an earlier one, in their order."""
    seen = {_measurement(r) for r in known}
    out = []
    for r in rows:
        key = _measurement(r)
        if key not in seen:
            seen.add(key)
            out.append(r)
    return out


def set_prepare_row(N, model, particle_steps, seconds, command, path=TABLE):
    """Replace the table's ``bench`` prepare row of (N, model) by a new measurement (``make prep-bench``)."""
    rows = [r for r in read_table(path) if not (r["stage"] == "prepare" and int(r["N"]) == N and r["model"] == model
                                                and (r.get("protocol") or "bench") == "bench")]
    rows.append({"stage": "prepare", "N": N, "P_Pa": "", "inertial_number": "", "model": model, "protocol": "bench",
                 "preparation": DEFAULT_PREPARATION, "particle_steps": particle_steps, "wall_s": f"{seconds:.1f}",
                 "command": command})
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
    """``--from-study docs/study/study.json``: rewrite the table's study rows; ``--from-runs DIR ...``:
    its campaign rows (``make cost-table [COST_RUNS=runs]``)."""
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.orchestration.cost", description=__doc__.splitlines()[0])
    ap.add_argument("--from-study", metavar="STUDY_JSON", help="the study's report: its rows replace the study rows")
    ap.add_argument("--from-runs", nargs="+", metavar="RUNS", default=[],
                    help="directories of finished products: their rows replace the campaign rows")
    ap.add_argument("--add", action="store_true",
                    help="add the rows of --from-runs to the campaign rows instead of replacing them")
    a = ap.parse_args(argv)
    if not a.from_study and not a.from_runs:
        ap.error("give --from-study STUDY_JSON, --from-runs RUNS ..., or both")
    if a.add and not a.from_runs:
        ap.error("--add adds the rows of --from-runs: give --from-runs RUNS ... (the study rows are always replaced)")
    for d in a.from_runs:
        if not os.path.isdir(d):
            ap.error(f"--from-runs: {d} is not a directory (COST_RUNS= names directories of run products)")
    rows = read_table()
    if a.from_study:
        rows = shear_rows_from_study(a.from_study) + [r for r in rows if r["stage"] != "shear"
                                                        or (r.get("protocol") or "study") != "study"]
    if a.from_runs:
        new = rows_from_runs(a.from_runs)
        rows = with_campaign_rows(rows, new, a.add)
        print(f"cost: {sum(r['stage'] == 'shear' for r in new)} shear and {sum(r['stage'] == 'prepare' for r in new)} "
              f"prepare rows from {', '.join(a.from_runs)}")
    write_table(rows)
    m = load()
    print(f"cost: {m.n_records} shear rows in {TABLE} ({', '.join(m.protocols)}); residual SD {m.sigma:.2f} "
          f"in ln(seconds)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
