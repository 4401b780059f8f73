"""The EMT at the DEM's tested states: ω(ε) and χ(p/p₁) beside the DEM's q/p, per locus point.

For every locus point of the loci tables (a packing and its keys at one confining pressure,
seeds averaged: :mod:`postprocess.loci`) the theory of :mod:`emt` is evaluated at the
state the DEM tested, measured at the start of each triaxial test (the first record of
``fabric_eps``, ``coordination`` and ``solid_fraction``, averaged over the point's seeds),
with the paper's glass (G = 17 GPa, ν = 0.2, μ = 0.2: the DEM's material too,
:mod:`yade_scripts.scene.models`):

* ``emt_omega`` — ω(ε), the first-yield q/p of the elastic consolidated state (Eq. 19);
* ``emt_q_over_p`` — the first-yield q/p at the point's p with the model's own first-sliding
  pressure p₁ (ω, or χ where consolidation slides, which for μ = ν = 0.2 needs ε ≥ ε* = 0.371
  or ε ≤ −0.318: docs/emt.md §4);
* ``emt_chi_imposed`` — the same with p₁ = 1000 kPa imposed, the reading of the paper's Figs. 1–3
  (χ(p/p₁), Eq. 25, beyond p₁, ω below);
* ω at the settled heap's ε and at the paper's Table I ε;
* ``eps_match`` — the ε at which ω equals the DEM's q/p, with the interval that the 95 %
  interval of q/p maps to: the paper's "different ε" as a number.

ω and χ depend on ε, μ, ν (and χ on p/p₁) but not on k, φ or p (docs/emt.md §5): the measured
k and φ are passed to the theory and recorded, and move nothing but the stresses' scale.
The DEM's q/p is the seed mean at the q_T plateau onset. Columns: :data:`postprocess.contract.tables.DEM_VS_EMT`.

    python -m postprocess.dem_vs_emt [--loci results/loci.h5] [--out results/dem_vs_emt.csv]
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np
from scipy.optimize import brentq

import emt
from postprocess.contract import tables as TBL
from postprocess.contract.h5md import Product
from postprocess.contract.units import kPa
from postprocess.loci import DEFAULT_OUT, POINT_KEYS, table_columns
from postprocess.loci_io import read_csv_table, read_hdf5, write_csv_table
from postprocess.table1 import PAPER

#: first-sliding pressure of the paper's Figs. 1–3 reading [Pa] (docs/emt.md §4)
P1_IMPOSED = 1e6
#: the key columns of a locus (as the fits), then the pressure
KEYS = tuple(c.name for c in TBL.LOCI_FITS[:[c.name for c in TBL.LOCI_FITS].index("fit")])
#: columns copied from the loci points table
FROM_POINTS = TBL.DEM_VS_EMT_FROM_POINTS


def settled_eps(path):
    """Last ``fabric_eps`` of the ``settled.h5`` beside triaxial product ``path`` (NaN if none):
    the heap's ε before the compression changed it."""

    f = os.path.join(os.path.dirname(str(path)), "settled.h5")
    if not os.path.exists(f):
        return np.nan
    try:
        with Product(f) as pr:
            if not pr.has("fabric_eps"):
                return np.nan
            v = pr.series("fabric_eps")[2]
    except Exception:  # an unreadable settled product only costs this column
        return np.nan
    return float(v[-1]) if len(v) else np.nan


def run_state(path):
    """``{"eps0", "k0", "phi0", "eps_settled"}`` of one triaxial product: the first record of
    ``fabric_eps``, ``coordination``, ``solid_fraction`` (NaN where a series is missing)."""

    out = {}
    with Product(str(path)) as pr:
        for key, name in (("eps0", "fabric_eps"), ("k0", "coordination"), ("phi0", "solid_fraction")):
            v = pr.series(name)[2] if pr.has(name) else ()
            out[key] = float(v[0]) if len(v) else np.nan
    out["eps_settled"] = settled_eps(path)
    return out


def _mean(values):
    v = np.asarray(values, float)
    return float(np.mean(v[np.isfinite(v)])) if np.isfinite(v).any() else np.nan


def specimen(eps, k=np.nan, phi=np.nan):
    """The EMT specimen of a measured state (the EMT's defaults for NaN k or φ)."""

    kw = {"eps": float(eps)}
    if np.isfinite(k):
        kw["k"] = float(k)
    if np.isfinite(phi):
        kw["phi"] = float(phi)
    return emt.Specimen.make(**kw)


def omega(eps):
    """ω(ε) of the paper's material (Eq. 19; NaN for a non-finite ε)."""

    return float(emt.omega(float(eps))) if np.isfinite(eps) else np.nan


def eps_of_omega(ratio):
    """The ε at which ω(ε) = ``ratio``, searched between the sliding thresholds ε*₋ and ε* where
    ω is the first yield and grows from 0 to ω(ε*) (NaN outside that range)."""

    sp = emt.Specimen()
    th = emt.sliding_threshold(sp.material.mu, sp.material.nu)
    lo, hi = th.eps_minus, th.eps_plus
    if not np.isfinite(ratio) or not omega(lo) <= ratio <= omega(hi):
        return np.nan
    return float(brentq(lambda e: omega(e) - ratio, lo, hi, xtol=1e-10))


def evaluate(p, eps, k=np.nan, phi=np.nan, p1=P1_IMPOSED):
    """The EMT columns of one state at pressure ``p`` [Pa]: ``emt_omega``, ``emt_q_over_p``,
    ``emt_bent``, ``emt_chi_imposed``, ``p1_imposed_Pa`` (NaN for a non-finite ε)."""

    nan = {"emt_omega": np.nan, "emt_q_over_p": np.nan, "emt_bent": -1, "emt_chi_imposed": np.nan,
           "p1_imposed_Pa": float(p1)}
    if not (np.isfinite(eps) and np.isfinite(p) and p > 0):
        return nan
    sp = specimen(eps, k, phi)
    own = emt.locus([float(p)], sp)
    imposed = emt.locus([float(p)], sp, p1=float(p1))
    return {"emt_omega": float(own.omega), "emt_q_over_p": float(own.ratio[0]), "emt_bent": int(own.bent[0]),
            "emt_chi_imposed": float(imposed.ratio[0]), "p1_imposed_Pa": float(p1)}


def build(tables, states=None):
    """The DEM_VS_EMT table of loci ``tables`` (:func:`postprocess.loci.build` or ``read_*``).

    Parameters
    ----------
    tables : dict
        Loci tables with ``runs`` and ``points``.
    states : dict, optional
        ``{product path: run_state(path)}``; by default read from each ok run's product. A run
        whose product is not here (a row carried into the runs table, :mod:`postprocess.carried`)
        adds nothing to the product-read columns (``coordination0``, ``solid_fraction0``,
        ``eps_settled``); ε comes from the points table, so the theory's columns are whole.

    Returns
    -------
    dict
        ``{column: array}`` in :data:`postprocess.contract.tables.DEM_VS_EMT` order, one row per point.
    """

    runs, pts = tables["runs"], tables["points"]
    by_point = {}
    for i in range(len(runs["path"])):
        if runs["status"][i] == "ok":
            by_point.setdefault(tuple(_norm(runs[k][i]) for k in POINT_KEYS), []).append(str(runs["path"][i]))
    states = dict(states or {})
    rows = []
    for i in range(len(pts["packing"])):
        row = {k: pts[k][i] for k in KEYS + FROM_POINTS}
        paths = by_point.get(tuple(_norm(pts[k][i]) for k in POINT_KEYS), [])
        # a row carried from a committed table (make loci KEEP=1) has no product here
        st = [states[p] if p in states else states.setdefault(p, run_state(p))
              for p in paths if p in states or os.path.exists(p)]
        row["coordination0"] = _mean([s["k0"] for s in st])
        row["solid_fraction0"] = _mean([s["phi0"] for s in st])
        row["eps_settled"] = _mean([s["eps_settled"] for s in st])
        eps = float(row["fabric_eps0"])
        if not np.isfinite(eps):  # an older loci table: the runs' own first records
            eps = row["fabric_eps0"] = _mean([s["eps0"] for s in st])
        row.update(evaluate(float(row["p_Pa"]), eps, row["coordination0"], row["solid_fraction0"]))
        row["emt_omega_settled"] = omega(row["eps_settled"])
        row["eps_paper"] = float(PAPER.get(str(row["packing"]), {}).get("eps", np.nan))
        row["emt_omega_paper"] = omega(row["eps_paper"])
        qp, hw = float(row["q_over_p"]), float(row["q_over_p_ci95"])
        row["eps_match"] = eps_of_omega(qp)
        row["eps_match_lo"], row["eps_match_hi"] = eps_of_omega(qp - hw), eps_of_omega(qp + hw)
        rows.append(row)
    return table_columns(rows, TBL.DEM_VS_EMT)


def _norm(v):
    """A key value as the tables store it (numbers as float, so 2000 and 2000.0 are one key)."""
    try:
        return float(v)
    except (TypeError, ValueError):
        return str(v)


def write_csv(cols, path):
    """Write the table whole (:func:`postprocess.loci_io.write_csv_table`)."""

    return write_csv_table(cols, TBL.DEM_VS_EMT, path)


def read_csv(path):
    return read_csv_table(path, TBL.DEM_VS_EMT)


def format_table(cols):
    """The table in words: per point the DEM's q/p beside the EMT's, and the matching ε."""
    out = [f"{'packing':<8} {'prep':<9} {'P kPa':>6} {'n':>2} {'ε0':>7} {'k0':>5} {'φ0':>6} "
           f"{'DEM q/p':>15} {'ω(ε0)':>6} {'χ p1=1MPa':>9} {'ω(ε_set)':>8} {'ω(ε_pap)':>8} {'ε match [95 %]':>22}"]
    for i in range(len(cols["packing"])):
        out.append(
            f"{cols['packing'][i]:<8} {cols['compaction_end'][i]:<9} {kPa(cols['P_Pa'][i]):>6g} {cols['n_seeds'][i]:>2} "
            f"{cols['fabric_eps0'][i]:>7.4f} {cols['coordination0'][i]:>5.2f} {cols['solid_fraction0'][i]:>6.3f} "
            f"{cols['q_over_p'][i]:>7.4f} ± {cols['q_over_p_ci95'][i]:<5.4f} {cols['emt_omega'][i]:>6.4f} "
            f"{cols['emt_chi_imposed'][i]:>9.4f} {cols['emt_omega_settled'][i]:>8.4f} {cols['emt_omega_paper'][i]:>8.4f} "
            f"{cols['eps_match'][i]:>7.4f} [{cols['eps_match_lo'][i]:.4f}, {cols['eps_match_hi'][i]:.4f}]")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.dem_vs_emt", description=__doc__.splitlines()[0])
    ap.add_argument("--loci", default=DEFAULT_OUT + ".h5", help="loci table (default %(default)s; make loci)")
    ap.add_argument("--out", default=os.path.join("results", "dem_vs_emt.csv"), help="CSV (default %(default)s)")
    a = ap.parse_args(argv)
    if not os.path.exists(a.loci):
        print(f"dem_vs_emt: no loci table {a.loci} (run `make loci`)", file=sys.stderr)
        return 1
    cols = build(read_hdf5(a.loci)[0])
    print(format_table(cols))
    print(f"dem_vs_emt: wrote {write_csv(cols, a.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
