"""The speed-against-accuracy study of the triaxial stage (``make study``), run by the table runner.

The plan varies one numerical knob at a time around the baseline of ``make triaxial``
(inertial number I, scene size N, time-step safety factor, recording interval, contact
model; several seeds at the baseline) at 800 and 5000 kPa. Each setting is one triaxial
product ``runs/study/<tag>/study_P<P>.h5`` (named ``study_*`` so that ``make loci`` does not
mix these variants into the loci). :func:`campaign` turns the plan into the runner's graph
(the compressed state of each (packing, N, seed, model) as ``make`` builds it for
``make triaxial``, then one shear per setting, made by the Makefile's ``$(STUDY_OUT)`` rule);
:func:`yade_scripts.orchestration.runner.run` builds it as it builds a table: locks,
logs beside the products, finished settings skipped, cheapest first, so a time budget leaves
the most informative partial study.

Usage::

    python -m yade_scripts.orchestration.study [--plan quick|standard|full] [--budget-minutes 60] [--dry-run]
"""
from __future__ import annotations

import argparse
import os
import sys

from postprocess.contract.units import kPa
from postprocess.study import BASELINE
from yade_scripts.core import layout
from yade_scripts.orchestration import campaign as C
from yade_scripts.orchestration import runner as R

#: knob -> values. "full" is every value of every knob (many hours of one core); "standard" is full
#: without N = 16 000 (whose compression alone takes about an hour here); "quick" cuts the
#: grid to about an hour.
PLANS = {
    "full": {"P": [800e3, 5000e3],
             "inertial_number": [1e-2, 3e-3, 1e-3, 3e-4, 1e-4],
             "N": [500, 1000, 2000, 4000, 8000, 16000],
             "dt_safety": [0.2, 0.35, 0.5, 0.8],
             "record_strain": [2.5e-4, 5e-4, 1e-3, 2e-3],
             "compaction_end": ["walls", "servo"],
             "seed": [1, 2, 3]},
    "standard": {"P": [800e3, 5000e3],
                 "inertial_number": [1e-2, 3e-3, 1e-3, 3e-4, 1e-4],
                 "N": [500, 1000, 2000, 4000, 8000],
                 "dt_safety": [0.2, 0.35, 0.5, 0.8],
                 "record_strain": [2.5e-4, 5e-4, 1e-3, 2e-3],
                 "compaction_end": ["walls", "servo"],
                 "seed": [1, 2, 3]},
    "quick": {"P": [800e3, 5000e3],
              "inertial_number": [1e-2, 3e-3, 1e-3, 3e-4],
              "N": [500, 1000, 2000, 4000],
              "dt_safety": [0.35, 0.5, 0.8],
              "record_strain": [5e-4, 1e-3, 2e-3],
              "compaction_end": ["walls", "servo"],
              "seed": [1, 2, 3]},
}

#: settings that change two knobs at once, in every plan: the linear model against Hertz
#: (the servo-ended Hertz row of "compaction_end") — the linear model does not survive the
#: fixed-wall end of the compaction (it unjams at fixed volume, docs/compress.md)
PAIRS = ({"model": "linear", "compaction_end": "servo"},)

#: relative cost of a setting (time steps × spheres), for ordering: steps ∝ 1/(I · dt_safety)
def relative_cost(s):
    return (s["N"] / BASELINE["N"]) * (BASELINE["inertial_number"] / s["inertial_number"]) * (BASELINE["dt_safety"] / s["dt_safety"])


def settings(plan):
    """The list of settings of a plan: the baseline, then one knob changed at a time.

    Returns
    -------
    list of dict
        Each with ``P`` [Pa] and every key of :data:`BASELINE`; no duplicates; cheapest first.
    """
    if plan not in PLANS:
        raise ValueError(f"plan={plan!r} unknown; allowed: {sorted(PLANS)}")
    spec = PLANS[plan]
    out, seen = [], set()
    for P in spec["P"]:
        for knob, values in spec.items():
            if knob == "P":
                continue
            for v in values:
                s = dict(BASELINE, P=P)
                s[knob] = v
                key = tuple(sorted(s.items()))
                if key not in seen:
                    seen.add(key)
                    out.append(s)
        for pair in PAIRS:
            out.append(dict(BASELINE, P=P, **pair))
    return sorted(out, key=lambda s: (relative_cost(s), s["P"]))


def tag(s):
    """Directory name of a setting."""
    end = "" if s.get("compaction_end", "walls") == "walls" else f"-{s['compaction_end']}"
    return (f"{s['packing']}-N{s['N']}-s{s['seed']}-{s['model']}-I{s['inertial_number']:g}"
            f"-dt{s['dt_safety']:g}-rec{s['record_strain']:g}{end}")


def product(s, root=os.path.join("runs", "study")):
    return os.path.join(root, tag(s), f"study_P{kPa(s['P']):g}.h5")


def compressed(s):
    """The compressed product a setting shears: the default preparation's (``make triaxial``'s)
    at the baseline's ``compaction_end``, else the strain-rate compaction ended that way."""
    run = layout.Run(s["packing"], s["N"], s["seed"], s["model"])
    end = s.get("compaction_end", BASELINE["compaction_end"])
    return run.compressed() if end == BASELINE["compaction_end"] else run.compressed(end)


def campaign(plan):
    """The runner's graph of a plan: a compressed node per distinct state, a shear per setting.

    Returns
    -------
    yade_scripts.orchestration.campaign.Campaign
        Its lines are the settings, numbered from 1 in the order they run (cheapest first).
    """
    camp = C.Campaign(f"study plan {plan}", {}, {})
    for i, s in enumerate(settings(plan), 1):
        comp = compressed(s)
        state = camp.nodes.get(comp)
        if state is None:
            state = camp.nodes[comp] = C.Node("compressed", comp, [comp, f"PACKING={s['packing']}", f"N={s['N']}",
                                                                 f"SEED={s['seed']}", f"MODEL={s['model']}"])
        state.lines.append(i)
        out = product(s)
        shear = C.Node("triaxial", out, ["-o", comp, out, f"STUDY_OUT={out}", f"STUDY_COMPRESSED={comp}",
                                         f"MODEL={s['model']}", f"P={kPa(s['P']):g}", f"I={s['inertial_number']:g}",
                                         f"DT_SAFETY={s['dt_safety']:g}", f"RECORD_STRAIN={s['record_strain']:g}"],
                       [state], {}, [i])
        camp.nodes[out] = shear
        camp.lines[i] = C.Line(i, tag(s), s["P"], s["inertial_number"], layout.Run(s["packing"], s["N"], s["seed"],
                                                                                     s["model"]), {}, shear)
    camp.nodes = {n.product: n for n in sorted(camp.nodes.values(), key=lambda n: n.kind != "compressed")}
    return camp


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.orchestration.study", description=__doc__.split("\n\n")[0])
    ap.add_argument("--plan", default="quick", help="quick | standard | full (default quick)")
    ap.add_argument("--budget-minutes", type=float, default=60.0,
                    help="start no new setting after this wall time (default 60)")
    ap.add_argument("--make", default=os.environ.get("MAKE", "make"))
    ap.add_argument("--dry-run", action="store_true", help="print the builds only")
    a = ap.parse_args(argv)
    if a.plan not in PLANS:
        ap.error(f"--plan={a.plan!r}: allowed {sorted(PLANS)}")
    if not a.budget_minutes > 0:
        ap.error(f"--budget-minutes={a.budget_minutes}: must be > 0")
    camp = campaign(a.plan)
    if a.dry_run:
        R.print_plan(camp, a.make)
        return 0
    sts, stopped = R.run(camp, 1, a.make, log=lambda m: print(m, flush=True), budget_seconds=60 * a.budget_minutes)
    print(C.format_states(camp, sts), flush=True)
    if stopped:
        return 130
    return 0 if all(st in ("done", "plateau not reached", "pending") for st, _ in sts.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
