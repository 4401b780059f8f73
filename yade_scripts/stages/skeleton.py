"""The stage skeleton: input product → resume → phases → progress → summary → product.

Every YADE stage (settle, compress, triaxial) is a :class:`Stage`: a short description of
its phases on this skeleton. The skeleton owns what they share:

* **identity and resume** — a stage's checkpoint records the identity of its inputs (the
  SHA-256 of the input scene, the configuration, the code version); an interrupted stage
  resumes only from a checkpoint of the same identity, else it says what changed and
  starts fresh. A resumed product says so (``/summary`` ``resumed_at_steps``), and so does
  every product built on it (``/summary`` ``upstream_resumed``,
  :mod:`yade_scripts.stages.provenance`).
* **the loop** (:class:`Runner`) — ``O.run(n, True)`` costs up to 40 ms per call in YADE
  2023.02a (its wait polls every 40 ms), so no phase runs in short chunks: the simulation
  runs in YADE's thread (``O.run()``) and one :class:`PyRunner` calls :func:`hook` every
  ``every`` steps, before the integrator (forces of this step are in ``O.forces``,
  positions not yet moved); a PyRunner costs ~0.1 ms, < 1 % at ``every = 10`` on a
  2000-sphere scene. A tick that stops its phase runs inside a step, which then finishes.
* **errors** — an exception inside a PyRunner only prints in YADE and stops the loop;
  :func:`hook` keeps it and the main thread re-raises it after the loop has stopped.
* **stopping at a step boundary** — never ``O.pause()``, which lets the step in progress run on
  after ``O.running`` turned False (:mod:`yade_scripts.stages.stepstop`).
* **progress** — ``O.stopAtIter`` is kept at the estimated final step, so that yade-batch,
  which shows ``iter / stopAtIter``, shows the stage's percentage; the loop restarts if the
  estimate was short. A progress line goes to stderr every ``progress_seconds``.
* **checkpoints** — written by the main thread while the loop is paused at a step
  boundary (``O.save`` to a temporary name, then ``os.replace``), after a flush of the
  product, so the ``.part`` holds every record up to the checkpoint's step. SIGINT and
  SIGTERM, whenever they arrive in the stage's life, checkpoint first, then stop with exit
  status 130 (:mod:`yade_scripts.stages.signals`).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass

# OpenMP threads that spin-wait on a shared ~1-core machine slow YADE down ~40× (measured:
# 60 instead of 2400 steps/s for 300 spheres); the Makefile sets these, direct runs too
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from postprocess.contract.atomic import DiskSpaceError, check_free_space  # noqa: E402
from postprocess.contract.h5md import FileBusyError  # noqa: E402
from postprocess.contract.writer import RunWriter, WriteError  # noqa: E402
from yade_scripts.core.errors import ParameterError  # noqa: E402
from yade_scripts.core.verbosity import verbose  # noqa: E402
from yade_scripts.core.yadeenv import import_yade  # noqa: E402
from yade_scripts.stages import signals  # noqa: E402
# re-exported: the stages import them from here
from yade_scripts.stages.provenance import (CARRIED_PARAMETERS, WHAT_CHANGED, code_version,  # noqa: E402,F401
                                            file_sha256, input_file_entry, input_parameters, upstream_resumed)
from yade_scripts.stages.signals import Interrupted  # noqa: E402
from yade_scripts.stages.stepstop import halt, stop_after_this_step  # noqa: E402

#: the phase the PyRunner hook calls (one stage runs at a time in a process)
_ACTIVE = None
#: callables run once at the next tick (a resumed controller's catch-up: boundary.Walls.after_resume)
_AT_FIRST_TICK = []
HOOK_LABEL = "lab_hook"
HOOK_COMMAND = "import yade_scripts.stages.skeleton as _lab_stage; _lab_stage.hook()"
#: ``O.tags`` keys of the skeleton (saved with every checkpoint)
TAG_PHASE, TAG_META, TAG_REASONS, TAG_IDENTITY = "lab_phase", "lab_meta", "lab_reasons", "lab_identity"
#: configuration fields that name outputs, not what is computed (not part of the identity)
OUTPUTS = ("out", "summary_json", "confined_checkpoint")


class Instability(RuntimeError):
    """The simulation diverged (energy, unbalanced force, pressure or time step); the
    message carries the numbers."""


@dataclass(frozen=True)
class RunControl:
    """How a stage runs, not what it computes (never part of its identity).

    Attributes
    ----------
    checkpoint_seconds : float
        Wall time between two checkpoints [s].
    progress_seconds : float
        Wall time between two progress lines on stderr [s].
    quiet : bool
        No progress lines or messages.
    report : bool
        Print the stage's result (:meth:`Stage.report`) at its end. ``make triaxial`` turns it
        off: it prints the product's result block itself (``postprocess/figures/fig_run.py --print``),
        also when the product was already there, and the same numbers twice are noise.
    """

    checkpoint_seconds: float = 180.0
    progress_seconds: float = 10.0
    quiet: bool = False
    report: bool = True


def hook():
    """Called by the stage's PyRunner in YADE's thread: run the active phase's tick."""
    ph = _ACTIVE
    if ph is None or ph.error is not None or ph.stop_reason is not None:
        return
    while _AT_FIRST_TICK:
        _AT_FIRST_TICK.pop(0)()
    t0 = time.perf_counter()
    try:
        ph.tick()
    except BaseException as e:  # noqa: BLE001 - must reach the main thread
        ph.error = e
        stop_after_this_step(ph.O)
    finally:
        ph.hook_seconds += time.perf_counter() - t0   # our Python cost, for the benchmark


class Phase:
    """One phase of a stage. Subclasses implement :meth:`tick` and :meth:`progress`.

    Attributes
    ----------
    name : str
        Stored in ``O.tags['lab_phase']`` so a resumed stage knows where it was.
    every : int
        Steps between two ticks.
    stop_reason : str or None
        Set by ``tick`` (through :meth:`stop`) to end the phase.
    """

    name = "phase"

    def __init__(self, O, every=10):
        self.O = O
        self.every = int(every)
        self.stop_reason = None
        self.error = None
        self.want_checkpoint = False
        self.runner = None
        self.hook_seconds = 0.0

    def tick(self):
        raise NotImplementedError

    def progress(self):
        """Fraction of the phase done, in [0, 1] (for ``O.stopAtIter`` and the report)."""
        return 0.0

    def status(self):
        """Short text for the progress line."""
        return ""

    def stop(self, reason):
        self.stop_reason = reason
        stop_after_this_step(self.O)


class StagePhase(Phase):
    """A phase of a stage object: ``self.st`` is the stage (its scene, walls, records, ``meta``),
    ``self.cfg`` its configuration, and a tick comes every ``cfg.<every_from>`` steps."""

    every_from = "tick_every"

    def __init__(self, stage):
        super().__init__(stage.O, every=getattr(stage.cfg, self.every_from))
        self.st, self.cfg = stage, stage.cfg


class Runner:
    """Run the phases of one stage with checkpoints and a progress line.

    Parameters
    ----------
    O : yade.Omega
    stage : str
        Name in the progress line ("compress", "triaxial").
    checkpoint : str
        Checkpoint path (``<product>.ckpt.yade.gz``).
    writer : postprocess.contract.writer.RunWriter
        Flushed before each checkpoint.
    control : RunControl
    before_save : callable, optional
        Called before each checkpoint (stores the stage's bookkeeping in ``O.tags``).
    """

    def __init__(self, O, stage, checkpoint, writer, control, before_save=None):
        self.O = O
        self.stage = stage
        self.checkpoint_path = checkpoint
        self.writer = writer
        self.control = control
        self.before_save = before_save
        self.last_checkpoint = self.last_progress = self.wall_start = time.time()
        self.halted = False   # the main thread is stopping the loop (halt): ticks keep O.stopAtIter

    def save_checkpoint(self, phase_name=None):
        """Flush the product and save the scene atomically (loop must be paused)."""
        if self.before_save is not None:
            self.before_save()
        self.writer.flush()
        if phase_name is not None:
            self.O.tags[TAG_PHASE] = phase_name
        save_atomic(self.O, self.checkpoint_path)
        self.last_checkpoint = time.time()

    def run(self, phase):
        """Run ``phase`` until its ``stop_reason`` is set; re-raise its errors.

        Returns
        -------
        str
            The phase's stop reason.
        """
        global _ACTIVE
        O = self.O
        phase.runner = self
        install_hook(O, phase.every)
        O.tags[TAG_PHASE] = phase.name
        _ACTIVE = phase
        self.phase_start_iter, self.phase_start_wall = O.iter, time.time()
        try:
            with signals.in_loop():
                return self._loop(phase)
        except Interrupted as e:
            self.halted = True
            halt(O)
            self.save_checkpoint(phase.name)
            self.say_interrupted(e)
            raise signals.reported(e)
        finally:
            _ACTIVE = None

    def say_interrupted(self, why, where=""):
        """The message of a stop by a signal at a checkpoint: where, and how to go on."""
        if not self.control.quiet:
            print(f"[{self.stage}] interrupted ({why}) at step {self.O.iter}{where}: checkpoint "
                  f"{self.checkpoint_path}; rerun to resume", file=sys.stderr, flush=True)

    def _loop(self, phase):
        O = self.O
        while True:
            self.halted = False
            self._set_stop_at(phase)
            O.run()
            while O.running:
                time.sleep(0.02)
            if phase.error is not None:
                raise phase.error
            if phase.stop_reason is not None:
                return phase.stop_reason
            if phase.want_checkpoint:
                phase.want_checkpoint = False
                self.save_checkpoint(phase.name)

    def _set_stop_at(self, phase):
        if self.halted or phase.stop_reason is not None or phase.error is not None or phase.want_checkpoint:
            return   # a stop at the end of this step is pending: keep its O.stopAtIter
        O = self.O
        done = max(1e-3, min(1.0, phase.progress()))
        ran = max(0, O.iter - self.phase_start_iter)
        est = self.phase_start_iter + (ran / done if ran > 0 else 1000 * phase.every)
        O.stopAtIter = int(max(est, O.iter + 20 * phase.every))

    def maybe(self, phase):
        """Periodic duties of a tick: progress line, stopAtIter, checkpoint request."""
        now = time.time()
        if now - self.last_progress >= self.control.progress_seconds:
            self.last_progress = now
            self._set_stop_at(phase)
            if not self.control.quiet:
                print(self.progress_line(phase), file=sys.stderr, flush=True)
        if now - self.last_checkpoint >= self.control.checkpoint_seconds:
            phase.want_checkpoint = True
            stop_after_this_step(self.O)

    def progress_line(self, phase):
        O = self.O
        frac = max(0.0, min(1.0, phase.progress()))
        ran = O.iter - self.phase_start_iter
        wall = time.time() - self.phase_start_wall
        rate = ran / wall if wall > 0 else float("nan")
        left = (wall / frac - wall) if frac > 1e-6 else float("nan")
        return (f"[{self.stage}:{phase.name}] {100 * frac:5.1f}% step {O.iter} {phase.status()} "
                f"{rate:.0f} steps/s, ~{_fmt_time(left)} left")


class Stage:
    """The skeleton every stage follows; subclasses describe their phases.

    A subclass sets :attr:`kind` (the product kind of :mod:`postprocess.contract.schema`) and
    :attr:`phases`, and implements

    * :meth:`load` — fresh start: build or load the scene, set its engines; return the
      product's ``/parameters`` (the skeleton adds the identity);
    * :meth:`attach` — after a fresh start or a resume: find the scene's handles (optional);
    * :meth:`begin` — fresh start, after :meth:`attach`: static data, first records (optional);
    * :meth:`phase` — the :class:`Phase` called ``name``;
    * :meth:`between` — what happens after a phase ends (optional);
    * :meth:`summary` — the final records and the ``/summary`` of the product;
    * :meth:`report` — the line printed at the end (optional).

    Its bookkeeping lives in :attr:`meta` (JSON-able; saved in ``O.tags`` with every
    checkpoint, so a resumed stage continues with it).

    Parameters
    ----------
    cfg : dataclass
        The stage's frozen configuration; ``cfg.out`` is the product path.
    control : RunControl
    """

    kind = ""
    phases = ()

    def __init__(self, cfg, control=RunControl()):
        self.cfg = cfg
        self.control = control
        self.out = cfg.out
        self.ckpt = cfg.out + ".ckpt.yade.gz"
        self.meta = {}
        self.writer = None
        self.O = None

    # -- to be described by each stage ----------------------------------------------------------
    def input_path(self):
        """The file whose content identifies this stage's input (a scene or a product)."""
        raise NotImplementedError

    def load(self, O):
        raise NotImplementedError

    def begin(self, O):
        """Fresh start, after :meth:`attach`: static data and the first records."""

    def attach(self, O, resumed):
        """After a fresh start or a resume: find the scene's handles."""

    def phase(self, name):
        raise NotImplementedError

    def between(self, name, reason):
        pass

    def summary(self, reasons):
        raise NotImplementedError

    def report(self, summary):
        return f"[{self.kind}] {self.out}"

    def log(self, text):
        if not self.control.quiet:
            print(f"[{self.kind}] {text}", file=sys.stderr, flush=True)

    def detail(self, text):
        """A diagnostic line: printed with ``VERBOSE=1`` only (:mod:`yade_scripts.core.verbosity`)."""
        if verbose():
            self.log(text)

    # -- identity -------------------------------------------------------------------------------
    def identity(self):
        """What this stage's result depends on: the input's content, the configuration and
        the code (``/parameters``: ``input_sha256``, ``config_sha256``, ``code_version``)."""
        cfg = {k: v for k, v in asdict(self.cfg).items() if k not in OUTPUTS}
        return {"input_sha256": file_sha256(self.input_path()),
                "config_sha256": hashlib.sha256(json.dumps(cfg, sort_keys=True, default=str).encode()).hexdigest(),
                "code_version": code_version()}

    # -- the skeleton ---------------------------------------------------------------------------
    def run(self):
        """Run the stage to its product; return the ``/summary`` written.

        SIGINT and SIGTERM stop it cleanly wherever they arrive (:mod:`yade_scripts.stages.signals`):
        :class:`Interrupted` after a checkpoint, if one can be written.
        """
        with signals.whole_life():
            return self._run()

    def _run(self):
        if signals.pending():
            raise Interrupted(signals.pending())   # nothing done yet: nothing to resume
        O = self.O = import_yade().O
        wall0 = time.time()
        ident = self.identity()
        resumed = self._resume(O, ident)
        if not resumed:
            self._fresh(O, ident)
        self.attach(O, resumed)
        if not resumed:
            self.begin(O)
        runner = self.runner = Runner(O, self.kind, self.ckpt, self.writer, self.control,
                                      before_save=lambda: tag_json(O, TAG_META, self.meta))
        reasons = tag_json(O, TAG_REASONS) or {}
        current = O.tags[TAG_PHASE]
        todo = list(self.phases[self.phases.index(current):]) if current in self.phases else []
        for k, name in enumerate(todo):
            self._stop_if_signalled(runner, name)
            reasons[name] = runner.run(self.phase(name))
            tag_json(O, TAG_REASONS, reasons)
            self.detail(f"{name}: {reasons[name]}")
            self.between(name, reasons[name])
            if k + 1 < len(todo):
                runner.save_checkpoint(todo[k + 1])
        self._stop_if_signalled(runner, None)
        summary = self.summary(reasons)
        summary["resumed_at_steps"] = list(self.meta.get("resumed_at_steps", []))
        summary["upstream_resumed"] = upstream_resumed(self.input_path())
        summary["wall_seconds_last_run"] = time.time() - wall0
        self.writer.summary(**{k: v for k, v in summary.items() if v is not None})
        self.finish(summary)
        if signals.pending():
            self.log(f"{signals.pending()} arrived while the product was being finished; it is whole: {self.out}")
        if self.control.report:
            self.log(self.report(summary))
        return summary

    def _stop_if_signalled(self, runner, name):
        """At a safe point, a signal that arrived outside a phase's loop stops the stage: before
        phase ``name`` after a checkpoint there; before the summary (``name`` None) at the last one."""
        why = signals.pending()
        if why is None:
            return
        if name is not None:
            runner.save_checkpoint(name)
            runner.say_interrupted(why, f" before its phase {name}")
        elif os.path.exists(self.ckpt):
            self.log(f"interrupted ({why}) at step {self.O.iter}, after its last phase: rerun to resume from its "
                     f"last checkpoint {self.ckpt}")
        else:
            self.log(f"interrupted ({why}) at step {self.O.iter}, before its first checkpoint; rerun to start over")
        raise signals.reported(Interrupted(why))

    def finish(self, summary):
        """Rename the product to its final name and drop the resume checkpoint."""
        self.writer.finish()
        if os.path.exists(self.ckpt):
            os.remove(self.ckpt)

    def _fresh(self, O, ident):
        prm = self.load(O)
        prm.update(ident, input_file=input_file_entry(self.input_path(), self.out))
        self.meta.setdefault("iter0", int(O.iter))
        self.writer = RunWriter(self.out, kind=self.kind, parameters=prm, n_particles=prm.get("n_particles"))
        tag_json(O, TAG_IDENTITY, ident)
        tag_json(O, TAG_REASONS, {})
        O.tags[TAG_PHASE] = self.phases[0] if self.phases else "done"

    def _resume(self, O, ident):
        """Reload an interrupted run of the same identity; True if resumed.

        Anything else — a checkpoint of another input, configuration or code, an unreadable
        checkpoint or ``.part`` — is said and removed, and the stage starts fresh.
        """
        if not (os.path.exists(self.ckpt) and os.path.exists(self.out + ".part")):
            return False
        try:
            O.load(self.ckpt)
            old = tag_json(O, TAG_IDENTITY) or {}
        except Exception as e:  # noqa: BLE001 - any unreadable checkpoint is a fresh start
            return self._discard(O, f"its checkpoint cannot be read ({e})")
        changed = [WHAT_CHANGED[k] for k in ident if old.get(k) != ident[k]]
        if changed:
            return self._discard(O, f"{' and '.join(changed)} since it was interrupted")
        try:
            self.writer = RunWriter(self.out, kind=self.kind, resume=True)
            self.writer.truncate(O.iter)
        except Exception as e:  # noqa: BLE001 - a .part a crash left unreadable
            return self._discard(O, f"its partial product {self.out}.part cannot be reopened ({e})")
        self.meta = tag_json(O, TAG_META) or {}
        self.meta.setdefault("resumed_at_steps", []).append(int(O.iter))
        self.log(f"resuming from {self.ckpt} at step {O.iter} (phase {O.tags[TAG_PHASE]})")
        return True

    def _discard(self, O, why):
        self.log(f"not resuming the interrupted run of {self.out}: {why}; starting fresh")
        for p in (self.ckpt, self.out + ".part"):
            if os.path.exists(p):
                os.remove(p)
        O.reset()
        return False


# ------------------------------------------------------------------------------------------
# small shared tools
# ------------------------------------------------------------------------------------------
def _fmt_time(s):
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    return f"{s // 3600}h{(s % 3600) // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


def install_hook(O, every):
    """Put the stage's PyRunner (calling :func:`hook` every ``every`` steps) before the integrator,
    or re-arm the one a loaded checkpoint has."""
    PyRunner = import_yade().PyRunner    # the caller has the scene: YADE is imported already
    for e in O.engines:
        if getattr(e, "label", "") == HOOK_LABEL:
            e.iterPeriod = int(every)
            e.dead = False
            return e
    eng = list(O.engines)
    # before NewtonIntegrator: forces of this step are in O.forces, positions not yet moved
    k = next((n for n, e in enumerate(eng) if e.__class__.__name__ == "NewtonIntegrator"), len(eng))
    pr = PyRunner(command=HOOK_COMMAND, iterPeriod=int(every), label=HOOK_LABEL)
    eng.insert(k, pr)
    O.engines = eng
    return pr


def at_first_tick(fn):
    """Run ``fn()`` once, at the next tick of the running phase (nothing if ``fn`` is None)."""
    if fn is not None:
        _AT_FIRST_TICK.append(fn)


def insert_before_integrator(O, engine):
    """Put ``engine`` just before the NewtonIntegrator."""
    eng = list(O.engines)
    k = next(n for n, e in enumerate(eng) if e.__class__.__name__ == "NewtonIntegrator")
    eng.insert(k, engine)
    O.engines = eng


#: size of a checkpoint per body when there is none yet to go by [bytes] (0.67 kB measured at N = 200)
CHECKPOINT_BYTES_PER_BODY = 1000


def save_atomic(O, path):
    """``O.save`` to a temporary file next to ``path`` and rename it (never a half checkpoint).

    The free space is checked first (:func:`postprocess.contract.atomic.check_free_space`, the previous
    checkpoint's size or :data:`CHECKPOINT_BYTES_PER_BODY` per body): YADE's ``O.save`` on a
    full disk retries its write forever instead of failing.
    """
    if not path.endswith(".yade.gz"):
        raise ValueError(f"checkpoint {path!r} must end in .yade.gz (YADE picks the format from it)")
    tmp = path[: -len(".yade.gz")] + f".tmp{os.getpid()}.yade.gz"
    need = os.path.getsize(path) if os.path.exists(path) else CHECKPOINT_BYTES_PER_BODY * len(O.bodies)
    check_free_space(tmp, need)
    try:
        O.save(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def tag_json(O, key, value=None):
    """Read (``value`` None) or write a JSON value in ``O.tags`` (saved with checkpoints)."""
    if value is None:
        raw = O.tags[key] if key in O.tags.keys() else ""
        return json.loads(raw) if raw else None
    O.tags[key] = json.dumps(value)
    return value


#: exit statuses of the stage commands
EXIT_BAD_PARAMETER, EXIT_UNSTABLE, EXIT_IO, EXIT_INTERRUPTED = 2, 3, 4, 130


def exit_status(name, run):
    """Call ``run()`` and turn the stages' errors into one message and an exit status:
    2 bad parameter, 3 unstable (diagnosis printed), 4 the files (a full disk, a file another
    process holds), 130 interrupted by SIGINT or SIGTERM (checkpointed if it could be, whenever the
    signal arrived: :mod:`yade_scripts.stages.signals`)."""
    try:
        with signals.whole_life():
            run()
    except ParameterError as e:
        print(f"{name}: {e}", file=sys.stderr)
        return EXIT_BAD_PARAMETER
    except Instability as e:
        print(f"{name}: UNSTABLE: {e}", file=sys.stderr)
        return EXIT_UNSTABLE
    except (WriteError, DiskSpaceError, FileBusyError) as e:
        print(f"{name}: {e}", file=sys.stderr)
        return EXIT_IO
    except Interrupted as e:
        if not e.reported:
            print(f"{name}: interrupted ({e}); rerun to resume from its last checkpoint, if it wrote one, "
                  f"else to start over", file=sys.stderr)
        # the checkpoint and the product are written and closed (the stage's finally blocks have
        # run); the interpreter's teardown with YADE's threads stopped mid-run aborted now and
        # then ("FATAL: exception not rethrown", status 134), so the process ends here
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(EXIT_INTERRUPTED)
    return 0


def input_checkpoint(path):
    """``x.h5`` → ``x.yade.gz`` (a product's checkpoint); a ``.yade.gz`` is returned as is."""
    if path.endswith(".yade.gz"):
        return path
    if path.endswith(".h5"):
        return path[:-3] + ".yade.gz"
    raise ParameterError(f"{path!r}: expected a product .h5 or a checkpoint .yade.gz")
