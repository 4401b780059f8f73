"""Speed of the triaxial shear stage against a bare YADE loop with the same engines.

    python benchmarks/bench_triaxial.py [--compressed runs/aniso-N2000-s1/hertz/compressed.h5]
                                        [--P-kPa 800] [--I 1e-3] [--N 2000] [--repeat 2]

1. runs the whole triaxial stage (:func:`yade_scripts.stages.triaxial.run_triaxial`: confinement,
   then the shear with control, recording and plateau detection) and takes the shear's
   particle-steps per second from the product summary, and the steps from the start of
   the shear to the q_T plateau onset;
2. loads the confined state and runs the same engines *without* the stage's PyRunner
   (walls at fixed goals: lateral stress −P, axial strain rate −ε̇), as many steps as the
   shear took, in one ``O.run(n, True)``;
3. prints both rates and the overhead ``1 − ours/bare`` (our control + recording cost), and
   the fraction of the shear's wall time spent inside the stage's PyRunner (measured by the
   stage itself: the noise-free part of the overhead), split into the records, the fine
   records (docs/yield.md), the plateau checks and the control ticks (the rest), each per call
   and as a share of the shear. The bare loop has the contact law's dissipation accounting
   off (the stage has it on to ε_q = energy_to: part of the overhead).

The bare loop is timed before and after the stage and averaged: the machine is shared,
its speed drifts. Without ``--compressed`` a test scene of N spheres is made (a cloud
pressed by the compression stage, tests/yade/scenes.py) in ``runs/bench/``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from postprocess.contract.units import from_kPa  # noqa: E402 (after the path set-up)


def bare_rate(confined, steps, P, rate):
    """Particle-steps/s of the same engines without our PyRunner, from the confined state."""
    from yade_scripts.core.yadeenv import import_yade
    from yade_scripts.stages import skeleton as S
    from yade_scripts.scene.boundary import Walls
    from yade_scripts.scene.fine import energy_on
    yade = import_yade()
    O = yade.O
    O.load(confined)
    O.engines = [e for e in O.engines if getattr(e, "label", "") != S.HOOK_LABEL]
    energy_on(O, False)        # bare YADE: the confined checkpoint may have the law's accounting on
    Walls.detect(O).drive(O, (True, True, False), (-P, -P, -rate))
    n = sum(1 for b in O.bodies if b.shape.__class__.__name__ == "Sphere")
    t0 = time.time()
    O.run(int(steps), True)
    dt = time.time() - t0
    return n * steps / dt, n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--compressed", default=None)
    ap.add_argument("--P-kPa", type=float, default=800.0)
    ap.add_argument("--I", type=float, default=1e-3)
    ap.add_argument("--N", type=int, default=2000)
    ap.add_argument("--max-strain", type=float, default=0.1)
    ap.add_argument("--out-dir", default=os.path.join(ROOT, "runs", "bench"))
    a = ap.parse_args(argv)
    load0 = os.getloadavg()
    from postprocess.contract.h5md import Product
    from yade_scripts.stages.triaxial import run_triaxial
    os.makedirs(a.out_dir, exist_ok=True)
    comp = a.compressed
    if comp is None:
        comp = os.path.join(a.out_dir, f"compressed-N{a.N}.h5")
        if not os.path.exists(comp):
            from tests.yade.scenes import dense_scene
            from yade_scripts.stages.compress import run_compress
            scene = os.path.join(a.out_dir, f"dense-N{a.N}.yade.gz")
            dense_scene(scene, n=a.N, seed=1)
            run_compress(scene, comp, quiet=True)
    P = from_kPa(a.P_kPa)
    out = os.path.join(a.out_dir, f"triax-bench-P{a.P_kPa:g}.h5")
    confined = os.path.join(a.out_dir, "confined.yade.gz")
    for f in (out, out + ".part", out + ".ckpt.yade.gz", out[:-3] + ".json"):
        if os.path.exists(f):
            os.remove(f)
    # warm-up bare run needs the confined state: run the stage first, then bare twice around a rerun
    run_triaxial(comp, out, P, inertial_number=a.I, max_strain=a.max_strain, quiet=True,
                 confined_checkpoint=confined)
    with Product(out) as p:
        s, prm = p.summary, p.parameters
        steps = p.series("stress")[0]
    shear_steps = int(s["shear_steps_last_run"])
    rate = float(prm["strain_rate"])
    b1, n = bare_rate(confined, shear_steps, P, rate)
    ours = float(s["particle_steps_per_second"])
    b2, _ = bare_rate(confined, shear_steps, P, rate)
    bare = 0.5 * (b1 + b2)
    onset = int(s["yield_index"]) if "yield_index" in s else None
    sec, hook = float(s["shear_seconds_last_run"]), float(s["shear_hook_seconds_last_run"])
    rec, plat = float(s["shear_record_seconds_last_run"]), float(s["shear_plateau_seconds_last_run"])
    fine, n_fine = float(s.get("shear_fine_seconds_last_run") or 0.0), int(s.get("shear_fine_records_last_run") or 0)
    ticks = shear_steps // int(prm["control_every"])
    n_rec = int(s["shear_records"]) - 1          # the first record is taken before the shear's clock
    res = {"N": n, "P_kPa": a.P_kPa, "I": a.I, "shear_steps": shear_steps, "records": len(steps),
           "steps_per_record": shear_steps / max(1, len(steps) - 1),
           "ours_particle_steps_per_s": ours, "bare_particle_steps_per_s": bare,
           "bare_runs": [b1, b2], "overhead": 1.0 - ours / bare,
           "hook_fraction": hook / sec, "record_fraction": rec / sec, "plateau_fraction": plat / sec,
           "tick_fraction": (hook - rec - plat - fine) / sec, "record_ms": 1e3 * rec / max(1, n_rec),
           "fine_fraction": fine / sec, "fine_records": n_fine, "fine_ms": 1e3 * fine / max(1, n_fine),
           "records_total_fraction": (rec + fine) / sec,
           "tick_ms": 1e3 * (hook - rec - plat - fine) / max(1, ticks), "shear_seconds": sec,
           "load_average": [load0[0], os.getloadavg()[0]],
           "steps_to_plateau_onset": int(steps[onset] - steps[0]) if onset is not None else None,
           "yield_reached": bool(s.get("yield_reached")), "stop_reason": s.get("stop_reason")}
    print(f"N = {n}, P = {a.P_kPa:g} kPa, I = {a.I:g}: shear {shear_steps} steps, {len(steps)} records "
          f"(every {res['steps_per_record']:.0f} steps)")
    print(f"  triaxial stage (control + recording): {ours:10.4g} particle-steps/s")
    print(f"  bare YADE loop, same engines:         {bare:10.4g} particle-steps/s "
          f"(runs {b1:.4g}, {b2:.4g})")
    print(f"  overhead: {100 * res['overhead']:.1f} % (wall clock, ± the machine's drift: compare the two bare runs)")
    print(f"  time inside the stage's PyRunner (control, records, plateau checks): "
          f"{100 * res['hook_fraction']:.2f} % of the shear's wall time ({sec:.1f} s)")
    print(f"    records:        {100 * res['record_fraction']:.2f} % ({n_rec} records, {res['record_ms']:.1f} ms each)")
    print(f"    fine records:   {100 * res['fine_fraction']:.2f} % ({n_fine} records, {res['fine_ms']:.1f} ms each)")
    print(f"    all records:    {100 * res['records_total_fraction']:.2f} % of the shear (the bar: ≤ 5 %)")
    print(f"    plateau checks: {100 * res['plateau_fraction']:.2f} % ({1e3 * plat:.0f} ms in all)")
    print(f"    control ticks:  {100 * res['tick_fraction']:.2f} % ({ticks} ticks, {res['tick_ms']:.3f} ms each, "
          f"every {prm['control_every']} steps)")
    print(f"  load average (1 min) {load0[0]:.2f} at the start, {os.getloadavg()[0]:.2f} at the end "
          f"({os.cpu_count()} CPUs)")
    print(f"  steps from shear start to the q_T plateau onset: {res['steps_to_plateau_onset']} "
          f"(plateau {'reached' if res['yield_reached'] else 'NOT reached'}; {res['stop_reason']})")
    with open(os.path.join(a.out_dir, "bench_triaxial.json"), "w") as fh:
        json.dump(res, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
