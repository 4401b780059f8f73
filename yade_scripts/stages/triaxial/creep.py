"""The confinement's equilibration: hold at P until the confined state stops creeping.

Once the wall stresses are at P and the unbalanced force is small (the confinement's first end
condition), contacts still slide: the confined state creeps, in time, whatever the strain rate
the shear will have. That creep is frictional dissipation the elastic-limit measure would read
as yield (docs/yield.md, "Rate"). So the confinement goes on, the contact law's dissipation
accounting on (:func:`yade_scripts.scene.fine.energy_on`), and every ``creep_window`` steps
the dissipation rate r [J/s] is compared with what the measure can tolerate:

    share = r t_ref / (level p V)  <  creep_tol,

t_ref the time the shear takes to strain to ``creep_strain`` (the elastic limit's scale, at
the slow start's rate: :func:`~yade_scripts.stages.triaxial.schedule.time_to_strain`) and
level the measure's (:data:`postprocess.yieldpoint.elastic.DEFAULT_LEVEL`): the creep
over the elastic range is then below ``creep_tol`` of the yield level. The check gives up
after ``creep_max_steps`` (the product says so). A frictionless confinement has no
dissipation to wait for. The state lives in the stage's ``meta["creep"]`` (kept over a resume).
"""
from __future__ import annotations

import numpy as np

from postprocess.yieldpoint.elastic import DEFAULT_LEVEL, hold_creep_rate
from yade_scripts.scene.fine import energy_on, friction_dissipation
from yade_scripts.stages.triaxial.schedule import creep_share, time_to_strain


def reference_time(cfg, rate):
    """t_ref [s]: the shear's time to ``cfg.creep_strain`` at the target ``rate`` [1/s] and the slow start."""
    return time_to_strain(cfg.creep_strain, rate, cfg.start_factor, cfg.start_from, cfg.start_to)


class CreepCheck:
    """The equilibration's verdict at the confinement's checks (:meth:`verdict`)."""

    def __init__(self, O, cfg, meta, volume):
        self.O, self.cfg, self.meta, self.volume = O, cfg, meta, volume

    @property
    def active(self):
        """The check applies: a tolerance is set and the confinement has friction."""
        return bool(self.cfg.creep_tol) and not self.cfg.confine_frictionless

    def verdict(self):
        """Called while the first end condition holds: the stop reason once the creep is small
        (or the check gave up), else None (hold on)."""
        O, cfg, m = self.O, self.cfg, self.meta
        c = m.get("creep")
        if c is None:                         # start: the accounting on, the first reading
            if not energy_on(O):
                return "no dissipation accounting in this contact law: creep not checked"
            m["creep"] = {"start": int(O.iter), "last": [int(O.iter), float(O.time), friction_dissipation(O)],
                          "t_ref": reference_time(cfg, m["rate"]), "shares": []}
            return None
        it, t, D = int(O.iter), float(O.time), friction_dissipation(O)
        i0, t0, D0 = c["last"]
        if it - i0 < cfg.creep_window:
            return None
        share = creep_share((D - D0) / (t - t0), cfg.P, self.volume(), c["t_ref"], DEFAULT_LEVEL["dissipation"])
        c["shares"].append([it, share])
        c["last"] = [it, t, D]
        held = it - c["start"]
        if share < cfg.creep_tol:
            return (f"equilibrated: the creep over the elastic range is {share:.3g} of the yield level "
                    f"(< {cfg.creep_tol:g}) after {held} steps at P")
        if held >= cfg.creep_max_steps:
            return (f"creep check gave up after {held} steps at P: the creep over the elastic range is "
                    f"still {share:.3g} of the yield level (> {cfg.creep_tol:g})")
        return None


def rate(meta):
    """The confined state's creep w_c [1/s] at the hold's last reading: its dissipation rate over
    p V (:func:`postprocess.yieldpoint.elastic.hold_creep_rate`), the baseline the elastic limit
    subtracts in time (:func:`postprocess.yieldpoint.elastic.elastic_limit`); 0 with no reading
    (no hold, or a frictionless confinement)."""
    c = meta.get("creep")
    if not c or not c["shares"]:
        return 0.0
    return hold_creep_rate(c["shares"][-1][1], c["t_ref"])


def summary(meta):
    """The equilibration's ``/summary`` entries: steps held, the last creep share, its readings."""
    c = meta.get("creep")
    if not c:
        return {"confine_creep_steps": 0}
    shares = np.array(c["shares"], float).reshape(-1, 2)
    return {"confine_creep_steps": int(c["last"][0] - c["start"]),
            "confine_creep_share": float(shares[-1, 1]) if len(shares) else None,
            "confine_creep_shares": shares[:, 1].tolist() if len(shares) else None,
            "confine_creep_t_ref": float(c["t_ref"]), "confine_creep_rate": rate(meta)}
