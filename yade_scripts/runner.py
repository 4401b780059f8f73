"""Run a campaign on this machine, JOBS builds at a time.

Usage::

    python -m yade_scripts.runner TABLE [--jobs 2] [--lines 3,5-7] [--dry-run]
    make batch TABLE=yade_scripts/tables/fig8.table JOBS=2
    python -m yade_scripts.batch TABLE          # the same with JOBS=1

The table's dependency graph (:mod:`yade_scripts.campaign`) is walked in order: a node
(packing, settled, compressed state, or a line's triaxial run) starts as soon as every node
it reads is whole, so each prepared state is built once and the lines that shear it then
run concurrently. Every build goes through :func:`yade_scripts.campaign.build` (a lock
beside the product, ``make`` logged beside it, finished products skipped). A failed build
fails only the lines that need it. At the end — or when the runner is stopped with
Ctrl-C / SIGTERM, after its builds have checkpointed — it prints every line: done
(q/p ± its standard error), plateau not reached, failed (reason, log) or pending.

One job per core: the stages run with ``OMP_NUM_THREADS=1`` (the Makefile's default), which
keeps every product bit-identical to the serial batch.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

from . import campaign as C

#: largest JOBS accepted (a typo like JOBS=200 on a laptop is refused, not obeyed)
MAX_JOBS = 64


def make_dry_run(makeflags=None):
    """True under ``make -n``: the recipe runs (it calls $(MAKE)) but must only print."""
    flags = os.environ.get("MAKEFLAGS", "") if makeflags is None else makeflags
    first = flags.split()[0] if flags.split() else ""
    # GNU make puts the single-letter flags first ("n", "-n", "ns -j2 ..."), without '='
    return "=" not in first and not first.startswith("--") and "n" in first.lstrip("-")


def validate_jobs(jobs):
    """``JOBS`` as an int in 1 .. :data:`MAX_JOBS`; :class:`CampaignError` naming JOBS otherwise."""
    try:
        j = int(str(jobs))
    except ValueError:
        j = None
    if j is None or not 1 <= j <= MAX_JOBS:
        raise C.CampaignError(f"JOBS={jobs!r}: must be an integer from 1 to {MAX_JOBS} "
                              f"(builds run at a time; this machine has {os.cpu_count()} CPUs)")
    return j


def run(camp, jobs=1, make="make", log=print):
    """Build every node of ``camp``, ``jobs`` at a time; return ``{line: (state, text)}``.

    Stops starting new builds on SIGINT/SIGTERM (when called from the main thread),
    sends SIGTERM to the running ``make`` process groups (the stages checkpoint and
    leave their ``.part``) and returns the states as they are.
    """
    result = {}                     # product -> skipped | done | failed | busy
    procs = set()
    stop = threading.Event()

    def on_signal(signum, _frame):
        if not stop.is_set():
            log(f"runner: {signal.Signals(signum).name}: stopping the running builds "
                f"(they checkpoint; rerun to finish)")
        stop.set()
        for p in list(procs):
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass

    old = {}
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            old[s] = signal.signal(s, on_signal)

    def one(node):
        t0 = time.monotonic()
        r = C.build(node, make, wait=True, log=log, procs=procs, stopping=stop)
        what = f"line {node.lines[0]}" if node.kind == "triaxial" else node.kind
        if r == "done":
            log(f"runner: {what} done in {time.monotonic() - t0:.0f} s: {node.product}")
        elif r == "failed":
            rec = C.failure(node) or {}
            log(f"runner: {what} FAILED: {rec.get('reason', '?')} (log {node.log})")
        return r

    todo = list(camp.nodes.values())
    running = {}
    try:
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            while todo or running:
                for node in list(todo):
                    if stop.is_set():
                        break
                    if len(running) >= jobs:
                        break
                    dep = [result.get(d.product) for d in node.deps]
                    if any(r in ("failed", "busy") for r in dep):
                        result[node.product] = "failed"
                        bad = [d for d in node.deps if result.get(d.product) in ("failed", "busy")]
                        if not node.done():
                            recs = [C.failure(d) or {} for d in bad]
                            why = "; ".join(f"{d.kind} {d.product} failed: {r.get('reason', '?')}"
                                            for d, r in zip(bad, recs))
                            C.record_failure(node, why, None, log=recs[0].get("log"))
                        todo.remove(node)
                    elif all(r in ("skipped", "done") for r in dep):
                        todo.remove(node)
                        running[pool.submit(one, node)] = node
                if stop.is_set():
                    todo.clear()
                if not running:
                    continue
                fin, _ = wait(list(running), return_when=FIRST_COMPLETED)
                for f in fin:
                    node = running.pop(f)
                    try:
                        result[node.product] = f.result()
                    except Exception as e:  # noqa: BLE001 - one broken build must not stop the rest
                        result[node.product] = "failed"
                        C.record_failure(node, f"runner error: {e!r}", None)
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    return C.states(camp), stop.is_set()


def estimate_line(camp, jobs):
    """The cost of what is still to run, before it starts: core-hours and wall time at ``jobs``
    builds at a time, from the study's cost model (the estimate of ``make slurm DRY_RUN=1``)."""
    from . import slurm
    try:
        state_lines, lines = slurm.plan(camp)
        prep, shear, _ = slurm.estimate(camp, state_lines, lines, {"CPUS": 1, "MAX_PARALLEL": jobs})
    except Exception as e:  # an estimate is advice: a missing cost model must not stop the campaign
        return f"no cost estimate ({type(e).__name__}: {e})"
    return ("estimate, " + slurm.summary(prep, shear, 1, jobs, "JOBS").replace("campaign: ", "")
            + " (cost model of docs/study.md; `make slurm DRY_RUN=1` itemises it)")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.runner", description=__doc__.splitlines()[0])
    ap.add_argument("table", help="yade-batch table (TABLE)")
    ap.add_argument("--jobs", default="1", help="JOBS: builds at a time (1 .. %d)" % MAX_JOBS)
    ap.add_argument("--lines", help="LINES: file lines, yade-batch syntax 3,5-7 (default all)")
    ap.add_argument("--dry-run", action="store_true", help="print the builds without running them")
    ap.add_argument("--make", default=os.environ.get("MAKE", "make"), help="make program")
    a = ap.parse_args(argv)
    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
    try:
        jobs = validate_jobs(a.jobs)
        camp = C.load(a.table, a.lines)
    except C.CampaignError as e:
        print(f"runner: {e}", file=sys.stderr)
        print("runner: nothing was run", file=sys.stderr)
        return 2
    if a.dry_run or make_dry_run():
        for n in camp.nodes.values():
            print(f"{'exists' if n.done() else 'build '}  {n.kind:<10} {n.product}"
                  + ("" if n.done() else f"\n          {a.make} {' '.join(n.make_args)}"))
        return 0
    print(f"runner: {a.table}: {len(camp.lines)} line(s), {len(camp.states)} prepared state(s), "
          f"JOBS={jobs}", flush=True)
    print(f"runner: {estimate_line(camp, jobs)}", flush=True)
    sts, stopped = run(camp, jobs, a.make, log=lambda m: print(m, flush=True))
    print(C.format_states(camp, sts), flush=True)
    if stopped:
        return 130
    return 0 if all(st in ("done", "plateau not reached") for st, _ in sts.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
