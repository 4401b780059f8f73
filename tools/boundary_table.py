"""Yield points against N for both boundaries, as docs/study.md tabulates and charts them.

    PYTHONPATH=. /usr/bin/python3 tools/boundary_table.py --runs runs [--runs other_runs ...] \\
        [--P-kPa 800] [--csv docs/figures/study_boundary.csv] [--figure docs/figures/study_boundary]

Reads every ``<runs>/<packing>-N<N>-s<seed>[-periodic]/hertz/triax_P<P>_I1e-3.json`` of every
``--runs`` folder (a run found in two folders counts once, the first folder's): the boundary
(``/parameters``) and the preparation of its compressed state (walled: handover, dense, ...;
cell: its compaction friction and lateral ratio — runs of different preparations are never
averaged), the q_T plateau's q/p and its standard error (the plateau detector,
docs/plateau.md), the peak q/p of the control ticks and where it lies (``eps_q_peak``; a peak
at the end of the record is a lower bound), the spheres in the cell, the shear's steps,
particle-steps and wall seconds, how closely p was held. Then per (boundary, preparation, packing, P, N):
the mean over seeds, the seed SD and the error of the mean, SD/√n (for one seed: its own
standard error combined with the seed SD at the nearest N with several seeds of the same
boundary, packing and P), for the plateau q/p and the peak q/p alike; each mean's
deviation from the largest N's mean with both errors combined, the smallest N within
2 % of it, for three measures — the q_T plateau, the peak, and q/p at ε_q = 0.03 (every
record reaches it; :func:`yield_measures.at_strain`) — and how many plateau onsets lie below ε_q = 0.005 (where q still rises: such a
"plateau" is no yield point, docs/study.md). ``--csv`` writes the per-group table, ``--figure`` the chart (PDF and PNG):
the three measures against N, and the cost in particle-steps against N. q is the
paper's q = (σ_xx − σ_zz)/2 throughout.
"""
from __future__ import annotations

import argparse
import csv
import glob
import json
import math
import os
import re

import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from yield_measures import at_strain, curves  # noqa: E402  (puts the repository on sys.path)

from postprocess import plateau  # noqa: E402

PAT = re.compile(r"(?P<packing>[a-z]+)-N(?P<N>\d+)-s(?P<seed>\d+)(?P<per>-periodic)?")
#: a family of groups: one boundary, preparation, packing and pressure


def FAM(g):
    return g["boundary"], g["prep"], g["packing"], g["P_kPa"]


#: the fixed deviatoric strain of the third yield measure (every record reaches it)
FIXED_STRAIN = plateau.FIXED_STRAIN
#: a plateau onset below this deviatoric strain lies where q still rises: not a yield point
EARLY = 5e-3
#: a peak this close to the last record [deviatoric strain] may not be the peak
END_TOL = 2e-3


def preparation(triax_json):
    """The preparation of the compressed state a run started from, as a label: the walled
    chain's ``preparation`` (handover, dense, compaction), or for the cell
    ``cell mu_c=<μ_c> ratio=<lateral ratio>`` (a product made before the ratio was recorded
    was compacted isotropically: ratio 1)."""
    src = str(json.load(open(triax_json))["parameters"].get("input", ""))
    comp = src[:-len(".yade.gz")] + ".h5" if src.endswith(".yade.gz") else src
    if not os.path.exists(comp):
        return "?"
    with h5py.File(comp, "r") as h:
        a = h["/parameters"].attrs
        if str(a.get("boundary", "walls")) != "periodic":
            return str(a.get("preparation", "?"))
        return f"cell mu_c={float(a.get('mu_compaction', 0.0)):g} ratio={float(a.get('lateral_ratio', 1.0)):g}"


def rows(roots, P_kPa):
    """One dict per triaxial product at ``P_kPa`` under the ``roots`` folders."""
    out, seen = [], set()
    for root in roots:
        for f in sorted(glob.glob(os.path.join(root, "*", "hertz", f"triax_P{P_kPa:g}_I1e-3.json"))):
            m = PAT.fullmatch(os.path.basename(os.path.dirname(os.path.dirname(f))))
            if not m:
                continue
            js = json.load(open(f))
            s, prm = js["summary"], js["parameters"]
            boundary = prm.get("boundary", "walls")
            prep = preparation(f)
            key = (boundary, prep, m["packing"], int(m["N"]), int(m["seed"]))
            if key in seen or (boundary == "periodic") != bool(m["per"]):
                continue
            seen.add(key)
            n = int(prm["n_particles"])
            eq, pp, qq, _ = curves(f[:-5] + ".h5")
            out.append(dict(boundary=boundary, prep=prep, packing=m["packing"], N=int(m["N"]), seed=int(m["seed"]), n=n,
                            P_kPa=P_kPa, qp=s.get("yield_q_over_p", math.nan),
                            qp_err=s.get("yield_q_over_p_stderr", math.nan), reached=bool(s.get("yield_reached")),
                            onset=s.get("yield_eps_q", math.nan), peak=s.get("peak_q_over_p", math.nan),
                            eq_peak=s.get("eps_q_peak", math.nan), eq_end=s.get("eps_q_final", math.nan),
                            steps=int(s["steps_total"]), particle_steps=int(s["steps_total"]) * n,
                            seconds=s.get("shear_seconds_last_run", math.nan), p_max=s["p_dev_max"],
                            p_rms=s["p_dev_rms"], phi=s.get("phi_confined", math.nan), path=f,
                            qp03=at_strain(eq, pp, qq, FIXED_STRAIN)))
    return out


def groups(rs):
    """Per (boundary, packing, P, N): means, SDs, errors of the mean, cost; deviations from
    the largest N of the same (boundary, packing, P)."""
    out = []
    for key in sorted({(r["boundary"], r["prep"], r["packing"], r["P_kPa"], r["N"]) for r in rs}):
        g = [r for r in rs if (r["boundary"], r["prep"], r["packing"], r["P_kPa"], r["N"]) == key]
        row = dict(boundary=key[0], prep=key[1], packing=key[2], P_kPa=key[3], N=key[4], seeds=len(g),
                   n_cell=float(np.mean([r["n"] for r in g])),
                   particle_steps=float(np.mean([r["particle_steps"] for r in g])),
                   seconds=float(np.mean([r["seconds"] for r in g])),
                   peak_at_end=int(sum(r["eq_end"] - r["eq_peak"] < END_TOL for r in g)),
                   early_onsets=int(sum(r["onset"] < EARLY for r in g)))
        for name, own in (("qp", "qp_err"), ("peak", None), ("qp03", None)):
            v = np.array([r[name] for r in g])
            row[name] = float(v.mean())
            row[f"{name}_sd"] = float(np.std(v, ddof=1)) if len(v) > 1 else math.nan
            row[f"{name}_err"] = row[f"{name}_sd"] / math.sqrt(len(v)) if len(v) > 1 else math.nan
            row[f"{name}_own"] = float(g[0][own]) if (own and len(v) == 1) else 0.0
        out.append(row)
    for row in out:   # a single seed carries the seed SD of its family's nearest N with several seeds
        fam = sorted((o for o in out if FAM(o) == FAM(row) and o["seeds"] > 1),
                     key=lambda o: abs(math.log(o["N"] / row["N"])))
        for name in ("qp", "peak", "qp03"):
            if row["seeds"] == 1:
                sd = fam[0][f"{name}_sd"] if fam else math.nan
                row[f"{name}_err"] = math.hypot(row[f"{name}_own"], sd)
    for row in out:
        ref = max((o for o in out if FAM(o) == FAM(row)), key=lambda o: o["N"])
        for name in ("qp", "peak", "qp03"):
            dev = row[name] / ref[name] - 1.0
            err = (0.0 if row is ref else
                   math.hypot(row[f"{name}_err"] / ref[name], row[name] * ref[f"{name}_err"] / ref[name] ** 2))
            row[f"{name}_dev"], row[f"{name}_dev_err"], row["ref_N"] = dev, err, ref["N"]
    return out


def smallest_within(gs, name, target=0.02):
    """Per (boundary, packing, P): the smallest N whose |deviation| + error ≤ ``target`` and
    every larger N's too (None if only the reference qualifies)."""
    out = {}
    for fam in sorted({FAM(g) for g in gs}):
        f = sorted((g for g in gs if FAM(g) == fam), key=lambda g: g["N"])
        ok = [abs(g[f"{name}_dev"]) + g[f"{name}_dev_err"] <= target for g in f[:-1]]
        n = None
        for i in range(len(ok) - 1, -1, -1):
            if not ok[i]:
                break
            n = f[i]["N"]
        out[fam] = n
    return out


def figure(gs, base):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(2, 2, figsize=(11, 9.0))
    ax = axs.ravel()
    style = {"walls": dict(marker="s", ls="-"), "periodic": dict(marker="o", ls="--")}
    fams = sorted({FAM(g)[:3] for g in gs})
    for fam in sorted({FAM(g) for g in gs}):
        f = sorted((g for g in gs if FAM(g) == fam), key=lambda g: g["N"])
        N = np.array([g["N"] for g in f], float)
        lab = f"{fam[2]}, {fam[0]} ({fam[1]}), {fam[3]:g} kPa"
        kw = dict(color=f"C{fams.index(fam[:3]) % 10}", alpha=1.0 if fam[3] == 800 else 0.5, capsize=3,
                  **style[fam[0]])
        ax[0].errorbar(N, [g["qp"] for g in f], yerr=np.nan_to_num([g["qp_err"] for g in f]), label=lab, **kw)
        ax[1].errorbar(N, [g["peak"] for g in f], yerr=np.nan_to_num([g["peak_err"] for g in f]), label=lab, **kw)
        ax[2].errorbar(N, [g["qp03"] for g in f], yerr=np.nan_to_num([g["qp03_err"] for g in f]), label=lab, **kw)
        ax[3].plot(N, [g["particle_steps"] for g in f], label=lab, color=kw["color"], alpha=kw["alpha"],
                   **style[fam[0]])
    for a, t in zip(ax, ("q/p at the q_T plateau (MSER)", "peak q/p of the record",
                         f"q/p at ε_q = {FIXED_STRAIN:g}", "shear cost [particle-steps]")):
        a.set_xscale("log")
        ticks = sorted({g["N"] for g in gs})
        a.set_xticks(ticks)
        a.set_xticklabels([str(t) for t in ticks])
        a.minorticks_off()
        a.set_xlabel("N (spheres of the packing)")
        a.set_title(t, fontsize=10)
    ax[0].set_ylabel("q/p, q = (σ_xx − σ_zz)/2")
    ax[2].set_ylabel("q/p")
    ax[3].set_yscale("log")
    handles, labels = ax[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    for ext in ("pdf", "png"):
        fig.savefig(f"{base}.{ext}", dpi=130)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", action="append", default=None, help="run folder (repeatable; default runs)")
    ap.add_argument("--P-kPa", type=float, action="append", default=None, help="pressure (repeatable; default 800)")
    ap.add_argument("--csv", help="write the per-(boundary, packing, P, N) table here")
    ap.add_argument("--figure", help="write the chart here (.pdf and .png)")
    ap.add_argument("--markdown", action="store_true", help="also print the per-group table in Markdown")
    a = ap.parse_args(argv)
    rs = [r for P in (a.P_kPa or [800.0]) for r in rows(a.runs or ["runs"], P)]
    print("boundary [preparation] packing P_kPa N seed n_cell phi_conf q/p ± err (plateau reached) onset peak_q/p eps_q_peak "
          "eps_q_end steps particle_steps shear_s p_dev_max p_dev_rms")
    for r in rs:
        print(f"{r['boundary']} [{r['prep']}] {r['packing']} {r['P_kPa']:g} {r['N']} {r['seed']} {r['n']} {r['phi']:.4f} "
              f"{r['qp']:.4f} ± {r['qp_err']:.4f} ({'yes' if r['reached'] else 'NO'}) {r['onset']:.4f} "
              f"{r['peak']:.4f} {r['eq_peak']:.4f} {r['eq_end']:.4f} {r['steps']} {r['particle_steps']:.3g} "
              f"{r['seconds']:.0f} {r['p_max']:.2%} {r['p_rms']:.2%}")
    gs = groups(rs)
    print("\nboundary [preparation] packing P_kPa N seeds n_cell q/p ± err (SD) dev ± err | peak ± err (SD) dev ± err | "
          "q/p at eq 0.03 ± err (SD) dev ± err | peaks_at_record_end early_onsets particle_steps shear_s")
    for g in gs:
        print(f"{g['boundary']} [{g['prep']}] {g['packing']} {g['P_kPa']:g} {g['N']} {g['seeds']} {g['n_cell']:.0f} "
              f"{g['qp']:.4f} ± {g['qp_err']:.4f} ({g['qp_sd']:.4f}) {g['qp_dev']:+.1%} ± {g['qp_dev_err']:.1%} | "
              f"{g['peak']:.4f} ± {g['peak_err']:.4f} ({g['peak_sd']:.4f}) {g['peak_dev']:+.1%} ± "
              f"{g['peak_dev_err']:.1%} | {g['qp03']:.4f} ± {g['qp03_err']:.4f} ({g['qp03_sd']:.4f}) "
              f"{g['qp03_dev']:+.1%} ± {g['qp03_dev_err']:.1%} | {g['peak_at_end']} {g['early_onsets']} "
              f"{g['particle_steps']:.3g} {g['seconds']:.0f}")
    for name in ("qp", "peak", "qp03"):
        print(f"\nsmallest N within 2 % (|dev| + err) of the largest N, {name}:")
        for fam, n in smallest_within(gs, name).items():
            print(f"  {fam[0]} ({fam[1]}) {fam[2]} {fam[3]:g} kPa: "
                  f"{n if n is not None else 'none below the largest N'}")
    if a.markdown:
        print("\n| boundary (preparation) | packing | P [kPa] | N (in the cell) | seeds | q/p plateau ± err (seed SD) "
              "| dev. from largest N | onsets < 0.005 | peak q/p ± err (seed SD) | dev. | q/p at ε_q = 0.03 ± err (seed SD) "
              "| dev. | particle-steps | shear s |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for g in gs:
            cell = f" ({g['n_cell']:.0f})" if g["n_cell"] != g["N"] else ""
            sd = (lambda v: f" ({v:.4f})" if math.isfinite(v) else "")
            print(f"| {g['boundary']} ({g['prep']}) | {g['packing']} | {g['P_kPa']:g} | {g['N']}{cell} | {g['seeds']} | "
                  f"{g['qp']:.4f} ± {g['qp_err']:.4f}{sd(g['qp_sd'])} | {g['qp_dev']:+.1%} ± {g['qp_dev_err']:.1%} | "
                  f"{g['early_onsets']} | "
                  f"{g['peak']:.4f} ± {g['peak_err']:.4f}{sd(g['peak_sd'])} | {g['peak_dev']:+.1%} ± "
                  f"{g['peak_dev_err']:.1%} | {g['qp03']:.4f} ± {g['qp03_err']:.4f}{sd(g['qp03_sd'])} | "
                  f"{g['qp03_dev']:+.1%} ± {g['qp03_dev_err']:.1%} | {g['particle_steps']:.2g} | {g['seconds']:.0f} |")
    if a.csv:
        keys = list(gs[0].keys())
        with open(a.csv + ".tmp", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=keys)
            w.writeheader()
            w.writerows(gs)
        os.replace(a.csv + ".tmp", a.csv)
    if a.figure:
        figure(gs, a.figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
