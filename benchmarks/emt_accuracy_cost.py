"""Accuracy vs cost of the EMT numerics; writes docs/figures/emt_accuracy_cost.png (and .pdf).

    make emt-accuracy     # or: PYTHONPATH=. /usr/bin/python3 benchmarks/emt_accuracy_cost.py

(a) Gauss–Legendre quadrature in cosθ: relative error of ω(ε = 0.2) against the exact
    moments (emt.omega_exact) and of the consolidation ratio γ̂/Δ̂ (Eq. 9) against a
    512-node reference, vs wall time, for n = 2 … 64 nodes.
(b) Affine-assembly solver (ε = 0.2, p = 800 kPa, secant law): relative error of the
    first-yield q/p against ω, and of q/p at the end of the path (γ̃ = 2× the elastic
    first-yield increment, after progressive sliding) against a reference run
    (256 orientations, 1600 triaxial steps), vs wall time, varying the orientation
    nodes (201 steps) and the load increments (64 nodes). An even number of steps puts a
    step exactly on the continuum's first-yield strain ("aligned"), an odd number does not;
    the first yield is drawn for both, with the node-spacing law C·(θ_node − θ_c)².
Also prints the numbers as a table.
"""
from __future__ import annotations

import argparse
import importlib
import sys

import numpy as np

from timing import best_of




def quadrature_study(eps=0.2):
    import emt
    from emt import consolidation as C

    Y = importlib.import_module("emt.yield_locus")
    ref_w = Y.omega_exact(eps)
    ref_r = C.elastic_ratio(eps, 0.2, n=512)
    rows = []
    for n in (2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64):
        tw, w = best_of(lambda: [emt.omega(eps, n=n) for _ in range(50)], repeat=3)
        tr, r = best_of(lambda: C.elastic_ratio(eps, 0.2, n=n), repeat=2)
        rows.append((n, abs(w[0] - ref_w) / ref_w, tw / 50, abs(r - ref_r) / ref_r, tr))
    return rows


def assembly_study(eps=0.2, p=8e5):
    import emt

    sp = emt.Specimen.make(eps=eps)
    w = emt.omega(eps)
    thc = emt.triaxial_critical_angle(sp.material.mu, sp.material.nu)
    G_y, _, _ = emt.first_yield_elastic(p, sp)
    g_c = float(emt.consolidate(p, sp).gamma[0])
    gmax = 2.0 * (G_y - g_c)  # an even number of steps has a step at the continuum's first yield
    run = lambda n, steps: emt.AffineAssembly(sp, n_theta=n).compute(p, gamma_t_max=gmax, n_consolidation=10,
                                                                     n_triaxial=steps)
    ref = run(256, 1600)
    ref_end = ref.q[-1] / ref.p[-1]
    fy_err = lambda r: r.first_yield().ratio / w - 1.0  # signed: the discrete first yield is never below omega
    end_err = lambda r: abs(r.q[-1] / r.p[-1] - ref_end) / ref_end
    out = {"nodes": [], "steps": []}
    for n in (8, 16, 32, 64, 128, 256):
        t, r = best_of(lambda: run(n, 201), repeat=3)
        dth = float(np.min(np.abs(np.arccos(r.cos_theta) - thc)))
        out["nodes"].append((n, fy_err(r), fy_err(run(n, 200)), end_err(r) if n < 256 else np.nan, t, dth))
    for steps in (25, 50, 100, 200, 400, 800):
        t, r = best_of(lambda: run(64, steps), repeat=3)
        other = run(64, steps + 1)
        odd = r if steps % 2 else other
        out["steps"].append((steps, fy_err(r), fy_err(other), end_err(r), t, lerp_ratio(odd) / w - 1.0))
    return out


def lerp_ratio(r):
    """q/p at first sliding from q interpolated linearly between the bracketing steps (for comparison only:
    the later step's q already has capped forces, so this is biased low unless a step hits the yield strain)."""
    k = int(np.flatnonzero((r.stage == 1) & (r.mobilization_max >= 1.0))[0])
    m0, m1 = r.mobilization_max[k - 1], r.mobilization_max[k]
    f = (1.0 - m0) / (m1 - m0)
    return (r.q[k - 1] + f * (r.q[k] - r.q[k - 1])) / r.p[k]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="docs/figures/emt_accuracy_cost", help="output prefix (.png and .pdf)")
    a = ap.parse_args(argv)
    from postprocess.figures import style

    q = quadrature_study()
    s = assembly_study()
    print("quadrature (eps = 0.2): n, rel. error omega, time omega [s], rel. error gamma/Delta, time Eq. 9 root [s]")
    for row in q:
        print("  %3d  %.2e  %.2e  %.2e  %.2e" % row)
    print("assembly vs orientation nodes: n, first-yield q/p / omega - 1 with 201 (not aligned) and 200 (aligned) "
          "steps, rel. error final q/p vs reference, time [s], |theta_node - theta_c| [rad], "
          "(q/p / omega - 1)/(theta_node - theta_c)^2")
    for row in s["nodes"]:
        print("  %4d  %+.3e  %+.3e  %.2e  %.3f  %.3e  %.4f" % (row + (row[1] / row[5] ** 2,)))
    print("assembly vs triaxial steps (64 nodes): steps, first-yield q/p / omega - 1 with steps and steps + 1, "
          "rel. error final q/p vs reference, time [s], q interpolated between steps (odd count) / omega - 1")
    for row in s["steps"]:
        print("  %4d  %+.3e  %+.3e  %.2e  %.3f  %+.3e" % row)

    floor = 1e-17  # exact zeros drawn at the floor
    fig, axes = style.figure(width=style.DOUBLE_WIDTH, aspect=0.5, ncols=3)
    n, ew, tw, er, tr = (np.array(c) for c in zip(*q))
    panels = [
        (axes[0], n, [(ew, "o-", "ω(ε=0.2) vs exact moments"), (er, "s-", "γ̂/Δ̂ (Eq. 9 root) vs 512 nodes")],
         [(tw, "ω"), (tr, "Eq. 9 root")], "Gauss–Legendre nodes in cos θ", "(a) quadrature", "time per call [s]"),
    ]
    v, e_odd, e_even, e_end, t, dth = (np.array(c) for c in zip(*s["nodes"]))
    coef = float(np.median(e_odd / dth**2))
    panels.append((axes[1], v, [(e_odd, "o-", "first yield q/p/ω − 1, 201 steps (not aligned)"),
                                (e_even, "k+", "same, 200 steps (aligned)"),
                                (coef * dth**2, ":", f"{coef:.3f}(θ_node − θ_c)²"),
                                (e_end, "s-", "final q/p vs reference run")],
                   [(t, "path")], "orientation nodes (201 steps)", "(b) assembly: orientations", "time per path [s]"))
    v, e_a, e_b, e_end, t, e_lerp = (np.array(c) for c in zip(*s["steps"]))
    odd = v % 2 == 1
    panels.append((axes[2], v, [(np.where(odd, e_a, e_b), "o-", "first yield q/p/ω − 1, odd n (not aligned)"),
                                (np.where(odd, e_b, e_a), "k+", "same, even n (aligned)"),
                                (np.abs(e_lerp), "v--", "|same| with q interpolated, odd n"),
                                (e_end, "s-", "final q/p vs reference run")],
                   [(t, "path")], "triaxial steps n or n + 1 (64 nodes)", "(c) assembly: load increments",
                   "time per path [s]"))
    for ax, x, errs, times, xl, title, tl in panels:
        for e, fmt, lab in errs:
            ax.loglog(x, np.maximum(e, floor), fmt, label=lab)
        ax.set_xlabel(xl)
        ax.set_ylabel("relative error")
        ax.set_title(title)
        tax = ax.twinx()
        for t, lab in times:
            tax.loglog(x, t, ":", color="0.45", marker="x", ms=3, label=f"time ({lab})")
        tax.set_ylabel(tl, color="0.45")
        tax.tick_params(axis="y", which="both", colors="0.45")
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = tax.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=5, frameon=False)
    axes[0].axhline(1e-10, color="0.6", lw=0.6, ls="--")
    fig.tight_layout()
    style.save(fig, a.out, formats=("png", "pdf"), close=True)
    print(f"wrote {a.out}.png, {a.out}.pdf")
    return 0


if __name__ == "__main__":
    sys.exit(main())
