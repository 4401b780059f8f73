"""Drive one YADE stage: a PyRunner hook, an interruptible wait loop, checkpoints, progress.

Why this shape (docs/dem.md, "Control and recording"):

* ``O.run(n, True)`` costs ~40 ms per call in YADE 2023.02a (its wait polls), so a stage
  never runs in short chunks: the simulation runs in YADE's thread (``O.run()``) and one
  :class:`PyRunner` calls :func:`hook` every ``every`` steps; the hook runs the phase's
  ``tick`` (control, records, checks). A PyRunner costs ~0.1 ms, i.e. < 1 % at
  ``every = 10`` on a 2000-sphere scene.
* An exception inside a PyRunner only prints in YADE and stops the loop; :func:`hook`
  keeps it and the main thread re-raises it after the loop has stopped.
* ``O.stopAtIter`` is kept at the estimated final step, so that yade-batch, which shows
  ``iter / stopAtIter`` (``yade-batch``: ``info['iter']*100./info['stopAtIter']``), shows
  the stage's percentage; the loop restarts if the estimate was short.
* Checkpoints are written by the main thread while the loop is paused at a step
  boundary (``O.save`` to a temporary name, then ``os.replace``), after a flush of the
  product, so the ``.part`` holds every record up to the checkpoint's step. SIGINT and
  SIGTERM checkpoint first, then stop.
"""
from __future__ import annotations

import json
import math
import os
import signal
import sys
import time

# OpenMP threads that spin-wait on a shared ~1-core machine slow YADE down ~40× (measured:
# 60 instead of 2400 steps/s for 300 spheres); the Makefile sets these, direct runs too
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

#: the phase the PyRunner hook calls (one stage runs at a time in a process)
_ACTIVE = None
#: stiffnessUpdateInterval to put back on the TSC at the first tick after a resume
_RESTORE_STIFFNESS_INTERVAL = None
HOOK_LABEL = "lab_hook"
HOOK_COMMAND = "import yade_scripts.stage as _lab_stage; _lab_stage.hook()"


class Instability(RuntimeError):
    """The simulation diverged (energy, unbalanced force, pressure or time step); the
    message carries the numbers."""


class Interrupted(KeyboardInterrupt):
    """SIGINT/SIGTERM: the stage checkpointed and stopped; rerun to resume."""


def hook():
    """Called by the stage's PyRunner in YADE's thread: run the active phase's tick."""
    global _RESTORE_STIFFNESS_INTERVAL
    ph = _ACTIVE
    if ph is None or ph.error is not None or ph.stop_reason is not None:
        return
    if _RESTORE_STIFFNESS_INTERVAL is not None:
        find_engine(ph.O, TSC_LABEL).stiffnessUpdateInterval = _RESTORE_STIFFNESS_INTERVAL
        _RESTORE_STIFFNESS_INTERVAL = None
    t0 = time.perf_counter()
    try:
        ph.tick()
    except BaseException as e:  # noqa: BLE001 - must reach the main thread
        ph.error = e
        ph.O.pause()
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
        Set by ``tick`` to end the phase.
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
        self.O.pause()


class Runner:
    """Run phases of one stage with checkpoints and a progress line.

    Parameters
    ----------
    O : yade.Omega
    stage : str
        Name in the progress line ("compress", "triaxial").
    checkpoint : str
        Checkpoint path (``<product>.ckpt.yade.gz``).
    writer : postprocess.h5md.RunWriter, optional
        Flushed before each checkpoint.
    checkpoint_seconds : float
        Wall time between checkpoints [s].
    progress_seconds : float
        Wall time between progress lines on stderr [s].
    """

    def __init__(self, O, stage, checkpoint, writer=None, checkpoint_seconds=180.0,
                 progress_seconds=10.0, quiet=False):
        self.O = O
        self.stage = stage
        self.checkpoint_path = checkpoint
        self.writer = writer
        self.checkpoint_seconds = float(checkpoint_seconds)
        self.progress_seconds = float(progress_seconds)
        self.quiet = quiet
        self.last_checkpoint = time.time()
        self.last_progress = time.time()
        self._signal = None
        self.wall_start = time.time()
        self.before_save = None

    # -- checkpoints ---------------------------------------------------------------------
    def save_checkpoint(self, phase_name=None):
        """Flush the product and save the scene atomically (loop must be paused)."""
        if self.before_save is not None:
            self.before_save()
        if self.writer is not None:
            self.writer.flush()
        if phase_name is not None:
            self.O.tags["lab_phase"] = phase_name
        save_atomic(self.O, self.checkpoint_path)
        self.last_checkpoint = time.time()

    # -- the loop ------------------------------------------------------------------------
    def _on_signal(self, signum, frame):
        self._signal = signum
        raise Interrupted(f"signal {signum}")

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
        _install_hook(O, phase.every)
        O.tags["lab_phase"] = phase.name
        _ACTIVE = phase
        self.phase_start_iter = O.iter
        self.phase_start_wall = time.time()
        old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
        for s in old:
            signal.signal(s, self._on_signal)
        try:
            while True:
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
        except Interrupted:
            O.pause()
            while O.running:
                time.sleep(0.01)
            self.save_checkpoint(phase.name)
            if not self.quiet:
                print(f"[{self.stage}] interrupted at step {O.iter}: checkpoint {self.checkpoint_path}; "
                      f"rerun to resume", file=sys.stderr, flush=True)
            raise
        finally:
            _ACTIVE = None
            for s, h in old.items():
                signal.signal(s, h)

    def _set_stop_at(self, phase):
        O = self.O
        done = max(1e-3, min(1.0, phase.progress()))
        ran = max(0, O.iter - self.phase_start_iter)
        est = self.phase_start_iter + (ran / done if ran > 0 else 1000 * phase.every)
        O.stopAtIter = int(max(est, O.iter + 20 * phase.every))

    def maybe(self, phase):
        """Periodic duties of a tick: progress line, stopAtIter, checkpoint request."""
        now = time.time()
        if now - self.last_progress >= self.progress_seconds:
            self.last_progress = now
            self._set_stop_at(phase)
            if not self.quiet:
                print(self.progress_line(phase), file=sys.stderr, flush=True)
        if now - self.last_checkpoint >= self.checkpoint_seconds:
            phase.want_checkpoint = True
            self.O.pause()

    def progress_line(self, phase):
        O = self.O
        frac = max(0.0, min(1.0, phase.progress()))
        ran = O.iter - self.phase_start_iter
        wall = time.time() - self.phase_start_wall
        rate = ran / wall if wall > 0 else float("nan")
        left = (wall / frac - wall) if frac > 1e-6 else float("nan")
        return (f"[{self.stage}:{phase.name}] {100 * frac:5.1f}% step {O.iter} {phase.status()} "
                f"{rate:.0f} steps/s, ~{_fmt_time(left)} left")


def _fmt_time(s):
    if not math.isfinite(s):
        return "?"
    s = int(round(s))
    return f"{s // 3600}h{(s % 3600) // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


def _install_hook(O, every):
    from yade import PyRunner  # noqa: import here: YADE is imported by the caller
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


def save_atomic(O, path):
    """``O.save`` to a temporary file next to ``path`` and rename it (never a half checkpoint)."""
    if not path.endswith(".yade.gz"):
        raise ValueError(f"checkpoint {path!r} must end in .yade.gz (YADE picks the format from it)")
    tmp = path[: -len(".yade.gz")] + f".tmp{os.getpid()}.yade.gz"
    O.save(tmp)
    os.replace(tmp, path)


def tag_json(O, key, value=None):
    """Read (``value`` None) or write a JSON value in ``O.tags`` (saved with checkpoints)."""
    if value is None:
        raw = O.tags[key] if key in O.tags.keys() else ""
        return json.loads(raw) if raw else None
    O.tags[key] = json.dumps(value)
    return value


# ------------------------------------------------------------------------------------------
# engines of the compression and triaxial stages
# ------------------------------------------------------------------------------------------
TSC_LABEL = "lab_tsc"


def build_engines(O, walls, model, dt_safety=0.5, damping=0.2):
    """Engines of a walled, gravity-free compression/triaxial stage.

    ``ForceResetter``, collider (spheres, boxes), the contact model's interaction loop,
    ``GlobalStiffnessTimeStepper`` (``dt_safety`` × the critical step, updated every 10
    steps, capped by ``dt_safety`` × the Rayleigh step so that a state with few contacts
    cannot take a huge step), ``TriaxialStressController`` (``internalCompaction=False``:
    the walls move, the particles do not grow) and ``NewtonIntegrator`` with local
    damping and **no gravity** (docs/dem.md: gravity is ≈ 1e-3 of the confining stress at
    100 kPa over a 4 mm box, and would make the state non-uniform for nothing).

    The contact model comes from :func:`yade_scripts.scene.engines` when the packings
    engineer's scene module provides it (one definition of "hertz" and "linear" for every
    stage), else from :func:`_model_functors`.
    """
    import yade

    coll, iloop = _model_functors(yade, model)
    gsts = yade.GlobalStiffnessTimeStepper(timestepSafetyCoefficient=dt_safety, timeStepUpdateInterval=10,
                                           maxDt=dt_safety * rayleigh_dt(O), label="lab_gsts")
    tsc = yade.TriaxialStressController(label=TSC_LABEL, internalCompaction=False, stressMask=0,
                                        goal1=0.0, goal2=0.0, goal3=0.0, thickness=walls.thickness(),
                                        computeStressStrainInterval=1, stiffnessUpdateInterval=10,
                                        **walls.tsc_ids())
    newton = yade.NewtonIntegrator(damping=damping, gravity=(0, 0, 0), label="lab_newton")
    O.engines = [yade.ForceResetter(), coll, iloop, gsts, tsc, newton]
    if O.dt <= 0 or O.dt > dt_safety * rayleigh_dt(O):
        O.dt = dt_safety * rayleigh_dt(O)
    return tsc


def _model_functors(yade, model):
    try:  # the shared definition, if present
        from yade_scripts import scene as _scene
        if hasattr(_scene, "interaction_functors"):
            return _scene.interaction_functors(model)
    except ImportError:
        pass
    coll = yade.InsertionSortCollider([yade.Bo1_Sphere_Aabb(), yade.Bo1_Box_Aabb()])
    ig = [yade.Ig2_Sphere_Sphere_ScGeom(), yade.Ig2_Box_Sphere_ScGeom()]
    if model == "hertz":
        ip, law = yade.Ip2_FrictMat_FrictMat_MindlinPhys(), yade.Law2_ScGeom_MindlinPhys_Mindlin()
    elif model == "linear":
        ip, law = yade.Ip2_FrictMat_FrictMat_FrictPhys(), yade.Law2_ScGeom_FrictPhys_CundallStrack()
    else:
        raise ValueError(f"model={model!r}: allowed hertz, linear")
    return coll, yade.InteractionLoop(ig, [ip], [law])


def rayleigh_dt(O):
    """Rayleigh-wave time step of the spheres [s] (YADE's ``utils.RayleighWaveTimeStep``)."""
    from yade import utils
    return float(utils.RayleighWaveTimeStep())


def after_resume(O):
    """Make a scene loaded from a checkpoint continue as if it had not stopped.

    TriaxialStressController does not save its wall stiffnesses; it recomputes them when
    ``iter % stiffnessUpdateInterval == 0``, and a checkpoint is taken at ``iter % 10 == 1``.
    With zero stiffness a stress-controlled wall moves at ``max_vel`` (1 m/s): for up to
    nine steps that is hundreds of nanometres, i.e. the size of the overlaps (a 30 % jump
    of p was measured). So update the stiffness every step until the first tick.
    """
    global _RESTORE_STIFFNESS_INTERVAL
    t = find_engine(O, TSC_LABEL)
    _RESTORE_STIFFNESS_INTERVAL = int(t.stiffnessUpdateInterval)
    t.stiffnessUpdateInterval = 1


def resume_interrupted(O, out, ckpt, kind, tag, quiet=False):
    """Reload an interrupted stage, if it left its checkpoint ``ckpt`` and ``out.part``.

    The product is reopened and cut back to the checkpoint's step (records written after
    it are recomputed), the controller is made to continue smoothly (:func:`after_resume`)
    and the stage's bookkeeping is read back from ``O.tags[tag]``.

    Returns
    -------
    (writer, meta) or None
        ``None`` if there is nothing to resume (a fresh start).
    """
    if not (os.path.exists(ckpt) and os.path.exists(out + ".part")):
        return None
    from postprocess.h5md import RunWriter
    from yade_scripts import observe

    O.load(ckpt)
    writer = observe.fast_writer(RunWriter(out, kind=kind, resume=True))
    writer.truncate(O.iter)
    after_resume(O)
    meta = tag_json(O, tag)
    if not quiet:
        print(f"[{kind}] resuming from {ckpt} at step {O.iter} (phase {O.tags['lab_phase']})",
              file=sys.stderr)
    return writer, meta


def find_engine(O, label):
    for e in O.engines:
        if getattr(e, "label", "") == label:
            return e
    raise RuntimeError(f"no engine labelled {label!r} in the scene")


def sphere_friction(O):
    """Friction coefficient tan(φ_μ) of the spheres' material (the first dynamic sphere's)."""
    for b in O.bodies:
        if b is not None and b.dynamic and b.shape.__class__.__name__ == "Sphere":
            return math.tan(b.material.frictionAngle)
    raise RuntimeError("no dynamic sphere in the scene")


def set_friction(O, mu):
    """Set the spheres' friction coefficient, in their material and every existing contact
    (``utils.setContactFriction``; walls keep theirs)."""
    from yade import utils
    utils.setContactFriction(math.atan(mu))


_LAW_MODEL = {"Law2_ScGeom_MindlinPhys_Mindlin": "hertz", "Law2_ScGeom_FrictPhys_CundallStrack": "linear"}


def loaded_model(O):
    """Contact model of a loaded scene's engines (``"hertz"``, ``"linear"``) or None."""
    for e in O.engines:
        if e.__class__.__name__ == "InteractionLoop":
            for law in e.lawDispatcher.functors:
                if law.__class__.__name__ in _LAW_MODEL:
                    return _LAW_MODEL[law.__class__.__name__]
    return None


def use_model(O, model):
    """Make a loaded scene's materials and contacts those of ``model``.

    FrictMat's ``poisson`` means ν for Hertz–Mindlin but k_t/k_n for the linear law
    (``scene.poisson_parameter``); so the materials get the model's value, and if the scene
    was run with the other model its contacts (whose physics objects belong to that model)
    are dropped and recreated by the collider at the next step. (The compression refuses a
    settled state of the other model before calling this: its overlaps are an equilibrium of
    that model's law, docs/dem.md.)

    Returns
    -------
    bool
        True if the contacts were dropped.
    """
    try:
        from yade_scripts.scene import poisson_parameter
        pois = poisson_parameter(model)
    except ImportError:
        pois = None
    if pois is not None:
        for m in O.materials:
            if m.__class__.__name__ == "FrictMat":
                m.poisson = pois
    old = loaded_model(O)
    if old is not None and old != model:
        O.interactions.clear()
        return True
    return False
