"""The load hand-over (``preparation="handover"``, the default) and the dense preparation:
the phases :class:`Load`, :class:`Fade` and :class:`Hold` (the package docstring has the
protocol). The dense preparation is the hand-over with a frictionless
``Hold(densify=True)`` (phase ``densify``) before the last hold.
"""
from __future__ import annotations

import numpy as np

from postprocess.contract import units
from yade_scripts.scene import models
from yade_scripts.stages.skeleton import Instability, StagePhase


class Load(StagePhase):
    """Hand-over 1: the walls load the settled heap with its gravity still on.

    All walls stress-controlled (the floor fixed while gravity acts); the top wall's goal
    rises linearly from 0 to ``p_handover`` over ``load_steps``, the lateral walls' from
    their settled stress, never above ``lateral_ratio`` × the mean vertical wall stress
    (a lateral stress ahead of the vertical one erases the fabric: docs/compress.md).
    """

    name = "load"

    def setup(self):
        m = self.st.meta
        fresh = "load_start" not in m
        self.start = m.setdefault("load_start", int(self.O.iter))
        tsc = self.st.walls.tsc(self.O)
        tsc.max_vel = self.cfg.wall_speed
        tsc.wall_back_activated = m["g0"] == 0.0     # TSC's "back" wall is the floor (z lo)
        self.st.newton.gravity = (0.0, 0.0, -m["g0"])
        # a resumed scene has no forces before its first step: keep the goals it was saved with
        goals = self.goals() if fresh else (tsc.goal1, tsc.goal2, tsc.goal3)
        self.st.walls.drive(self.O, (True, True, True), goals)

    def goals(self, stress=None):
        """The three stress goals now (tension-positive) [Pa]; ``stress``: the wall stress now,
        if measured already."""
        cfg, m = self.cfg, self.st.meta
        x = min(1.0, (self.O.iter - self.start) / cfg.load_steps)
        gz = x * cfg.p_handover
        lat = m["sigma_lat0"] + x * (cfg.p_handover - m["sigma_lat0"])
        if m["g0"] > 0.0:
            s = self.st.walls.stress(self.O) if stress is None else stress
            lat = min(lat, cfg.lateral_ratio * max(0.0, -s[2, 2]))
        else:
            gz = lat = max(gz, lat)
        return (-lat, -lat, -gz)

    def tick(self):
        st, cfg = self.st, self.cfg
        obs = st.monitor_walls(unbalanced=False)
        st.check(obs)
        st.walls.set_goals(self.O, self.goals(obs["stress"]))
        if self.O.iter - st.last_record_iter >= cfg.record_steps:
            st.record()
        sig = -np.diag(obs["stress"])
        if self.O.iter - self.start >= cfg.load_steps and sig.min() >= (1 - cfg.servo_tol) * cfg.p_handover:
            st.record()
            self.stop(f"loaded to p = {units.kPa(obs['mean_pressure']):.1f} kPa in {self.O.iter - self.start} "
                      f"steps (goal {units.kPa(cfg.p_handover):g} kPa)")
        elif self.O.iter - self.start >= 3 * cfg.load_steps:
            raise Instability(f"the walls did not reach {units.kPa(cfg.p_handover):g} kPa in "
                              f"{3 * cfg.load_steps} steps: wall stresses {units.kPa(sig).round(1).tolist()} kPa")
        self.runner.maybe(self)

    def progress(self):
        return min(1.0, (self.O.iter - self.start) / self.cfg.load_steps)

    def status(self):
        return f"p={units.kPa(self.st.last_p):.1f}/{units.kPa(self.cfg.p_handover):g} kPa"


class Fade(StagePhase):
    """Hand-over 2: gravity fades linearly to 0 over ``fade_steps`` under the wall servo at
    ``p_handover``; then the floor is released (all six walls stress-controlled)."""

    name = "fade"

    def setup(self):
        self.start = self.st.meta.setdefault("fade_start", int(self.O.iter))
        g = -self.cfg.p_handover
        self.st.walls.tsc(self.O).max_vel = self.cfg.wall_speed
        self.st.walls.drive(self.O, (True, True, True), (g, g, g))

    def tick(self):
        st, cfg, g0 = self.st, self.cfg, self.st.meta["g0"]
        x = min(1.0, (self.O.iter - self.start) / max(1, cfg.fade_steps)) if g0 > 0 else 1.0
        st.newton.gravity = (0.0, 0.0, -g0 * (1.0 - x))
        obs = st.monitor_walls(unbalanced=False)
        st.check(obs)
        if self.O.iter - st.last_record_iter >= cfg.record_steps:
            st.record()
        if x >= 1.0:
            st.newton.gravity = (0.0, 0.0, 0.0)
            st.walls.tsc(self.O).wall_back_activated = True
            st.record()
            self.stop("no gravity to fade" if g0 == 0 else
                      f"gravity faded from {g0:.4g} m/s² to 0 in {self.O.iter - self.start} steps")
        self.runner.maybe(self)

    def progress(self):
        return min(1.0, (self.O.iter - self.start) / max(1, self.cfg.fade_steps))

    def status(self):
        return f"g={-self.st.newton.gravity[2]:.4g} m/s² p={units.kPa(self.st.last_p):.1f} kPa"


class Hold(StagePhase):
    """Isotropic stress servo at ``p_handover`` (all six walls) until the unbalanced force is
    below ``ub_tol`` and every wall stress is within ``servo_tol`` of the goal. ``densify``
    (the dense preparation) holds frictionless until φ_bulk ≥ ``phi_bulk_target`` first."""

    name = "hold"

    def __init__(self, stage, densify=False, name=None):
        super().__init__(stage)
        self.densify = densify
        if densify or name:
            self.name = name or "densify"     # the strain route's last hold is ``rehold``

    def setup(self):
        self.start = self.st.meta.setdefault(f"{self.name}_start", int(self.O.iter))
        g = -self.cfg.p_handover
        tsc = self.st.walls.tsc(self.O)
        tsc.max_vel, tsc.wall_back_activated = self.cfg.wall_speed, True
        self.st.newton.gravity = (0.0, 0.0, 0.0)
        self.st.walls.drive(self.O, (True, True, True), (g, g, g))
        self.st.mu_now = 0.0 if self.densify else self.st.meta["mu"]
        models.set_friction(self.st.mu_now)     # the checkpoints keep it (materials and contacts)

    def tick(self):
        st, cfg = self.st, self.cfg
        obs = st.monitor_walls()
        st.check(obs)
        n = self.O.iter - self.start
        if self.O.iter - st.last_record_iter >= cfg.record_steps:
            rec = st.record()
            if self.densify and rec["solid_fraction_bulk"] >= cfg.phi_bulk_target:
                self.stop(f"densified: φ_bulk = {rec['solid_fraction_bulk']:.4f} ≥ {cfg.phi_bulk_target:g} "
                          f"after {n} frictionless steps (φ_box = {rec['solid_fraction']:.4f})")
        held = np.all(np.abs(-np.diag(obs["stress"]) / cfg.p_handover - 1.0) < cfg.servo_tol)
        limit = cfg.densify_max_steps if self.densify else cfg.hold_max_steps
        if not self.densify and n >= cfg.relax_min_steps and obs["unbalanced_force"] < cfg.ub_tol and held:
            st.record()
            self.stop(f"held at p = {units.kPa(obs['mean_pressure']):.1f} kPa: unbalanced force "
                      f"{obs['unbalanced_force']:.3g} < {cfg.ub_tol:g} after {n} steps")
        elif n >= limit and self.stop_reason is None:
            st.record()
            self.stop(f"{self.name} step limit {limit} reached: unbalanced force {obs['unbalanced_force']:.3g}, "
                      f"p = {units.kPa(obs['mean_pressure']):.1f} kPa, φ = {obs['solid_fraction']:.4f}")
        self.runner.maybe(self)

    def progress(self):
        limit = self.cfg.densify_max_steps if self.densify else self.cfg.hold_max_steps
        return min(1.0, (self.O.iter - self.start) / limit)

    def status(self):
        return f"φ={self.st.last_phi:.4f} p={units.kPa(self.st.last_p):.1f} kPa unbalanced={self.st.last_ub:.3g}"
