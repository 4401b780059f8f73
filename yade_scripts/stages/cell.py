"""A periodic sample for the cell boundary: packing → periodic cell → compaction in the cell.

    python -m yade_scripts.stages.cell --packing runs/packings/iso-N1000-s1.h5 --model hertz \\
        --out runs/iso-N1000-s1-periodic/hertz/compressed.h5

The product is a ``compress`` product (same schema) and ``compressed.yade.gz`` beside it,
the input of ``python -m yade_scripts.stages.triaxial --boundary periodic``. Protocol (docs/periodic.md,
"The periodic cell"):

0. *the sample* — a packing periodic in all three axes (Jodrey–Tory) goes into the cell as
   it is. A packing with a floor (the Powell deposit: periodic in x and y) gives its bulk
   slab: the spheres whose centres lie between ``slab_floor`` mean diameters above the
   lowest centre and ``slab_top`` below the highest (the floor layer and the loose free
   surface go); the slab's height is the cell's z period. Where a sphere near the top then
   overlaps the image of one near the bottom, the upper one is removed; the seam that is
   left (a slightly looser layer) heals in the compaction that follows.
1. *compact* — friction ``mu_compaction``, the cell's z axis contracts at
   ε̇_c = I_c sqrt(p_cap/ρ)/d and x, y at ``lateral_ratio`` × ε̇_c, scaled by
   ``max(0, 1 − p/p_cap)`` — the walled compression's law (:mod:`yade_scripts.stages.compress`,
   "compaction") in a cell — until p ≥ (1 − ``servo_tol``) p_cap.
2. *hold* — each axis stress-controlled at p_cap (the cell servo,
   :class:`yade_scripts.scene.boundary.PeriodicCell`), friction still ``mu_compaction``, until the
   unbalanced force is below ``ub_tol`` and every normal stress within ``servo_tol`` of p_cap
   (at least ``hold_min_steps``, at most ``hold_max_steps``).
3. friction restored to the material's μ, a last record, the checkpoint, the product.

The compaction target is the stress p_cap = 50 kPa in equilibrium, not a solid fraction; the
friction and the strain path set the state (docs/study.md, "Matched states"). Defaults, per
sample (:data:`ROUTES`):

* a slab (the Powell deposit's bulk): μ_c = 0.1, z alone (``lateral_ratio`` = 0, the
  deposit loaded along gravity's axis at constant lateral size). At 800 kPa this gives the
  walled hand-over's bulk: φ 0.613 against φ_bulk 0.617, ε 0.030 against ε_bulk 0.046 (N =
  1000 slab against the N = 2000 box, seed 1). Frictionless and isotropic instead (μ_c = 0,
  ratio 1: the state of the walled ``dense`` preparation, φ ≈ 0.64, ε ≈ 0) is
  ``--mu-compaction 0 --lateral-ratio 1``;
* a cube (Jodrey–Tory, isotropic by construction): frictionless and isotropic; it jams near
  random close packing, φ ≈ 0.646, the walled iso hand-over's φ_bulk 0.639.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import dataclass

import numpy as np

from postprocess.contract import schema, units
from yade_scripts.core.yadeenv import yade_version
from yade_scripts.packing import check as packing_check
from yade_scripts.scene import assemble as scene
from yade_scripts.scene import models, observe
from yade_scripts.scene import params as PRM
from yade_scripts.scene.boundary import PeriodicCell
from yade_scripts.scene.observe import Spheres
from yade_scripts.stages import states
from yade_scripts.stages.skeleton import (
    TAG_PHASE,
    Instability,
    RunControl,
    Stage,
    StagePhase,
    at_first_tick,
    exit_status,
    input_checkpoint,
    save_atomic,
)

#: the compaction per sample (:class:`CellConfig`, None = these): a Powell slab is compacted
#: with friction along z alone, to the walled hand-over's bulk φ and ε; a Jodrey–Tory cube
#: frictionless and isotropically, to the walled iso bulk's φ (docs/study.md, "Matched states")
ROUTES = {"slab": {"mu_compaction": 0.1, "lateral_ratio": 0.0},
          "cube": {"mu_compaction": 0.0, "lateral_ratio": 1.0}}


def periodic_sample(centres, radius, edges, periodic, slab_floor=1.0, slab_top=1.0, period=None):
    """The spheres and box of a periodic sample of a packing (module docstring, step 0).

    Parameters
    ----------
    centres : ndarray (N, 3) [m]
    radius : ndarray (N,) [m]
    edges : ndarray (3, 2) [m]
        The packing's box (its period along periodic axes).
    periodic : sequence of 3 bool
        The packing's periodic axes; x and y must be periodic.
    slab_floor, slab_top : float
        Along a non-periodic z: the slab starts ``slab_floor`` mean diameters above the
        lowest centre and ends ``slab_top`` below the highest.
    period : float, optional
        Edge of a triply periodic cube ``[0, period)³`` [m] the packing was made in (a
        Jodrey–Tory product stores it as ``L_periodic`` and walls its box): the centres are
        wrapped into it and every axis is periodic.

    Returns
    -------
    dict
        ``centres``, ``radius``, ``edges`` (periodic along all axes), ``periodic``,
        ``kept`` (indices into the input), ``slab`` (z range of the centres [m], or None).
    """
    c = np.asarray(centres, float)
    r = np.asarray(radius, float)
    e = np.asarray(edges, float).copy()
    per = np.asarray(periodic, bool)
    if period is not None:
        e = np.array([[0.0, float(period)]] * 3)
        c = np.mod(c, float(period))
        per = np.ones(3, bool)
    if not (per[0] and per[1]):
        raise ValueError(f"periodic sample: the packing must be periodic in x and y (periodic = {per.tolist()})")
    keep = np.arange(len(r))
    slab = None
    if not per[2]:
        d = 2.0 * float(r.mean())
        z0 = float(c[:, 2].min()) + slab_floor * d
        z1 = float(c[:, 2].max()) - slab_top * d
        if z1 - z0 < 4.0 * d:
            raise ValueError(f"periodic sample: the slab is {(z1 - z0) / d:.1f} diameters high (< 4): too few layers")
        keep = keep[(c[:, 2] >= z0) & (c[:, 2] < z1)]
        e[2] = z0, z1
        slab = (z0, z1)
        keep = _drop_seam_overlaps(c, r, keep, e)
    return dict(centres=c[keep], radius=r[keep], edges=e, periodic=np.ones(3, bool), kept=keep, slab=slab)


def _drop_seam_overlaps(c, r, keep, e, tol=0.0):
    """Remove, highest first, spheres that overlap another sphere's image across the z seam."""
    H = e[2, 1] - e[2, 0]
    L = e[:2, 1] - e[:2, 0]
    keep = list(keep[np.argsort(-c[keep, 2])])            # highest first
    alive = np.ones(len(keep), bool)
    pos = c[keep]
    rad = r[keep]
    rmax = float(rad.max())
    for a in range(len(keep)):
        if not alive[a] or pos[a, 2] < e[2, 1] - 2.0 * rmax:
            continue
        # images of the spheres near the bottom, lifted by one period
        dz = pos[:, 2] + H - pos[a, 2]
        dxy = pos[:, :2] - pos[a, :2]
        dxy -= L * np.round(dxy / L)
        dist = np.sqrt(np.sum(dxy ** 2, axis=1) + dz ** 2)
        hit = alive & (dist < rad + rad[a] - tol)
        hit[a] = False
        if hit.any():
            alive[a] = False
    return np.sort(np.asarray(keep)[alive])


@dataclass(frozen=True)
class CellConfig:
    """The periodic preparation (SI); built once from the command line, validated, frozen.

    Attributes
    ----------
    packing : str
        Packing product (``.h5``): periodic in x, y (and z, or a floor along z).
    out : str
        Product path (``compressed.h5``; ``compressed.yade.gz`` beside it).
    model : str
        Contact model (:mod:`yade_scripts.scene.models`).
    p_cap : float
        Compaction stress [Pa].
    mu_compaction : float, optional
        Friction during compaction (restored to the material's afterwards); None: the
        sample's default (:data:`ROUTES`).
    inertial_number : float
        Sets ε̇_c = I sqrt(p_cap/ρ)/d.
    dt_safety, damping : float
        As in the other stages.
    ub_tol, servo_tol : float
        End of the hold: unbalanced force, relative error of each normal stress.
    hold_min_steps, hold_max_steps, compact_max_steps : int
    record_steps, tick_every : int
        Steps between records, between ticks.
    slab_floor, slab_top : float
        Bulk slab of a packing with a floor [mean diameters] (:func:`periodic_sample`).
    ke_max : float
        Kinetic energy that stops the run, in units of max(p, p_cap) V.
    lateral_ratio : float, optional
        Compaction strain rate of x and y relative to z's (1: isotropic; 0: z alone, at
        constant lateral size, as a deposit is loaded by its weight — the contacts turn
        towards z); None: the sample's default (:data:`ROUTES`).
    """

    packing: str
    out: str
    model: str = models.DEFAULT
    p_cap: float = 50e3
    mu_compaction: float | None = None
    inertial_number: float = 1e-3
    dt_safety: float = 0.5
    damping: float = 0.2
    ub_tol: float = 0.01
    servo_tol: float = 0.01
    hold_min_steps: int = 500
    hold_max_steps: int = 100000
    compact_max_steps: int = 400000
    record_steps: int = 2000
    tick_every: int = 10
    slab_floor: float = 1.0
    slab_top: float = 1.0
    ke_max: float = 0.05
    lateral_ratio: float | None = None

    def validate(self):
        """Check the ranges, then the packing's spheres (before any YADE work); return ``self``."""
        PRM.validate_compress(0.64, self.mu_compaction or 0.0, self.inertial_number, self.model, self.dt_safety,
                              self.p_cap, "servo")
        for name, v in (("slab_floor", self.slab_floor), ("slab_top", self.slab_top)):
            if not 0.0 <= v <= 5.0:
                raise PRM.ParameterError(f"{name}={v!r}: allowed 0 ≤ {name} ≤ 5 mean diameters")
        if self.lateral_ratio is not None and not 0.0 <= self.lateral_ratio <= 1.0:
            raise PRM.ParameterError(f"lateral_ratio={self.lateral_ratio!r}: allowed 0 ≤ lateral_ratio ≤ 1 "
                                     f"(x, y compaction rate relative to z's)")
        packing_check.check_spheres(self.packing)
        return self


class Compact(StagePhase):
    """Uniform strain-rate contraction of the cell, throttled by max(0, 1 − p/p_cap)."""

    name = "compact"

    def __init__(self, stage):
        super().__init__(stage)
        self.start = stage.meta.setdefault("compact_start", int(self.O.iter))

    def tick(self):
        st, cfg = self.st, self.cfg
        obs = st.monitor()
        p = obs["mean_pressure"]
        rate = st.meta["rate"] * min(1.0, max(0.0, 1.0 - p / cfg.p_cap))
        lat = -rate * st.meta["lateral_ratio"]
        st.cell.drive(self.O, (False, False, False), (lat, lat, -rate))
        if self.O.iter - st.last_record_iter >= cfg.record_steps:
            st.record()
        if p >= (1.0 - cfg.servo_tol) * cfg.p_cap:
            st.record()
            self.stop(f"p = {units.kPa(p):.2f} kPa reached at φ = {obs['solid_fraction']:.4f} after "
                      f"{self.O.iter - self.start} steps")
        elif self.O.iter - self.start > cfg.compact_max_steps:
            raise Instability(f"compaction did not reach p_cap = {units.kPa(cfg.p_cap):g} kPa in "
                              f"{cfg.compact_max_steps} steps (p = {units.kPa(p):.2f} kPa, φ = "
                              f"{obs['solid_fraction']:.4f})")
        self.runner.maybe(self)

    def progress(self):
        return max(0.0, min(1.0, self.st.last_p / self.cfg.p_cap))

    def status(self):
        return f"φ={self.st.last_phi:.4f} p={units.kPa(self.st.last_p):.2f} kPa"


class Hold(StagePhase):
    """Each axis at −p_cap under the cell servo until the state is in equilibrium."""

    name = "hold"

    def __init__(self, stage):
        super().__init__(stage)
        self.start = stage.meta.setdefault("hold_start", int(self.O.iter))
        g = -self.cfg.p_cap
        stage.cell.drive(self.O, (True, True, True), (g, g, g))

    def tick(self):
        st, cfg = self.st, self.cfg
        obs = st.monitor()
        n = self.O.iter - self.start
        if self.O.iter - st.last_record_iter >= cfg.record_steps:
            st.record()
        err = float(np.max(np.abs(-np.diag(obs["stress"]) / cfg.p_cap - 1.0)))
        ub = obs["unbalanced_force"]
        if n >= cfg.hold_min_steps and ub < cfg.ub_tol and err < cfg.servo_tol:
            st.record()
            self.stop(f"held at p = {units.kPa(obs['mean_pressure']):.2f} kPa (max axis error {err:.2%}), "
                      f"unbalanced force {ub:.3g} after {n} steps")
        elif n >= cfg.hold_max_steps:
            st.record()
            self.stop(f"hold step limit {cfg.hold_max_steps}: unbalanced force {ub:.3g}, max axis error {err:.2%}")
        self.runner.maybe(self)

    def progress(self):
        return min(1.0, (self.O.iter - self.start) / self.cfg.hold_max_steps)

    def status(self):
        return f"φ={self.st.last_phi:.4f} p={units.kPa(self.st.last_p):.2f} kPa unbalanced={self.st.last_ub:.3g}"


class CellStage(Stage):
    """Packing → periodic sample → compaction in the cell (module docstring)."""

    kind = "compress"
    phases = (Compact.name, Hold.name)

    def __init__(self, cfg, control=RunControl()):
        super().__init__(cfg, control)
        self.last_record_iter = -10 ** 9
        self.last_phi, self.last_p, self.last_ub = float("nan"), 0.0, float("nan")

    def input_path(self):
        if not os.path.exists(self.cfg.packing):
            raise FileNotFoundError(f"no packing product {self.cfg.packing}")
        return self.cfg.packing

    def load(self, O):
        cfg = self.cfg
        pk = scene.load_packing(cfg.packing)
        try:
            smp = periodic_sample(pk["centres"], pk["radius"], pk["edges"], pk["periodic"], cfg.slab_floor,
                                  cfg.slab_top, period=pk["parameters"].get("L_periodic"))
        except ValueError as e:
            raise PRM.ParameterError(f"PACKING={cfg.packing}: {e}") from None
        scene.build(smp, cfg.model, O=O, dt_safety=cfg.dt_safety, damping=cfg.damping, boundary="periodic")
        cell, spheres = PeriodicCell.detect(O), Spheres(O)
        L0 = cell.faces(O)[:, 1]
        PRM.validate_scene(L0, spheres.radius)
        scene.walled_engines(O, cell, cfg.model, dt_safety=cfg.dt_safety, damping=cfg.damping)
        d = 2.0 * float(spheres.radius.mean())
        rho = float(np.sum(spheres.mass) / spheres.volume)
        rate = cfg.inertial_number * math.sqrt(cfg.p_cap / rho) / d
        route = ROUTES["slab" if smp["slab"] is not None else "cube"]
        mu_c = route["mu_compaction"] if cfg.mu_compaction is None else cfg.mu_compaction
        ratio = route["lateral_ratio"] if cfg.lateral_ratio is None else cfg.lateral_ratio
        self.meta.update(mu_compaction=mu_c, lateral_ratio=ratio)
        self.meta.update(L0=L0.tolist(), mu=models.sphere_friction(O), rate=rate)
        pp = pk["parameters"]
        prm = {"model": cfg.model, "preparation": "cell-compaction", "boundary": "periodic",
               "mu": self.meta["mu"], "mu_compaction": mu_c, "p_cap": cfg.p_cap,
               "inertial_number_compaction": cfg.inertial_number, "strain_rate": rate,
               "lateral_ratio": ratio,
               "dt_safety": cfg.dt_safety, "damping": cfg.damping, "ub_tol": cfg.ub_tol, "servo_tol": cfg.servo_tol,
               "compaction_end": "servo", "gravity": 0.0, "input": os.path.abspath(cfg.packing),
               "yade_version": yade_version(), "n_particles": len(spheres.ids),
               "packing": "aniso" if pp.get("algorithm", "").startswith("powell") else
               ("iso" if "jodrey" in str(pp.get("algorithm", "")).lower() else "unknown"),
               "N": int(pp.get("N", len(pk["radius"]))), "seed": int(pp.get("seed", -1)),
               "packing_file": os.path.abspath(cfg.packing), "n_packing": len(pk["radius"])}
        if smp["slab"] is not None:
            prm.update(slab_floor=cfg.slab_floor, slab_top=cfg.slab_top, slab_z0=smp["slab"][0],
                       slab_z1=smp["slab"][1])
        return prm

    def attach(self, O, resumed):
        self.cell, self.spheres = PeriodicCell.detect(O), Spheres(O)
        self.L0 = np.asarray(self.meta["L0"], float)
        self.mu_now = self.meta["mu_compaction"]
        if resumed:
            at_first_tick(self.cell.after_resume(O))

    def begin(self, O):
        self.writer.write_particles(self.spheres.ids, self.spheres.radius)
        self.writer.set_box(periodic=(True, True, True))
        models.set_friction(self.meta["mu_compaction"])
        O.step()   # contacts exist after one step
        self.record()

    def phase(self, name):
        ph = {"compact": Compact, "hold": Hold}[name](self)
        self.monitor()
        return ph

    def monitor(self):
        obs = observe.state(self.O, self.cell, self.spheres, self.L0, self.mu_now, with_contacts=False)
        self.last_phi, self.last_p, self.last_ub = obs["solid_fraction"], obs["mean_pressure"], obs["unbalanced_force"]
        if not np.isfinite(self.last_p) or obs["kinetic_energy"] > self.cfg.ke_max * max(self.last_p, self.cfg.p_cap) \
                * float(np.prod(obs["box_size"])):
            raise Instability(f"kinetic energy exploded at step {self.O.iter}: E_kin = {obs['kinetic_energy']:.3g} J, "
                              f"p = {units.kPa(self.last_p):.3g} kPa (dt = {self.O.dt:.3g} s)")
        return obs

    def record(self):
        obs = observe.state(self.O, self.cell, self.spheres, self.L0, self.mu_now)
        observe.append(self.writer, self.O, obs)
        self.last_record_iter = self.O.iter
        return obs

    def summary(self, reasons):
        O = self.O
        models.set_friction(self.meta["mu"])
        self.mu_now = self.meta["mu"]
        obs = self.record()
        if obs["coordination"] < 2.0:
            raise Instability(f"the compacted cell is no contact network: coordination {obs['coordination']:.3g}")
        states.write_record(self.writer, O, "final", obs, self.spheres, self.cell, self.mu_now)
        out = dict(preparation="cell-compaction", phi_reached=obs["solid_fraction"],
                   phi_bulk_final=obs["solid_fraction_bulk"], p_final=obs["mean_pressure"],
                   coordination_final=obs["coordination"],
                   coordination_nonrattler_final=obs["coordination_nonrattler"],
                   fabric_eps_final=obs["fabric_eps"], unbalanced_force_final=obs["unbalanced_force"],
                   steps=int(O.iter - self.meta["iter0"]), phi_target_reached=False)
        out.update({f"{n}_stop": reasons.get(n, "") for n in self.phases})
        out[schema.OUTSIDE_TESTED] = PRM.outside_tested_range(N=self.writer.parameters.get("N"))
        return out

    def finish(self, summary):
        self.O.tags[TAG_PHASE] = "done"
        save_atomic(self.O, input_checkpoint(self.out))
        super().finish(summary)

    def report(self, s):
        return (f"{self.out} [periodic cell]: N = {self.spheres.ids.size}, φ = {s['phi_reached']:.4f}, "
                f"p = {units.kPa(s['p_final']):.2f} kPa, Z = {s['coordination_final']:.2f}, "
                f"ε = {s['fabric_eps_final']:.3f}" + (f"; {schema.untested_tag(s)}" if schema.untested_tag(s) else ""))


def run_cell(packing, out, validate=True, quiet=False, checkpoint_seconds=180.0, progress_seconds=10.0, **kw):
    """Prepare the periodic sample of ``packing``; return the product path (``kw``: :class:`CellConfig`)."""
    cfg = CellConfig(packing, out, **kw)
    if validate:
        cfg.validate()
    CellStage(cfg, RunControl(checkpoint_seconds, progress_seconds, quiet)).run()
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.stages.cell", description=__doc__.split("\n")[0])
    ap.add_argument("--packing", required=True, help="packing product .h5 (periodic in x, y)")
    ap.add_argument("--out", required=True, help="compressed product .h5 (checkpoint .yade.gz beside it)")
    ap.add_argument("--model", default=models.DEFAULT, help=" | ".join(models.NAMES))
    ap.add_argument("--p-cap-kPa", type=float, default=50.0, help="compaction stress [kPa]")
    ap.add_argument("--mu-compaction", type=float, default=None,
                    help="friction during compaction (default: 0.1 for a slab, 0 for a cube)")
    ap.add_argument("--slab-floor", type=float, default=1.0)
    ap.add_argument("--slab-top", type=float, default=1.0)
    ap.add_argument("--lateral-ratio", type=float, default=None,
                    help="x, y compaction rate relative to z's (default: 0 for a slab, 1 for a cube)")
    ap.add_argument("--progress-seconds", type=float, default=10.0)
    a = ap.parse_args(argv)
    return exit_status("cell", lambda: run_cell(a.packing, a.out, model=a.model, p_cap=units.from_kPa(a.p_cap_kPa),
                                                slab_floor=a.slab_floor, slab_top=a.slab_top, mu_compaction=a.mu_compaction,
                                                lateral_ratio=a.lateral_ratio,
                                                progress_seconds=a.progress_seconds))


if __name__ == "__main__":
    sys.exit(main())
