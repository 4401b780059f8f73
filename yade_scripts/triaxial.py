"""Confinement to P and triaxial compression at constant mean pressure (Sec. III D).

    python -m yade_scripts.triaxial --compressed runs/aniso-N2000-s1/hertz/compressed.h5 \\
        --P-kPa 800 --I 1e-3 --out runs/aniso-N2000-s1/hertz/triax_P800_I1e-3.h5

Also under ``yade-batch`` / ``yade -n -x yade_scripts/triaxial.py`` with
``YADE_BATCH=table:line`` (columns P [Pa], packing, N, seed, model, I; the paths follow the
Makefile's, and a missing compressed product is made by ``make``).

Protocol (docs/dem.md, "Triaxial test"):

1. *confine* — the six walls stress-controlled (TriaxialStressController,
   ``stressMask=7``, goals −P, tension-positive) until every wall stress is within
   ``confine_tol`` of P and the unbalanced force is below ``ub_tol``.
2. *shear* — z (gravity, loading axis) strain-rate controlled, ``goal3 = −ε̇`` (negative:
   compression in YADE's tension-positive convention; TSC moves the z walls at
   ∓½ goal3 × depth), ε̇ = I sqrt(P/ρ)/d; x and y stress-controlled with
   ``goal1 = goal2 = σ_lat = (−3P − σ_zz)/2`` updated every ``control_every`` steps from the
   wall stress, so that p = −(σ_xx + σ_yy + σ_zz)/3 stays at P. Records every
   ``record_strain`` of deviatoric strain; stops once :func:`postprocess.plateau.detect_plateau`
   finds the q_T plateau and the strain is ``plateau_margin`` past its onset, or at
   ``max_strain``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

if __package__ in (None, ""):  # run as a file (``yade -n -x``, yade-batch): the repo on sys.path
    _f = globals().get("__file__", "")
    _f = _f if _f.endswith(".py") else (sys.argv[0] if sys.argv else "")  # yade -x: __file__ is yade
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(_f))))

from postprocess import conventions as C
from postprocess import units
from yade_scripts import params as PRM
from yade_scripts.stage import Instability, Interrupted, Phase

VTK_LABEL = "lab_vtk"


def product_name(P, I):
    """``triax_P<kPa>_I<I>.h5`` as the Makefile names it (P in Pa)."""
    return f"triax_P{units.kPa(P):g}_I{I:g}.h5"


#: extra records at small strain, where q_T rises (tangential forces mobilise within ~1e-4)
EARLY_STRAINS = (1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4)


def next_record_strain(eq, step):
    """Deviatoric strain of the next record after one at ``eq``: the next of
    :data:`EARLY_STRAINS` below ``step``, then ``eq + step``."""
    for e in EARLY_STRAINS:
        if e < step and e > eq * (1 + 1e-9) + 1e-12:
            return e
    return eq + step


class Confine(Phase):
    name = "confine"

    def __init__(self, ctx):
        super().__init__(ctx.O, every=ctx.control_every)
        self.ctx = ctx
        self.start = ctx.O.iter
        self.err = float("inf")

    def setup(self):
        t = self.ctx.tsc
        t.stressMask = 7
        t.goal1 = t.goal2 = t.goal3 = -self.ctx.P
        self.start = self.O.iter

    def tick(self):
        c = self.ctx
        sig, faces = c.wall_stress()
        d = -np.diagonal(sig)
        self.err = float(np.max(np.abs(d - c.P)) / c.P)
        c.check_finite(sig)
        n = self.O.iter - self.start
        if n % (10 * self.every) == 0:
            c.check_energy()
        if n % (10 * self.every) == 0 and n >= c.confine_min_steps and self.err < c.confine_tol:
            from yade import utils
            ub = utils.unbalancedForce()
            c.last_ub = ub
            if ub < c.ub_tol:
                self.stop(f"confined: wall stresses within {self.err:.2%} of P, unbalanced force "
                          f"{ub:.3g} after {n} steps")
        if n > c.confine_max_steps:
            raise Instability(f"confinement did not converge in {n} steps: wall stresses "
                              f"{units.kPa(d).round(2).tolist()} kPa vs P = {units.kPa(c.P):g} kPa, "
                              f"unbalanced force {c.last_ub:.3g}")
        c.runner.maybe(self)

    def progress(self):
        # log-distance of the wall stresses from P, from 100 % off to the tolerance
        e = min(1.0, max(self.err, self.ctx.confine_tol))
        return max(0.0, min(1.0, math.log(1.0 / e) / math.log(1.0 / self.ctx.confine_tol)))

    def status(self):
        return f"max |σ_ii − P|/P = {self.err:.3g}"


class Shear(Phase):
    name = "shear"

    def __init__(self, ctx):
        super().__init__(ctx.O, every=ctx.control_every)
        self.ctx = ctx

    def setup(self, resumed=False):
        c = self.ctx
        t = c.tsc
        t.stressMask = 3          # x, y: stress; z: strain rate
        t.goal3 = -c.rate         # compression along z
        if not resumed:
            # a loaded checkpoint has no forces until its first step: keep its saved goals
            sig, _ = c.wall_stress()
            t.goal1 = t.goal2 = 0.5 * (-3.0 * c.P - sig[2, 2])

    def tick(self):
        c = self.ctx
        sig, faces = c.wall_stress()
        c.check_finite(sig)
        t = c.tsc
        p = -np.trace(sig) / 3.0
        dev = (p - c.P) / c.P
        # constant mean pressure: σ_xx + σ_yy + σ_zz = −3P with σ_xx = σ_yy (tension-positive),
        # plus a slow integral term that removes the servo's steady lag (+0.18 % of P without)
        c.meta["p_integral"] = c.meta.get("p_integral", 0.0) + c.p_gain * 1.5 * (p - c.P)
        t.goal1 = t.goal2 = 0.5 * (-3.0 * c.P - sig[2, 2]) + c.meta["p_integral"]
        c.pstats_add(dev)
        L = faces[:, 1] - faces[:, 0]
        eps = np.log(L / c.L0)
        eq = float(C.deviatoric_strain(eps))
        c.last_eq, c.last_p = eq, p
        if abs(dev) > c.p_tol and eq > c.p_tol_after:
            raise Instability(f"mean pressure drifted at step {self.O.iter}: p = {units.kPa(p):.2f} kPa, "
                              f"{dev:+.2%} from P = {units.kPa(c.P):g} kPa (tolerance ±{c.p_tol:.0%}); "
                              f"wall stresses {units.kPa(np.diagonal(sig)).round(2).tolist()} kPa, dt = "
                              f"{self.O.dt:.3g} s")
        if self.O.dt < c.dt_min:
            raise Instability(f"time step collapsed at step {self.O.iter}: dt = {self.O.dt:.3g} s < "
                              f"{c.dt_min:.3g} s (0.1 × the confined state's {c.dt_ref:.3g} s)")
        if (self.O.iter // self.every) % 10 == 0:
            c.check_energy()
        c.vtk_maybe(eq)
        if eq >= c.next_eq:
            c.record(eq)
            if c.n_records % c.plateau_every == 0:
                why = c.plateau_stop()
                if why:
                    self.stop(why)
                    return
            if eq >= c.max_strain:
                self.stop(f"strain limit: ε_q = {eq:.4f} ≥ max_strain {c.max_strain:g}")
                return
        c.runner.maybe(self)

    def progress(self):
        c = self.ctx
        return max(0.0, min(1.0, c.last_eq / c.expected_strain))

    def status(self):
        c = self.ctx
        qp = c.last_qp if c.last_qp is not None else float("nan")
        return (f"ε_q={c.last_eq:.4f} q/p={qp:.3f} p={units.kPa(c.last_p):.1f} kPa "
                f"(rms dev {c.pstats()['rms']:.2%})")


class Context:
    """State shared by the phases of one triaxial run (scene handles, writer, records)."""

    def __init__(self, O, writer, walls, spheres, cfg):
        self.O = O
        self.writer = writer
        self.walls = walls
        self.spheres = spheres
        self.__dict__.update(cfg)
        self.runner = None
        self.tsc = None
        self.last_eq = 0.0
        self.last_p = self.P
        self.last_qp = None
        self.last_ub = float("nan")
        self.n_records = 0
        self.next_eq = -1.0
        self.curves = {"eq": [], "qT": [], "qN": [], "q": [], "p": []}
        self.yield_point = None
        self.vtk_pending = []
        self.L0 = None

    # -- cheap monitoring ------------------------------------------------------------------
    def wall_stress(self):
        from yade_scripts import observe
        faces = self.walls.faces(self.O)
        return observe.wall_stress(faces, self.walls.forces(self.O)), faces

    def check_finite(self, sig):
        if not np.all(np.isfinite(sig)):
            raise Instability(f"non-finite wall stress at step {self.O.iter}: {sig.tolist()}")

    def pstats_add(self, dev):
        s = self.ps
        s["n"] += 1
        s["sum2"] += dev * dev
        s["sum"] += dev
        s["max"] = max(s["max"], abs(dev))

    def pstats(self):
        s = self.ps
        n = max(1, s["n"])
        return {"n": s["n"], "max": s["max"], "rms": math.sqrt(s["sum2"] / n), "mean": s["sum"] / n}

    # -- records ---------------------------------------------------------------------------
    def record(self, eq=None):
        from yade_scripts import observe
        obs = observe.state(self.O, self.walls, self.spheres, self.L0, self.mu)
        self.check_record(obs)
        observe.append(self.writer, self.O, obs)
        eq = float(C.deviatoric_strain(obs["strain"]))
        self.n_records += 1
        self.next_eq = next_record_strain(eq, self.record_strain)
        p = obs["mean_pressure"]
        self._add_curve(eq, obs["stress"], obs["stress_normal"], obs["stress_tangential"])
        self.last_qp = float(C.deviator_q(obs["stress"])) / p if p > 0 else float("nan")
        return obs

    def _add_curve(self, eq, sig, sn, st):
        c = self.curves
        c["eq"].append(eq)
        c["q"].append(float(C.deviator_q(sig)))
        c["p"].append(float(C.mean_pressure(sig)))
        c["qN"].append(float(C.deviator_q(sn)))
        c["qT"].append(float(C.deviator_q(st)))

    def reload_curves(self):
        """Rebuild the in-memory curves from the (truncated) product after a resume."""
        f = self.writer.f
        if "/observables/stress" not in f:
            return
        sig = f["/observables/stress/value"][()]
        sn = f["/observables/stress_normal/value"][()]
        st = f["/observables/stress_tangential/value"][()]
        eps = f["/observables/strain/value"][()]
        for k in range(len(sig)):
            self._add_curve(float(C.deviatoric_strain(eps[k])), sig[k], sn[k], st[k])
        self.n_records = len(sig)
        if len(sig):
            self.next_eq = next_record_strain(self.curves["eq"][-1], self.record_strain)

    def check_energy(self):
        """Kinetic-energy check between records (cheap: YADE sums it in C++)."""
        from yade import utils
        ke = float(utils.kineticEnergy())
        faces = self.walls.faces(self.O)
        V = float(np.prod(faces[:, 1] - faces[:, 0]))
        if not np.isfinite(ke) or ke > self.ke_max * self.P * V:
            raise Instability(f"kinetic energy exploded at step {self.O.iter}: E_kin = {ke:.3g} J > "
                              f"{self.ke_max:g} × P V = {self.ke_max * self.P * V:.3g} J "
                              f"(dt = {self.O.dt:.3g} s)")

    def check_record(self, obs):
        """Instability checks that need a full record (energy, unbalanced force)."""
        V = float(np.prod(obs["box_size"]))
        ke, ub = obs["kinetic_energy"], obs["unbalanced_force"]
        if not (np.isfinite(ke) and np.isfinite(ub)):
            raise Instability(f"non-finite energy/unbalanced force at step {self.O.iter}: "
                              f"E_kin = {ke}, unbalanced = {ub}")
        if ke > self.ke_max * self.P * V:
            raise Instability(f"kinetic energy exploded at step {self.O.iter}: E_kin = {ke:.3g} J > "
                              f"{self.ke_max:g} × P V = {self.ke_max * self.P * V:.3g} J "
                              f"(unbalanced force {ub:.3g}, dt = {self.O.dt:.3g} s)")
        if ub > self.ub_max:
            raise Instability(f"unbalanced force exploded at step {self.O.iter}: {ub:.3g} > {self.ub_max:g} "
                              f"(E_kin = {ke:.3g} J, dt = {self.O.dt:.3g} s)")

    # -- stopping --------------------------------------------------------------------------
    def detect(self):
        from postprocess import plateau
        c = self.curves
        return plateau.detect_plateau(np.array(c["eq"]), np.array(c["qT"]), p=np.array(c["p"]),
                                      q=np.array(c["q"]))

    def plateau_stop(self):
        """Stop reason if the q_T plateau is found and the record is ``plateau_margin`` past it."""
        from postprocess import plateau
        if self.n_records < self.plateau_min_records:
            return None
        try:
            yp = self.detect()
        except plateau.PlateauNotReached:
            return None
        if self.curves["eq"][-1] < yp.strain + self.plateau_margin:
            return None
        self.yield_point = yp
        return (f"q_T plateau from ε_q = {yp.strain:.4f} (q_T = {units.kPa(yp.value):.2f} ± "
                f"{units.kPa(yp.stderr):.2f} kPa), record ends {self.curves['eq'][-1] - yp.strain:.4f} past it")

    # -- VTK snapshots ---------------------------------------------------------------------
    def vtk_maybe(self, eq):
        while self.vtk_pending and eq >= self.vtk_pending[0]:
            self.vtk_pending.pop(0)
            for e in self.O.engines:
                if getattr(e, "label", "") == VTK_LABEL:
                    e.nDo = e.nDone + 1
                    e.dead = False


def _install_vtk(O, prefix):
    import yade
    eng = list(O.engines)
    k = next(n for n, e in enumerate(eng) if e.__class__.__name__ == "NewtonIntegrator")
    os.makedirs(os.path.dirname(os.path.abspath(prefix)), exist_ok=True)
    v = yade.VTKRecorder(fileName=prefix, recorders=["spheres", "velocity", "intr", "boxes", "ids"],
                         iterPeriod=1, nDo=0, dead=True, label=VTK_LABEL)
    eng.insert(k, v)
    O.engines = eng


def run_triaxial(compressed, out, P, inertial_number=1e-3, model=None, dt_safety=0.5, damping=0.2,
                 record_strain=1e-3, max_strain=PRM.MAX_STRAIN, plateau_margin=0.01, control_every=10,
                 p_tol=0.05, p_gain=0.05, vtk=(), checkpoint_seconds=180.0, progress_seconds=10.0, quiet=False,
                 extra_parameters=None, validate=True, summary_json=None, confined_checkpoint=None):
    """Confine to ``P`` and shear at constant mean pressure; return the product path.

    Parameters
    ----------
    compressed : str
        Compressed product (``compressed.h5``; checkpoint ``compressed.yade.gz`` beside it),
        or a ``.yade.gz`` scene with six walls.
    out : str
        Triaxial product ``.h5``.
    P : float
        Confining and mean pressure [Pa].
    inertial_number : float
        Target I = ε̇ d sqrt(ρ/P) of the shear.
    model : str, optional
        Contact model (default: the compressed product's).
    dt_safety : float
        GlobalStiffnessTimeStepper safety coefficient (fraction of the critical step).
    damping : float
        NewtonIntegrator local damping.
    record_strain : float
        Deviatoric strain between records.
    max_strain : float
        Deviatoric-strain limit (:data:`yade_scripts.params.MAX_STRAIN`).
    plateau_margin : float
        Deviatoric strain the record must extend past the plateau onset before stopping.
    control_every : int
        Steps between two updates of the lateral stress goals.
    p_tol : float
        Relative deviation of p from P that stops the run as unstable.
    p_gain : float
        Integral gain of the lateral-stress control (per tick, on 3/2 (p − P)).
    vtk : sequence of float
        Deviatoric strains of the VTK snapshots.
    summary_json : str, optional
        JSON summary path (default: the product path with ``.json``).
    confined_checkpoint : str, optional
        Also save the confined state there (``.yade.gz``; the benchmark starts from it).
    """
    from yade_scripts.compress import CARRIED_PARAMETERS, input_checkpoint, input_parameters
    src = input_checkpoint(compressed)
    prm_in = input_parameters(compressed)
    if model is None:  # the compressed product's
        model = _input_model(compressed) or "hertz"
    if validate:
        PRM.validate_triaxial(P, inertial_number, model, dt_safety=dt_safety, max_strain=max_strain,
                              record_strain=record_strain)
        warning = PRM.quasi_static_warning(inertial_number)
        if warning and not quiet:
            print(f"[triaxial] {warning}", file=sys.stderr, flush=True)
    if not os.path.exists(src):
        raise FileNotFoundError(f"no compressed checkpoint {src} (make {compressed})")
    from yade_scripts.yadeenv import import_yade, yade_version
    from postprocess.h5md import RunWriter
    from yade_scripts import observe, stage as S

    yade = import_yade()
    O = yade.O
    ckpt = out + ".ckpt.yade.gz"
    wall0 = time.time()
    resumed = S.resume_interrupted(O, out, ckpt, "triaxial", "lab_triax", quiet=quiet)
    resume = resumed is not None
    if resume:
        writer, meta = resumed
    else:
        O.load(src)
        walls = observe.Walls.detect(O)
        spheres = observe.Spheres(O)
        faces = walls.faces(O)
        PRM.validate_scene(faces[:, 1] - faces[:, 0], spheres.radius)
        if S.use_model(O, model):
            raise PRM.ParameterError(f"model={model!r} but {src} was compressed with "
                                     f"{S.loaded_model(O)!r}; use MODEL={S.loaded_model(O)} or "
                                     f"recompress")
        S.build_engines(O, walls, model, dt_safety=dt_safety, damping=damping)
        d = 2.0 * float(spheres.radius.mean())
        rho = float(np.sum(spheres.mass) / spheres.volume)
        rate = inertial_number * math.sqrt(P / rho) / d
        meta = {"mu": S.sphere_friction(O), "rate": rate, "iter0": int(O.iter), "d": d, "rho": rho,
                "pstats": {"n": 0, "sum": 0.0, "sum2": 0.0, "max": 0.0}}
        S.tag_json(O, "lab_triax", meta)
        prm = {"P": P, "inertial_number": inertial_number, "model": model, "strain_rate": rate,
               "dt_safety": dt_safety, "damping": damping, "record_strain": record_strain,
               "max_strain": max_strain, "plateau_margin": plateau_margin,
               "control_every": control_every, "p_tol": p_tol, "p_gain": p_gain, "mu": meta["mu"], "gravity": 0.0,
               "mean_diameter": d, "density": rho, "input": os.path.abspath(src),
               "vtk_strains": list(vtk) or "none", "yade_version": yade_version(),
               "n_particles": len(spheres.ids), "packing": "unknown", "N": len(spheres.ids),
               "seed": -1}
        prm.update({k: v for k, v in prm_in.items() if k in CARRIED_PARAMETERS})
        prm["N"] = len(spheres.ids)
        prm.update(extra_parameters or {})
        writer = observe.fast_writer(RunWriter(out, kind="triaxial", parameters=prm,
                                               n_particles=len(spheres.ids)))
        writer.write_particles(spheres.ids, spheres.radius)
        writer.set_box()
        O.tags["lab_phase"] = "confine"
    walls = observe.Walls.detect(O)
    spheres = observe.Spheres(O)
    cfg = dict(P=P, rate=meta["rate"], mu=meta["mu"], record_strain=record_strain, max_strain=max_strain,
               plateau_margin=plateau_margin, plateau_every=5, plateau_min_records=40,
               control_every=control_every, p_tol=p_tol, p_gain=p_gain, p_tol_after=0.0, ke_max=0.05, ub_max=5.0,
               ub_tol=0.01, confine_tol=0.005, confine_min_steps=500, confine_max_steps=400000,
               expected_strain=max_strain, dt_min=0.0, dt_ref=float("nan"))
    ctx = Context(O, writer, walls, spheres, cfg)
    ctx.ps = meta["pstats"]
    ctx.meta = meta
    ctx.tsc = S.find_engine(O, S.TSC_LABEL)
    runner = S.Runner(O, "triaxial", ckpt, writer=writer, checkpoint_seconds=checkpoint_seconds,
                      progress_seconds=progress_seconds, quiet=quiet)
    ctx.runner = runner
    S._install_hook(O, control_every)
    if vtk and not any(getattr(e, "label", "") == VTK_LABEL for e in O.engines):
        _install_vtk(O, os.path.join(os.path.dirname(os.path.abspath(out)), "vtk",
                                     os.path.basename(out)[:-3] + "-"))
    ctx.vtk_pending = sorted(float(x) for x in vtk)

    runner.before_save = lambda: S.tag_json(O, "lab_triax", meta)  # p statistics survive a resume

    phase = O.tags["lab_phase"]
    reasons = S.tag_json(O, "lab_reasons") or {}
    if phase == "confine":
        ph = Confine(ctx)
        ph.setup()
        reasons["confine"] = runner.run(ph)
        S.tag_json(O, "lab_reasons", reasons)
        if not quiet:
            print(f"[triaxial:confine] {reasons['confine']}", file=sys.stderr, flush=True)
        faces = walls.faces(O)
        meta["L0"] = (faces[:, 1] - faces[:, 0]).tolist()
        meta["dt_ref"] = float(O.dt)
        meta["confine"] = {"steps": int(O.iter - meta["iter0"]),
                           "phi": spheres.volume / float(np.prod(meta["L0"]))}
        phase = "shear"
        runner.save_checkpoint("shear")
        if confined_checkpoint:
            S.save_atomic(O, confined_checkpoint)
    # -- shear --------------------------------------------------------------------------------
    ctx.L0 = np.asarray(meta["L0"], float)
    ctx.dt_ref = meta["dt_ref"]
    ctx.dt_min = 0.1 * meta["dt_ref"]
    ctx.ps = meta["pstats"]
    if resume and writer.last_step() is not None:
        ctx.reload_curves()
    sh = Shear(ctx)
    sh.setup(resumed=resume)
    if ctx.n_records == 0:
        obs0 = ctx.record(0.0)
        writer.append("position", O.iter, O.time, obs0["_pos"], group="particles")
        writer.flush()
        if ctx.vtk_pending and ctx.vtk_pending[0] <= 0.0:
            ctx.vtk_maybe(0.0)
    t_shear, it_shear = time.time(), O.iter
    reasons["shear"] = runner.run(sh)
    meta["shear_timing"] = {"steps": int(O.iter - it_shear), "seconds": time.time() - t_shear,
                            "hook_seconds": sh.hook_seconds, "resumed": bool(resume)}
    S.tag_json(O, "lab_reasons", reasons)
    if not quiet:
        print(f"[triaxial:shear] {reasons['shear']}", file=sys.stderr, flush=True)
    # -- results --------------------------------------------------------------------------------
    writer.append("position", O.iter, O.time, spheres.positions(), group="particles")
    summary = _summary(ctx, meta, reasons, wall0)
    writer.summary(**{k: v for k, v in summary.items() if v is not None})
    # the JSON first: once the product has its final name, make takes the stage as done
    from postprocess.h5md import _decode
    prm_out = {k: _decode(v) for k, v in writer.f["/parameters"].attrs.items()}
    js = summary_json or (out[:-3] + ".json")
    with open(js + ".tmp", "w") as fh:
        json.dump({"product": out, "parameters": _jsonable(prm_out), "summary": summary},
                  fh, indent=1, default=_jsonable)
    os.replace(js + ".tmp", js)
    path = writer.finish()
    if os.path.exists(ckpt):
        os.remove(ckpt)
    if not quiet:
        print(yield_line(summary, P), file=sys.stderr, flush=True)
    return path


def _input_model(path):
    h5 = path if path.endswith(".h5") else path[: -len(".yade.gz")] + ".h5"
    if os.path.exists(h5):
        from postprocess.h5md import Product
        with Product(h5) as p:
            m = p.parameters.get("model")
        if m in PRM.MODELS:
            return m
    d = os.path.basename(os.path.dirname(os.path.abspath(path)))
    return d if d in PRM.MODELS else None


def _jsonable(v):
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def _summary(ctx, meta, reasons, wall0):
    from postprocess import plateau
    c = ctx.curves
    yp = ctx.yield_point
    reached = yp is not None
    if yp is None:
        try:
            yp = ctx.detect()
            reached = True
        except plateau.PlateauNotReached as e:
            yp = e.partial
        except ValueError:
            yp = None
    ps = ctx.pstats()
    p_rec = np.asarray(c["p"][1:] if len(c["p"]) > 1 else c["p"], float)
    dev_rec = (p_rec - ctx.P) / ctx.P if len(p_rec) else np.array([np.nan])
    s = {"stop_reason": reasons.get("shear", ""), "confine_stop": reasons.get("confine", ""),
         "confine_steps": meta.get("confine", {}).get("steps"),
         "phi_confined": meta.get("confine", {}).get("phi"),
         "shear_records": len(c["eq"]), "eps_q_final": c["eq"][-1] if c["eq"] else None,
         "p_dev_max": ps["max"], "p_dev_rms": ps["rms"], "p_dev_mean": ps["mean"], "p_dev_samples": ps["n"],
         "p_dev_max_records": float(np.max(np.abs(dev_rec))),
         "p_dev_rms_records": float(np.sqrt(np.mean(dev_rec ** 2))),
         "steps_total": int(ctx.O.iter - meta["iter0"]), "wall_seconds_last_run": time.time() - wall0,
         "yield_reached": bool(reached),
         "shear_steps_last_run": meta.get("shear_timing", {}).get("steps"),
         "shear_seconds_last_run": meta.get("shear_timing", {}).get("seconds"),
         "shear_hook_seconds_last_run": meta.get("shear_timing", {}).get("hook_seconds"),
         "particle_steps_per_second": (meta["shear_timing"]["steps"] * ctx.spheres.ids.size
                                       / meta["shear_timing"]["seconds"]) if meta.get("shear_timing") else None}
    if yp is not None:
        p, q = yp.p, yp.q
        ps_, qs_ = yp.p_stderr or 0.0, yp.q_stderr or 0.0
        ratio = q / p if p else float("nan")
        ratio_se = abs(ratio) * math.sqrt((qs_ / q) ** 2 + (ps_ / p) ** 2) if p and q else float("nan")
        s.update({"yield_criterion": yp.criterion, "yield_eps_q": yp.strain, "yield_qT": yp.value,
                  "yield_qT_stderr": yp.stderr, "yield_p": p, "yield_p_stderr": ps_, "yield_q": q,
                  "yield_q_stderr": qs_, "yield_q_over_p": ratio, "yield_q_over_p_stderr": ratio_se,
                  "yield_index": yp.index})
    return s


def yield_line(s, P):
    if "yield_p" not in s:
        return "[triaxial] no yield point (too few records)"
    tag = "" if s["yield_reached"] else " (PLATEAU NOT REACHED: partial estimate)"
    return (f"[triaxial] yield point at P = {units.kPa(P):g} kPa{tag}: p = {units.kPa(s['yield_p']):.2f} ± "
            f"{units.kPa(s['yield_p_stderr']):.2f} kPa, q = {units.kPa(s['yield_q']):.2f} ± "
            f"{units.kPa(s['yield_q_stderr']):.2f} kPa, q/p = {s['yield_q_over_p']:.4f} ± "
            f"{s['yield_q_over_p_stderr']:.4f} (q_T plateau from ε_q = {s['yield_eps_q']:.4f}); "
            f"p held within max {s['p_dev_max']:.2%}, rms {s['p_dev_rms']:.2%}")


# ------------------------------------------------------------------------------------------
# command line and yade-batch
# ------------------------------------------------------------------------------------------
def _batch_arguments():
    """Arguments from ``YADE_BATCH=table:line`` (None if not a batch job)."""
    from yade_scripts.yadeenv import batch_params
    bp = batch_params()
    if bp is None:
        return None
    table, line = bp
    from yade_scripts import table as T
    rows = T.TableParamReader(table).paramDict()
    if line not in rows:
        raise PRM.ParameterError(f"YADE_BATCH={table}:{line}: no parameter line {line} in the table")
    row = T.evaluate(rows[line], defaults={"P": 800e3, "packing": "aniso", "N": 2000, "seed": 1,
                                           "model": "hertz", "I": 1e-3}, unknown_ok=True)
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.triaxial", description=__doc__.split("\n")[0])
    ap.add_argument("--compressed", help="compressed product .h5 (checkpoint .yade.gz beside it)")
    ap.add_argument("--out", help="triaxial product .h5")
    ap.add_argument("--P-kPa", type=float, default=800.0, help="confining = mean pressure [kPa]")
    ap.add_argument("--I", dest="inertial_number", type=float, default=1e-3, help="inertial number of the shear")
    ap.add_argument("--model", default=None, help="hertz | linear (default: the compressed product's)")
    ap.add_argument("--dt-safety", type=float, default=0.5)
    ap.add_argument("--damping", type=float, default=0.2)
    ap.add_argument("--record-strain", type=float, default=1e-3)
    ap.add_argument("--max-strain", type=float, default=PRM.MAX_STRAIN,
                    help="deviatoric-strain limit (default %(default)s; docs/study.md)")
    ap.add_argument("--plateau-margin", type=float, default=0.01)
    ap.add_argument("--control-every", type=int, default=10)
    ap.add_argument("--vtk", default="", help='deviatoric strains of VTK snapshots, e.g. "0 0.01 0.05"')
    ap.add_argument("--checkpoint-minutes", type=float, default=3.0)
    ap.add_argument("--progress-seconds", type=float, default=10.0)
    a = ap.parse_args(argv)
    try:
        row = _batch_arguments()
        if row is not None:
            return _run_batch_line(row, a)
        if not a.compressed or not a.out:
            ap.error("--compressed and --out are required outside yade-batch")
        vtk = [float(x) for x in a.vtk.replace(",", " ").split()]
        run_triaxial(a.compressed, a.out, units.from_kPa(a.P_kPa), inertial_number=a.inertial_number,
                     model=a.model, dt_safety=a.dt_safety, damping=a.damping, record_strain=a.record_strain,
                     max_strain=a.max_strain, plateau_margin=a.plateau_margin, control_every=a.control_every,
                     vtk=vtk, checkpoint_seconds=60 * a.checkpoint_minutes, progress_seconds=a.progress_seconds)
    except PRM.ParameterError as e:
        print(f"triaxial: {e}", file=sys.stderr)
        return 2
    except Instability as e:
        print(f"triaxial: UNSTABLE: {e}", file=sys.stderr)
        return 3
    except Interrupted:
        return 130  # checkpointed; the message is printed
    return 0


def _run_batch_line(row, a):
    """One yade-batch job: the Makefile's paths for the line; ``make`` builds what is missing."""
    import subprocess
    P, I, model = float(row["P"]), float(row["I"]), str(row["model"])
    packing, N, seed = str(row["packing"]), int(row["N"]), int(row["seed"])
    PRM.validate_triaxial(P, I, model, packing=packing, N=N, seed=seed)
    if packing.endswith(".h5"):
        run = os.path.join("runs", "user-" + os.path.splitext(os.path.basename(packing))[0])
    else:
        run = os.path.join("runs", f"{packing}-N{N}-s{seed}")
    mdir = os.path.join(run, model)
    comp = os.path.join(mdir, "compressed.h5")
    mk = ["make", f"PACKING={packing}", f"N={N}", f"SEED={seed}", f"MODEL={model}"]
    if not os.path.exists(comp):
        subprocess.run(mk + [comp], check=True)
    out = os.path.join(mdir, f"triax_P{units.kPa(P):g}_I{I:g}.h5")
    run_triaxial(comp, out, P, inertial_number=I, model=model, progress_seconds=a.progress_seconds,
                 extra_parameters={"packing": packing, "seed": seed})
    return 0


if __name__ == "__main__":
    sys.exit(main())
