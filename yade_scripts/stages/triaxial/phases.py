"""The two phases of the triaxial test (the package docstring has the protocol).

:class:`Confine` stress-controls the six walls at −P until they and the unbalanced force
settle; :class:`Shear` drives z at a constant strain rate with x and y at the lateral
stress that holds p = P, and stops at the q_T plateau or the strain limit. Each reads its
knobs from the stage's frozen configuration and its state from the stage's ``meta``.
"""
from __future__ import annotations

import math
import time

import numpy as np

from postprocess.contract import conventions as C
from postprocess.contract import units
from postprocess.yieldpoint import peak as PK
from yade_scripts.core.yadeenv import import_yade
from yade_scripts.scene import models
from yade_scripts.stages.skeleton import Instability, StagePhase
from yade_scripts.stages.triaxial.checks import check_energy, check_finite
from yade_scripts.stages.triaxial.creep import CreepCheck
from yade_scripts.stages.triaxial.records import pstats_add, pstats_summary
from yade_scripts.stages.triaxial.schedule import rate_factor


class Confine(StagePhase):
    """Phase 1: the six walls stress-controlled at −P until the wall stresses and the
    unbalanced force settle."""

    every_from = "control_every"

    name = "confine"

    def __init__(self, stage):
        super().__init__(stage)
        self.err = float("inf")
        self.last_ub = float("nan")
        self.creep = CreepCheck(stage.O, stage.cfg, stage.meta, self.volume)

    def volume(self):
        """The box's volume now [m³]."""
        faces = self.st.walls.faces(self.O)
        return float(np.prod(faces[:, 1] - faces[:, 0]))

    def setup(self):
        m = self.st.meta
        self.ramp = m.get("confine_ramp_steps", 0)     # the stage's load() set it (kept over a resume)
        if self.ramp and "confine_ramp_start" not in m:
            m["confine_ramp_start"] = int(self.O.iter)
        if self.cfg.confine_frictionless:    # no tangential force at the shear's start (docs/yield.md)
            models.set_friction(0.0)
        g = -self.goal()
        self.st.walls.drive(self.O, (True, True, True), (g, g, g))
        self.last_goal = g
        self.start = self.O.iter
        self.k0 = None   # the checks' clock: its step count at the first tick (below)
        self.ticks = 0
        if "confine_L0" not in self.st.meta:   # the compressed state's box (kept over a resume)
            faces = self.st.walls.faces(self.O)
            self.st.meta["confine_L0"] = (faces[:, 1] - faces[:, 0]).tolist()

    def goal(self):
        """The mean-pressure goal now [Pa]: P, or on the ramp p_start (P/p_start)^(n/ramp)."""
        cfg, m = self.cfg, self.st.meta
        if not self.ramp:
            return cfg.P
        x = (self.O.iter - m["confine_ramp_start"]) / self.ramp
        p0 = m["confine_p_start"]
        return cfg.P if x >= 1.0 else p0 * (cfg.P / p0) ** max(0.0, x)

    def tick(self):
        st, cfg = self.st, self.cfg
        ramping = bool(self.ramp) and self.O.iter - st.meta["confine_ramp_start"] <= self.ramp
        if self.ramp:
            # the last tick on the ramp may fall short of its end: the goal is set once more, to P
            g = -self.goal()
            if g != self.last_goal:
                st.walls.set_goals(self.O, (g, g, g))
                self.last_goal = g
        sig = st.walls.stress(self.O)
        d = -np.diagonal(sig)
        self.err = float(np.max(np.abs(d - cfg.P)) / cfg.P)
        check_finite(self.O, sig)
        n = self.O.iter - self.start
        # the checks count ticks: n itself on a fresh start, while a scene resumed from a checkpoint
        # saved between two ticks ticks off the multiples of `every` (n = 9, 19, …: no check ever ran)
        if self.k0 is None:
            self.k0 = self.every * round(n / self.every)
        k = self.k0 + self.ticks * self.every
        self.ticks += 1
        if k % (10 * self.every) == 0:
            check_energy(self.O, cfg, st.walls)
        if (k % (10 * self.every) == 0 and n >= cfg.confine_min_steps and not ramping
                and self.err < cfg.confine_tol):
            self.confined(n)
        every = cfg.confine_record_every
        if every and not self.stop_reason and (k - self.every) % every == 0:
            st.record_confinement()         # the confined state itself: at the end of the phase
        if n > cfg.confine_max_steps:
            raise Instability(f"confinement did not converge in {n} steps: wall stresses "
                              f"{units.kPa(d).round(2).tolist()} kPa vs P = {units.kPa(cfg.P):g} kPa, "
                              f"unbalanced force {self.last_ub:.3g}")
        self.runner.maybe(self)

    def confined(self, n):
        """The wall stresses are at P: stop if the unbalanced force is small too (a pass over
        every body and interaction, so only tested then)."""
        self.last_ub = ub = import_yade().utils.unbalancedForce()
        if ub < self.cfg.ub_tol:
            why = f"confined: wall stresses within {self.err:.2%} of P, unbalanced force {ub:.3g} after {n} steps"
            if self.creep.active:            # then held at P until the creep is small (creep.py)
                more = self.creep.verdict()
                if more is None:
                    return
                why += f"; {more}"
            self.stop(why)

    def progress(self):
        # log-distance of the wall stresses from P, from 100 % off to the tolerance
        tol = self.cfg.confine_tol
        e = min(1.0, max(self.err, tol))
        return max(0.0, min(1.0, math.log(1.0 / e) / math.log(1.0 / tol)))

    def status(self):
        return f"max |σ_ii − P|/P = {self.err:.3g}"


class Shear(StagePhase):
    """Phase 2: z strain-rate controlled, x and y at the lateral stress that holds p = P;
    records every ``record_strain``; stops at the q_T plateau, when it has peaked and keeps
    softening without one, or at the strain limit."""

    every_from = "control_every"

    name = "shear"

    def __init__(self, stage):
        super().__init__(stage)
        # the parts of ``hook_seconds`` spent in the records and in the plateau checks [s]
        self.record_seconds = self.plateau_seconds = 0.0

    def setup(self, started):
        st, P = self.st, self.cfg.P
        sig = st.walls.stress(self.O)
        lat = 0.5 * (-3.0 * P - sig[2, 2])
        # a loaded checkpoint has no forces until its first step: keep its saved goals
        goals = self.st.walls.goals(self.O)
        lateral = (goals[0], goals[1]) if started else (lat, lat)
        st.walls.drive(self.O, (True, True, False), (*lateral, -self.rate(st.last_eq)))

    def rate(self, eq):
        """The axial strain rate at ε_q = ``eq`` [1/s]: the target's, slower at the start (schedule.py)."""
        cfg = self.cfg
        return self.st.meta["rate"] * rate_factor(eq, cfg.start_factor, cfg.start_from, cfg.start_to)

    def tick(self):
        st, cfg, O = self.st, self.cfg, self.O
        faces = st.walls.faces(O)
        sig = st.walls.stress(O, faces)
        check_finite(O, sig)
        p = -sig.trace() / 3.0
        dev = (p - cfg.P) / cfg.P
        eq = float(C.deviatoric_strain(np.log((faces[:, 1] - faces[:, 0]) / st.L0)))
        self.hold_pressure(p, sig, self.rate(eq))
        pstats_add(st.meta["pstats"], dev)
        st.last_eq, st.last_p = eq, p
        PK.update(st.meta["peak"], eq, sig.diagonal())   # O(1): the peak between the records
        self.check(dev, eq, p, sig)
        if (O.iter // self.every) % 10 == 0:
            check_energy(O, cfg, st.walls)
        st.vtk_maybe(eq)
        st.fine.maybe(faces, eq)
        if eq >= st.next_eq:
            why = self.record(eq)
            if why:
                self.stop(why)
                return
        self.runner.maybe(self)

    def hold_pressure(self, p, sig, rate):
        """Set the lateral goals for constant mean pressure: σ_xx + σ_yy + σ_zz = −3P with
        σ_xx = σ_yy (tension-positive), plus a slow integral term that removes the servo's
        steady lag (+0.18 % of P without); the axial goal the strain rate ``rate`` [1/s]."""
        cfg, m = self.cfg, self.st.meta
        m["p_integral"] = m.get("p_integral", 0.0) + cfg.p_gain * 1.5 * (p - cfg.P)
        lat = 0.5 * (-3.0 * cfg.P - sig[2, 2]) + m["p_integral"]
        self.st.walls.set_goals(self.O, (lat, lat, -rate))

    def record(self, eq):
        """Record, check for the plateau every ``plateau_every`` records and for the strain
        limit; return the reason to stop, or None. The time of each part is kept."""
        st, cfg = self.st, self.cfg
        t0 = time.perf_counter()
        st.record()
        t1 = time.perf_counter()
        checked = st.n_records % cfg.plateau_every == 0
        why = st.plateau_stop() if checked else None
        if why is None and checked:
            why = st.softening_stop()   # peaked and softening, no plateau: stop with that verdict
        t2 = time.perf_counter()
        self.record_seconds += t1 - t0
        self.plateau_seconds += t2 - t1
        if why is None and eq >= cfg.max_strain:
            why = f"strain limit: ε_q = {eq:.4f} ≥ max_strain {cfg.max_strain:g}"
        return why

    def check(self, dev, eq, p, sig):
        cfg, O = self.cfg, self.O
        if abs(dev) > cfg.p_tol and eq > cfg.p_tol_after:
            hint = ("; a small stiff packing (a crystal) peaks within ε_q ≈ 5e-4 and oscillates in "
                    "stick-slip at the random packings' rate: shear it slower, I ≤ 1e-5 (docs/own-packing.md, "
                    "\"A crystal check\")" if cfg.preparation == "none" else "")
            raise Instability(f"mean pressure drifted at step {O.iter}: p = {units.kPa(p):.2f} kPa, "
                              f"{dev:+.2%} from P = {units.kPa(cfg.P):g} kPa (tolerance ±{cfg.p_tol:.0%}); "
                              f"wall stresses {units.kPa(np.diagonal(sig)).round(2).tolist()} kPa, dt = "
                              f"{O.dt:.3g} s{hint}")
        if O.dt < self.st.dt_min:
            raise Instability(f"time step collapsed at step {O.iter}: dt = {O.dt:.3g} s < "
                              f"{self.st.dt_min:.3g} s (0.1 × the confined state's {self.st.meta['dt_ref']:.3g} s)")

    def progress(self):
        return max(0.0, min(1.0, self.st.last_eq / self.cfg.max_strain))

    def status(self):
        st = self.st
        qp = st.last_qp if st.last_qp is not None else float("nan")
        return (f"ε_q={st.last_eq:.4f} q/p={qp:.3f} p={units.kPa(st.last_p):.1f} kPa "
                f"(rms dev {pstats_summary(st.meta['pstats'])['rms']:.2%})")
