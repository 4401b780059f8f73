"""The strain route (``aniso-dense`` and the fabric series): after the hand-over, a
frictionless densification at a lateral strain ratio, then the walls brought back to an
isotropic stress with the friction restored. The phases :class:`Strain` and
:class:`Isotropize`; a last :class:`~yade_scripts.stages.compress.handover.Hold` (``rehold``)
ends the route.

*strain* — friction ``strain_mu`` (0), gravity off, every wall strain-rate controlled: the
volumetric rate ε̇_v = I_v √(p_handover/ρ)/d (I_v = ``strain_inertial_number``) is shared by
every ratio r = ``strain_ratio``, the vertical walls move at ε̇_z = ε̇_v/(1 + 2r) and the lateral
ones at r ε̇_z (compression-positive: r < 0 moves the lateral walls out; r < −1/2 moves the
vertical walls out, the lateral ones in). The rate is scaled by max(``strain_throttle_min``,
1 − p/``strain_p_cap``) so that the assembly rearranges instead of jamming at a dynamic
pressure. The walls stop when the bulk solid fraction (measured every ``strain_check_steps``)
reaches ``phi_bulk_target``. At high density the fabric follows the stress (ε ≈ 0.25 q/p), so
r sets ε: docs/preparations.md.

*isotropize* — μ restored (or ``iso_mu``), the six walls stress-controlled, the lateral and vertical goals
going geometrically from the wall stresses to ``p_handover`` over ``iso_steps``; the deviator
never changes sign on the way (the goal of the trailing axis is capped by the leading axis's
stress): the fabric is lost on any path where the other stress leads (docs/compress.md).
"""
from __future__ import annotations

import math

import numpy as np

from postprocess.contract import measures, units
from yade_scripts.scene import models
from yade_scripts.stages.skeleton import StagePhase

#: the lowest wall stress a geometric goal starts from [Pa] (a wall that lost its contacts)
MIN_GOAL = 1e3


class Strain(StagePhase):
    """Strain route 1: the frictionless densification at a lateral strain ratio (module docstring)."""

    name = "strain"

    def __init__(self, stage):
        super().__init__(stage)
        self.ticks = 0

    def setup(self):
        st, cfg, m = self.st, self.cfg, self.st.meta
        self.start = m.setdefault("strain_start", int(self.O.iter))
        m.setdefault("strain_rate", volumetric_rate(cfg, m["rho"], m["d"]))
        st.newton.gravity = (0.0, 0.0, 0.0)
        st.mu_now = cfg.strain_mu
        models.set_friction(cfg.strain_mu)     # the checkpoints keep it (materials and contacts)
        self.drive(st.last_p)

    def drive(self, p):
        """Set the walls' strain rates for the mean wall stress ``p`` [Pa] (the throttle)."""
        cfg = self.cfg
        ev = self.st.meta["strain_rate"] * max(cfg.strain_throttle_min, 1.0 - p / cfg.strain_p_cap)
        ez, ex = axis_rates(ev, cfg.strain_ratio)
        self.st.walls.drive(self.O, (False, False, False), (-ex, -ex, -ez))

    def tick(self):
        st, cfg = self.st, self.cfg
        obs = st.monitor_walls(unbalanced=False)
        st.check(obs)
        self.drive(obs["mean_pressure"])
        self.ticks += 1
        n = self.O.iter - self.start
        if self.O.iter - st.last_record_iter >= cfg.record_steps:
            st.record()
        if self.ticks % max(1, cfg.strain_check_steps // cfg.tick_every) == 0:
            phib = measures.bulk_solid_fraction(st.spheres.positions(), st.spheres.radius, st.walls.faces(self.O))
            st.meta["strain_phi_bulk"] = float(phib)
            if phib >= cfg.phi_bulk_target:
                self.halt(f"densified: φ_bulk = {phib:.4f} ≥ {cfg.phi_bulk_target:g} after {n} steps at lateral "
                          f"strain ratio {cfg.strain_ratio:g}, μ = {cfg.strain_mu:g}, p = "
                          f"{units.kPa(obs['mean_pressure']):.1f} kPa")
        if n >= cfg.densify_max_steps and self.stop_reason is None:
            self.halt(f"strain step limit {cfg.densify_max_steps} reached: φ_bulk = "
                      f"{st.meta.get('strain_phi_bulk', float('nan')):.4f} < {cfg.phi_bulk_target:g}")
        self.runner.maybe(self)

    def halt(self, why):
        """Stop the walls, record, and end the phase with ``why``."""
        self.st.walls.drive(self.O, (False, False, False), (0.0, 0.0, 0.0))
        self.st.record()
        self.stop(why)

    def progress(self):
        m, cfg = self.st.meta, self.cfg
        if "strain_phi_bulk" not in m:
            return 0.0
        phi = m["strain_phi_bulk"]
        phi0 = m.setdefault("strain_phi0", phi)     # the first measurement
        if not cfg.phi_bulk_target > phi0:
            return min(1.0, (self.O.iter - self.start) / cfg.densify_max_steps)
        return max(0.0, min(1.0, (phi - phi0) / (cfg.phi_bulk_target - phi0)))

    def status(self):
        phib = self.st.meta.get("strain_phi_bulk", float("nan"))
        return f"φ_bulk={phib:.4f}/{self.cfg.phi_bulk_target:g} p={units.kPa(self.st.last_p):.1f} kPa"


class Isotropize(StagePhase):
    """Strain route 2: μ restored, the goals ramped geometrically to ``p_handover`` (module docstring)."""

    name = "isotropize"

    def setup(self):
        st, m = self.st, self.st.meta
        st.mu_now = m["mu"] if self.cfg.iso_mu is None else self.cfg.iso_mu
        models.set_friction(st.mu_now)
        self.start = m.setdefault("iso_start", int(self.O.iter))
        if "iso_from" not in m:
            s = np.maximum(-np.diag(st.walls.stress(self.O)), MIN_GOAL)
            m["iso_from"] = [float(0.5 * (s[0] + s[1])), float(s[2])]
        lat0, z0 = m["iso_from"]
        tsc = st.walls.tsc(self.O)
        tsc.max_vel, tsc.wall_back_activated = self.cfg.wall_speed, True
        st.walls.drive(self.O, (True, True, True), (-lat0, -lat0, -z0))

    def tick(self):
        st, cfg = self.st, self.cfg
        n = self.O.iter - self.start
        x = min(1.0, n / max(1, cfg.iso_steps))
        obs = st.monitor_walls(unbalanced=False)
        st.check(obs)
        lat, z = isotropic_goals(st.meta["iso_from"], cfg.p_handover, x, -np.diag(obs["stress"]))
        st.walls.set_goals(self.O, (-lat, -lat, -z))
        if self.O.iter - st.last_record_iter >= cfg.record_steps:
            st.record()
        if x >= 1.0:
            st.record()
            lat0, z0 = st.meta["iso_from"]
            self.stop(f"goals ramped from (lateral {units.kPa(lat0):.1f}, vertical {units.kPa(z0):.1f}) kPa to "
                      f"{units.kPa(cfg.p_handover):g} kPa in {n} steps")
        self.runner.maybe(self)

    def progress(self):
        return min(1.0, (self.O.iter - self.start) / max(1, self.cfg.iso_steps))

    def status(self):
        return f"p={units.kPa(self.st.last_p):.1f} kPa"


def volumetric_rate(cfg, rho, d):
    """The strain route's volumetric strain rate ε̇_v = I_v √(p_handover/ρ)/d [1/s] (``rho``
    [kg/m³] the grains' density, ``d`` [m] their mean diameter)."""
    return cfg.strain_inertial_number * math.sqrt(cfg.p_handover / rho) / d


def axis_rates(ev, r):
    """Vertical and lateral compressive strain rates [1/s] of the volumetric rate ``ev`` at the
    lateral strain ratio ``r``: ε̇_z = ε̇_v/(1 + 2r), ε̇_lateral = r ε̇_z (so ε̇_z + 2 ε̇_lateral = ε̇_v)."""
    ez = ev / (1.0 + 2.0 * r)
    return ez, r * ez


def isotropic_goals(start, P, x, stress):
    """The lateral and vertical goals [Pa, compression-positive] at the fraction ``x`` of the
    isotropisation from ``start`` = (lateral, vertical) to ``P``: geometric, and the goal of the
    trailing axis never above the leading axis's wall stress now (``stress``, the three diagonal
    wall stresses, compression-positive), so that the deviator keeps its sign."""
    lat0, z0 = start
    lat, z = lat0 * (P / lat0) ** x, z0 * (P / z0) ** x
    if x < 1.0:
        if z0 >= lat0:
            lat = min(lat, max(float(stress[2]), MIN_GOAL))
        else:
            z = min(z, max(0.5 * float(stress[0] + stress[1]), MIN_GOAL))
    return lat, z
