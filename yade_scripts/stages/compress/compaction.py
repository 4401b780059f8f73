"""The strain-rate compaction (``preparation="compaction"``, kept for comparison): the
phases :class:`Compact` and :class:`Relax` (the package docstring has the protocol).
"""
from __future__ import annotations

import math

from postprocess.contract import units
from yade_scripts.stages.skeleton import StagePhase


class Compact(StagePhase):
    """Phase 1: uniform strain-rate compaction until φ_target or p_cap."""

    name = "compact"

    def __init__(self, stage):
        super().__init__(stage)
        # the jam test's window: (step, time, φ, p), in the bookkeeping a resume restores
        self.hist = stage.meta.setdefault("hist", [])

    def setup(self):
        r = self.st.meta["rate"]
        self.st.walls.drive(self.O, (False, False, False), (-r, -r, -r))

    def tick(self):
        st, cfg, m = self.st, self.cfg, self.st.meta
        obs = st.monitor()
        phi, p = obs["solid_fraction"], obs["mean_pressure"]
        st.check(obs)
        # pressure-limited strain rate: the walls slow down as p approaches p_cap, so the
        # assembly can rearrange instead of building a dynamic pressure (uniform strain:
        # the same rate on the three axes)
        rate = m["rate"] * min(1.0, max(0.0, 1.0 - p / cfg.p_cap))
        st.walls.set_goals(self.O, (-rate, -rate, -rate))
        it = self.O.iter
        if p > 0.5 * cfg.p_cap and m.get("creep_start") is None:
            # near jamming: from here on the assembly creeps
            m["creep_start"], m["creep_start_time"] = int(it), float(self.O.time)
        elif p < 0.25 * cfg.p_cap and m.get("creep_start") is not None:
            # the pressure fell back: that was a transient (e.g. a release of stored elastic
            # energy), not the jammed assembly creeping; the creep clock starts again later
            m["creep_start"] = m["creep_start_time"] = None
        t = float(self.O.time)
        self.hist.append((it, t, phi, p))
        while len(self.hist) > 2 and 3.0 * m["rate"] * (t - self.hist[1][1]) >= cfg.jam_nominal:
            self.hist.pop(0)
        if phi >= st.next_record_phi or it - st.last_record_iter >= cfg.max_record_steps:
            st.record()
        why = self.end(phi, p)
        if why:
            st.record()
            self.stop(why)
        self.runner.maybe(self)

    def end(self, phi, p):
        """The reason to end the compaction now, or None."""
        cfg, h0, m = self.cfg, self.hist[0], self.st.meta
        if phi >= cfg.phi_target:
            return f"phi_target {cfg.phi_target:g} reached (φ = {phi:.4f}, p = {units.kPa(p):.1f} kPa)"
        if (3.0 * m["rate"] * (self.O.time - h0[1]) >= cfg.jam_nominal
                and min(h[3] for h in self.hist) > 0.5 * cfg.p_cap
                and math.log(phi / h0[2]) < cfg.jam_fraction * cfg.jam_nominal):
            # jammed: for a whole window the assembly carried more than p_cap/2 while it
            # compacted by less than jam_fraction of what the unthrottled walls would impose
            return (f"jammed at φ = {phi:.4f} < phi_target {cfg.phi_target:g}: volumetric strain "
                    f"{math.log(phi / h0[2]):.2g} in {self.O.iter - h0[0]} steps "
                    f"(< {cfg.jam_fraction:g} × the nominal {cfg.jam_nominal:.2g}) with p > "
                    f"{units.kPa(cfg.p_cap) / 2:g} kPa throughout (p_cap = {units.kPa(cfg.p_cap):g} kPa)")
        if self.creep() >= cfg.creep_strain:
            return (f"creep limit: since p first reached p_cap/2 ({self.O.iter - m['creep_start']} steps) the "
                    f"unthrottled walls would have compacted by {self.creep():.3g} ≥ creep_strain "
                    f"{cfg.creep_strain:g}; φ = {phi:.4f} < phi_target {cfg.phi_target:g} "
                    f"(p = {units.kPa(p):.1f} kPa)")
        return None

    def creep(self):
        """Volumetric strain the unthrottled walls would have imposed since the creep began."""
        t0 = self.st.meta.get("creep_start_time")
        return 0.0 if t0 is None else 3.0 * self.st.meta["rate"] * (self.O.time - t0)

    def progress(self):
        st, cfg = self.st, self.cfg
        phi0 = st.meta["phi0"]
        fphi = (st.last_phi - phi0) / max(1e-9, cfg.phi_target - phi0)
        fp = math.log1p(max(0.0, units.kPa(st.last_p))) / math.log1p(units.kPa(cfg.p_cap))
        fs = self.creep() / cfg.creep_strain
        return max(0.0, min(1.0, max(fphi, 0.9 * fp, fs)))

    def status(self):
        return f"φ={self.st.last_phi:.4f}/{self.cfg.phi_target:g} p={units.kPa(self.st.last_p):.2f} kPa"


class Relax(StagePhase):
    """Phase 2: walls at rest (or a stress servo at p_cap) until the unbalanced force is
    below ``ub_tol``."""

    name = "relax"

    def setup(self):
        cfg = self.cfg
        if cfg.relax == "servo":
            # hold the mean pressure: the walls follow the assembly as it relaxes
            g = -cfg.p_cap
            self.st.walls.drive(self.O, (True, True, True), (g, g, g))
        else:
            self.st.walls.drive(self.O, (False, False, False), (0.0, 0.0, 0.0))
        self.start = self.st.meta.setdefault("relax_start", int(self.O.iter))

    def tick(self):
        st, cfg = self.st, self.cfg
        obs = st.monitor()
        st.check(obs)
        if self.O.iter - st.last_record_iter >= cfg.relax_record_steps:
            st.record()
        ub = obs["unbalanced_force"]
        n = self.O.iter - self.start
        held = cfg.relax != "servo" or abs(obs["mean_pressure"] - cfg.p_cap) < cfg.servo_tol * cfg.p_cap
        if n >= cfg.relax_min_steps and ub < cfg.ub_tol and held:
            st.record()
            self.stop(f"relaxed ({cfg.relax}): unbalanced force {ub:.3g} < {cfg.ub_tol:g} after {n} steps"
                      + (f", p = {units.kPa(obs['mean_pressure']):.2f} kPa" if cfg.relax == "servo" else ""))
        elif n >= cfg.relax_max_steps:
            st.record()
            self.stop(f"relax ({cfg.relax}) step limit {cfg.relax_max_steps} reached with unbalanced force "
                      f"{ub:.3g}, p = {units.kPa(obs['mean_pressure']):.2f} kPa")
        self.runner.maybe(self)

    def progress(self):
        return min(1.0, (self.O.iter - self.start) / max(1, self.cfg.relax_max_steps))

    def status(self):
        st = self.st
        return f"φ={st.last_phi:.4f} p={units.kPa(st.last_p):.2f} kPa unbalanced={st.last_ub:.3g}"
