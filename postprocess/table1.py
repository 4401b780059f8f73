"""Table I of the paper beside the measured values of our two packings; JSON and drawings.

    /usr/bin/python3 -m postprocess.table1 --aniso runs/packings/aniso-N16000-s1.h5 \\
        --iso runs/packings/iso-N16000-s1.h5 [--json runs/packings/table1-N16000-s1.json] [--no-figures]

Which measured number is set beside each paper value (docs/packings.md, "Table I"):

* gravitational (Powell): φ = ``phi_box`` (periodic square base × top of the highest
  sphere), k = ``k_walls`` (periodic contacts cut: "six minus the wall perturbation",
  the value "before this gravitational step"), ε = ``eps`` (all contacts, periodic);
* homogeneous (Jodrey–Tory): φ = ``periodic_phi_box`` (the triply periodic cube),
  k = ``periodic_k_nonrattler``, ε = ``periodic_eps``.

The other readings (box with walls, bulk window, all particles / non-rattlers) are
printed too and all go to the JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

#: Table I of the paper
PAPER = {"iso": {"k": 6.27, "phi": 0.646, "eps": 0.002},
         "aniso": {"k": 5.47, "phi": 0.581, "eps": 0.107}}

#: summary keys compared with the paper's (k, φ, ε)
READING = {"aniso": {"k": "k_walls", "phi": "phi_box", "eps": "eps"},
           "iso": {"k": "periodic_k_nonrattler", "phi": "periodic_phi_box", "eps": "periodic_eps"}}

EXTRA = ("phi_box", "phi_walls", "phi_bulk", "k", "k_walls", "k_bulk", "k_nonrattler", "eps", "eps_walls",
         "eps_bulk", "periodic_phi_box", "periodic_k", "periodic_k_nonrattler", "periodic_eps", "tol",
         "generation_time_s")


def measured(path):
    """Summary, parameters of a packing product."""
    from postprocess.h5md import Product
    with Product(path) as p:
        return p.summary, p.parameters


def table(products):
    """Rows ``{case: {quantity: (paper, measured)}}`` and the full summaries."""
    rows, full = {}, {}
    for case, path in products.items():
        s, prm = measured(path)
        full[case] = {"file": path, "command": prm.get("command", ""), "N": prm.get("N"),
                      "seed": prm.get("seed"), "summary": {k: s[k] for k in EXTRA if k in s}}
        rows[case] = {q: (PAPER[case][q], float(s[key]), key) for q, key in READING[case].items()}
    return rows, full


def format_table(rows, full):
    lines = ["Table I — paper vs measured (reading in brackets)",
             f"{'packing':<16}{'k paper':>9}{'k ours':>9}{'φ paper':>9}{'φ ours':>9}{'ε paper':>9}{'ε ours':>9}   N"]
    names = {"iso": "Homogeneous", "aniso": "Gravitational"}
    for case in ("iso", "aniso"):
        if case not in rows:
            continue
        r = rows[case]
        lines.append(f"{names[case]:<16}{r['k'][0]:>9.2f}{r['k'][1]:>9.2f}{r['phi'][0]:>9.3f}{r['phi'][1]:>9.3f}"
                     f"{r['eps'][0]:>9.3f}{r['eps'][1]:>9.3f}   {full[case]['N']}")
        lines.append(f"{'':<16}[k = {r['k'][2]}, φ = {r['phi'][2]}, ε = {r['eps'][2]}]")
    lines.append("")
    for case in ("iso", "aniso"):
        if case in full:
            s = full[case]["summary"]
            lines.append(f"{names[case]} (all readings): " + ", ".join(f"{k}={v:.4g}" for k, v in s.items()))
            lines.append(f"  command: {full[case]['command']}")
    return "\n".join(lines)


def _atomic_json(path, obj):
    import tempfile
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-table1", suffix=".json", dir=d)
    with os.fdopen(fd, "w") as f:
        json.dump(obj, f, indent=2, sort_keys=True)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.table1", description=__doc__.split("\n")[0])
    ap.add_argument("--aniso", help="Powell packing product")
    ap.add_argument("--iso", help="Jodrey–Tory packing product")
    ap.add_argument("--json", help="output JSON (default: table1-<aniso stem>.json beside the packings)")
    ap.add_argument("--no-figures", action="store_true", help="do not draw the packings")
    a = ap.parse_args(argv)
    products = {k: v for k, v in (("aniso", a.aniso), ("iso", a.iso)) if v}
    if not products:
        ap.error("give --aniso and/or --iso packing products")
    for k, v in products.items():
        if not os.path.exists(v):
            ap.error(f"--{k} {v!r}: no such file")
    rows, full = table(products)
    print(format_table(rows, full))
    out = a.json
    if out is None:
        first = next(iter(products.values()))
        stem = os.path.basename(first)[:-3].split("-", 1)[-1]
        out = os.path.join(os.path.dirname(first), f"table1-{stem}.json")
    obj = {"paper": PAPER, "reading": READING,
           "measured": {c: {q: v[1] for q, v in r.items()} for c, r in rows.items()}, "products": full}
    _atomic_json(out, obj)
    print(f"-> {out}")
    if not a.no_figures:
        from postprocess.figures import fig_packing
        for case, path in products.items():
            for f in fig_packing.draw(path, path[:-3]):
                print(f"-> {f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
