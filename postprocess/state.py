"""The named states of a product, measured again from their stored positions and contacts alone.

    python -m postprocess.state PRODUCT.h5 [PRODUCT.h5 ...] [--state NAME]     # make state

For every state the product stores (:data:`postprocess.contract.schema.STATES`: the settled
and compressed states, the triaxial test's confined, peak and final states) this prints
φ_box, φ_bulk, Z, Z without rattlers, ε and the sliding fraction recomputed from
``particles/spheres`` (centres of the state's frame, radii) and its contact table
``observables/contacts/<state>`` (ids, forces), beside what the product reports for that state:
the ``/summary`` entries that name it (:data:`postprocess.contract.schema.STATE_SUMMARY`) and
the record of the same step (:data:`postprocess.contract.schema.STATE_MEASURES`). It exits 1
if any differs by more than :data:`TOLERANCE`. No YADE: numpy, h5py and the contract's
measures (docs/states.md).
"""
from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from postprocess.contract import contacts, measures, schema
from postprocess.contract.h5md import Product

#: largest |recomputed − reported| accepted per measure (absolute; the sliding fraction is a
#: ratio of counts of the same contacts: exact up to rounding)
TOLERANCE = {"phi_box": 1e-6, "phi_bulk": 1e-6, "coordination": 1e-6, "coordination_nonrattler": 1e-6,
             "fabric_eps": 1e-6, "sliding_fraction": 1e-12}
#: column headings of the printed table
HEADINGS = {"phi_box": "φ_box", "phi_bulk": "φ_bulk", "coordination": "Z", "coordination_nonrattler": "Z_nr",
            "fabric_eps": "ε", "sliding_fraction": "sliding"}


def measure(st):
    """φ_box, φ_bulk, Z, Z without rattlers, ε and the sliding fraction of a stored state.

    Parameters
    ----------
    st : dict
        A state as :meth:`postprocess.contract.h5md.Product.state` reads it.

    Returns
    -------
    dict
        The measures [1], keyed as :data:`postprocess.contract.schema.STATE_MEASURES`, and
        ``sliding_column_agrees`` (the stored ``sliding`` flags are the forces' own).
    """
    pos, r, edges, tab = st["positions"], st["radius"], st["edges"], st["contacts"]
    L = edges[:, 1] - edges[:, 0]
    phi_box = float(4.0 / 3.0 * np.pi * np.sum(r ** 3) / float(np.prod(L)))
    periodic = bool(np.any(st["periodic"]))
    is_pp, rows = contacts.table_arrays(tab, st["ids"])
    pairs = rows[is_pp]
    n = len(r)
    branch = pos[pairs[:, 1]] - pos[pairs[:, 0]]
    if "shift" in tab:
        branch = branch + tab["shift"][is_pp]
    A = measures.fabric_tensor(branch) if len(branch) else np.eye(3) / 3.0
    mu, tol = float(st["attrs"]["mu"]), float(st["attrs"]["sliding_tol"])
    fn, fs = tab["force_normal"], tab["force_tangential"]
    flags = contacts.sliding_flags(fn, fs, mu, tol)
    loaded = np.linalg.norm(fn[is_pp], axis=1) > 0
    return {"phi_box": phi_box,
            "phi_bulk": phi_box if periodic else float(measures.bulk_solid_fraction(pos, r, edges)),
            "coordination": measures.coordination(pairs, n),
            "coordination_nonrattler": measures.coordination(pairs, n, remove_rattlers=True, min_contacts=2),
            "fabric_eps": float(measures.fabric_eps(A)),
            "sliding_fraction": float(np.mean(flags[is_pp][loaded])) if loaded.any() else 0.0,
            "sliding_column_agrees": bool(np.array_equal(flags, tab["sliding"]))}


def reported(product, name, step):
    """What ``product`` reports of the state ``name`` at ``step``: ``(summary, record)`` dicts of
    the measures that have an entry (``/summary``) or a record of that step (observables)."""
    keys = schema.STATE_SUMMARY.get(product.kind, {}).get(name, {})
    summ = product.summary
    from_summary = {m: float(summ[k]) for m, k in keys.items() if k in summ}
    record = {}
    for m, obs in schema.STATE_MEASURES.items():
        if product.has(obs):
            steps, _, v = product.series(obs)
            at = np.flatnonzero(steps == step)
            if len(at):
                record[m] = float(v[at[-1]])
    return from_summary, record


def check(path, names=None):
    """Every stored state of the product at ``path`` (or those in ``names``), measured and compared.

    Returns
    -------
    list of dict
        Per state: ``state``, ``step``, ``attrs``, ``n_contacts``, ``recomputed``, ``summary``,
        ``record`` (dicts of measures) and ``worst`` ({measure: largest |recomputed − reported|}).
    """
    out = []
    with Product(path) as p:
        for name in names or p.states():
            st = p.state(name)
            got = measure(st)
            summ, rec = reported(p, name, st["step"])
            worst = {}
            for src in (summ, rec):
                for m, v in src.items():
                    worst[m] = max(worst.get(m, 0.0), abs(got[m] - v) if math.isfinite(v) else 0.0)
            out.append({"state": name, "step": st["step"], "attrs": st["attrs"], "kind": p.kind,
                        "n_contacts": len(st["contacts"]["id"]), "recomputed": got, "summary": summ,
                        "record": rec, "worst": worst})
    return out


def failures(results):
    """Lines naming every measure of ``results`` (:func:`check`) beyond its :data:`TOLERANCE`."""
    bad = []
    for r in results:
        bad += [f"{r['state']}: {m} differs by {d:.3g} > {TOLERANCE[m]:g}" for m, d in r["worst"].items()
                if d > TOLERANCE[m]]
        if not r["recomputed"]["sliding_column_agrees"]:
            bad.append(f"{r['state']}: the stored sliding column is not its forces' own")
    return bad


def table(results):
    """The printed table of :func:`check`'s results (lines)."""
    cols = list(HEADINGS)
    lines = [f"{'state':<14} {'step':>8} {'source':<8} " + " ".join(f"{HEADINGS[c]:>10}" for c in cols)]
    for r in results:
        extra = ", ".join(f"{k} = {r['attrs'][k] + 0.0:.6g}" for k in ("eps_q", "q_over_p") if k in r["attrs"])
        for k, (src, vals) in enumerate((("stored", r["recomputed"]), ("summary", r["summary"]),
                                         ("record", r["record"]))):
            if k and not vals:
                continue
            head = f"{r['state']:<14} {r['step']:>8}" if k == 0 else " " * 23
            lines.append(f"{head} {src:<8} " + " ".join(f"{vals[c]:>10.6f}" if c in vals else f"{'—':>10}"
                                                         for c in cols))
        lines.append(f"{'':23} {r['n_contacts']} contacts{'; ' + extra if extra else ''}")
    return lines


def report(path, names=None):
    """Print the states of one product (:func:`check`, :func:`table`); return the exit status (0: all agree)."""
    results = check(path, names)
    if not results:
        print(f"{path}: stores no state (made before products held their states: rerun its stage)")
        return 1
    print(f"{path} ({results[0]['kind']}): 'stored' = recomputed from the stored positions and contacts")
    print("\n".join(table(results)))
    bad = failures(results)
    worst = max((d for r in results for d in r["worst"].values()), default=0.0)
    tol = ", ".join(f"{HEADINGS[m]} {t:g}" for m, t in TOLERANCE.items())
    print("\n".join(bad) if bad else f"every reported value recomputed within tolerance ({tol}); largest "
                                     f"difference {worst:.3g}")
    return 1 if bad else 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.state", description=__doc__.split("\n")[0])
    ap.add_argument("products", nargs="+", help="settled, compressed or triaxial products (.h5)")
    ap.add_argument("--state", action="append", help="only this state (repeatable; default all it stores)")
    a = ap.parse_args(argv)
    return max(report(p, a.state) for p in a.products)


if __name__ == "__main__":
    sys.exit(main())
