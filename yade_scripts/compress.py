"""Isotropic compression of a settled packing to φ ≈ 0.64 (Sec. III C of the paper).

    python -m yade_scripts.compress --settled runs/aniso-N2000-s1/hertz/settled.h5 \\
        --model hertz --out runs/aniso-N2000-s1/hertz/compressed.h5

Protocol (docs/dem.md, "Compression"):

1. *compact* — all six walls move at one strain rate (TriaxialStressController,
   ``stressMask=0``, ``internalCompaction=False``), gravity off, with the friction lowered
   to ``mu_compaction`` (default 0: the reduced-friction compaction of YADE's triaxial
   examples, ``examples/triax-tutorial/script-session1.py``). The wall rate is scaled by
   ``max(0, 1 − p/p_cap)`` so that the pressure stays below ``p_cap`` and the assembly
   rearranges instead of building a dynamic pressure. Ends at φ ≥ ``phi_target``, or
   *jammed* (over a window in which the unthrottled walls would compact by 0.5 %, p stayed
   above p_cap/2 and φ grew by less than a tenth of that), or at the *creep limit*
   (``creep_strain`` of nominal volumetric strain since p first reached p_cap/2). In a
   walled box φ = 0.64 is out of reach even for frictionless spheres (docs/dem.md); the
   φ reached is reported.
2. *relax* — ``relax="walls"`` (Hertz's default): the walls stop and the assembly relaxes
   at fixed volume until the unbalanced force is small. ``relax="servo"`` (the linear
   model's default): the walls are stress-controlled at ``p_cap`` instead (``stressMask=7``),
   so the network stays loaded while it relaxes. A frictionless assembly below isostaticity
   (k < 6) unjams at fixed volume: the linear model's does (k 4.06 → 0.20, docs/dem.md),
   Hertz's keeps its contacts but loses most of its pressure; under the servo both keep
   their load.
3. friction restored to the material's μ, a last record, the checkpoint
   ``compressed.yade.gz`` for the triaxial stage, and the product ``compressed.h5``.

The strain rate is set by an inertial number at the reference pressure ``p_cap``:
ε̇ = I sqrt(p_cap / ρ) / d.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

if __package__ in (None, ""):  # run as a file (``yade -n -x``, yade-batch): the repo on sys.path
    _f = globals().get("__file__", "")
    _f = _f if _f.endswith(".py") else (sys.argv[0] if sys.argv else "")  # yade -x: __file__ is yade
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(_f))))

from postprocess import units
from yade_scripts import params as PRM
from yade_scripts.stage import Instability, Interrupted, Phase

#: the product's checkpoint for the next stage, and the stage's own resume checkpoint
def checkpoint_paths(out):
    stem = out[:-3] if out.endswith(".h5") else out
    return stem + ".yade.gz", stem + ".h5.ckpt.yade.gz"


def input_checkpoint(path):
    """``x.h5`` → ``x.yade.gz`` (a product's checkpoint); a ``.yade.gz`` is returned as is."""
    if path.endswith(".yade.gz"):
        return path
    if path.endswith(".h5"):
        return path[:-3] + ".yade.gz"
    raise ValueError(f"{path!r}: expected a product .h5 or a checkpoint .yade.gz")


#: the parameters a product hands on to the next stage's product (provenance of the sweep)
CARRIED_PARAMETERS = ("packing", "N", "seed", "packing_file", "compaction_end")


def input_parameters(path):
    """``/parameters`` of the input product (packing, N, seed, ...) if it exists, else {}."""
    h5 = path if path.endswith(".h5") else path[: -len(".yade.gz")] + ".h5"
    if not os.path.exists(h5):
        return {}
    from postprocess.h5md import Product
    with Product(h5) as p:
        prm = p.parameters
    keep = CARRIED_PARAMETERS + ("phi_packing",)
    return {k: prm[k] for k in keep if k in prm}


class Compact(Phase):
    """Phase 1: uniform strain-rate compaction until φ_target or p_cap."""

    name = "compact"

    def __init__(self, ctx):
        super().__init__(ctx.O, every=ctx.tick_every)
        self.ctx = ctx
        self.tsc = ctx.tsc
        self.phi0 = ctx.phi_start
        self.hist = []
        self.start = ctx.meta["iter0"]   # survives a resume (O.tags)

    def setup(self):
        t = self.tsc
        t.stressMask = 0
        t.goal1 = t.goal2 = t.goal3 = -self.ctx.rate

    def tick(self):
        c = self.ctx
        obs = c.monitor()
        phi, p = obs["solid_fraction"], obs["mean_pressure"]
        c.check(obs)
        # pressure-limited strain rate: the walls slow down as p approaches p_cap, so the
        # assembly can rearrange instead of building a dynamic pressure (uniform strain:
        # the same rate on the three axes)
        rate = c.rate * min(1.0, max(0.0, 1.0 - p / c.p_cap))
        self.tsc.goal1 = self.tsc.goal2 = self.tsc.goal3 = -rate
        it = c.O.iter
        if p > 0.5 * c.p_cap and c.meta.get("creep_start") is None:
            # near jamming: from here on the assembly creeps
            c.meta["creep_start"], c.meta["creep_start_time"] = int(it), float(c.O.time)
        elif p < 0.25 * c.p_cap and c.meta.get("creep_start") is not None:
            # the pressure fell back: that was a transient (e.g. a release of stored elastic
            # energy), not the jammed assembly creeping; the creep clock starts again later
            c.meta["creep_start"] = c.meta["creep_start_time"] = None
        # window of the jam test: the last stretch in which the unthrottled walls would have
        # compacted by jam_nominal (in time, so the same for any time step)
        t = float(c.O.time)
        self.hist.append((it, t, phi, p))
        while len(self.hist) > 2 and 3.0 * c.rate * (t - self.hist[1][1]) >= c.jam_nominal:
            self.hist.pop(0)
        if phi >= c.next_record_phi or it - c.last_record_iter >= c.max_record_steps:
            c.record()
        if phi >= c.phi_target:
            c.record()
            self.stop(f"phi_target {c.phi_target:g} reached (φ = {phi:.4f}, p = {units.kPa(p):.1f} kPa)")
        elif (3.0 * c.rate * (t - self.hist[0][1]) >= c.jam_nominal
              and min(h[3] for h in self.hist) > 0.5 * c.p_cap
              and math.log(phi / self.hist[0][2]) < c.jam_fraction * c.jam_nominal):
            # jammed: for a whole window the assembly carried more than p_cap/2 while it
            # compacted by less than jam_fraction of what the unthrottled walls would impose
            c.record()
            self.stop(f"jammed at φ = {phi:.4f} < phi_target {c.phi_target:g}: volumetric strain "
                      f"{math.log(phi / self.hist[0][2]):.2g} in {it - self.hist[0][0]} steps "
                      f"(< {c.jam_fraction:g} × the nominal {c.jam_nominal:.2g}) with p > "
                      f"{units.kPa(c.p_cap) / 2:g} kPa throughout (p_cap = {units.kPa(c.p_cap):g} kPa)")
        elif self.creep() >= c.creep_strain:
            c.record()
            self.stop(f"creep limit: since p first reached p_cap/2 ({it - c.meta['creep_start']} steps) the "
                      f"unthrottled walls would have compacted by {self.creep():.3g} ≥ creep_strain "
                      f"{c.creep_strain:g}; φ = {phi:.4f} < phi_target {c.phi_target:g} "
                      f"(p = {units.kPa(p):.1f} kPa)")
        c.runner.maybe(self)

    def creep(self):
        """Volumetric strain the unthrottled walls would have imposed since the creep began."""
        t0 = self.ctx.meta.get("creep_start_time")
        return 0.0 if t0 is None else 3.0 * self.ctx.rate * (self.O.time - t0)

    def progress(self):
        c = self.ctx
        phi = c.last_phi
        fphi = (phi - self.phi0) / max(1e-9, c.phi_target - self.phi0)
        fp = math.log1p(max(0.0, c.last_p) / 1e3) / math.log1p(c.p_cap / 1e3)
        fs = self.creep() / c.creep_strain
        return max(0.0, min(1.0, max(fphi, 0.9 * fp, fs)))

    def status(self):
        c = self.ctx
        return f"φ={c.last_phi:.4f}/{c.phi_target:g} p={units.kPa(c.last_p):.2f} kPa"


class Relax(Compact):
    """Phase 2: walls at rest until the unbalanced force is below ``ub_tol``."""

    name = "relax"

    def setup(self):
        t = self.tsc
        if self.ctx.relax == "servo":
            # hold the mean pressure: the walls follow the assembly as it relaxes
            t.stressMask = 7
            t.goal1 = t.goal2 = t.goal3 = -self.ctx.p_cap
        else:
            t.stressMask = 0
            t.goal1 = t.goal2 = t.goal3 = 0.0
        self.start = self.O.iter

    def tick(self):
        c = self.ctx
        obs = c.monitor()
        c.check(obs)
        if c.O.iter - c.last_record_iter >= c.relax_record_steps:
            c.record()
        ub = obs["unbalanced_force"] if "unbalanced_force" in obs else float("nan")
        if not hasattr(self, "start"):
            self.start = c.O.iter
        n = c.O.iter - self.start
        held = c.relax != "servo" or abs(obs["mean_pressure"] - c.p_cap) < c.servo_tol * c.p_cap
        if n >= c.relax_min_steps and ub < c.ub_tol and held:
            c.record()
            self.stop(f"relaxed ({c.relax}): unbalanced force {ub:.3g} < {c.ub_tol:g} after {n} steps"
                      + (f", p = {units.kPa(obs['mean_pressure']):.2f} kPa" if c.relax == "servo" else ""))
        elif n >= c.relax_max_steps:
            c.record()
            self.stop(f"relax ({c.relax}) step limit {c.relax_max_steps} reached with unbalanced force {ub:.3g}, "
                      f"p = {units.kPa(obs['mean_pressure']):.2f} kPa")
        c.runner.maybe(self)

    def progress(self):
        if not hasattr(self, "start"):
            return 0.0
        return min(1.0, (self.O.iter - self.start) / max(1, self.ctx.relax_max_steps))

    def status(self):
        return f"φ={self.ctx.last_phi:.4f} p={units.kPa(self.ctx.last_p):.2f} kPa unbalanced={self.ctx.last_ub:.3g}"


class Context:
    """What the phases share: the scene handles, the writer, the record bookkeeping."""

    def __init__(self, O, writer, walls, spheres, L0, mu_now, cfg):
        self.O = O
        self.writer = writer
        self.walls = walls
        self.spheres = spheres
        self.L0 = np.asarray(L0, float)
        self.mu_now = mu_now
        self.__dict__.update(cfg)
        self.last_record_iter = -10 ** 9
        self.next_record_phi = 0.0
        self.last_phi = float("nan")
        self.last_p = 0.0
        self.last_ub = float("nan")
        self.runner = None
        self.tsc = None
        self.phi_start = 0.0

    def monitor(self):
        from yade_scripts import observe
        from yade import utils
        obs = observe.state(self.O, self.walls, self.spheres, self.L0, self.mu_now, with_contacts=False)
        self.last_phi, self.last_p = obs["solid_fraction"], obs["mean_pressure"]
        self.last_ub = obs["unbalanced_force"]
        return obs

    def check(self, obs):
        """Stop with a diagnosis if the state is not finite, or the kinetic energy or the
        time step went wrong."""
        from yade_scripts.stage import Instability
        vals = [obs["mean_pressure"], obs["kinetic_energy"], obs["solid_fraction"]]
        if not all(np.isfinite(v) for v in vals):
            raise Instability(f"non-finite state at step {self.O.iter}: p={vals[0]}, "
                              f"E_kin={vals[1]}, φ={vals[2]}")
        V = float(np.prod(obs["box_size"]))
        scale = max(obs["mean_pressure"], self.p_cap) * V
        if obs["kinetic_energy"] > self.ke_max * scale:
            raise Instability(f"kinetic energy exploded at step {self.O.iter}: E_kin = "
                              f"{obs['kinetic_energy']:.3g} J > {self.ke_max:g} × p V = "
                              f"{self.ke_max * scale:.3g} J (dt = {self.O.dt:.3g} s)")
        if self.O.dt < self.dt_min:
            raise Instability(f"time step collapsed at step {self.O.iter}: dt = {self.O.dt:.3g} s "
                              f"< {self.dt_min:.3g} s")

    def record(self):
        from yade_scripts import observe
        obs = observe.state(self.O, self.walls, self.spheres, self.L0, self.mu_now)
        observe.append(self.writer, self.O, obs)
        self.last_record_iter = self.O.iter
        self.next_record_phi = obs["solid_fraction"] + self.record_phi
        return obs


def run_compress(settled, out, model="hertz", phi_target=0.64, mu_compaction=0.0,
                 inertial_number=1e-3, p_cap=50e3, dt_safety=0.5, damping=0.2, record_phi=5e-4,
                 ub_tol=0.01, creep_strain=0.07, relax=None, relax_max_steps=3000, checkpoint_seconds=180.0,
                 progress_seconds=10.0, quiet=False,
                 extra_parameters=None, validate=True, require_load=True):
    """Run the compression stage; return the product path.

    Parameters
    ----------
    settled : str
        Settled product (``settled.h5``, its checkpoint ``settled.yade.gz`` beside it) or
        a ``.yade.gz`` scene with six walls.
    out : str
        Product path (``compressed.h5``); ``compressed.yade.gz`` is written beside it.
    model : {"hertz", "linear"}
    phi_target : float
        Solid fraction to reach.
    mu_compaction : float
        Friction coefficient during compaction (restored to the material's afterwards).
    inertial_number : float
        Sets the strain rate ε̇ = I sqrt(p_cap/ρ)/d.
    p_cap : float
        Pressure at which compaction stops if φ_target is not reached [Pa].
    dt_safety : float
        GlobalStiffnessTimeStepper safety coefficient.
    damping : float
        NewtonIntegrator local damping.
    record_phi : float
        Solid-fraction increment between records.
    ub_tol : float
        Unbalanced force that ends the relaxation.
    creep_strain : float
        Limit of the compaction once p has first reached p_cap/2, as the volumetric strain
        the unthrottled walls would have imposed meanwhile (a time limit in units of the
        strain rate, the same for both contact models): near jamming frictionless spheres
        creep for 10⁵ steps and more, φ growing by ~10⁻³ per 10⁴ steps (docs/dem.md);
        0.07 is ~20 000 steps of the Hertz model at 50 kPa.
    relax : {"walls", "servo"}, optional
        End of the compaction: walls at rest (fixed volume), or walls stress-controlled at
        ``p_cap`` (the network stays loaded; the frictionless linear model needs it).
        Default: the model's, :func:`yade_scripts.params.default_compaction_end` (walls
        for Hertz, servo for linear).
    relax_max_steps : int
        Step limit of the relaxation.
    validate : bool
        Check the parameters' ranges first (False only for test scenes).
    require_load : bool
        Raise :class:`~yade_scripts.stage.Instability` if the final state is no contact
        network (coordination < 2): a gas is no input for the triaxial stage.
        False for preparation steps whose output is compressed again (test stand-ins).
    """
    if relax is None and model in PRM.MODELS:
        relax = PRM.default_compaction_end(model)
    if validate:
        PRM.validate_compress(phi_target, mu_compaction, inertial_number, model, dt_safety, p_cap, relax)
    src = input_checkpoint(settled)
    if not os.path.exists(src):
        raise FileNotFoundError(f"no settled checkpoint {src} (make {settled})")
    from yade_scripts.yadeenv import import_yade, yade_version
    from postprocess.h5md import RunWriter
    from yade_scripts import observe, stage as S

    yade = import_yade()
    O = yade.O
    final_ckpt, ckpt = checkpoint_paths(out)
    wall0 = time.time()
    resumed = S.resume_interrupted(O, out, ckpt, "compress", "lab_compress", quiet=quiet)
    resume = resumed is not None
    if resume:
        writer, meta = resumed
    else:
        O.load(src)
        walls = observe.Walls.detect(O)
        spheres = observe.Spheres(O)
        faces = walls.faces(O)
        L0 = faces[:, 1] - faces[:, 0]
        PRM.validate_scene(L0, spheres.radius)
        mu = S.sphere_friction(O)
        settled_with = S.loaded_model(O)
        if settled_with is not None and settled_with != model:
            # the settled overlaps are an equilibrium of their own law: a state settled under
            # 1000 g with Hertz holds ~1000× its forces under linear springs and explodes
            raise PRM.ParameterError(
                f"model={model!r}: {src} was settled with {settled_with!r}; settle the packing with "
                f"--model {model} (make keeps one settled state per model, runs/<run>/<MODEL>/settled.h5)")
        dropped = S.use_model(O, model)   # before the engines: reads the loaded law
        S.build_engines(O, walls, model, dt_safety=dt_safety, damping=damping)
        d = 2.0 * float(spheres.radius.mean())
        rho = float(np.sum(spheres.mass) / spheres.volume)
        rate = inertial_number * math.sqrt(p_cap / rho) / d
        meta = {"L0": L0.tolist(), "mu": mu, "rate": rate, "iter0": int(O.iter),
                "phi0": spheres.volume / float(np.prod(L0))}
        S.tag_json(O, "lab_compress", meta)
        prm = {"model": model, "phi_target": phi_target, "mu_compaction": mu_compaction, "mu": mu,
               "inertial_number_compaction": inertial_number, "p_cap": p_cap, "strain_rate": rate,
               "dt_safety": dt_safety, "damping": damping, "record_phi": record_phi,
               "ub_tol": ub_tol, "creep_strain": creep_strain, "compaction_end": relax, "gravity": 0.0, "input": os.path.abspath(src),
               "yade_version": yade_version(), "n_particles": len(spheres.ids),
               "contacts_recreated": bool(dropped)}
        prm.update(input_parameters(settled))
        prm.update(extra_parameters or {})
        writer = observe.fast_writer(RunWriter(out, kind="compress", parameters=prm,
                                               n_particles=len(spheres.ids)))
        writer.write_particles(spheres.ids, spheres.radius)
        writer.set_box()
        O.tags["lab_phase"] = "compact"
    walls = observe.Walls.detect(O)
    spheres = observe.Spheres(O)
    mu = meta["mu"]
    cfg = dict(phi_target=phi_target, p_cap=p_cap, rate=meta["rate"], record_phi=record_phi,
               max_record_steps=4000, relax_record_steps=1000, relax_min_steps=500,
               relax_max_steps=relax_max_steps, creep_strain=creep_strain, ub_tol=ub_tol, ke_max=0.05, tick_every=10,
               relax=relax, servo_tol=0.05,
               dt_min=1e-3 * S.rayleigh_dt(O), jam_fraction=0.1, jam_nominal=5e-3)
    phase_name = O.tags["lab_phase"]
    ctx = Context(O, writer, walls, spheres, meta["L0"], mu_compaction, cfg)
    ctx.phi_start = meta["phi0"]
    ctx.meta = meta
    if resume and "/observables/solid_fraction" in writer.f:
        v = writer.f["/observables/solid_fraction/value"]
        if v.shape[0]:
            ctx.next_record_phi = float(v[-1]) + record_phi
            ctx.last_record_iter = int(writer.f["/observables/solid_fraction/step"][-1])
    ctx.tsc = S.find_engine(O, S.TSC_LABEL)
    runner = S.Runner(O, "compress", ckpt, writer=writer, checkpoint_seconds=checkpoint_seconds,
                      progress_seconds=progress_seconds, quiet=quiet)
    ctx.runner = runner
    runner.before_save = lambda: S.tag_json(O, "lab_compress", meta)  # creep_start survives a resume
    reasons = S.tag_json(O, "lab_reasons") or {}
    order = ["compact", "relax"]
    if not resume:
        S.set_friction(O, mu_compaction)   # the checkpoints keep it (materials and contacts)
        ctx.record()
    for name in order[order.index(phase_name):] if phase_name in order else []:
        ph = (Compact if name == "compact" else Relax)(ctx)
        ph.setup()
        ctx.monitor()
        reasons[name] = runner.run(ph)
        S.tag_json(O, "lab_reasons", reasons)
        if not quiet:
            print(f"[compress:{name}] {reasons[name]}", file=sys.stderr, flush=True)
        if name == "compact":
            runner.save_checkpoint("relax")
    # restore friction for the next stages, last record, product checkpoint
    S.set_friction(O, mu)
    ctx.mu_now = mu
    obs = ctx.record()
    reached = obs["solid_fraction"] >= phi_target
    if require_load and obs["coordination"] < 2.0:
        # not a solid (a jammed sphere packing has ≥ 4 contacts per sphere): the next stage
        # would confine a gas and measure noise as a yield point
        why = (f"the compressed state is no contact network: coordination {obs['coordination']:.3g} < 2, "
               f"p = {units.kPa(obs['mean_pressure']):.3g} kPa, φ = {obs['solid_fraction']:.4f}; "
               f"compaction: {reasons.get('compact', '')}")
        writer.summary(phi_reached=obs["solid_fraction"], phi_target_reached=False, stop=f"unstable: {why}",
                       p_final=obs["mean_pressure"], coordination_final=obs["coordination"])
        writer.close()
        raise Instability(why)
    writer.summary(phi_reached=obs["solid_fraction"], phi_target_reached=bool(reached),
                   p_final=obs["mean_pressure"], coordination_final=obs["coordination"],
                   coordination_nonrattler_final=obs["coordination_nonrattler"],
                   fabric_eps_final=obs["fabric_eps"], unbalanced_force_final=obs["unbalanced_force"],
                   steps=int(O.iter - meta["iter0"]), compact_stop=reasons.get("compact", ""),
                   relax_stop=reasons.get("relax", ""), wall_seconds_last_run=time.time() - wall0)
    O.tags["lab_phase"] = "done"
    S.save_atomic(O, final_ckpt)
    path = writer.finish()
    if os.path.exists(ckpt):
        os.remove(ckpt)
    if not quiet:
        print(f"[compress] {path}: φ = {obs['solid_fraction']:.4f} (target {phi_target:g}"
              f"{'' if reached else ', not reached'}), p = {units.kPa(obs['mean_pressure']):.2f} kPa, "
              f"Z = {obs['coordination']:.2f}, ε = {obs['fabric_eps']:.3f}", file=sys.stderr)
    return path


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.compress", description=__doc__.split("\n")[0])
    ap.add_argument("--settled", required=True, help="settled product .h5 (checkpoint .yade.gz beside it)")
    ap.add_argument("--out", required=True, help="compressed product .h5")
    ap.add_argument("--model", default="hertz", help="hertz | linear")
    ap.add_argument("--phi-target", type=float, default=0.64)
    ap.add_argument("--mu-compaction", type=float, default=0.0,
                    help="friction coefficient during compaction (restored afterwards)")
    ap.add_argument("--I", dest="inertial_number", type=float, default=1e-3,
                    help="inertial number at p_cap setting the compaction strain rate")
    ap.add_argument("--p-cap-kPa", type=float, default=50.0,
                    help="stop compaction at this mean pressure if phi_target is out of reach [kPa]")
    ap.add_argument("--creep-strain", type=float, default=0.07,
                    help="compaction limit after p first reaches p_cap/2, as nominal volumetric strain")
    ap.add_argument("--relax", default=None,
                    help="end of compaction: walls (at rest, fixed volume) | servo (stress-controlled at p_cap); "
                         "default walls for hertz, servo for linear")
    ap.add_argument("--dt-safety", type=float, default=0.5)
    ap.add_argument("--damping", type=float, default=0.2)
    ap.add_argument("--checkpoint-minutes", type=float, default=3.0)
    ap.add_argument("--progress-seconds", type=float, default=10.0)
    a = ap.parse_args(argv)
    try:
        run_compress(a.settled, a.out, model=a.model, phi_target=a.phi_target,
                     mu_compaction=a.mu_compaction, inertial_number=a.inertial_number,
                     p_cap=units.from_kPa(a.p_cap_kPa), dt_safety=a.dt_safety, damping=a.damping,
                     creep_strain=a.creep_strain, relax=a.relax,
                     checkpoint_seconds=60 * a.checkpoint_minutes, progress_seconds=a.progress_seconds)
    except PRM.ParameterError as e:
        print(f"compress: {e}", file=sys.stderr)
        return 2
    except Instability as e:
        print(f"compress: UNSTABLE: {e}", file=sys.stderr)
        return 3
    except Interrupted:
        return 130  # checkpointed; the message is printed
    return 0


if __name__ == "__main__":
    sys.exit(main())
