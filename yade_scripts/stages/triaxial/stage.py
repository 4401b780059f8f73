"""The triaxial stage on the skeleton: :class:`TriaxialStage` (load the compressed state or
the packing as it is, confine, shear, summarise) and :func:`run_triaxial`, its entry point.

The phases are in :mod:`~yade_scripts.stages.triaxial.phases`, the records' bookkeeping in
:mod:`~yade_scripts.stages.triaxial.records`, the ``/summary`` in
:mod:`~yade_scripts.stages.triaxial.summary`.
"""
from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

from postprocess.contract import conventions as C
from postprocess.contract import units
from postprocess.yieldpoint import peak as PK
from postprocess.yieldpoint import plateau
from yade_scripts.core import layout
from yade_scripts.core.yadeenv import import_yade, yade_version
from yade_scripts.scene import assemble as scene
from yade_scripts.scene import boundary, models, observe
from yade_scripts.scene import params as PRM
from yade_scripts.scene.observe import Spheres
from yade_scripts.stages import states
from yade_scripts.stages.skeleton import (RunControl, Stage, at_first_tick, input_checkpoint, input_parameters,
                                          insert_before_integrator, install_hook, save_atomic)
from yade_scripts.stages.triaxial import checks, records, softening
from yade_scripts.stages.triaxial import summary as summaries
from yade_scripts.stages.triaxial.config import TriaxialConfig, input_pressure
from yade_scripts.stages.triaxial.fine_records import FineRecords
from yade_scripts.stages.triaxial.phases import Confine, Shear

VTK_LABEL = "lab_vtk"
#: the state the live elastic limit names (schema.STATES["triaxial"])
LIMIT = "elastic_limit"


class TriaxialStage(Stage):
    """Confinement to P, then shear at constant mean pressure (the package docstring)."""

    kind = "triaxial"
    phases = (Confine.name, Shear.name)

    def __init__(self, cfg, control=RunControl()):
        super().__init__(cfg, control)
        as_is = cfg.preparation == "none"
        self.src = cfg.compressed if as_is else input_checkpoint(cfg.compressed)
        self.last_eq, self.last_p, self.last_qp = 0.0, cfg.P, None
        self.n_records, self.next_eq = 0, -1.0
        self.curves = records.new_curves()
        self.yield_point = None
        self.plateau_onset = None   # where the live detector last found the q_T plateau (None: not found)
        self.fine = None

    def input_path(self):
        if not os.path.exists(self.src):
            if self.cfg.preparation == "none":
                raise FileNotFoundError(f"no packing product {self.src}")
            raise FileNotFoundError(f"no compressed checkpoint {self.src} (make {self.cfg.compressed})")
        return self.src

    # -- fresh start ---------------------------------------------------------------------------
    def load(self, O):
        cfg = self.cfg
        spheres = self.load_scene(O)
        d = 2.0 * float(spheres.radius.mean())
        rho = float(np.sum(spheres.mass) / spheres.volume)
        rate = cfg.inertial_number * math.sqrt(cfg.P / rho) / d
        self.meta.update(mu=models.sphere_friction(O), rate=rate, d=d, rho=rho, pstats=records.new_pstats())
        self.plan_consolidation()
        return self.parameters(len(spheres.ids))

    def plan_consolidation(self):
        """The consolidation's ramp from the compressed state's pressure (its last record) to P:
        its start pressure and its steps in ``meta`` (0 steps: the step to P)."""
        cfg, m = self.cfg, self.meta
        m["confine_p_start"] = input_pressure(cfg.compressed) if cfg.consolidation == "ramp" else float("nan")
        m["confine_ramp_steps"] = cfg.ramp_steps(m["confine_p_start"]) if cfg.consolidation == "ramp" else 0

    def load_scene(self, O):
        """Build (a packing as it is, between walls at its box's faces: not a step run) or
        load (a compressed state) the scene, check it and set its engines; return its spheres."""
        cfg = self.cfg
        if cfg.preparation == "none":
            scene.build(self.src, cfg.model, O=O, material=cfg.material())
        else:
            O.load(self.src)
        walls, spheres = detect_boundary(cfg.boundary, O, self.src), Spheres(O)
        faces = walls.faces(O)
        PRM.validate_scene(faces[:, 1] - faces[:, 0], spheres.radius)
        if cfg.rotations == "blocked":
            for i in spheres.ids:
                O.bodies[int(i)].state.blockedDOFs = "XYZ"
        self.meta["V_input"] = float(np.prod(faces[:, 1] - faces[:, 0]))
        self.meta["peak"] = PK.start()
        if models.use(O, cfg.model):
            raise PRM.ParameterError(f"model={cfg.model!r} but {self.src} was compressed with "
                                     f"{models.loaded(O)!r}; use MODEL={models.loaded(O)} or recompress")
        scene.walled_engines(O, walls, cfg.model, dt_safety=cfg.dt_safety, damping=cfg.damping)
        return spheres

    def parameters(self, n):
        """The product's ``/parameters`` (``n`` spheres): the configuration, the scene's
        numbers, the input's provenance and the sweep line's labels."""
        cfg, m = self.cfg, self.meta
        prm = {"P": cfg.P, "inertial_number": cfg.inertial_number, "model": cfg.model, "strain_rate": m["rate"],
               "dt_safety": cfg.dt_safety, "damping": cfg.damping, "record_strain": cfg.record_strain,
               "max_strain": cfg.max_strain, "plateau_margin": cfg.plateau_margin,
               "control_every": cfg.control_every, "confine_record_every": cfg.confine_record_every,
               "confine_ramp_steps": m["confine_ramp_steps"], "consolidation": cfg.consolidation,
               "ramp_steps_per_decade": cfg.ramp_steps_per_decade, "confine_p_start": m["confine_p_start"],
               "p_tol": cfg.p_tol, "p_gain": cfg.p_gain, "soften_drop": cfg.soften_drop,
               "soften_strain": cfg.soften_strain, "soften_steady": cfg.soften_steady,
               "mu": m["mu"], "gravity": 0.0, "mean_diameter": m["d"], "density": m["rho"],
               "input": os.path.abspath(self.src), "vtk_strains": list(cfg.vtk) or "none",
               "yade_version": yade_version(), "n_particles": n, "packing": "unknown", "N": n, "seed": -1}
        prm.update(input_parameters(cfg.compressed))
        prm["N"] = n
        prm.update(preparation=cfg.preparation, rotations=cfg.rotations, boundary=cfg.boundary)
        if cfg.preparation == "none":
            prm.update(packing=cfg.compressed, packing_file=os.path.abspath(self.src),
                       packing_hash=layout.content_hash(self.src), periodic_faces=cfg.periodic,
                       compaction_end="none")     # never compressed: not a walls/servo end
        prm.update(dict(cfg.labels))
        return prm

    def attach(self, O, resumed):
        self.walls, self.spheres = detect_boundary(self.cfg.boundary, O, self.src), Spheres(O)
        if resumed:
            at_first_tick(self.walls.after_resume(O))
        install_hook(O, self.cfg.control_every)
        if self.cfg.vtk and not any(getattr(e, "label", "") == VTK_LABEL for e in O.engines):
            install_vtk(O, os.path.join(os.path.dirname(os.path.abspath(self.out)), "vtk",
                                        os.path.basename(self.out)[:-3] + "-"))
        self.vtk_pending = list(self.cfg.vtk)

    def begin(self, O):
        self.writer.write_particles(self.spheres.ids, self.spheres.radius)
        self.writer.set_box(periodic=(self.cfg.boundary == "periodic",) * 3)
        if observe.wall_ids(self.walls) is not None:
            self.writer.write_wall_ids(observe.wall_ids(self.walls))

    # -- the phases ----------------------------------------------------------------------------
    def phase(self, name):
        if name == Confine.name:
            ph = Confine(self)
            ph.setup()
            return ph
        m = self.meta
        self.L0, self.dt_min = np.asarray(m["L0"], float), 0.1 * m["dt_ref"]
        started = self.writer.last_step() is not None and self.n_records == 0 and self.reload_curves()
        ph = Shear(self)
        ph.setup(started)
        self.fine = FineRecords(self)
        if self.n_records == 0:
            self.fine.start(self.walls.faces(self.O))
            obs0 = self.record(0.0)   # the confined state: its positions and contacts
            states.write_record(self.writer, self.O, "confined", obs0, self.spheres, self.walls, self.meta["mu"],
                                attrs=self.state_attrs(obs0))
            if self.vtk_pending and self.vtk_pending[0] <= 0.0:
                self.vtk_maybe(0.0)
        else:
            self.fine.resume()
        warm_up_detector()
        self._shear_t0, self._shear_it0 = time.time(), self.O.iter
        self.shear = ph
        return ph

    def between(self, name, reason):
        if name == Confine.name:
            self.after_confinement()
        else:
            ph, O = self.shear, self.O
            self.meta["shear_timing"] = {"steps": int(O.iter - self._shear_it0), "seconds": time.time() - self._shear_t0,
                                         "hook_seconds": ph.hook_seconds, "record_seconds": ph.record_seconds,
                                         "plateau_seconds": ph.plateau_seconds, "fine_seconds": self.fine.seconds}

    def after_confinement(self):
        """Keep the confined box and time step (the shear's references), record the confined
        state, refuse a packing tested as it is that it changed, save the confined checkpoint."""
        O, m = self.O, self.meta
        faces = self.walls.faces(O)
        m["L0"] = (faces[:, 1] - faces[:, 0]).tolist()
        m["dt_ref"] = float(O.dt)
        m["confine"] = {"steps": int(O.iter - m["iter0"]), "phi": self.spheres.volume / float(np.prod(m["L0"]))}
        if self.cfg.confine_frictionless:    # the shear's friction on, with no tangential force yet
            models.set_friction(m["mu"])
        if self.cfg.confine_record_every:   # the state the shear's first record reads
            self.record_confinement()
        if self.cfg.preparation == "none":
            checks.check_confined_as_is(O, self.cfg, m, self.walls, self.spheres)
        if self.cfg.confined_checkpoint:
            save_atomic(O, self.cfg.confined_checkpoint)

    # -- what the phases share -----------------------------------------------------------------
    def record(self, eq=None):
        """One full record of the shear (every schema observable), checked; return it."""
        obs = observe.state(self.O, self.walls, self.spheres, self.L0, self.meta["mu"])
        checks.check_record(self.O, self.cfg, obs)
        observe.append(self.writer, self.O, obs)
        eq = float(C.deviatoric_strain(obs["strain"]))
        self.n_records += 1
        self.next_eq = records.next_record_strain(eq, self.cfg.record_strain)
        p = obs["mean_pressure"]
        records.add_curve(self.curves, eq, obs["stress"], obs["stress_normal"], obs["stress_tangential"])
        self.last_qp = float(C.deviator_q(obs["stress"])) / p if p > 0 else float("nan")
        if self.fine is not None:
            self.fine.at_record()      # the elastic limit so far, before this record may be its state
        self.keep_states(obs, eq)
        return obs

    # -- the named states (yade_scripts/stages/states.py) -------------------------------------
    def state_attrs(self, obs):
        """The attributes of a state at the record ``obs``: its ε_q and the paper's q/p (wall stress)."""
        p = obs["mean_pressure"]
        return {"eps_q": float(C.deviatoric_strain(obs["strain"])),
                "q_over_p": float(C.deviator_q(obs["stress"])) / p if p > 0 else float("nan")}

    def name_state(self, state, eps_q=None, step=None):
        """Store the state ``state`` (a name of ``schema.STATES["triaxial"]``, e.g. the elastic
        limit) at the first shear record at or past the deviatoric strain ``eps_q`` [1] and the
        step ``step`` (either may be None; with neither, the next record). The request is kept
        in ``meta``, so over a resume too; a second request for a name replaces the first."""
        self.meta.setdefault("state_targets", {})[state] = {"eps_q": eps_q, "step": step}

    def follow_limit(self, eps_q):
        """The elastic limit measured so far is at ``eps_q`` [1] (the fine records' :class:`LiveLimit
        <yade_scripts.stages.triaxial.fine_records.LiveLimit>`): its state is the kept record if that
        is at or past it, else the first record at or past it (requested, replacing the kept one)."""
        kept = self.meta.get(states.KEPT, {}).get(LIMIT)
        if kept is not None and kept["attrs"]["eps_q"] >= eps_q:
            self.meta.get("state_targets", {}).pop(LIMIT, None)   # an earlier request past it is moot
        else:
            self.name_state(LIMIT, eps_q=eps_q)

    def settle_limit(self, yp):
        """At the end, the final elastic limit ``yp`` (YieldPoint or None) against its kept state:
        none without a limit; True if the kept state is missing or before it (the state is then
        the scene now, past every fine record), else False."""
        m = self.meta
        m.get("state_targets", {}).pop(LIMIT, None)
        kept = m.get(states.KEPT, {}).get(LIMIT)
        if yp is None:
            m.get(states.KEPT, {}).pop(LIMIT, None)
            return False
        if kept is not None and kept["attrs"]["eps_q"] >= yp.strain:
            return False
        m.get(states.KEPT, {}).pop(LIMIT, None)
        return True

    def keep_states(self, obs, eq):
        """After each shear record: keep it as the peak if its q/p is the largest so far, and as
        every state :meth:`name_state` asked for that it reaches."""
        m, qp = self.meta, self.last_qp
        if math.isfinite(qp) and qp > m.get("peak_record_q_over_p", -math.inf):
            m["peak_record_q_over_p"] = qp
            states.keep(m, "peak", self.O, obs, self.spheres, self.walls, m["mu"], self.state_attrs(obs))
        for state, t in list(m.get("state_targets", {}).items()):
            if ((t["eps_q"] is None or eq >= t["eps_q"]) and (t["step"] is None or self.O.iter >= t["step"])):
                states.keep(m, state, self.O, obs, self.spheres, self.walls, m["mu"], self.state_attrs(obs))
                del m["state_targets"][state]

    def record_confinement(self):
        """Append one record of the confinement path (``confine_*`` series) and flush."""
        m = self.meta
        obs = observe.confinement_state(self.O, self.walls, self.spheres, m["confine_L0"], m["mu"])
        step, t = int(self.O.iter), float(self.O.time)
        for k, v in obs.items():
            self.writer.append(k, step, t, v)
        self.writer.flush()
        m["confine_records"] = m.get("confine_records", 0) + 1

    def reload_curves(self):
        """Rebuild the in-memory curves from the (truncated) product after a resume; True if
        the shear had started."""
        n = records.reload_curves(self.curves, self.writer)
        if not n:
            return False
        self.n_records = n
        self.next_eq = records.next_record_strain(self.curves["eq"][-1], self.cfg.record_strain)
        return True

    def plateau_stop(self):
        """Stop reason if the q_T plateau is found and the record is ``plateau_margin`` past it."""
        self.plateau_onset = None
        if self.n_records < self.cfg.plateau_min_records:
            return None
        try:
            yp = records.detect(self.curves)
        except plateau.PlateauNotReached:
            return None
        self.plateau_onset = yp.strain
        if self.curves["eq"][-1] < yp.strain + self.cfg.plateau_margin:
            return None
        self.yield_point = yp
        return (f"q_T plateau from ε_q = {yp.strain:.4f} (q_T = {units.kPa(yp.value):.2f} ± "
                f"{units.kPa(yp.stderr):.2f} kPa), record ends {self.curves['eq'][-1] - yp.strain:.4f} past it")

    def softening_stop(self):
        """Stop reason if q/p has peaked and keeps softening while the detector, which has looked,
        finds no q_T plateau (:func:`yade_scripts.stages.triaxial.softening.verdict`), else None."""
        if self.n_records < self.cfg.plateau_min_records or self.plateau_onset is not None:
            return None
        c, cfg = self.curves, self.cfg
        return softening.verdict(c["eq"], np.asarray(c["q"]) / np.asarray(c["p"]), cfg.soften_drop,
                                 cfg.soften_strain, cfg.soften_steady)

    def vtk_maybe(self, eq):
        """Arm the VTK recorder for one snapshot for each VTK strain ``eq`` has passed."""
        while self.vtk_pending and eq >= self.vtk_pending[0]:
            self.vtk_pending.pop(0)
            for e in self.O.engines:
                if getattr(e, "label", "") == VTK_LABEL:
                    e.nDo = e.nDone + 1
                    e.dead = False

    # -- the end -------------------------------------------------------------------------------
    def summary(self, reasons):
        late = self.settle_limit(self.fine.elastic_limit()[0] if self.fine is not None else None)
        states.write_kept(self.writer, self.meta)    # the peak (and named states), before the final frame
        O, mu = self.O, self.meta["mu"]
        pos, faces, table = observe.current_table(O, self.walls, self.spheres, mu)
        states.write(self.writer, "final", int(O.iter), float(O.time), pos, faces, table, mu)
        if late:      # no record at or past the final limit: the final scene is the first state past it
            states.write(self.writer, LIMIT, int(O.iter), float(O.time), pos, faces, table, mu, frame=False,
                         attrs=self.scene_attrs(faces))
        return summaries.summary(self, reasons)

    def scene_attrs(self, faces):
        """:meth:`state_attrs` of the scene now (box ``faces`` [m]), from the walls' stress."""
        sig = self.walls.stress(self.O, faces)
        p = float(C.mean_pressure(sig))
        return {"eps_q": float(C.deviatoric_strain(np.log((faces[:, 1] - faces[:, 0]) / self.L0))),
                "q_over_p": float(C.deviator_q(sig)) / p if p > 0 else float("nan")}

    def finish(self, summary):
        # the JSON first: once the product has its final name, make takes the stage as done
        js = self.cfg.summary_json or (self.out[:-3] + ".json")
        summaries.write_json(js, self.out, self.writer.parameters, summary)
        super().finish(summary)

    def report(self, s):
        return summaries.yield_line(s, self.cfg.P)


def warm_up_detector():
    """Import the plateau detector's scipy modules before the shear's PyRunner runs, rather
    than at the detector's first check inside it (~0.5 s: a start-up cost, not a cost per step)."""
    # lazy, not at the top: they made every import of this package (``--help``, a refused
    # parameter, ``from yade_scripts.stages.triaxial import EARLY_STRAINS``) 1.1-1.5 s slower
    # (python -X importtime, scipy.signal, on the shared 2-core machine)
    import scipy.ndimage  # noqa: F401
    import scipy.signal  # noqa: F401


def install_vtk(O, prefix):
    """A VTK recorder before the integrator, dead until :meth:`TriaxialStage.vtk_maybe` arms it."""
    os.makedirs(os.path.dirname(os.path.abspath(prefix)), exist_ok=True)
    recorder = import_yade().VTKRecorder(fileName=prefix, recorders=["spheres", "velocity", "intr", "boxes", "ids"],
                                         iterPeriod=1, nDo=0, dead=True, label=VTK_LABEL)
    insert_before_integrator(O, recorder)


def detect_boundary(name, O, src):
    """The boundary ``name`` of the loaded scene; a scene of the other kind is a BOUNDARY error."""
    try:
        return boundary.detect(name, O)
    except RuntimeError as e:
        raise PRM.ParameterError(f"BOUNDARY={name}: {src} does not have that boundary ({e})") from None


def run_triaxial(compressed, out, P, validate=True, quiet=False, checkpoint_seconds=180.0, progress_seconds=10.0,
                 extra_parameters=None, report=True, **kw):
    """Confine to ``P`` [Pa] and shear at constant mean pressure; return the product path.

    ``kw`` are the fields of :class:`TriaxialConfig` (SI); ``extra_parameters`` (dict) become
    its ``labels``. ``validate=False`` skips the range checks (test scenes only). ``report=False``:
    no result at the end and no warning at the start (``make triaxial`` prints the product's
    result block, its one warning of a run outside the tested ranges included).
    """
    cfg = TriaxialConfig(compressed, out, P, labels=tuple((extra_parameters or {}).items()), **kw)
    if validate:
        cfg.validate()
        warning = PRM.quasi_static_warning(cfg.inertial_number)
        if warning and report and not quiet:
            print(f"[triaxial] {warning}", file=sys.stderr, flush=True)
    TriaxialStage(cfg, RunControl(checkpoint_seconds, progress_seconds, quiet, report)).run()
    return out
