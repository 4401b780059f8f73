"""The compression stage on the skeleton: :class:`CompressStage` (load the settled state,
run the preparation's phases, restore the friction, summarise, hand the checkpoint on) and
:func:`run_compress`, its entry point.

The phases are in :mod:`~yade_scripts.stages.compress.handover` (the hand-over and the
dense preparation), :mod:`~yade_scripts.stages.compress.strain` (the strain route),
:mod:`~yade_scripts.stages.compress.loose` (the loose route's dilation) and
:mod:`~yade_scripts.stages.compress.compaction` (the strain-rate compaction, also the loose
route's).
"""
from __future__ import annotations

import math
import os
import time

import numpy as np

from postprocess.contract import conventions as C
from postprocess.contract import measures
from postprocess.contract import schema, units
from yade_scripts.core.yadeenv import import_yade, yade_version
from yade_scripts.scene import assemble as scene
from yade_scripts.scene import models, observe
from yade_scripts.scene import params as PRM
from yade_scripts.scene.boundary import Walls
from yade_scripts.scene.observe import Spheres
from yade_scripts.stages import states
from yade_scripts.stages.compress.compaction import Compact, Relax
from yade_scripts.stages.compress.config import CompressConfig
from yade_scripts.stages.compress.handover import Fade, Hold, Load
from yade_scripts.stages.compress.loose import Stir, dilate, dilation_factor
from yade_scripts.stages.compress.strain import Isotropize, Strain
from yade_scripts.stages.skeleton import (TAG_PHASE, Instability, RunControl, Stage, at_first_tick, input_checkpoint,
                                          input_parameters, save_atomic)

#: the phases by name (``densify`` is a frictionless :class:`Hold`, ``rehold`` the strain route's last one)
PHASES = {"compact": Compact, "relax": Relax, "load": Load, "fade": Fade, "hold": Hold, "strain": Strain,
          "isotropize": Isotropize, "stir": Stir}
#: the routes that start with gravity off, from a compaction (no hand-over of a heap)
COMPACTING = ("compaction", "loose")


class CompressStage(Stage):
    """Isotropic compression of a settled packing (the package docstring)."""

    kind = "compress"

    def __init__(self, cfg, control=RunControl()):
        super().__init__(cfg, control)
        self.phases = cfg.phases()
        self.src = input_checkpoint(cfg.settled)
        self.last_record_iter = -10 ** 9
        self.next_record_phi = 0.0
        self.last_phi, self.last_p, self.last_ub = float("nan"), 0.0, float("nan")

    def input_path(self):
        if not os.path.exists(self.src):
            raise FileNotFoundError(f"no settled checkpoint {self.src} (make {self.cfg.settled})")
        return self.src

    # -- fresh start ---------------------------------------------------------------------------
    def load(self, O):
        cfg = self.cfg
        O.load(self.src)
        walls, spheres = Walls.detect(O), Spheres(O)
        g0 = settled_gravity(O)
        faces = walls.faces(O)
        L0 = faces[:, 1] - faces[:, 0]
        PRM.validate_scene(L0, spheres.radius)
        mu = models.sphere_friction(O)
        dropped = self.use_model(O)
        scene.walled_engines(O, walls, cfg.model, dt_safety=cfg.dt_safety, damping=cfg.damping)
        d = 2.0 * float(spheres.radius.mean())
        rho = float(np.sum(spheres.mass) / spheres.volume)
        rate = cfg.inertial_number * math.sqrt(cfg.p_cap / rho) / d
        self.meta.update(L0=L0.tolist(), mu=mu, rate=rate, phi0=spheres.volume / float(np.prod(L0)),
                         g0=0.0 if cfg.route in COMPACTING else g0, rho=rho, d=d)
        if cfg.route == "loose":    # the dilation begin() applies
            phib = measures.bulk_solid_fraction(spheres.positions(), spheres.radius, faces)
            s = dilation_factor(phib, cfg.loose_phi_bulk)
            self.meta.update(dilation=s, phi_bulk_input=float(phib), phi0=self.meta["phi0"] / s ** 3)
        return self.parameters(mu, g0, len(spheres.ids), dropped)

    def use_model(self, O):
        """Put the configured contact model in the loaded scene (before its engines: it reads
        the loaded law); True if the contacts were dropped to be recreated under it."""
        cfg = self.cfg
        settled_with = models.loaded(O)
        if settled_with is not None and settled_with != cfg.model:
            # the settled overlaps are an equilibrium of their own law: a state settled under
            # 1000 g with Hertz holds ~1000× its forces under linear springs and explodes
            raise PRM.ParameterError(
                f"model={cfg.model!r}: {self.src} was settled with {settled_with!r}; settle the packing with "
                f"--model {cfg.model} (make keeps one settled state per model, runs/<run>/<MODEL>/settled.h5)")
        return models.use(O, cfg.model)

    def parameters(self, mu, g0, n, dropped):
        """The product's ``/parameters``: the preparation's knobs, the settled friction ``mu``
        and gravity ``g0``, ``n`` spheres, whether the contacts were ``dropped``, the input's
        provenance."""
        cfg, compaction = self.cfg, self.cfg.route in COMPACTING
        # compaction_end is the key the triaxial products carry and the loci tables sort by: the
        # preparation's product name, or for the strain-rate compaction how it ended (walls | servo)
        prm = {"model": cfg.model, "preparation": cfg.product_name, "route": cfg.route, "mu": mu,
               "dt_safety": cfg.dt_safety,
               "compaction_end": cfg.relax if cfg.route == "compaction" else cfg.product_name,
               "damping": cfg.damping, "ub_tol": cfg.ub_tol, "input": os.path.abspath(self.src),
               "yade_version": yade_version(), "n_particles": n, "contacts_recreated": bool(dropped)}
        if compaction:
            prm.update(phi_target=cfg.phi_target, mu_compaction=cfg.mu_compaction, p_cap=cfg.p_cap,
                       inertial_number_compaction=cfg.inertial_number, strain_rate=self.meta["rate"],
                       record_phi=cfg.record_phi, creep_strain=cfg.creep_strain, gravity=0.0)
            if cfg.route == "loose":
                prm.update(loose_phi_bulk=cfg.loose_phi_bulk, dilation=self.meta["dilation"],
                           phi_bulk_input=self.meta["phi_bulk_input"], p_handover=cfg.p_handover,
                           loose_stir_steps=cfg.loose_stir_steps, loose_stir_speed=cfg.loose_stir_speed,
                           loose_stir_seed=cfg.loose_stir_seed,
                           hold_max_steps=cfg.hold_max_steps, wall_speed=cfg.wall_speed)
        else:
            prm.update(p_handover=cfg.p_handover, load_steps=cfg.load_steps, fade_steps=cfg.fade_steps,
                       wall_speed=cfg.wall_speed, lateral_ratio=cfg.lateral_ratio, gravity_settled=g0,
                       record_steps=cfg.record_steps, hold_max_steps=cfg.hold_max_steps)
            if cfg.route in ("dense", "strain"):
                prm.update(phi_bulk_target=cfg.phi_bulk_target, densify_max_steps=cfg.densify_max_steps)
            if cfg.route == "strain":
                prm.update(strain_ratio=cfg.strain_ratio, strain_mu=cfg.strain_mu,
                           strain_inertial_number=cfg.strain_inertial_number, strain_p_cap=cfg.strain_p_cap,
                           strain_throttle_min=cfg.strain_throttle_min, strain_check_steps=cfg.strain_check_steps,
                           iso_steps=cfg.iso_steps)
                if cfg.iso_mu is not None:      # unset: the material's μ, as before the knob
                    prm.update(iso_mu=cfg.iso_mu)
        prm.update(input_parameters(cfg.settled, extra=("phi_packing",)))
        return prm

    def attach(self, O, resumed):
        self.walls, self.spheres = Walls.detect(O), Spheres(O)
        self.newton = next(e for e in O.engines if e.__class__.__name__ == "NewtonIntegrator")
        self.L0 = np.asarray(self.meta["L0"], float)
        self.mu_now = self.cfg.mu_compaction if self.cfg.route in COMPACTING else models.sphere_friction(O)
        self.dt_min = 1e-3 * models.rayleigh_dt()
        if resumed:
            at_first_tick(self.walls.after_resume(O))
            steps, phi = self.writer.series("solid_fraction") or ((), ())
            if len(phi):
                self.next_record_phi = float(phi[-1]) + self.cfg.record_phi
                self.last_record_iter = int(steps[-1])

    def begin(self, O):
        self.writer.write_particles(self.spheres.ids, self.spheres.radius)
        self.writer.set_box()
        self.writer.write_wall_ids(self.walls.ids)
        if self.cfg.route == "loose":
            dilate(O, self.walls, self.spheres, self.meta["dilation"])
        if self.cfg.route in COMPACTING:
            models.set_friction(self.cfg.mu_compaction)   # the checkpoints keep it (materials and contacts)
        else:
            self.top_wall_onto_heap(O)
        self.record()

    def top_wall_onto_heap(self, O):
        """Move the top wall down to the highest sphere (a settled heap sits well below the
        wall it was generated in), take one step under the settled gravity, and keep the
        lateral wall stress it leaves as the start of the lateral ramp (``sigma_lat0``)."""
        pos = self.spheres.positions()
        top = float(np.max(pos[:, 2] + self.spheres.radius))
        wall = O.bodies[int(self.walls.ids[2, 1])]
        wall.state.pos = (wall.state.pos[0], wall.state.pos[1], top + self.walls.half_thickness[2, 1])
        self.walls.drive(O, (False, False, False), (0.0, 0.0, 0.0))
        self.newton.gravity = (0.0, 0.0, -self.meta["g0"])
        O.step()
        s = self.walls.stress(O)
        self.meta["sigma_lat0"] = float(max(0.0, -0.5 * (s[0, 0] + s[1, 1])))

    # -- the phases ----------------------------------------------------------------------------
    def phase(self, name):
        if name in ("densify", "rehold"):
            ph = Hold(self, densify=name == "densify", name=name)
        else:
            ph = PHASES[name](self)
        ph.setup()
        self.monitor()
        self.current = (ph, int(self.O.iter), time.time())
        return ph

    def between(self, name, reason):
        """Keep each phase's cost for the summary (this run's part of it, if resumed):
        steps, wall time and the time spent in our own Python (the PyRunner ticks)."""
        ph, it0, t0 = self.current
        cost = self.meta.setdefault("phase_cost", {})
        prev = cost.get(name, (0, 0.0, 0.0))
        cost[name] = (prev[0] + int(self.O.iter) - it0, prev[1] + time.time() - t0, prev[2] + ph.hook_seconds)

    # -- what the phases share -----------------------------------------------------------------
    def monitor(self):
        """Cheap observables (no contact pass): wall stress, strain, φ."""
        obs = observe.state(self.O, self.walls, self.spheres, self.L0, self.mu_now, with_contacts=False)
        self.last_phi, self.last_p = obs["solid_fraction"], obs["mean_pressure"]
        self.last_ub = obs["unbalanced_force"]
        return obs

    def monitor_walls(self, unbalanced=True):
        """The hand-over phases' tick: wall stress, φ, p, kinetic energy and (if
        ``unbalanced``) the unbalanced force from the six walls and YADE's C++ sums; no pass
        over the spheres in Python (a third of a 300-sphere run's wall time went into the
        sphere positions of :meth:`monitor`). The unbalanced force is a pass over every body
        and interaction (0.5 ms at N = 2000, most of a tick): the load and the fade, which do
        not test it, skip it."""
        utils = import_yade().utils
        faces = self.walls.faces(self.O)
        L = faces[:, 1] - faces[:, 0]
        sig = self.walls.stress(self.O, faces)
        obs = {"stress": sig, "mean_pressure": float(C.mean_pressure(sig)), "box_size": L,
               "solid_fraction": self.spheres.volume / float(np.prod(L)),
               "kinetic_energy": float(utils.kineticEnergy())}
        self.last_phi, self.last_p = obs["solid_fraction"], obs["mean_pressure"]
        if unbalanced:
            self.last_ub = obs["unbalanced_force"] = float(utils.unbalancedForce())
        return obs

    def check(self, obs):
        """Stop with a diagnosis if the state is not finite, or the kinetic energy or the
        time step went wrong."""
        O, cfg = self.O, self.cfg
        vals = [obs["mean_pressure"], obs["kinetic_energy"], obs["solid_fraction"]]
        if not all(np.isfinite(v) for v in vals):
            raise Instability(f"non-finite state at step {O.iter}: p={vals[0]}, E_kin={vals[1]}, φ={vals[2]}")
        scale = max(obs["mean_pressure"], cfg.p_cap) * float(np.prod(obs["box_size"]))
        if obs["kinetic_energy"] > cfg.ke_max * scale:
            raise Instability(f"kinetic energy exploded at step {O.iter}: E_kin = "
                              f"{obs['kinetic_energy']:.3g} J > {cfg.ke_max:g} × p V = "
                              f"{cfg.ke_max * scale:.3g} J (dt = {O.dt:.3g} s)")
        if O.dt < self.dt_min:
            raise Instability(f"time step collapsed at step {O.iter}: dt = {O.dt:.3g} s < {self.dt_min:.3g} s")

    def record(self):
        """One full record (every schema observable) at the friction now in force; return it."""
        obs = observe.state(self.O, self.walls, self.spheres, self.L0, self.mu_now)
        observe.append(self.writer, self.O, obs)
        self.last_record_iter = self.O.iter
        self.next_record_phi = obs["solid_fraction"] + self.cfg.record_phi
        return obs

    # -- the end -------------------------------------------------------------------------------
    def summary(self, reasons):
        models.set_friction(self.meta["mu"])    # restored for the next stages
        self.mu_now = self.meta["mu"]
        obs = self.record()
        if self.cfg.require_load and obs["coordination"] < 2.0:
            self.refuse_unloaded(obs, reasons)
        self.final = obs
        states.write_record(self.writer, self.O, "final", obs, self.spheres, self.walls, self.mu_now)
        return self.summary_entries(obs, reasons)

    def refuse_unloaded(self, obs, reasons):
        """Not a solid (a jammed sphere packing has ≥ 4 contacts per sphere): the next stage
        would confine a gas and measure noise as a yield point. Close the ``.part`` with what
        was found and raise :class:`~yade_scripts.stages.skeleton.Instability`."""
        why = (f"the compressed state is no contact network: coordination {obs['coordination']:.3g} < 2, "
               f"p = {units.kPa(obs['mean_pressure']):.3g} kPa, φ = {obs['solid_fraction']:.4f}; "
               f"compaction: {reasons.get('compact', '')}")
        self.writer.summary(phi_reached=obs["solid_fraction"], phi_target_reached=False, stop=f"unstable: {why}",
                            p_final=obs["mean_pressure"], coordination_final=obs["coordination"])
        self.writer.close()
        raise Instability(why)

    def summary_entries(self, obs, reasons):
        """The ``/summary`` of the final record ``obs``: the state reached, each phase's stop
        reason and cost, and whether the assembly was left relaxed."""
        cfg = self.cfg
        out = dict(preparation=cfg.product_name, phi_reached=obs["solid_fraction"],
                   phi_bulk_final=obs["solid_fraction_bulk"],
                   p_final=obs["mean_pressure"], coordination_final=obs["coordination"],
                   coordination_nonrattler_final=obs["coordination_nonrattler"],
                   fabric_eps_final=obs["fabric_eps"], unbalanced_force_final=obs["unbalanced_force"],
                   steps=int(self.O.iter - self.meta["iter0"]))
        out.update({f"{name}_stop": reasons.get(name, "") for name in self.phases})
        for name, (steps, wall, hook) in self.meta.get("phase_cost", {}).items():
            out.update({f"{name}_steps": int(steps), f"{name}_seconds": float(wall), f"{name}_hook_seconds": float(hook)})
        if cfg.route == "compaction":
            out["phi_target_reached"] = bool(obs["solid_fraction"] >= cfg.phi_target)
        # a phase that ended at its step limit left the assembly out of equilibrium: said, kept
        out["relaxed"] = not [n for n in self.phases if "step limit" in reasons.get(n, "")]
        # the preparation keeps its fabric only from some N on (params.TESTED)
        out[schema.OUTSIDE_TESTED] = PRM.outside_tested_range(N=self.writer.parameters.get("N"))
        return out

    def finish(self, summary):
        self.O.tags[TAG_PHASE] = "done"
        save_atomic(self.O, input_checkpoint(self.out))
        super().finish(summary)

    def report(self, s):
        target = ""
        if "phi_target_reached" in s:
            target = f" (target {self.cfg.phi_target:g}{'' if s['phi_target_reached'] else ', not reached'})"
        warn = "" if s["relaxed"] else (f"; WARNING: NOT RELAXED, a phase ended at its step limit with unbalanced "
                                        f"force {s['unbalanced_force_final']:.3g} (tolerance {self.cfg.ub_tol:g})")
        return (f"{self.out} [{s['preparation']}]: φ_box = {s['phi_reached']:.4f}{target}, φ_bulk = "
                f"{s['phi_bulk_final']:.4f}, p = {units.kPa(s['p_final']):.2f} kPa, "
                f"Z = {s['coordination_final']:.2f}, ε = {s['fabric_eps_final']:.3f}{warn}"
                + (f"; {schema.untested_tag(s)}" if schema.untested_tag(s) else ""))


def settled_gravity(O):
    """Magnitude of the gravity the loaded scene's integrator acts with [m/s²] (0 if none)."""
    for e in O.engines:
        if e.__class__.__name__ == "NewtonIntegrator":
            return float(abs(e.gravity[2]))
    return 0.0


def run_compress(settled, out, model=models.DEFAULT, validate=True, quiet=False, checkpoint_seconds=180.0,
                 progress_seconds=10.0, **kw):
    """Run the compression stage; return the product path.

    ``kw`` are the fields of :class:`CompressConfig` (SI). ``validate=False`` skips the
    range checks (test scenes only).
    """
    cfg = CompressConfig(settled, out, model, **kw)
    if validate:
        cfg.validate()
    CompressStage(cfg, RunControl(checkpoint_seconds, progress_seconds, quiet)).run()
    return out
