"""Run a campaign on a SLURM cluster as two job arrays.

Usage::

    python -m yade_scripts.orchestration.slurm TABLE [--lines 3,5-7] [--partition P] [--account A]
        [--time HH:MM:SS] [--cpus 1] [--max-parallel 8] [--dry-run]
    make slurm TABLE=... [PARTITION= ACCOUNT= TIME= CPUS= MAX_PARALLEL=] [DRY_RUN=1]

From the campaign of TABLE (:mod:`yade_scripts.orchestration.campaign`) it writes two sbatch scripts
into ``<runs>/campaigns/<table>/`` and submits them:

* ``prepare.sbatch``: one array task per prepared state still missing, indexed by the
  first table line that uses it (packing → settled → compressed);
* ``lines.sbatch``: one array task per unfinished line, ``--array=<lines>%<MAX_PARALLEL>``,
  each run as ``YADE_BATCH=<table>:$SLURM_ARRAY_TASK_ID`` (YADE's one-line convention),
  submitted with ``--dependency=afterany:<prepare job>`` so that a failed state fails
  only its own lines.

Every task builds through :func:`yade_scripts.orchestration.campaign.build` (lock beside the product,
log beside the product, finished products skipped), so submitting again after a crash,
a time-out or a fix runs only what is missing. ``make status TABLE=...`` shows each line,
``make loci`` gathers the results.

Unless ``TIME`` is given, each array's time limit comes from :mod:`yade_scripts.orchestration.cost`
(the study's measured particle-steps): the longest task's prediction times its margin.
The campaign estimate (core-hours, wall time at MAX_PARALLEL) is printed first.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import subprocess
import sys
import time

from yade_scripts.orchestration import campaign as C
from yade_scripts.orchestration import cost as K
from yade_scripts.orchestration import table as T
from yade_scripts.core import layout

#: the interpreter the tasks run: the one submitting them (make's, README "Interpreter policy")
PYTHON = sys.executable
#: default MAX_PARALLEL: array tasks of one campaign running at once
MAX_PARALLEL = 8
#: seconds before its time limit at which a task gets SIGTERM (time to checkpoint)
STOP_NOTICE_S = 120
_TIME = re.compile(r"^(\d+-)?\d{1,3}(:\d{2}){0,2}$")


def campaign_dir(table, root=None):
    """Where a campaign's scripts and SLURM's own output go: ``<runs>/campaigns/<table stem>``."""
    root = root or os.environ.get("RUNS") or layout.DEFAULT_ROOT
    return os.path.join(root, "campaigns", os.path.splitext(os.path.basename(table))[0])


def validate(time=None, cpus="1", max_parallel=str(MAX_PARALLEL), partition=None, account=None):
    """The SLURM settings, checked; :class:`CampaignError` naming the variable otherwise."""
    out = {}
    for name, v, lo, hi in (("CPUS", cpus, 1, 256), ("MAX_PARALLEL", max_parallel, 1, 100000)):
        try:
            iv = int(str(v))
        except ValueError:
            iv = None
        if iv is None or not lo <= iv <= hi:
            raise C.CampaignError(f"{name}={v!r}: must be an integer from {lo} to {hi}")
        out[name] = iv
    if time not in (None, "") and not _TIME.match(str(time)):
        raise C.CampaignError(f"TIME={time!r}: not a SLURM time limit (MM, HH:MM:SS or D-HH:MM:SS)")
    for name, v in (("PARTITION", partition), ("ACCOUNT", account)):
        if v and not re.match(r"^[A-Za-z0-9_.,-]+$", v):
            raise C.CampaignError(f"{name}={v!r}: letters, digits, '_', '.', '-' and ',' only")
    out.update(TIME=time or None, PARTITION=partition or None, ACCOUNT=account or None)
    return out


def plan(camp):
    """``(state lines, line numbers)`` still to run: a state by its first line, then unfinished lines.

    A node being built right now (its lock is held) is left out: its builder finishes it.
    """
    states = []
    for st in camp.states:
        chain = camp.chain(st)
        if all(n.done() for n in chain):
            continue
        if any(C.node_state(n)[0] == "running" for n in chain):
            continue
        states.append(st.lines[0])
    lines = [ln for ln, line in camp.lines.items() if C.node_state(line.node)[0] not in ("done", "running")]
    return states, lines


def summary(prep, shear, cpus, slots, slots_name="MAX_PARALLEL"):
    """One line on a campaign's predicted cost: core-hours, and wall time on ``slots`` parallel
    tasks (``prep``, ``shear``: predicted seconds per task, :func:`estimate`)."""
    core_s = cpus * (sum(prep.values()) + sum(shear.values()))
    wall = K.makespan(list(prep.values()), slots) + K.makespan(list(shear.values()), slots)
    return (f"campaign: {len(prep)} state task(s), {len(shear)} line task(s): {K.duration(core_s, 'core-')}, "
            f"wall time {K.duration(wall)} at {slots_name}={slots} (one-core speed; CPUS={cpus} reserved per task)")


def _prep_key(run):
    """The cost model's name of the state a run's preparation makes (``aniso/aniso-dense``)."""
    return K.preparation_key(run.packing, run.preparation)


def estimate(camp, state_lines, lines, settings, model=None):
    """Predicted seconds per task and the printed campaign estimate.

    Returns
    -------
    (dict, dict, str)
        ``{state line: s}``, ``{line: s}`` (one core) and the text printed before submission.
    """
    model = model or K.load()
    prep = {ln: model.prep_seconds(camp.lines[ln].run.N, camp.lines[ln].run.model, camp.lines[ln].run.boundary,
                                   _prep_key(camp.lines[ln].run)) for ln in state_lines}
    shear = {ln: model.shear_seconds(camp.lines[ln].run.N, camp.lines[ln].P, camp.lines[ln].I,
                                     camp.lines[ln].run.model, camp.lines[ln].run.boundary) for ln in lines}
    cpus, slots = settings["CPUS"], settings["MAX_PARALLEL"]
    out = [f"slurm: cost model fitted on {model.n_records} measured shears (yade_scripts/orchestration/cost_table.csv, "
           f"protocols {', '.join(model.protocols)}; {len(model.prepare)} measured preparations), "
           f"residual SD {model.sigma:.2f} in ln(seconds); time limits = prediction × "
           f"{K.math.exp(K.MARGIN_SIGMAS * model.sigma):.1f}, at least {K.MIN_LIMIT_S / 60:.0f} min"]
    caveats = set()
    for ln, s in prep.items():
        r = camp.lines[ln].run
        key = _prep_key(r)
        used = model.prep_rows(r.N, r.model, key)
        names = sorted({u[2] for u in used})
        what = f"{names[0]} {used[0][1]}" if len(names) == 1 else f"{used[0][1]} states of its route ({', '.join(names)})"
        out.append(f"  state of line {ln:>3}: {key} N={r.N} seed={r.seed} {r.model}: predicted {s / 60:.1f} min "
                   f"(the mean of {len(used)} measured {what} at N={used[0][0]:g}{'' if used[0][0] == r.N else ', scaled'})")
        if names != [key] or used[0][1] != r.model:
            caveats.add(f"the preparation {key} of model={r.model} not measured (priced as {what})")
    for ln, s in shear.items():
        line = camp.lines[ln]
        out.append(f"  line {ln:>3}: N={line.run.N} P={layout.fmt_kPa(line.P)} kPa I={layout.fmt_I(line.I)} "
                   f"{line.run.model}: predicted {s / 60:.1f} min")
        caveats.update(model.caveats(line.run.N, line.P, line.I, line.run.model, line.run.boundary))
    out.append("  " + summary(prep, shear, cpus, slots))
    for c in sorted(caveats):
        out.append(f"  extrapolated: {c}")
    return prep, shear, "\n".join(out)


def _header(name, array, limit, settings, out_dir, chdir):
    h = ["#!/bin/bash", f"#SBATCH --job-name={name}", f"#SBATCH --array={array}",
         f"#SBATCH --time={limit}", "#SBATCH --ntasks=1", f"#SBATCH --cpus-per-task={settings['CPUS']}",
         f"#SBATCH --chdir={chdir}", f"#SBATCH --output={os.path.join(out_dir, 'slurm-%A_%a.out')}",
         # SIGTERM 2 min before the limit: the stage checkpoints and the task says it was stopped
         f"#SBATCH --signal=B:TERM@{STOP_NOTICE_S}"]
    if settings["PARTITION"]:
        h.append(f"#SBATCH --partition={settings['PARTITION']}")
    if settings["ACCOUNT"]:
        h.append(f"#SBATCH --account={settings['ACCOUNT']}")
    return h


def _body(table, what, settings, chdir):
    threads = settings["CPUS"]
    return ["set -euo pipefail",
            f"# OpenMP threads = CPUS ({threads}); only 1 is bit-reproducible (docs/reliability.md, \"Threads\")",
            f"export OMP_NUM_THREADS={threads} OMP_WAIT_POLICY=PASSIVE MPLBACKEND=Agg",
            f"export PYTHONPATH={shlex.quote(chdir)}${{PYTHONPATH:+:$PYTHONPATH}}",
            "export HDF5_USE_FILE_LOCKING=FALSE   # cluster file systems often have no HDF5 locks",
            f"export YADE_BATCH={shlex.quote(table)}:$SLURM_ARRAY_TASK_ID",
            f"exec {PYTHON} -m yade_scripts.orchestration.runner {what}"]


def scripts(camp, state_lines, lines, settings, prep_s, shear_s, model=None, chdir=None):
    """``{"prepare": text or None, "lines": text or None}``: the two sbatch scripts."""
    model = model or K.load()
    chdir = os.path.abspath(chdir or os.getcwd())
    out_dir = os.path.abspath(campaign_dir(camp.table, camp.lines[next(iter(camp.lines))].run.root))
    table = os.path.relpath(os.path.abspath(camp.table), chdir)
    table = camp.table if table.startswith("..") else table
    stem = os.path.splitext(os.path.basename(camp.table))[0]
    slots = settings["MAX_PARALLEL"]
    out = {"prepare": None, "lines": None}
    if state_lines:
        limit = settings["TIME"] or K.hms(model.limit(max(prep_s.values())))
        out["prepare"] = "\n".join(_header(f"yl-{stem}-prep", f"{T.line_ranges(state_lines, sep=',')}%{slots}", limit,
                                           settings, out_dir, chdir)
                                   + _body(table, "prepare", settings, chdir)) + "\n"
    if lines:
        # the limit of the slowest line: a line whose state failed to build exits at once
        limit = settings["TIME"] or K.hms(model.limit(max(shear_s.values())))
        out["lines"] = "\n".join(_header(f"yl-{stem}", f"{T.line_ranges(lines, sep=',')}%{slots}", limit,
                                         settings, out_dir, chdir)
                                 + _body(table, "line", settings, chdir)) + "\n"
    return out


def _sbatch(path, dependency=None, sbatch="sbatch"):
    cmd = [sbatch, "--parsable"] + ([f"--dependency=afterany:{dependency}", "--kill-on-invalid-dep=no"]
                                    if dependency else []) + [path]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode:
        raise C.CampaignError(f"sbatch {path} failed (exit {r.returncode}): {r.stderr.strip() or r.stdout.strip()}")
    return r.stdout.strip().split(";")[0]


def submit(camp, settings, dry_run=False, sbatch="sbatch", log=print, chdir=None):
    """Write and submit the arrays (or print them); return ``{"prepare": id, "lines": id}``."""
    state_lines, lines = plan(camp)
    if not state_lines and not lines:
        log(f"slurm: {camp.table}: nothing to submit (every line finished or being built)")
        return {}
    model = K.load()
    prep_s, shear_s, text = estimate(camp, state_lines, lines, settings, model)
    log(text)
    sc = scripts(camp, state_lines, lines, settings, prep_s, shear_s, model, chdir)
    d = campaign_dir(camp.table, camp.lines[next(iter(camp.lines))].run.root)
    if dry_run:
        for k, v in sc.items():
            if v:
                extra = " --dependency=afterany:<prepare job id>" if k == "lines" and sc["prepare"] else ""
                log(f"\n# sbatch --parsable{extra} {os.path.join(d, k + '.sbatch')}\n{v}")
        return {}
    os.makedirs(d, exist_ok=True)
    ids = {}
    for k in ("prepare", "lines"):
        if not sc[k]:
            continue
        path = os.path.join(d, f"{k}.sbatch")
        with open(path + ".part", "w") as fh:
            fh.write(sc[k])
        os.replace(path + ".part", path)
        ids[k] = _sbatch(path, ids.get("prepare"), sbatch)
        what = (f"prepared states of lines {T.line_ranges(state_lines, sep=',')}" if k == "prepare"
                else f"lines {T.line_ranges(lines, sep=',')}")
        log(f"slurm: submitted {path}: job {ids[k]} ({what})")
    with open(os.path.join(d, "jobs.json"), "a") as fh:
        fh.write(json.dumps({"table": camp.table, "prepare_job": ids.get("prepare"), "lines_job": ids.get("lines"),
                             "state_lines": state_lines, "lines": lines,
                             "submitted": time.strftime("%Y-%m-%dT%H:%M:%S")}) + "\n")
    return ids


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.orchestration.slurm", description=__doc__.splitlines()[0])
    ap.add_argument("table", help="yade-batch table (TABLE)")
    ap.add_argument("--lines", help="LINES: file lines, yade-batch syntax 3,5-7 (default all)")
    ap.add_argument("--partition", help="PARTITION (default: the cluster's)")
    ap.add_argument("--account", help="ACCOUNT (default: the user's)")
    ap.add_argument("--time", help="TIME: time limit per task (default: from the cost model)")
    ap.add_argument("--cpus", default="1", help="CPUS per task = OpenMP threads (1: bit-reproducible)")
    ap.add_argument("--max-parallel", default=str(MAX_PARALLEL), help="MAX_PARALLEL: array tasks at once")
    ap.add_argument("--dry-run", action="store_true", help="DRY_RUN: print the scripts, submit nothing")
    ap.add_argument("--sbatch", default="sbatch", help="sbatch program")
    a = ap.parse_args(argv)
    try:
        settings = validate(a.time, a.cpus, a.max_parallel, a.partition, a.account)
        camp = C.load(a.table, a.lines)
        submit(camp, settings, a.dry_run, a.sbatch, log=lambda m: print(m, flush=True))
    except C.CampaignError as e:
        print(f"slurm: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
