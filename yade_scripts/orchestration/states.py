"""The table of prepared states (``make states``): every named preparation × seed × N × model.

``make states`` builds what is missing of the requested states through make (``make compress
PREPARATION=<name> N=<N> SEED=<s> MODEL=<m>``, one at a time: each holds one core for minutes),
then writes one row per compressed product of a named preparation found under ``RUNS`` — the
requested ones and any other — to ``docs/figures/states.csv`` (columns
:data:`postprocess.contract.tables.STATES_TABLE`) and prints it. Two names of one state
(``aniso-loose`` and ``handover`` of the aniso packing) share a product and get one row each, so
that every name a researcher may type has its row.

Usage::

    python -m yade_scripts.orchestration.states [--build] [--preparations ...] [--seeds 1 2 3]
        [--N 2000] [--models hertz] [--runs runs] [--out docs/figures/states.csv] [--make make] [--keep]

``--keep`` (``make states KEEP=1``) keeps the rows of ``--out`` whose states are not under ``RUNS``,
as ``make paper-tables KEEP=1`` keeps the loci's: the committed table travels, the runs do not.
"""
from __future__ import annotations

import argparse
import csv
import glob
import os
import subprocess
import sys

import numpy as np


from postprocess.carried import carry
from postprocess.contract import tables as TBL
from postprocess.contract.atomic import atomic_write_text
from postprocess.contract.h5md import Product
from postprocess.contract.units import kPa
from yade_scripts.core import layout, preparations

#: the preparations ``make states`` builds unless told: the corners, the fabric series and the
#: frictionless isotropic densification (``handover`` is aniso-loose or iso-dense)
DEFAULT_PREPARATIONS = tuple(n for n in preparations.NAMES if n != "handover")
COLUMNS = tuple(c.name for c in TBL.STATES_TABLE)
TABLE = os.path.join("docs", "figures", "states.csv")


def command(name, N, seed, model, packing=None):
    """The command that makes the state (what a researcher types; ``packing`` named for a
    preparation that takes either)."""
    pk = f" PACKING={packing}" if packing and preparations.packing_of(name) is None else ""
    return f"make compress PREPARATION={name}{pk} N={N} SEED={seed} MODEL={model}"


def run_of(name, N, seed, model, root):
    """The :class:`yade_scripts.core.layout.Run` of a named preparation's state (its packing: the
    preparation's own, the aniso packing for one that takes either)."""
    return layout.Run(preparations.packing_of(name) or "aniso", int(N), int(seed), model, root=root,
                      preparation=name)


def build(wanted, root, make="make", log=print):
    """Make the missing states of ``wanted`` ((name, N, seed, model) tuples), one at a time.

    Returns
    -------
    list of str
        The commands that failed (their make output went to the terminal).
    """
    failed = []
    for name, N, seed, model in wanted:
        out = run_of(name, N, seed, model, root).compressed()
        if os.path.exists(out):
            continue
        cmd = command(name, N, seed, model).split()
        cmd = make.split() + ["--no-print-directory"] + cmd[1:] + [f"RUNS={root}"]
        log(f"[states] {' '.join(cmd)}")
        if subprocess.call(cmd) != 0:
            failed.append(" ".join(cmd))
    return failed


def row(name, product, settled):
    """The table row of the compressed ``product`` of preparation ``name`` (its settled state
    ``settled`` gives the settling's steps), or None if it is no finished product."""
    try:
        with Product(product) as p:
            s, prm = dict(p.summary), dict(p.parameters)
            sliding = p.series("sliding_fraction")[2]
    except (OSError, KeyError):
        return None
    try:
        with Product(settled) as p:
            settle_steps = int(p.summary.get("steps", 0))
    except (OSError, KeyError):
        settle_steps = -1
    wall = sum(float(v) for k, v in s.items() if k.endswith("_seconds") and not k.endswith("hook_seconds"))
    N, seed, model = int(prm.get("N", prm.get("n_particles", -1))), int(prm.get("seed", -1)), prm.get("model", "")
    return {"preparation": name, "packing": prm.get("packing", ""), "model": model, "N": N, "seed": seed,
            "phi_box": s["phi_reached"], "phi_bulk": s["phi_bulk_final"], "Z": s["coordination_final"],
            "Z_nonrattler": s.get("coordination_nonrattler_final", np.nan), "fabric_eps": s["fabric_eps_final"],
            "sliding_fraction": float(sliding[-1]) if len(sliding) else np.nan, "p_Pa": s["p_final"],
            "settle_steps": settle_steps, "compress_steps": int(s.get("steps", -1)), "compress_wall_s": wall,
            "product": product, "command": command(name, N, seed, model, prm.get("packing"))}


def collect(root, names=preparations.NAMES):
    """Every row of the named preparations ``names`` whose product exists under ``root``, sorted
    by preparation (in the order of ``names``), model, N, seed."""
    rows = []
    for name in names:
        prep = preparations.get(name)
        packings = (prep.packing,) if prep.packing else layout.NAMED_PACKINGS
        for pk in packings:
            for d in sorted(glob.glob(os.path.join(root, f"{pk}-N*-s*"))):
                for model_dir in sorted(glob.glob(os.path.join(d, "*"))):
                    model = os.path.basename(model_dir)
                    try:
                        N, seed = (int(x) for x in os.path.basename(d)[len(pk) + 2:].split("-s"))
                        run = layout.Run(pk, N, seed, model, root=root, preparation=name)
                    except ValueError:
                        continue
                    r = row(name, run.compressed(), run.settled()) if os.path.exists(run.compressed()) else None
                    if r is not None:
                        rows.append(r)
    return _in_order(rows, names)


#: what names a row's state: two rows with one key are one state
KEY = ("preparation", "packing", "model", "N", "seed")


def carried(rows, kept):
    """``rows`` (the products at hand) and the rows of ``kept`` (a committed table's) whose state
    (:data:`KEY`) is not among them (:func:`postprocess.carried.carry`), in the table's order."""
    return _in_order(carry(rows, kept, key=lambda r: tuple(r[k] for k in KEY)))


def _in_order(rows, names=preparations.NAMES):
    order = {n: i for i, n in enumerate(names)}
    return sorted(rows, key=lambda r: (order.get(r["preparation"], len(order)), r["model"], r["N"], r["seed"],
                                       r["packing"]))


def write(rows, path):
    """Write ``rows`` to the CSV ``path`` (columns :data:`COLUMNS`, one header line; atomic)."""
    lines = [",".join(COLUMNS)]
    for r in rows:
        lines.append(",".join(_cell(r[c]) for c in COLUMNS))
    atomic_write_text(path, "\n".join(lines) + "\n")


def read(path):
    """The rows of a states table (numbers as floats or ints, text as text)."""
    kinds = {c.name: c.dtype for c in TBL.STATES_TABLE}
    with open(path, newline="") as fh:
        out = []
        for r in csv.DictReader(fh):
            out.append({k: (int(v) if kinds[k] == "i" else float(v) if kinds[k] == "f" else v) for k, v in r.items()})
    return out


def _cell(v):
    if isinstance(v, str):
        return f'"{v}"' if "," in v else v
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{float(v):.6g}"


def text(rows):
    """The table as aligned text (p in kPa), with the 3-seed means of each preparation × model × N."""
    head = f"{'preparation':<13} {'model':<6} {'N':>5} {'seed':>4} {'phi_box':>7} {'phi_bulk':>8} {'Z':>5} " \
           f"{'Z_nr':>5} {'eps':>7} {'slide':>6} {'p_kPa':>6} {'steps':>13}"
    out = [head]
    groups = {}
    for r in rows:
        groups.setdefault((r["preparation"], r["model"], r["N"]), []).append(r)
    for (name, model, N), rs in groups.items():
        for r in rs:
            out.append(f"{name:<13} {model:<6} {N:>5} {r['seed']:>4} {r['phi_box']:>7.4f} {r['phi_bulk']:>8.4f} "
                       f"{r['Z']:>5.2f} {r['Z_nonrattler']:>5.2f} {r['fabric_eps']:>7.4f} "
                       f"{r['sliding_fraction']:>6.3f} {kPa(r['p_Pa']):>6.1f} "
                       f"{r['settle_steps']:>6}+{r['compress_steps']:>6}")
        if len(rs) > 1:
            m = {k: np.mean([r[k] for r in rs]) for k in ("phi_box", "phi_bulk", "Z", "Z_nonrattler", "fabric_eps")}
            se = np.std([r["fabric_eps"] for r in rs], ddof=1) / np.sqrt(len(rs))
            out.append(f"{'  mean':<13} {'':<6} {'':>5} {len(rs):>4} {m['phi_box']:>7.4f} {m['phi_bulk']:>8.4f} "
                       f"{m['Z']:>5.2f} {m['Z_nonrattler']:>5.2f} {m['fabric_eps']:>7.4f} ± {se:.4f} (SE)")
    return "\n".join(out)


def main(argv=None):
    """``python -m yade_scripts.orchestration.states``: build the missing states, write and print the table."""
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.orchestration.states", description=__doc__.split("\n")[0])
    ap.add_argument("--build", action="store_true", help="make the missing requested states first")
    ap.add_argument("--preparations", nargs="+", default=list(DEFAULT_PREPARATIONS))
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    ap.add_argument("--N", nargs="+", type=int, default=[2000])
    ap.add_argument("--models", nargs="+", default=["hertz"])
    ap.add_argument("--runs", default=os.environ.get("RUNS") or layout.DEFAULT_ROOT)
    ap.add_argument("--out", default=TABLE)
    ap.add_argument("--make", default="make")
    ap.add_argument("--keep", action="store_true",
                    help="keep the rows of --out whose states are not under --runs (the products at hand replace theirs)")
    a = ap.parse_args(argv)
    try:
        for name in a.preparations:
            preparations.get(name, "STATES_PREPARATIONS")
    except ValueError as e:
        print(f"states: {e}", file=sys.stderr)
        return 2
    failed = []
    if a.build:
        wanted = [(n, N, s, m) for m in a.models for N in a.N for n in a.preparations for s in a.seeds]
        failed = build(wanted, a.runs, a.make)
    rows = collect(a.runs)
    if a.keep and os.path.exists(a.out):
        rows = carried(rows, read(a.out))
    write(rows, a.out)
    print(text(rows))
    print(f"[states] {len(rows)} rows -> {a.out}")
    for f in failed:
        print(f"[states] FAILED: {f}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
