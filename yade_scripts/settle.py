"""Gravity settling of a packing between rigid walls, to static equilibrium (Sec. III A, step 2).

The packing is loaded into a scene (:func:`yade_scripts.scene.build`: glass spheres,
six frictionless walls, the periodic faces moved out to the outermost spheres), gravity
``g_scale`` × 9.81 m/s² is switched on along −z and the scene runs until it is static:

* **equilibrium**: YADE's ``unbalancedForce()`` (mean resultant force on the spheres /
  mean contact force) below ``ub_tol`` (default 1e-3: the residual force is 0.1 % of the
  typical contact force, i.e. well below the force increment of one extra layer of
  grains at the scale of the box, 1/(H/D) ≈ 4 %), checked every ``record_every`` steps
  after at least ``min_steps`` steps, **and** the translational kinetic energy below
  ``ke_tol`` times the potential energy the packing would release by falling one mean
  diameter (``m g D`` with the gravity acting at the time; default 1e-6), so that a scene whose forces balance while it still
  moves (a free fall) is not taken as settled;
* **instability** (stops with a diagnosis, exit status 2, the ``.part`` product kept
  readable): a NaN position, a sphere whose centre leaves the walls' box, or a kinetic
  energy above ``m g_max H`` (more than all the potential energy the box could release);
* **step limit** ``max_steps`` (all phases together, a safety bound): the product is
  written with ``converged = False`` and a warning is printed.

Why gravity is scaled while settling (``g_scale``, default 1000): a Powell deposit is
stable sphere by sphere but not as a whole once its periodic faces become walls; it
really rearranges (docs/packings.md, "Settling"), on the gravitational time scale
√(D/g) ≈ 5.5 ms, while glass stiffness makes Δt ≈ 1e-7 s: under 9.81 m/s² the collapse
needs millions of steps. For rigid grains g only sets the time scale (Newton's law with
the dimensionless local damping is invariant under g → λg, t → t/√λ); what g also sets is
the self-weight overlap, δ/D ∝ (ρ g H / E*)^(2/3), ≈ 1e-4 at λ = 1000 (recorded as
``max_overlap_D``), and the self-weight stress on the floor (``self_weight_stress_Pa``,
≈ 50 kPa at λ = 1000, N = 2000; the compression stage that follows switches gravity off
and goes to ≥ 100 kPa). So the packing settles under λ g to equilibrium (≈ 35 000 steps
at N = 2000) and the product is that static state, with the gravity it was reached under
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

    /usr/bin/python3 -m yade_scripts.settle --packing runs/packings/aniso-N2000-s1.h5 \\
        --out runs/aniso-N2000-s1/hertz/settled.h5 [--model hertz]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

UB_TOL = 1e-3
KE_TOL = 1e-6
MIN_STEPS = 2000
MAX_STEPS = 400_000  # a safety bound: equilibrium comes at ≈ 40 000 steps (module docstring)
RECORD_EVERY = 500
DAMPING = 0.2
G_SCALE = 1000.0    # gravity multiplier while settling (module docstring, docs/packings.md)
G_SCALE_MAX = 1e4


class SettleError(RuntimeError):
    """The settling diverged; the message says how, at which step."""


def checkpoint_path(out):
    """``x/settled.h5`` → ``x/settled.yade.gz``."""
    return out[:-3] + ".yade.gz" if out.endswith(".h5") else out + ".yade.gz"


def check_args(packing, out, model, ub_tol, ke_tol, max_steps, min_steps, record_every, damping,
               g_scale=G_SCALE):
    """Raise ``ValueError`` naming the parameter and its allowed range (before any YADE work)."""
    from yade_scripts.scene import MODELS
    if not isinstance(packing, str) or not packing.endswith(".h5"):
        raise ValueError(f"packing={packing!r}: must be a packing product ending in .h5")
    if not os.path.exists(packing):
        raise ValueError(f"packing={packing!r}: no such file (make it first)")
    if not isinstance(out, str) or not out.endswith(".h5"):
        raise ValueError(f"out={out!r}: must end in .h5")
    if model not in MODELS:
        raise ValueError(f"model={model!r}: allowed {', '.join(MODELS)}")
    if not (0 < ub_tol < 1):
        raise ValueError(f"ub_tol={ub_tol!r}: the unbalanced-force threshold must be in (0, 1)")
    if not (0 < ke_tol < 1):
        raise ValueError(f"ke_tol={ke_tol!r}: the kinetic-energy threshold must be in (0, 1)")
    if not (isinstance(max_steps, int) and max_steps >= 1):
        raise ValueError(f"max_steps={max_steps!r}: must be an integer >= 1")
    if not (isinstance(min_steps, int) and 0 <= min_steps <= max_steps):
        raise ValueError(f"min_steps={min_steps!r}: must be an integer in [0, max_steps={max_steps}]")
    if not (isinstance(record_every, int) and record_every >= 1):
        raise ValueError(f"record_every={record_every!r}: must be an integer >= 1")
    if not (0 <= damping < 1):
        raise ValueError(f"damping={damping!r}: NewtonIntegrator damping must be in [0, 1)")
    if not (1.0 <= g_scale <= G_SCALE_MAX):
        raise ValueError(f"g_scale={g_scale!r}: the gravity multiplier must be in [1, {G_SCALE_MAX:g}] "
                         f"(above, self-weight overlaps stop being negligible)")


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
    """Settling observables of the current state (schema names) and the positions."""
    from yade import utils

    from postprocess import measures as ms
    from yade_scripts.scene import contact_arrays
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


def run_settle(packing, out, model="hertz", ub_tol=UB_TOL, ke_tol=KE_TOL, max_steps=MAX_STEPS,
               min_steps=MIN_STEPS, record_every=RECORD_EVERY, damping=DAMPING, g_scale=G_SCALE,
               gravity=True, quiet=False):
    """Settle ``packing`` under gravity; write ``out`` and its checkpoint.

    The scene settles under ``g_scale`` × 9.81 m/s² (module docstring).

    Parameters
    ----------
    packing : str
        Packing product (.h5).
    out : str
        Settled product (.h5); the checkpoint goes to :func:`checkpoint_path` (out).
    model : {"hertz", "linear"}
        Contact model (:mod:`yade_scripts.scene`).
    ub_tol : float
        Unbalanced-force threshold of equilibrium.
    ke_tol : float
        Translational kinetic-energy threshold, relative to ``m_total g D_mean`` [1] with
        the gravity acting at the time.
    max_steps, min_steps, record_every : int
        Step limit, minimum steps, steps between records (and checks).
    damping : float
        NewtonIntegrator local damping.
    g_scale : float
        Gravity multiplier, in [1, 1e4]; 1 settles under 9.81 m/s².
    gravity : bool
        False: no gravity step at all — the packing is loaded between its walls and written
        as it is (zero steps). This is the paper's isotropic protocol (Sec. III B: the
        Jodrey–Tory cube goes to the compression without a gravity step), and what the
        Makefile does for ``PACKING=iso``.

    Returns
    -------
    dict
        The ``/summary`` written.

    Raises
    ------
    SettleError
        On instability (the ``.part`` product stays readable, with the diagnosis in
        ``/summary``).
    """
    check_args(packing, out, model, ub_tol, ke_tol, max_steps, min_steps, record_every, damping,
               g_scale)
    from postprocess.h5md import RunWriter
    from yade_scripts import scene
    from yade_scripts.yadeenv import import_yade, yade_version
    yade = import_yade()
    t0 = time.perf_counter()
    g = -float(scene.GRAVITY[2])
    g_on = g * g_scale if gravity else 0.0
    s = scene.build(packing, model=model, gravity=(0.0, 0.0, -g_on), damping=damping)
    O = s["O"]
    pk = s["packing"]
    faces = s["faces"]
    n = len(s["sphere_ids"])
    rad = np.asarray(pk["radius"], float)
    D = 2.0 * float(rad.mean())
    # the stepper's estimate is soft while the geometric contacts carry no force yet
    from yade import utils
    dt_r = float(utils.RayleighWaveTimeStep())
    for e in O.engines:
        if isinstance(e, yade.GlobalStiffnessTimeStepper):
            e.maxDt = 0.5 * dt_r
    mass = float(sum(b.state.mass for b in O.bodies if b.shape.__class__.__name__ == "Sphere"))
    H = float(faces[2, 1] - faces[2, 0])
    prm = dict(model=model, ub_tol=ub_tol, ke_tol=ke_tol, max_steps=max_steps, min_steps=min_steps,
               record_every=record_every, damping=damping, gravity=g_on, g_scale=float(g_scale),
               packing=packing_name(pk["parameters"]),
               packing_file=os.path.abspath(packing), phi_packing=float(pk["summary"].get("phi_box", np.nan)),
               yade_version=yade_version(), G=scene.G_GLASS, nu=scene.NU_GLASS, mu=scene.MU_GLASS,
               density=scene.RHO_GLASS, young=scene.young(), poisson_parameter=scene.poisson_parameter(model),
               n_particles=n)
    for k in ("N", "seed", "algorithm", "D_mean", "size_spread"):
        if k in pk["parameters"]:
            prm[k] = pk["parameters"][k]
    w = RunWriter(out, kind="settle", parameters=prm, n_particles=n)
    w.write_particles(s["sphere_ids"], rad)
    w.set_box(periodic=(False, False, False))
    g_now = g_on
    obs, a = observe_state(O, g_now)
    w.append("position", 0, 0.0, a["positions"], group="particles")
    w.append("edges", 0, 0.0, faces, group="box")
    w.append_many(0, 0.0, obs)
    w.flush()
    pos0 = a["positions"]

    def advance(nsteps):
        """Run, record, and stop with a diagnosis on any sign of instability."""
        nonlocal obs, a
        O.run(nsteps, True)
        obs, a = observe_state(O, g_now)
        w.append_many(O.iter, O.time, obs)
        w.flush()
        p = a["positions"]
        if not np.all(np.isfinite(p)):
            raise SettleError(f"step {O.iter}: NaN sphere positions (time step {O.dt:.3g} s too large?)")
        out_lo = p - a["radius"][:, None] < faces[:, 0] - a["radius"][:, None]
        out_hi = p > faces[:, 1]
        if np.any(out_lo) or np.any(out_hi):
            k = int(np.nonzero(np.any(out_lo | out_hi, axis=1))[0][0])
            raise SettleError(f"step {O.iter}: sphere {int(a['sphere_ids'][k])} left the box: centre "
                              f"{p[k].tolist()} m, walls {faces.tolist()} m")
        if len(p) != n:
            raise SettleError(f"step {O.iter}: {n - len(p)} spheres lost")
        # more kinetic energy than the box could release by falling under the largest gravity
        if obs["kinetic_energy"] > mass * g * g_scale * H:
            raise SettleError(f"step {O.iter}: kinetic energy {obs['kinetic_energy']:.3g} J exceeds "
                              f"m g H = {mass * g * g_scale * H:.3g} J: the integration is unstable "
                              f"(dt = {O.dt:.3g} s)")
        if not quiet:
            print(f"[settle] step {O.iter} g={g_now:.4g}: ub={obs['unbalanced_force']:.3g} "
                  f"ke/mgD={obs['kinetic_energy_translational'] / (mass * g_now * D):.3g} "
                  f"k={obs['coordination']:.3f} eps={obs['fabric_eps']:.4f}", file=sys.stderr, flush=True)

    def to_equilibrium():
        """Advance until static under the current gravity; True if reached before max_steps."""
        first = O.iter
        while O.iter < max_steps:
            advance(min(record_every, max_steps - O.iter))
            if (O.iter - first >= min_steps and obs["unbalanced_force"] < ub_tol
                    and obs["kinetic_energy_translational"] < ke_tol * mass * g_now * D):
                return True
        return False

    stop, converged = "max_steps", False
    try:
        if not gravity:
            converged, stop = True, "no gravity step: the packing as it is between its walls"
        elif to_equilibrium():
            converged, stop = True, "equilibrium"
    except SettleError as e:
        w.summary(converged=False, stop=f"unstable: {e}", steps=int(O.iter))
        w.close()
        raise SettleError(f"{e} — partial product {out}.part") from None
    disp = np.linalg.norm(a["positions"] - pos0, axis=1)
    from postprocess import measures as ms
    # the stress the self-weight puts on the floor: what g_scale must keep ≪ the stresses of the next stages
    self_weight_stress = mass * g_now / float((faces[0, 1] - faces[0, 0]) * (faces[1, 1] - faces[1, 0]))
    overlap = max_overlap(a)
    summ = dict(converged=converged, stop=stop, steps=int(O.iter), gravity=g_now,
                time_simulated_s=float(O.time), wall_time_s=time.perf_counter() - t0,
                unbalanced_force=obs["unbalanced_force"], kinetic_energy_J=obs["kinetic_energy"],
                kinetic_energy_translational_J=obs["kinetic_energy_translational"],
                coordination=obs["coordination"], coordination_nonrattler=obs["coordination_nonrattler"],
                eps=obs["fabric_eps"], phi_box=obs["solid_fraction"], n_lost=int(n - len(a["positions"])),
                max_displacement_m=float(disp.max()), mean_displacement_m=float(disp.mean()),
                max_overlap_m=overlap, max_overlap_D=overlap / D,
                self_weight_stress_Pa=self_weight_stress,
                n_wall_contacts=int(len(a["wall_sphere"])),
                rattler_fraction=float(ms.rattlers(a["pairs"], n).mean()))
    if O.iter > 0:  # (no gravity step: the step-0 record is the final state)
        w.append("position", O.iter, O.time, a["positions"], group="particles")
        w.append("edges", O.iter, O.time, faces, group="box")
    w.summary(**summ)
    ck = checkpoint_path(out)
    from yade_scripts.stage import save_atomic
    save_atomic(O, ck)
    w.finish()
    if not quiet:
        print(f"[settle] {stop} at step {O.iter} ({summ['wall_time_s']:.1f} s): ub={summ['unbalanced_force']:.3g} "
              f"k={summ['coordination']:.3f} eps={summ['eps']:.4f} phi={summ['phi_box']:.4f} "
              f"max disp={summ['max_displacement_m'] / D:.3f} D -> {out}, {ck}", file=sys.stderr)
    return summ


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.settle", description=__doc__.split("\n")[0])
    ap.add_argument("--packing", required=True, help="packing product (.h5)")
    ap.add_argument("--out", required=True, help="settled product (.h5); checkpoint .yade.gz beside it")
    ap.add_argument("--model", default="hertz", help="hertz | linear")
    ap.add_argument("--ub-tol", type=float, default=UB_TOL, help="unbalanced-force threshold")
    ap.add_argument("--ke-tol", type=float, default=KE_TOL, help="kinetic energy / (m g D) threshold")
    ap.add_argument("--max-steps", type=int, default=MAX_STEPS)
    ap.add_argument("--min-steps", type=int, default=MIN_STEPS)
    ap.add_argument("--record-every", type=int, default=RECORD_EVERY)
    ap.add_argument("--damping", type=float, default=DAMPING)
    ap.add_argument("--g-scale", type=float, default=G_SCALE,
                    help=f"gravity multiplier while settling, in [1, {G_SCALE_MAX:g}] (1 = true gravity only)")
    ap.add_argument("--no-gravity", action="store_true",
                    help="no gravity step: write the packing between its walls as it is (the paper's isotropic case)")
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args(argv)
    try:
        check_args(a.packing, a.out, a.model, a.ub_tol, a.ke_tol, a.max_steps, a.min_steps,
                   a.record_every, a.damping, a.g_scale)
    except ValueError as e:
        ap.error(str(e))
    try:
        s = run_settle(a.packing, a.out, a.model, a.ub_tol, a.ke_tol, a.max_steps, a.min_steps,
                       a.record_every, a.damping, a.g_scale, gravity=not a.no_gravity, quiet=a.quiet)
    except SettleError as e:
        print(f"settle: UNSTABLE: {e}", file=sys.stderr)
        return 2
    if not s["converged"]:
        print(f"settle: no equilibrium within {a.max_steps} steps (ub={s['unbalanced_force']:.3g}); "
              f"product written with converged=False", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
