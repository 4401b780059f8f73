"""Table I of the paper beside the measured values of our two packings; JSON and drawings.

    /usr/bin/python3 -m postprocess.table1 --aniso runs/packings/aniso-N16000-s1.h5 \\
        --iso runs/packings/iso-N16000-s1.h5 [--json runs/packings/table1-N16000-s1.json] [--no-figures]
    /usr/bin/python3 -m postprocess.table1 --settled runs/aniso-N2000-s1/hertz/settled.h5 --no-figures

Which measured number is set beside each paper value (docs/packings.md, "Table I"):

* gravitational (Powell): φ = ``phi_box`` (periodic square base × top of the highest
  sphere), k = ``k_walls`` (periodic contacts cut: "six minus the wall perturbation",
  the value "before this gravitational step"), ε = ``eps`` (all contacts, periodic);
* homogeneous (Jodrey–Tory): φ = ``periodic_phi_box`` (the triply periodic cube),
  k = ``periodic_k_nonrattler``, ε = ``periodic_eps``.

The other readings (box with walls, bulk window, all particles / non-rattlers) are
printed too and all go to the JSON.

The paper's gravitational k is "before this gravitational step" (Sec. III A), but its ε
is where the consolidation starts from ("the fabric measure decreases regularly from the
value in Table I", Sec. III C), i.e. the settled packing; ``--settled`` adds the row
measured on a settling product
(:func:`settled_summary`): k = ``k_dem`` (YADE's contacts: overlapping pairs), φ =
``phi_heap`` (walls' base × top of the highest sphere), ε = ``eps_dem``.
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from postprocess.contract import measures as ms
from postprocess.contract.atomic import atomic_write_json
from postprocess.contract.h5md import Product
from postprocess.figures import fig_packing

#: Table I of the paper
PAPER = {"iso": {"k": 6.27, "phi": 0.646, "eps": 0.002},
         "aniso": {"k": 5.47, "phi": 0.581, "eps": 0.107}}

#: summary keys compared with the paper's (k, φ, ε)
READING = {"aniso": {"k": "k_walls", "phi": "phi_box", "eps": "eps"},
           "settled": {"k": "k_dem", "phi": "phi_heap", "eps": "eps_dem"},
           "iso": {"k": "periodic_k_nonrattler", "phi": "periodic_phi_box", "eps": "periodic_eps"}}

EXTRA = ("phi_box", "phi_walls", "phi_bulk", "k", "k_walls", "k_bulk", "k_nonrattler", "eps", "eps_walls",
         "eps_bulk", "periodic_phi_box", "periodic_k", "periodic_k_nonrattler", "periodic_eps", "tol",
         "generation_time_s")


#: geometric contact tolerances (× mean diameter) at which a settled state is also measured
SETTLED_TOLS = (1e-4, 1e-3)


def settled_summary(path, tols=SETTLED_TOLS, bulk_margin=2.0):
    """Table I measures of the last state of a settling product.

    Parameters
    ----------
    path : str
        Settling product (kind ``settle``).
    tols : sequence of float
        Gap tolerances [× mean diameter] of the geometric contact counts.
    bulk_margin : float
        Distance of the bulk window from the walls and from the heap's top [mean diameters].

    Returns
    -------
    dict
        ``k_dem``, ``k_dem_nonrattler``, ``eps_dem`` (YADE's contacts, from the product's
        summary), ``phi_heap`` (solid fraction between the walls up to the top of the
        highest sphere), ``phi_bulk`` (NaN in a box narrower than twice the margin), and per tolerance t ``k_tol<t>``,
        ``k_nonrattler_tol<t>``, ``eps_tol<t>``; with ``steps``, ``converged``,
        ``g_scale``, ``max_overlap_D`` of the settling.
    """
    with Product(path) as p:
        if p.kind != "settle":
            raise ValueError(f"{path!r} is a {p.kind!r} product; --settled needs a settling product")
        pos, edges, _ = p.last_positions()
        _, rad = p.particles()
        summ, prm = p.summary, p.parameters
    D = 2.0 * float(np.mean(rad))
    lo, hi = edges[:, 0].copy(), edges[:, 1].copy()
    hi[2] = float(np.max(pos[:, 2] + rad))  # the heap, not the empty space under the top wall
    wide = np.all(hi - lo > 2 * bulk_margin * D)  # else no bulk window: phi_bulk = NaN
    phi_bulk = ms.solid_fraction(pos, rad, lo, hi, window=ms.bulk_window(lo, hi, bulk_margin * D)) if wide else np.nan
    out = dict(k_dem=float(summ["coordination"]), k_dem_nonrattler=float(summ["coordination_nonrattler"]),
               eps_dem=float(summ["eps"]), phi_heap=float(ms.solid_fraction(pos, rad, lo, hi)),
               phi_bulk=float(phi_bulk),
               steps=int(summ["steps"]), converged=bool(summ["converged"]),
               g_scale=float(prm.get("g_scale", 1.0)), max_overlap_D=float(summ.get("max_overlap_D", np.nan)))
    for t in tols:
        pairs, normals = ms.contacts_from_geometry(pos, rad, lo, hi, periodic=(False, False, False), tol=t)[:2]
        out[f"k_tol{t:g}"] = float(ms.coordination(pairs, len(rad)))
        out[f"k_nonrattler_tol{t:g}"] = float(ms.coordination(pairs, len(rad), remove_rattlers=True))
        out[f"eps_tol{t:g}"] = float(ms.fabric_eps(ms.fabric_tensor(normals)))
    return out, prm


def measured(path, case=None):
    """Summary, parameters of a packing product (or of a settling product for ``settled``)."""
    if case == "settled":
        return settled_summary(path)
    with Product(path) as p:
        return p.summary, p.parameters


def table(products):
    """Rows ``{case: {quantity: (paper, measured)}}`` and the full summaries."""
    rows, full = {}, {}
    for case, path in products.items():
        s, prm = measured(path, case)
        keep = s if case == "settled" else {k: s[k] for k in EXTRA if k in s}
        full[case] = {"file": path, "command": prm.get("command", ""), "N": prm.get("N"),
                      "seed": prm.get("seed"), "summary": keep}
        paper = PAPER["aniso" if case == "settled" else case]
        rows[case] = {q: (paper[q], float(s[key]), key) for q, key in READING[case].items()}
    return rows, full


def format_table(rows, full):
    lines = ["Table I — paper vs measured (reading in brackets)",
             f"{'packing':<16}{'k paper':>9}{'k ours':>9}{'φ paper':>9}{'φ ours':>9}{'ε paper':>9}{'ε ours':>9}   N"]
    names = {"iso": "Homogeneous", "aniso": "Gravitational", "settled": "Grav., settled"}
    for case in ("iso", "aniso", "settled"):
        if case not in rows:
            continue
        r = rows[case]
        lines.append(f"{names[case]:<16}{r['k'][0]:>9.2f}{r['k'][1]:>9.2f}{r['phi'][0]:>9.3f}{r['phi'][1]:>9.3f}"
                     f"{r['eps'][0]:>9.3f}{r['eps'][1]:>9.3f}   {full[case]['N']}")
        lines.append(f"{'':<16}[k = {r['k'][2]}, φ = {r['phi'][2]}, ε = {r['eps'][2]}]")
    lines.append("")
    for case in ("iso", "aniso", "settled"):
        if case in full:
            s = full[case]["summary"]
            lines.append(f"{names[case]} (all readings): " + ", ".join(f"{k}={v:.4g}" for k, v in s.items()))
            lines.append(f"  command: {full[case]['command']}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.table1", description=__doc__.split("\n")[0])
    ap.add_argument("--aniso", help="Powell packing product")
    ap.add_argument("--iso", help="Jodrey–Tory packing product")
    ap.add_argument("--settled", help="settling product: Table I's gravitational row measured on the settled packing (the paper's ε is the settled one)")
    ap.add_argument("--json", help="output JSON (default: table1-<aniso stem>.json beside the packings)")
    ap.add_argument("--no-figures", action="store_true", help="do not draw the packings")
    ap.add_argument("--no-json", action="store_true", help="print the table only, write nothing")
    ap.add_argument("--quiet", action="store_true", help="write the JSON and drawings, print nothing")
    a = ap.parse_args(argv)
    products = {k: v for k, v in (("aniso", a.aniso), ("iso", a.iso), ("settled", a.settled)) if v}
    if not products:
        ap.error("give --aniso, --iso and/or --settled products")
    for k, v in products.items():
        if not os.path.exists(v):
            ap.error(f"--{k} {v!r}: no such file")
    rows, full = table(products)
    if not a.quiet:
        print(format_table(rows, full))
    if a.no_json:
        return 0
    out = a.json
    if out is None:
        first = next(iter(products.values()))
        stem = os.path.basename(first)[:-3].split("-", 1)[-1]
        out = os.path.join(os.path.dirname(first), f"table1-{stem}.json")
    obj = {"paper": PAPER, "reading": READING,
           "measured": {c: {q: v[1] for q, v in r.items()} for c, r in rows.items()}, "products": full}
    atomic_write_json(out, obj, indent=2, sort_keys=True)
    written = [out]
    if not a.no_figures:
        for case, path in products.items():
            if case == "settled":
                continue
            written += fig_packing.draw(path, path[:-3])
    if not a.quiet:
        print("\n".join(f"-> {f}" for f in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
