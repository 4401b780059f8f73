"""Benchmarks of the EMT package (emt/): cost and accuracy of its main computations.

    make emt-bench        # or: PYTHONPATH=. /usr/bin/python3 benchmarks/bench_emt.py

Prints (1) the time of one ω(ε) evaluation, (2) the time of the full Fig. 1–3 data
(6 values of ε × 60 pressures: γ̂, Δ̂, first-yield q), (3) the time of the affine-assembly
solver on a full consolidation + triaxial path, (4) the accuracy of ω against the exact
moments (target 1e-10 relative). Exit status 1 if the accuracy target is missed
(timings are reported, never asserted).
"""
from __future__ import annotations

import sys

import emt
from timing import best_of




def main(argv=None):
    import importlib

    Y = importlib.import_module("emt.yield_locus")
    eps = 0.2
    t_omega, _ = best_of(lambda: emt.omega(eps), repeat=5, number=200)
    print(f"omega(eps={eps}) [Gauss-Legendre, 64 nodes]: {t_omega * 1e6:.1f} us per call")

    n_p = 60
    p = emt.paper_data.pressure_grid(n_p)
    t_fig, _ = best_of(lambda: emt.figure_data(p=p), repeat=3)
    d = emt.figure_data(p=p)
    print(f"Fig. 1-3 data ({len(d['curves'])} values of eps x {n_p} pressures; gamma, Delta, q at first yield): "
          f"{t_fig:.3f} s")

    sp = emt.Specimen.make(eps=0.3)
    t_asm, r = best_of(lambda: emt.AffineAssembly(sp).compute(8e5, n_consolidation=40, n_triaxial=200), repeat=3)
    print(f"affine assembly (64 orientations, {r.p.size} load steps: 40 consolidation + 200 triaxial, secant law): "
          f"{t_asm:.3f} s; first-yield q/p = {r.first_yield().ratio:.6f} vs omega = {emt.omega(0.3):.6f}")

    worst = 0.0
    for e in (-0.5, 0.0, 0.2, emt.sliding_threshold(0.2, 0.2).eps_plus, 1.0):
        ref = Y.omega_exact(e)
        worst = max(worst, abs(emt.omega(e) - ref) / abs(ref))
    print(f"omega accuracy (64 nodes vs exact moments, eps in [-0.5, 1]): max relative error {worst:.2e} "
          f"(target 1e-10): {'ok' if worst < 1e-10 else 'MISSED'}")
    iso = abs(Y.omega_exact(0.0) - emt.omega_isotropic()) / emt.omega_isotropic()
    print(f"omega(0, 0.2) = {emt.omega_isotropic():.15f} (elementary closed form); moments differ by {iso:.1e}")
    return 0 if worst < 1e-10 else 1


if __name__ == "__main__":
    sys.exit(main())
