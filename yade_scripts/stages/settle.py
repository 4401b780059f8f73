"""Gravity settling of a packing between rigid walls, to static equilibrium (Sec. III A, step 2).

The packing is loaded into a scene (:func:`yade_scripts.scene.assemble.build`: glass spheres,
six frictionless walls, the periodic faces moved out to the outermost spheres), gravity
``g_scale`` × 9.81 m/s² is switched on along −z and the scene runs until it is static:

* **equilibrium**: YADE's ``unbalancedForce()`` (mean resultant force on the spheres /
  mean contact force) below ``ub_tol`` (default 0.01: the residual force is 1 % of the
  typical contact force, below the force increment of one extra layer of grains at the
  scale of the box, 1/(H/D) ≈ 4 %), checked every ``record_every`` steps after at least
  ``min_steps`` steps, **and** the translational kinetic energy below ``ke_tol`` times the
  potential energy the packing would release by falling one mean diameter (``m g D`` with
  the gravity acting at the time; default 1e-4, an rms speed of 1.4 % of √(g D)), so that
  a scene whose forces balance while it still moves (a free fall) is not taken as settled.
  The next stage loads the heap under the same gravity (``stages/compress/``); settling on to
  ub < 1e-3 and E_kin < 1e-6 m g D (``--ub-tol 1e-3 --ke-tol 1e-6``, the earlier default)
  costs 1.75x the steps (35 000 instead of 20 000 at N = 2000, time-step safety 0.5) for a
  settled k within 0.03 and ε within 0.002, and a compressed state within its seed scatter
  (docs/packings.md, "Settling");
* **instability** (stops with a diagnosis, exit status 3, the ``.part`` product kept
  readable): a NaN position, a sphere whose centre leaves the walls' box, or a kinetic
  energy above ``m g_max H`` (more than all the potential energy the box could release);
* **step limit** ``max_steps`` (all phases together, a safety bound): no equilibrium is
  no settled state: the stage stops with the diagnosis (exit status 3) and the ``.part``
  product stays readable with ``converged = False``; it is never renamed to its final name.

Why gravity is scaled while settling (``g_scale``, default 1000): a Powell deposit is
stable sphere by sphere but not as a whole once its periodic faces become walls; it
really rearranges (docs/packings.md, "Settling"), on the gravitational time scale
√(D/g) ≈ 5.5 ms, while glass stiffness makes Δt ≈ 1e-7 s: under 9.81 m/s² the collapse
needs millions of steps. For rigid grains g only sets the time scale (Newton's law with
the dimensionless local damping is invariant under g → λg, t → t/√λ); what g also sets is
the self-weight overlap, δ/D ∝ (ρ g H / E*)^(2/3), ≈ 1e-4 at λ = 1000 (recorded as
``max_overlap_D``), and the self-weight stress on the floor (``self_weight_stress_Pa``,
≈ 50 kPa at λ = 1000, N = 2000; the compression stage that follows switches gravity off
and goes to ≥ 100 kPa). So the packing settles under λ g to equilibrium (12 000–15 500 steps
at N = 2000 at the default time step, ``dt_safety`` 0.8: docs/packings.md, "The settling's time
step") and the product is that static state, with the gravity it was reached under
recorded. It is not unloaded back to 9.81 m/s²: done dynamically that costs more than the
settling (a 5000-step geometric ramp shook the packing, k 4.70 → 2.9, and 60 000 steps
later it was still relaxing, ub = 1e-2, k = 4.56), for a geometric change of order δ/D
that nothing downstream sees. ``--g-scale 1`` settles under the true gravity (hours).
``--no-gravity`` skips the step (zero steps, the packing written as it is between its
walls): the paper's isotropic Jodrey–Tory cube has no gravity step, and under gravity its
loose wall layers collapse (N = 2000: ε 0.003 → 0.15, displacements up to 2.9 D), which
would make the "isotropic" packing anisotropic; the Makefile passes it for ``PACKING=iso``.
The kinetic-energy test uses the translational energy: a rattler spinning in its cage
keeps its rotational energy forever (no contact, no damping) and says nothing about the
packing being static.

Outputs: ``<out>`` (HDF5, kind ``settle``: radii, initial and settled positions, wall
faces, time series of unbalanced force, kinetic energy, coordination, fabric, ε, φ,
time step) and the checkpoint ``<out minus .h5>.yade.gz`` the compression stage loads.

Command line::

    /usr/bin/python3 -m yade_scripts.stages.settle --packing runs/packings/aniso-N2000-s1.h5 \\
        --out runs/aniso-N2000-s1/hertz/settled.h5 [--model hertz]
"""
from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass

import numpy as np

from postprocess.contract import measures as ms
from postprocess.contract import schema
from yade_scripts.core import layout
from yade_scripts.core.yadeenv import import_yade, yade_version
from yade_scripts.packing import check as packing_check
from yade_scripts.scene import assemble as scene
from yade_scripts.scene import models
from yade_scripts.scene.assemble import contact_arrays
from yade_scripts.scene.boundary import Walls
from yade_scripts.scene.params import ParameterError, outside_tested_range, validate_parameter
from yade_scripts.stages import states
from yade_scripts.stages.skeleton import Instability, Phase, RunControl, Stage, exit_status, save_atomic

UB_TOL = 1e-2      # equilibrium criteria (module docstring; measured in docs/packings.md, "Settling")
KE_TOL = 1e-4
MIN_STEPS = 2000
MAX_STEPS = 400_000  # a safety bound: equilibrium comes at ≈ 15 000 steps (module docstring)
RECORD_EVERY = 500
DAMPING = 0.2
DT_SAFETY = 0.8     # YADE's default timestepSafetyCoefficient (docs/packings.md, "The settling's time step")
G_SCALE = 1000.0    # gravity multiplier while settling (module docstring, docs/packings.md)
G_SCALE_MAX = 1e4
GRAVITY = 9.81      # [m/s²], along −z (z = gravity axis)

#: the packing kinds settle accepts as input (a settled or sheared state is no packing)
INPUT_KINDS = ("packing",)


@dataclass(frozen=True)
class SettleConfig:
    """What the settling does (SI); built once from the command line, validated, frozen.

    Attributes
    ----------
    packing : str
        Packing product (.h5).
    out : str
        Settled product (.h5); the checkpoint goes to :func:`checkpoint_path` (out).
    model : str
        Contact model (:mod:`yade_scripts.scene.models`).
    ub_tol : float
        Unbalanced-force threshold of equilibrium.
    ke_tol : float
        Translational kinetic-energy threshold, relative to ``m_total g D_mean`` [1] with
        the gravity acting at the time.
    max_steps, min_steps, record_every : int
        Step limit, minimum steps, steps between records (and checks).
    damping : float
        NewtonIntegrator local damping.
    dt_safety : float
        The time step: this fraction of the stepper's critical step, capped at this fraction
        of the Rayleigh step (:func:`yade_scripts.scene.assemble.build`); in
        :data:`yade_scripts.scene.params.RANGES` ``dt_safety``.
    g_scale : float
        Gravity multiplier, in [1, 1e4]; 1 settles under 9.81 m/s².
    gravity : bool
        False: no gravity step at all — the packing is loaded between its walls and written
        as it is (zero steps). This is the paper's isotropic protocol (Sec. III B: the
        Jodrey–Tory cube goes to the compression without a gravity step), and what the
        Makefile does for ``PACKING=iso``.
    """

    packing: str
    out: str
    model: str = models.DEFAULT
    ub_tol: float = UB_TOL
    ke_tol: float = KE_TOL
    max_steps: int = MAX_STEPS
    min_steps: int = MIN_STEPS
    record_every: int = RECORD_EVERY
    damping: float = DAMPING
    g_scale: float = G_SCALE
    gravity: bool = True
    dt_safety: float = DT_SAFETY

    def validate(self):
        """Raise :class:`ParameterError` naming the parameter and its allowed range (before
        any YADE work); return ``self``."""
        if not isinstance(self.packing, str) or not self.packing.endswith(".h5"):
            raise ParameterError(f"packing={self.packing!r}: must be a packing product ending in .h5")
        if not os.path.exists(self.packing):
            raise ParameterError(f"packing={self.packing!r}: no such file (make it first)")
        if not isinstance(self.out, str) or not self.out.endswith(".h5"):
            raise ParameterError(f"out={self.out!r}: must end in .h5")
        models.get(self.model, "model")
        checks = (
            ("ub_tol", 0 < self.ub_tol < 1, "the unbalanced-force threshold must be in (0, 1)"),
            ("ke_tol", 0 < self.ke_tol < 1, "the kinetic-energy threshold must be in (0, 1)"),
            ("max_steps", isinstance(self.max_steps, int) and self.max_steps >= 1, "must be an integer >= 1"),
            ("min_steps", isinstance(self.min_steps, int) and 0 <= self.min_steps <= self.max_steps,
             f"must be an integer in [0, max_steps={self.max_steps}]"),
            ("record_every", isinstance(self.record_every, int) and self.record_every >= 1,
             "must be an integer >= 1"),
            ("damping", 0 <= self.damping < 1, "NewtonIntegrator damping must be in [0, 1)"),
            ("g_scale", 1.0 <= self.g_scale <= G_SCALE_MAX,
             f"the gravity multiplier must be in [1, {G_SCALE_MAX:g}] (above, self-weight overlaps "
             f"stop being negligible)"),
        )
        for name, ok, why in checks:
            if not ok:
                raise ParameterError(f"{name}={getattr(self, name)!r}: {why}")
        validate_parameter("dt_safety", self.dt_safety)
        packing_check.check_spheres(self.packing)   # every fault of its spheres at once, before YADE
        return self

    @property
    def g(self):
        """Gravity acting while settling [m/s²] (0 without a gravity step)."""
        return GRAVITY * self.g_scale if self.gravity else 0.0


def checkpoint_path(out):
    """``x/settled.h5`` → ``x/settled.yade.gz``."""
    return out[:-3] + ".yade.gz" if out.endswith(".h5") else out + ".yade.gz"


def packing_name(parameters):
    alg = str(parameters.get("algorithm", ""))
    if alg.startswith("powell"):
        return "aniso"
    if alg.startswith("jodrey"):
        return "iso"
    return "user"


def translational_kinetic_energy(O):
    """Σ ½ m v² over the spheres [J] (a rattler spinning in its cage does not count)."""
    return float(sum(0.5 * b.state.mass * b.state.vel.squaredNorm() for b in O.bodies
                     if b is not None and b.shape.__class__.__name__ == "Sphere"))


def max_overlap(a):
    """Largest sphere–sphere overlap r_i + r_j − |x_j − x_i| [m] of :func:`contact_arrays` output."""
    if not len(a["pairs"]):
        return 0.0
    r = a["radius"]
    ov = r[a["pairs"][:, 0]] + r[a["pairs"][:, 1]] - np.linalg.norm(a["branch"], axis=1)
    return float(max(ov.max(), 0.0))


def observe_state(O, gravity=None):
    """Settling observables of the current state (schema names) and the contact arrays."""
    utils = import_yade().utils
    a = contact_arrays(O)
    n = len(a["radius"])
    faces = a["faces"]
    L = faces[:, 1] - faces[:, 0]
    A = ms.fabric_tensor(a["normals"])
    obs = {
        "unbalanced_force": float(utils.unbalancedForce()),
        "kinetic_energy": float(utils.kineticEnergy()),
        "kinetic_energy_translational": translational_kinetic_energy(O),
        "coordination": ms.coordination(a["pairs"], n),
        "coordination_nonrattler": ms.coordination(a["pairs"], n, remove_rattlers=True),
        "fabric": A,
        "fabric_eps": float(ms.fabric_eps(A)),
        "solid_fraction": float(4.0 / 3.0 * np.pi * np.sum(a["radius"] ** 3) / np.prod(L)),
        "box_size": L,
        "dt": float(O.dt),
    }
    if gravity is not None:
        obs["gravity"] = float(gravity)
    return obs, a


class Settle(Phase):
    """The one phase: run under gravity until static; a record and the checks every
    ``record_every`` steps, in the stage's PyRunner like every phase (a loop of
    ``O.run(record_every, True)`` would wait up to 40 ms per call)."""

    name = "settle"

    def __init__(self, stage):
        super().__init__(stage.O, every=stage.cfg.record_every)
        self.st = stage

    def tick(self):
        st, cfg = self.st, self.st.cfg
        st.observe()
        st.check()
        m = st.meta
        if (self.O.iter - m["iter0"] >= cfg.min_steps and st.obs["unbalanced_force"] < cfg.ub_tol
                and st.obs["kinetic_energy_translational"] < cfg.ke_tol * m["mass"] * cfg.g * m["D"]):
            self.stop("equilibrium")
        elif self.O.iter >= cfg.max_steps:
            self.stop("max_steps")
        else:
            self.runner.maybe(self)

    def progress(self):
        ub = self.st.obs.get("unbalanced_force", 1.0) if self.st.obs else 1.0
        return max(0.0, min(1.0, np.log(max(ub, 1e-12)) / np.log(self.st.cfg.ub_tol)))

    def status(self):
        o, m = self.st.obs, self.st.meta
        return (f"g={self.st.cfg.g:.4g}: ub={o['unbalanced_force']:.3g} "
                f"ke/mgD={o['kinetic_energy_translational'] / (m['mass'] * self.st.cfg.g * m['D']):.3g} "
                f"k={o['coordination']:.3f} eps={o['fabric_eps']:.4f}")


class SettleStage(Stage):
    """Gravity settling between rigid walls (module docstring)."""

    kind = "settle"

    def __init__(self, cfg, control=RunControl()):
        super().__init__(cfg, control)
        self.phases = (Settle.name,) if cfg.gravity else ()
        self.obs = None

    def input_path(self):
        return self.cfg.packing

    def load(self, O):
        cfg = self.cfg
        s = scene.build(cfg.packing, model=cfg.model, gravity=(0.0, 0.0, -cfg.g), damping=cfg.damping,
                        dt_safety=cfg.dt_safety)
        pk = s["packing"]
        kind = pk["parameters"].get("kind")
        if kind not in INPUT_KINDS:
            raise ParameterError(f"PACKING={cfg.packing!r} is a {kind!r} product, not a packing: settle takes "
                                 f"a packing product (kind {', '.join(INPUT_KINDS)})")
        faces, rad = s["faces"], np.asarray(pk["radius"], float)
        self.meta.update(mass=float(sum(b.state.mass for b in O.bodies if b.shape.__class__.__name__ == "Sphere")),
                         H=float(faces[2, 1] - faces[2, 0]), D=2.0 * float(rad.mean()), faces=faces.tolist())
        self._ids, self._rad, self._wall_ids = s["sphere_ids"], rad, s["wall_ids"]
        m = models.GLASS
        prm = dict(model=cfg.model, ub_tol=cfg.ub_tol, ke_tol=cfg.ke_tol, max_steps=cfg.max_steps,
                   min_steps=cfg.min_steps, record_every=cfg.record_every, damping=cfg.damping, dt_safety=cfg.dt_safety,
                   gravity=cfg.g,
                   g_scale=float(cfg.g_scale), packing=packing_name(pk["parameters"]),
                   packing_file=os.path.abspath(cfg.packing), packing_hash=layout.content_hash(cfg.packing),
                   phi_packing=float(pk["summary"].get("phi_box", np.nan)),
                   yade_version=yade_version(), G=m.G, nu=m.nu, mu=m.mu, density=m.density, young=models.get(cfg.model).young_parameter(m),
                   poisson_parameter=models.get(cfg.model).poisson_parameter(), n_particles=len(s["sphere_ids"]))
        for k in ("N", "seed", "algorithm", "D_mean", "size_spread"):
            if k in pk["parameters"]:
                prm[k] = pk["parameters"][k]
        return prm

    def begin(self, O):
        w = self.writer
        w.write_particles(self._ids, self._rad)
        w.set_box(periodic=(False, False, False))
        w.write_wall_ids(self._wall_ids)
        self.obs, self.arrays = observe_state(O, self.cfg.g)
        a = self.arrays
        self.meta["pos0"] = a["positions"].tolist()
        self.meta["n"] = len(a["positions"])
        w.append("position", 0, 0.0, a["positions"], group="particles")
        w.append("edges", 0, 0.0, np.asarray(self.meta["faces"]), group="box")
        w.append_many(0, 0.0, self.obs)
        w.flush()

    def attach(self, O, resumed):
        if resumed:
            self.observe(record=False)

    def phase(self, name):
        return Settle(self)

    def observe(self, record=True):
        """The state's observables (and a record of them)."""
        O = self.O
        self.obs, self.arrays = observe_state(O, self.cfg.g)
        if record:
            self.writer.append_many(O.iter, O.time, self.obs)
            self.writer.flush()
            self.meta["last_record"] = int(O.iter)

    def between(self, name, reason):
        # the tick that stopped the phase ran inside a step, which then finished (the
        # integrator moved the spheres once more): the product ends with that final state
        if self.meta.get("last_record") != int(self.O.iter):
            self.observe()

    def check(self):
        """Stop with a diagnosis on any sign of instability."""
        O, a, m = self.O, self.arrays, self.meta
        faces = np.asarray(m["faces"])
        p = a["positions"]
        n = m["n"]
        if not np.all(np.isfinite(p)):
            raise Instability(f"step {O.iter}: NaN sphere positions (time step {O.dt:.3g} s too large?)")
        out = (p - a["radius"][:, None] < faces[:, 0] - a["radius"][:, None]) | (p > faces[:, 1])
        if np.any(out):
            k = int(np.nonzero(np.any(out, axis=1))[0][0])
            raise Instability(f"step {O.iter}: sphere {int(a['sphere_ids'][k])} left the box: centre "
                              f"{p[k].tolist()} m, walls {faces.tolist()} m")
        if len(p) != n:
            raise Instability(f"step {O.iter}: {n - len(p)} spheres lost")
        # more kinetic energy than the box could release by falling under the largest gravity
        if self.obs["kinetic_energy"] > m["mass"] * self.cfg.g * m["H"]:
            raise Instability(f"step {O.iter}: kinetic energy {self.obs['kinetic_energy']:.3g} J exceeds "
                              f"m g H = {m['mass'] * self.cfg.g * m['H']:.3g} J: the integration is unstable "
                              f"(dt = {O.dt:.3g} s)")

    def run(self):
        try:
            return super().run()
        except Instability as e:
            if self.writer is not None and self.writer.f is not None:
                self.writer.summary(converged=False, stop=f"unstable: {e}", steps=int(self.O.iter))
                self.writer.close()
            raise Instability(f"{e} — partial product {self.out}.part") from None

    def summary(self, reasons):
        stop = reasons.get(Settle.name, "no gravity step: the packing as it is between its walls")
        if stop == "max_steps":
            raise Instability(f"no equilibrium within max_steps={self.cfg.max_steps} steps (unbalanced force "
                              f"{self.obs['unbalanced_force']:.3g}, tolerance {self.cfg.ub_tol:g})")
        O, obs, a, m = self.O, self.obs, self.arrays, self.meta
        faces = np.asarray(m["faces"])
        disp = np.linalg.norm(a["positions"] - np.asarray(m["pos0"]), axis=1)
        n = len(a["positions"])
        overlap = max_overlap(a)
        # the stress the self-weight puts on the floor: what g_scale must keep ≪ the stresses of the next stages
        floor = float((faces[0, 1] - faces[0, 0]) * (faces[1, 1] - faces[1, 0]))
        return dict(converged=True, stop=stop, steps=int(O.iter), gravity=self.cfg.g,
                    time_simulated_s=float(O.time), unbalanced_force=obs["unbalanced_force"],
                    kinetic_energy_J=obs["kinetic_energy"],
                    kinetic_energy_translational_J=obs["kinetic_energy_translational"],
                    coordination=obs["coordination"], coordination_nonrattler=obs["coordination_nonrattler"],
                    eps=obs["fabric_eps"], phi_box=obs["solid_fraction"], n_lost=int(m["n"] - n),
                    max_displacement_m=float(disp.max()), mean_displacement_m=float(disp.mean()),
                    max_overlap_m=overlap, max_overlap_D=overlap / m["D"],
                    self_weight_stress_Pa=m["mass"] * self.cfg.g / floor,
                    n_wall_contacts=int(len(a["wall_sphere"])),
                    rattler_fraction=float(ms.rattlers(a["pairs"], n).mean()),
                    # the preparation keeps its fabric only from some N on (params.TESTED)
                    **{schema.OUTSIDE_TESTED: outside_tested_range(N=self.writer.parameters.get("N"))})

    def finish(self, summary):
        O, w = self.O, self.writer
        if O.iter > 0:  # (no gravity step: the step-0 record is the final state)
            w.append("position", O.iter, O.time, self.arrays["positions"], group="particles")
            w.append("edges", O.iter, O.time, np.asarray(self.meta["faces"]), group="box")
        # the settled state's contacts beside its positions (the frame just written)
        mu = models.sphere_friction(O)
        states.write(w, "final", int(O.iter), float(O.time), self.arrays["positions"], self.arrays["faces"],
                     states.table_of_arrays(self.arrays, Walls.detect(O).ids, mu), mu, frame=False)
        save_atomic(O, checkpoint_path(self.out))
        super().finish(summary)

    def report(self, s):
        return (f"{s['stop']} at step {s['steps']} ({s['wall_seconds_last_run']:.1f} s): "
                f"ub={s['unbalanced_force']:.3g} k={s['coordination']:.3f} eps={s['eps']:.4f} "
                f"phi={s['phi_box']:.4f} max disp={s['max_displacement_m'] / self.meta['D']:.3f} D -> "
                f"{self.out}, {checkpoint_path(self.out)}" + (f"; {schema.untested_tag(s)}" if schema.untested_tag(s) else ""))


def run_settle(packing, out, model=models.DEFAULT, ub_tol=UB_TOL, ke_tol=KE_TOL, max_steps=MAX_STEPS,
               min_steps=MIN_STEPS, record_every=RECORD_EVERY, damping=DAMPING, g_scale=G_SCALE,
               gravity=True, quiet=False, checkpoint_seconds=180.0, progress_seconds=10.0, dt_safety=DT_SAFETY):
    """Settle ``packing`` (:class:`SettleConfig` for the parameters); return the ``/summary``.

    Raises
    ------
    ParameterError
        Before any YADE work, on a bad parameter.
    Instability
        On instability or without equilibrium by ``max_steps`` (the ``.part`` product stays
        readable, with the diagnosis in ``/summary``).
    """
    cfg = SettleConfig(packing, out, model, ub_tol, ke_tol, max_steps, min_steps, record_every, damping,
                       g_scale, gravity, dt_safety).validate()
    return SettleStage(cfg, RunControl(checkpoint_seconds, progress_seconds, quiet)).run()


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.stages.settle", description=__doc__.split("\n")[0])
    ap.add_argument("--packing", required=True, help="packing product (.h5)")
    ap.add_argument("--out", required=True, help="settled product (.h5); checkpoint .yade.gz beside it")
    ap.add_argument("--model", default=models.DEFAULT, help=" | ".join(models.NAMES))
    ap.add_argument("--ub-tol", type=float, default=UB_TOL, help="unbalanced-force threshold")
    ap.add_argument("--ke-tol", type=float, default=KE_TOL, help="kinetic energy / (m g D) threshold")
    ap.add_argument("--max-steps", type=int, default=MAX_STEPS)
    ap.add_argument("--min-steps", type=int, default=MIN_STEPS)
    ap.add_argument("--record-every", type=int, default=RECORD_EVERY)
    ap.add_argument("--damping", type=float, default=DAMPING)
    ap.add_argument("--dt-safety", type=float, default=DT_SAFETY,
                    help="fraction of the critical time step (and cap: of the Rayleigh step), in [0.001, 1]")
    ap.add_argument("--g-scale", type=float, default=G_SCALE,
                    help=f"gravity multiplier while settling, in [1, {G_SCALE_MAX:g}] (1 = true gravity only)")
    ap.add_argument("--no-gravity", action="store_true",
                    help="no gravity step: write the packing between its walls as it is (the paper's isotropic case)")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--checkpoint-minutes", type=float, default=3.0)
    ap.add_argument("--progress-seconds", type=float, default=10.0)
    a = ap.parse_args(argv)
    try:
        cfg = SettleConfig(a.packing, a.out, a.model, a.ub_tol, a.ke_tol, a.max_steps, a.min_steps,
                           a.record_every, a.damping, a.g_scale, not a.no_gravity, a.dt_safety).validate()
    except ParameterError as e:
        ap.exit(2, f"{ap.prog}: error: {e}\n")   # (a usage error without the usage: the message is long)
    return exit_status("settle", SettleStage(cfg, RunControl(60 * a.checkpoint_minutes, a.progress_seconds, a.quiet)).run)

if __name__ == "__main__":
    sys.exit(main())
