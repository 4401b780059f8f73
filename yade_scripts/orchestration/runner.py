"""The table runner: every table line is built here, by ``make batch``, ``make paper``,
``make study`` and a SLURM task alike.

Usage::

    python -m yade_scripts.orchestration.runner table TABLE [--jobs 2] [--lines 3,5-7] [--dry-run]
    python -m yade_scripts.orchestration.runner line TABLE LINE      # a SLURM array task (or YADE_BATCH)
    python -m yade_scripts.orchestration.runner prepare TABLE LINE   # the prepared state of LINE
    python -m yade_scripts.orchestration.runner locked PRODUCT -- COMMAND ...  # a stage under PRODUCT's lock
    python -m yade_scripts.batch TABLE                              # the same as ``table`` with JOBS=1

A node (packing, settled, compressed state, or a line's triaxial run; the graph is
:mod:`yade_scripts.orchestration.campaign`'s) is built by :func:`build`: under a lock file
beside the product (:mod:`yade_scripts.orchestration.lock`), so that no two builders ever
write one product, and only if the product does not exist or is out of date (its recorded
input changed: :meth:`~yade_scripts.orchestration.campaign.Node.done`); its ``make`` output goes to a log
beside the product, and a failure leaves a ``.failed`` record there. :func:`run` walks the
graph ``jobs`` builds at a time: a node starts as soon as every node it reads is whole, so
each prepared state is built once and the lines that shear it then run concurrently; a failed
build fails only the lines that need it. At the end — or when the runner is stopped with
Ctrl-C / SIGTERM, after its builds have checkpointed — it prints every line: done (q/p ± its
standard error), plateau not reached, failed (reason, log), stopped or pending.
:func:`run_line` builds one line's chain, as a cluster task does.

One job per core: the stages run with ``OMP_NUM_THREADS=1`` (the Makefile's default), which
keeps every product bit-identical to the serial batch.
"""
from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

from yade_scripts.orchestration import campaign as C
from yade_scripts.orchestration import slurm
from yade_scripts.core.verbosity import verbose
from yade_scripts.orchestration.lock import LockBusy, ProductLock, lock_holder
from yade_scripts.stages import provenance, signals

#: environment variable naming the product whose lock the parent build holds (:func:`locked`)
HELD_ENV = "CAMPAIGN_HELD_LOCK"


#: largest JOBS accepted (a typo like JOBS=200 on a laptop is refused, not obeyed)
MAX_JOBS = 64
#: seconds the main thread waits for a build at a time (it then looks at the stop flag again)
POLL = 0.5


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


def run(camp, jobs=1, make="make", log=print, budget_seconds=None):
    """Build every node of ``camp``, ``jobs`` at a time; return ``({line: (state, text)}, stopped)``.

    Stops starting new builds on SIGINT/SIGTERM (when called from the main thread),
    sends SIGTERM to the running ``make`` process groups (the stages checkpoint and
    leave their ``.part``) and returns the states as they are. After ``budget_seconds``
    (``make study``'s BUDGET) it starts no new build and lets the running ones finish.
    """
    procs = set()
    stop = threading.Event()
    deadline = None if budget_seconds is None else time.monotonic() + budget_seconds
    old = _stop_on_signals(stop, procs, log)
    try:
        _Walk(camp, jobs, lambda node: _build_logged(node, make, log, procs, stop), stop, log,
              deadline, budget_seconds).run()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    return C.states(camp), stop.is_set()


def _stop_on_signals(stop, procs, log):
    """From the main thread, make SIGINT and SIGTERM set ``stop`` and SIGTERM the running builds.

    Returns the handlers replaced (``{signal: handler}``, empty from another thread), to restore.
    """
    def on_signal(signum, _frame):
        first = not stop.is_set()
        stop.set()           # before the message: a print that fails must not keep the builds running
        for p in list(procs):
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        if first:
            log(f"runner: {signal.Signals(signum).name}: stopping the running builds "
                f"(they checkpoint; rerun to finish)")

    old = {}
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            old[s] = signal.signal(s, on_signal)
    return old


def _build_logged(node, make, log, procs, stop):
    """:func:`build` one node of a runner, its outcome logged (done in how long, or why it failed)."""
    t0 = time.monotonic()
    r = build(node, make, wait=True, log=log, procs=procs, stopping=stop)
    what = f"line {node.lines[0]}" if node.kind == "triaxial" else node.kind
    if r == "done":
        log(f"runner: {what} done in {time.monotonic() - t0:.0f} s: {node.product}")
    elif r == "failed":
        rec = C.failure(node) or {}
        log(f"runner: {what} FAILED: {rec.get('reason', '?')} (log {node.log})")
    return r


class _Walk:
    """The walk of :func:`run` over a campaign's graph: a node starts when every node it reads is whole.

    Parameters
    ----------
    camp : yade_scripts.orchestration.campaign.Campaign
    jobs : int
        Builds at a time.
    one : callable
        ``one(node)`` builds a node and returns its outcome (:func:`build`'s).
    stop : threading.Event
        Set: start no new build.
    log : callable
    deadline, budget_seconds : float or None
        ``time.monotonic()`` after which no build starts, and the budget it came from (the message).
    """

    def __init__(self, camp, jobs, one, stop, log, deadline, budget_seconds):
        self.jobs, self.one, self.stop, self.log = jobs, one, stop, log
        self.deadline, self.budget_seconds = deadline, budget_seconds
        self.result = {}                 # product -> skipped | done | failed | busy
        self.todo = list(camp.nodes.values())
        self.running = {}                # future -> node

    def run(self):
        """Walk until every node has been built, failed, or is not to be started."""
        with ThreadPoolExecutor(max_workers=self.jobs) as pool:
            while self.todo or self.running:
                if self.deadline is not None and time.monotonic() > self.deadline and self.todo:
                    self.log(f"runner: budget of {self.budget_seconds / 60:g} min spent; {len(self.todo)} build(s) "
                             f"not started (rerun to continue)")
                    self.todo.clear()
                self._start_ready(pool)
                if self.stop.is_set():
                    self.todo.clear()
                if not self.running:
                    continue
                self._collect()

    def _start_ready(self, pool):
        """Start the nodes whose dependencies are whole (up to ``jobs`` running); fail those whose failed."""
        for node in list(self.todo):
            if self.stop.is_set():
                break
            if len(self.running) >= self.jobs:
                break
            dep = [self.result.get(d.product) for d in node.deps]
            if any(r in ("failed", "busy") for r in dep):
                self.result[node.product] = "failed"
                self._record_failed_dependencies(node)
                self.todo.remove(node)
            elif all(r in ("skipped", "done") for r in dep):
                self.todo.remove(node)
                self.running[pool.submit(self.one, node)] = node

    def _record_failed_dependencies(self, node):
        """A missing ``node`` fails with the reasons of the dependencies that failed (its ``.failed`` record)."""
        bad = [d for d in node.deps if self.result.get(d.product) in ("failed", "busy")]
        if not node.done():
            recs = [C.failure(d) or {} for d in bad]
            why = "; ".join(f"{d.kind} {d.product} failed: {r.get('reason', '?')}"
                            for d, r in zip(bad, recs))
            C.record_failure(node, why, None, log=recs[0].get("log"))

    def _collect(self):
        """Wait up to ``POLL`` seconds for a running build to end and record its outcome.

        The wait is short because a signal taken by a worker thread runs its Python handler only
        once the main thread wakes."""
        fin, _ = wait(list(self.running), timeout=POLL, return_when=FIRST_COMPLETED)
        for f in fin:
            node = self.running.pop(f)
            try:
                self.result[node.product] = f.result()
            except Exception as e:  # noqa: BLE001 - one broken build must not stop the rest
                self.result[node.product] = "failed"
                C.record_failure(node, f"runner error: {e!r}", None)


def estimate_line(camp, jobs):
    """The cost of what is still to run, before it starts: core-hours and wall time at ``jobs``
    builds at a time, from the study's cost model (the estimate of ``make slurm DRY_RUN=1``)."""
    try:
        state_lines, lines = slurm.plan(camp)
        prep, shear, _ = slurm.estimate(camp, state_lines, lines, {"CPUS": 1, "MAX_PARALLEL": jobs})
    except Exception as e:  # an estimate is advice: a missing cost model must not stop the campaign
        return f"no cost estimate ({type(e).__name__}: {e})"
    return ("estimate, " + slurm.summary(prep, shear, 1, jobs, "JOBS").replace("campaign: ", "")
            + " (the cost model of yade_scripts/orchestration/cost_table.csv; `make slurm DRY_RUN=1` itemises it)")


def _reason(log_path, returncode):
    """The line of a build log that says why it failed (the stage's own message if any)."""
    try:
        with open(log_path, errors="replace") as fh:
            lines = [ln.strip() for ln in fh if ln.strip()]
    except OSError:
        return f"exit {returncode}, no log"
    lines = [ln for ln in lines if not ln.startswith(("make", "Using python version", "# "))]
    keys = ("UNSTABLE", "Error", "error", "refused", "PLATEAU NOT REACHED", "Killed", "Interrupted")
    for ln in reversed(lines):
        if any(k in ln for k in keys):
            return ln[:300]
    return (lines[-1][:300] if lines else "") or f"exit {returncode}"


def build(node, make="make", wait=True, log=print, procs=None, stopping=None, redo=False):
    """Build one node if its product is missing (or ``redo``): under its lock, ``make`` logged beside it.

    Parameters
    ----------
    node : Node
    make : str
        The make program.
    wait : bool
        Wait for a lock held by another builder (else report ``"busy"``).
    log : callable
        Progress messages.
    procs : set, optional
        The running ``make`` process is added while it runs (so a runner can stop it).
    stopping : threading.Event, optional
        Set by a runner that stops its builds: a build ending then is ``"stopped"``, not failed.
    redo : bool
        Build it again even if it is finished: its product and what is drawn from it are removed
        first (:func:`_drop_outputs`), under the lock.

    Returns
    -------
    str
        ``"skipped"`` (it existed, of the current input), ``"done"``, ``"busy"``, ``"stopped"`` or ``"failed"``.
    """
    if node.done() and not redo:
        return "skipped"
    missing = [d.product for d in node.deps if not d.done()]
    if missing:
        C.record_failure(node, f"needs {', '.join(missing)}, which is missing or out of date (its build failed?)",
                         None)
        return "failed"
    os.makedirs(os.path.dirname(node.product) or ".", exist_ok=True)
    try:
        with ProductLock(node.product, wait=wait):
            if node.done() and not redo:  # built by whoever held the lock before us, from the current input
                return "skipped"
            if stopping is not None and stopping.is_set():
                return "stopped"
            if redo:
                _drop_outputs(node, log)
            _drop_stale(node, log)
            if os.path.exists(node.failed_record):
                os.remove(node.failed_record)
            cmd = [make, "--no-print-directory"] + node.make_args
            log(f"campaign: {node.kind} {node.product}: {' '.join(cmd)} > {node.log}")
            t0 = time.monotonic()
            rc = _run_make(node, cmd, procs, stopping)
            secs = time.monotonic() - t0
            if rc == 0 and node.done():
                return "done"
            if stopping is not None and stopping.is_set():
                # interrupted on purpose: its checkpoint and .part resume it (make status: stopped)
                C.record_failure(node, C.STOPPED_BY_RUNNER, rc, secs, stopped=True)
                return "stopped"
            why = _reason(node.log, rc) if rc else f"make succeeded but {node.product} is missing"
            C.record_failure(node, why, rc, secs)
            return "failed"
    except LockBusy as e:
        log(f"campaign: {node.product}: {e}")
        return "busy"


def outputs(node):
    """What a build of ``node`` writes: its product and, for a table line, the JSON and the PNG
    ``make triaxial`` makes beside it (the Makefile's ``$(TRIAX).json``, ``$(TRIAX).png``)."""
    return [node.product] + ([node.stem + ".json", node.stem + ".png"] if node.kind == "triaxial" else [])


def _drop_outputs(node, log):
    """Remove every output of ``node`` before it is built again, so that none is left from the
    old run: make redraws the PNG only when it is missing or older than the product, and a
    rebuild that fails would otherwise leave the old PNG beside no product."""
    gone = [p for p in outputs(node) if os.path.exists(p)]
    for p in gone:
        os.remove(p)
    if gone:
        log(f"campaign: {node.kind} {node.product}: built again (--redo); removed {', '.join(gone)}")


def _drop_stale(node, log):
    """Remove ``node``'s product if its input changed since it was built (saying why): the
    ``make`` that rebuilds it is told (``-o``) that its dependencies are whole, so it would
    otherwise take the old product as up to date."""
    why = node.stale()
    if why:
        log(f"campaign: {node.kind} {node.product} is out of date: {why}; rebuilding it")
        os.remove(node.product)


def _run_make(node, cmd, procs, stopping):
    """Run ``cmd`` (a ``make`` of ``node``) in its own session, its output appended to ``node.log``.

    The process is in ``procs`` while it runs; a runner ``stopping`` already gets it SIGTERMed.
    Returns its exit status.
    """
    with open(node.log, "a") as fh:
        fh.write(f"# {time.strftime('%Y-%m-%dT%H:%M:%S')} on {socket.gethostname()}: {' '.join(cmd)}\n")
        fh.flush()
        env = {**os.environ, **node.env, HELD_ENV: os.path.abspath(node.product)}
        p = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env,
                             start_new_session=True)
        if procs is not None:
            procs.add(p)
        if stopping is not None and stopping.is_set():  # stopped while it was starting
            os.killpg(p.pid, signal.SIGTERM)
        try:
            return p.wait()
        finally:
            if procs is not None:
                procs.discard(p)


#: the record of a cluster task's build stopped by SIGTERM (``make status``: stopped)
STOPPED = C.STOPPED


def _task_build(node, make, wait, log, task, redo=False):
    """:func:`build` inside a cluster task; a build stopped by SIGTERM leaves a record saying so."""
    r = build(node, make, wait=wait, log=log, redo=redo, **(task or {}))
    if r == "stopped":
        C.record_failure(node, STOPPED, None, stopped=True)
        return "failed"
    return r


def run_line(camp, ln, make="make", log=print, task=None, redo=False):
    """One table line as a cluster task: its prepared state, then the line.

    A line whose product is finished (and its input's) is not run again: it says so and the
    status is 0; ``redo`` runs it again (its product, JSON and PNG rebuilt; the prepared
    state is kept).

    A missing prepared-state product is built here (waiting for another builder's lock)
    unless its last build failed: then the line fails at once with that reason instead of
    every line of the state rebuilding it (``make slurm`` again retries the state). The
    line's own lock is not waited for: a line being built elsewhere is left to that builder.
    ``task`` (``procs``, ``stopping``: see :func:`build`) lets SIGTERM stop the build.
    """
    line = camp.lines[ln]
    if line.node.done() and not redo:
        _, text = C.line_state(line)
        log(f"campaign: line {ln}: finished ({text}): {line.node.product}; --redo to run it again")
        return 0
    for n in camp.chain(line.state):
        if n.done():
            continue
        rec = C.failure(n)
        if rec and not rec.get("stopped") and not lock_holder(n.product):   # a stopped build resumes
            log(f"campaign: line {ln}: its {n.kind} {n.product} failed: {rec['reason']} (log {rec['log']})")
            C.record_failure(line.node, f"{n.kind} {n.product} failed: {rec['reason']}", None, log=rec["log"])
            return 1
        if _task_build(n, make, True, log, task) == "failed":
            log(f"campaign: line {ln}: {n.kind} failed: {C.failure(n)['reason']} (log {n.log})")
            return 1
    r = _task_build(line.node, make, False, log, task, redo=redo)
    log(f"campaign: line {ln}: {r}: {line.node.product}" + (f" ({C.failure(line.node)['reason']})"
                                                            if r == "failed" else ""))
    return 1 if r == "failed" else 0


def prepare(camp, ln, make="make", log=print, task=None):
    """Build the prepared state of line ``ln``; exit status 0 if it exists afterwards."""
    for n in camp.chain(camp.lines[ln].state):
        if _task_build(n, make, True, log, task) == "failed":
            log(f"campaign: line {ln}: {n.kind} failed: {C.failure(n)['reason']} (log {n.log})")
            return 1
    return 0


def _stoppable():
    """``task`` for :func:`run_line` / :func:`prepare`: SIGTERM stops the running make group."""
    task = {"procs": set(), "stopping": threading.Event()}

    def on_term(signum, _frame):
        task["stopping"].set()
        for p in list(task["procs"]):
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    signal.signal(signal.SIGTERM, on_term)
    return task


def locked(product, cmd, log=None):
    """Run ``cmd`` (a stage writing ``product``) under ``product``'s lock; its exit status.

    The Makefile's stage recipes run through this (``python -m yade_scripts.orchestration.runner locked
    $@ -- ...``), so a ``make triaxial`` typed by hand and a campaign never build one product
    at once: the second waits, saying for whom. make runs a recipe only for a product it found
    missing or out of date, so ``cmd`` runs unless the product was built *while this one
    waited* (by the runner that held the lock) and is of the current input
    (:func:`yade_scripts.stages.provenance.stale`); a product that was there before the wait is
    rebuilt, and the message says why. A :func:`build` holds the lock itself and names the
    product in ``$CAMPAIGN_HELD_LOCK`` for the ``make`` it starts; then ``cmd`` runs directly.
    ``cmd`` itself always runs with ``$CAMPAIGN_HELD_LOCK`` naming ``product``: whoever checks
    the lock below it knows that its parent holds it. A stage killed by a signal gives 128 + its
    number (make's convention), and a lock that cannot be written an error naming ``RUNS``.
    """
    if os.environ.get(HELD_ENV) == os.path.abspath(product):
        return _status(subprocess.call(cmd))
    lock = ProductLock(product, wait=True, **({"log": log} if log else {}))
    before = _fingerprint(product)
    try:
        lock.acquire()
    except OSError as e:
        root = os.environ.get("RUNS") or "runs"
        print(f"runner: cannot write the lock of {product} ({e.strerror or e}): RUNS={root}, the output root of "
              f"every run product, must be a folder you can write (give RUNS=<a writable folder>)",
              file=sys.stderr, flush=True)
        return 2
    try:
        if not _rebuild(product, before):
            return 0
        # Ctrl-C or a runner stopping its builds signals the whole process group: the stage gets
        # it and checkpoints, and we hold the lock until it has exited
        with signals.noted(signals.SIGNALS) as got:
            child = subprocess.Popen(cmd, env={**os.environ, HELD_ENV: os.path.abspath(product)})
            signals.forward(got, child.pid)     # one that came before the stage's exec missed it
            return _stopped_early(product, child.wait())
    finally:
        lock.release()


def _fingerprint(product):
    """``(inode, size, mtime)`` of ``product``, or None if there is none (what changed while waiting)."""
    try:
        st = os.stat(product)
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_size, st.st_mtime_ns


def _rebuild(product, before):
    """Whether :func:`locked` must build ``product`` now that it holds the lock, the reason said."""
    if _fingerprint(product) is None:
        return True
    why = provenance.stale(product)
    if _fingerprint(product) != before:
        if why is None:
            print(f"campaign: {product} was built by another runner while this one waited, from the current "
                  f"input; kept", file=sys.stderr, flush=True)
            return False
        print(f"campaign: {product} was built by another runner while this one waited, but {why}; rebuilding it",
              file=sys.stderr, flush=True)
        return True
    if not (why and rebuilt_by_this_make(provenance.input_of(product))) or verbose():
        print(f"campaign: {product} is out of date ({why or 'make found a prerequisite newer than it'}); rebuilding it",
              file=sys.stderr, flush=True)
    return True


#: environment variable with the time [s since the epoch] the top-level make started (the Makefile exports it)
MAKE_STARTED_ENV = "LAB_MAKE_STARTED"


def rebuilt_by_this_make(path):
    """Whether ``path`` was written since the running make started (``$LAB_MAKE_STARTED``): a
    product rebuilt because of it follows from that rebuild, which said why (one line for a chain
    of settle, compress, triaxial rebuilt after a code change, not one per product)."""
    try:
        return path is not None and os.path.getmtime(path) >= float(os.environ[MAKE_STARTED_ENV])
    except (KeyError, ValueError, OSError):
        return False


def _stopped_early(product, rc):
    """A stage killed by SIGINT or SIGTERM before it could handle them (while Python and its
    modules start: the stages handle both from then on) stopped cleanly too: status 130, said."""
    if rc in (-signal.SIGINT, -signal.SIGTERM):
        print(f"campaign: {product}: interrupted ({signal.Signals(-rc).name}) while its stage started, before "
              f"any work; rerun to start it", file=sys.stderr, flush=True)
        return 130
    return _status(rc)


def _status(rc):
    """A child's exit status as a shell gives it: 128 + the signal that killed it (not Python's −n)."""
    return 128 - rc if rc < 0 else rc


def print_plan(camp, make="make"):
    """Print every node: exists, or the ``make`` command that would build it."""
    for n in camp.nodes.values():
        print(f"{'exists' if n.done() else 'build '}  {n.kind:<10} {n.product}"
              + ("" if n.done() else f"\n          {make} {' '.join(n.make_args)}"))


def run_table(table, jobs="1", lines=None, dry_run=False, make="make"):
    """Build a table's lines, ``jobs`` at a time; the exit status (0 all done, 1 a failure,
    2 a bad table or JOBS, 130 stopped)."""
    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")
    try:
        jobs = validate_jobs(jobs)
        camp = C.load(table, lines)
        C.check_root()
    except C.CampaignError as e:
        print(f"runner: {e}", file=sys.stderr)
        print("runner: nothing was run", file=sys.stderr)
        return 2
    print(f"runner: {table}: {len(camp.lines)} line(s), {len(camp.states)} prepared state(s), "
          f"JOBS={jobs}", flush=True)
    print(f"runner: {estimate_line(camp, jobs)}", flush=True)
    if dry_run or make_dry_run():
        print_plan(camp, make)
        return 0
    sts, stopped = run(camp, jobs, make, log=lambda m: print(m, flush=True))
    print(C.format_states(camp, sts), flush=True)
    if stopped:
        return 130
    return 0 if all(st in ("done", "plateau not reached") for st, _ in sts.values()) else 1


def run_one(what, table=None, line=None, make="make", redo=False):
    """A line (``what = "line"``) or its prepared state (``"prepare"``) as a task; ``table`` and
    ``line`` default to ``YADE_BATCH=table:line``. ``redo``: a finished line runs again (:func:`run_line`)."""
    try:
        if table is None:
            table, line = C.line_from_env()
        # the stages refuse YADE_BATCH (a line runs here): it stops here
        os.environ.pop("YADE_BATCH", None)
        if line is None:
            raise C.CampaignError(f"{what}: a table LINE is needed")
        camp = C.load(table, str(line), lines_var="YADE_BATCH")
        C.check_root()
    except C.CampaignError as e:
        print(f"runner: {e}", file=sys.stderr)
        return 2
    if what == "prepare":
        return prepare(camp, line, make, log=lambda m: print(m, flush=True), task=_stoppable())
    return run_line(camp, line, make, log=lambda m: print(m, flush=True), task=_stoppable(), redo=redo)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["locked"]:
        if len(argv) < 4 or argv[2] != "--":
            print("usage: python -m yade_scripts.orchestration.runner locked PRODUCT -- COMMAND ...", file=sys.stderr)
            return 2
        return locked(argv[1], argv[3:])
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.orchestration.runner",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("table", "line", "prepare"))
    ap.add_argument("table", nargs="?", help="yade-batch table (TABLE); line, prepare: default from YADE_BATCH")
    ap.add_argument("line", nargs="?", type=int, help="file line of the table (line, prepare)")
    ap.add_argument("--jobs", default="1", help="JOBS: builds at a time (1 .. %d)" % MAX_JOBS)
    ap.add_argument("--lines", help="LINES: file lines, yade-batch syntax 3,5-7 (default all)")
    ap.add_argument("--dry-run", action="store_true", help="print the builds without running them")
    ap.add_argument("--make", default=os.environ.get("MAKE", "make"), help="make program")
    ap.add_argument("--redo", action="store_true", help="line: run a finished line again (its product, JSON, PNG)")
    a = ap.parse_args(argv)
    if a.what == "table":
        if not a.table:
            ap.error("TABLE is required")
        return run_table(a.table, a.jobs, a.lines, a.dry_run, a.make)
    return run_one(a.what, a.table, a.line, a.make, redo=a.redo)


if __name__ == "__main__":
    sys.exit(main())
