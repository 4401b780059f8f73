"""Sliding and mobilised friction during the isotropic confinement, beside the EMT's prediction.

The paper's mechanism (Sec. II A, Eqs. 4–10): while an anisotropic packing is loaded at
q = 0, its contacts may reach the Coulomb limit (first sliding at p₁), which freezes part of
the tangential stress and lowers the elastic limit of the later triaxial test (Eqs. 22–25).
This module measures it in the triaxial products' confinement from the compressed state to
P, and puts the theory beside it:

* :func:`confinement_path` — the ``confine_*`` series of one product (p, φ, Z, ε, the
  sliding fraction, the mean of m = |f_t|/(μ f_n) and the fractions with m ≥ 0.9 and 0.99);
  a product made before the confinement was recorded raises :class:`NoConfinementRecord`;
* :func:`confined_state` — the first record of the shear (the end of the confinement), which
  every triaxial product has (its sliding fraction, not its mobilisation);
* :func:`emt_prediction` — the EMT's consolidation at the measured ε: the model's own p₁
  (:func:`emt.sliding_threshold`: p₁ = ∞, no sliding, for ε*₋ < ε < ε*, docs/emt.md §4)
  and the contact-by-contact affine solver's sliding fraction and mobilisation at the end of
  the consolidation (:class:`emt.AffineAssembly`; proportional path, so independent of p);
* :func:`table` / the command line — one row per record, the table of
  ``postprocess/figures/fig_sliding.py``::

      python -m postprocess.mobilisation RUN.h5 ... [--csv docs/figures/fig_sliding.csv]

SI throughout; the statistics are :func:`postprocess.contract.measures.mobilisation_stats`.
"""
from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from dataclasses import dataclass

import numpy as np

import emt
from postprocess.contract import measures
from postprocess.contract.atomic import atomic_write_text
from postprocess.contract.h5md import Product
from postprocess.contract.tables import SLIDING_TABLE

#: the confinement series (postprocess.contract.schema) -> the field of :class:`Path`
CONFINE_SERIES = {"confine_mean_pressure": "p", "confine_sliding_fraction": "sliding_fraction",
                  "confine_mobilisation_mean": "mobilisation_mean",
                  "confine_mobilisation_above_090": "above_090", "confine_mobilisation_above_099": "above_099",
                  "confine_solid_fraction": "solid_fraction", "confine_coordination": "coordination",
                  "confine_fabric_eps": "fabric_eps"}


class NoConfinementRecord(KeyError):
    """A triaxial product without the confinement path (made before it was recorded)."""

    def __str__(self):
        return str(self.args[0])


@dataclass(frozen=True)
class Path:
    """Records of one product's confinement (or its single confined state), SI.

    Attributes
    ----------
    packing : str
    seed : int
    P : float
        Confining pressure the product was confined to [Pa].
    ramp_steps : int
        Steps of its ramp of the confining goal (0: a step to P).
    step : ndarray
    p, sliding_fraction, mobilisation_mean, above_090, above_099, solid_fraction,
    coordination, fabric_eps, strain_v : ndarray
        Per record; ``strain_v`` = −tr ln(L/L0) (compaction-positive, from the compressed
        state); NaN where not recorded.
    """

    packing: str
    seed: int
    P: float
    ramp_steps: int
    step: np.ndarray
    p: np.ndarray
    sliding_fraction: np.ndarray
    mobilisation_mean: np.ndarray
    above_090: np.ndarray
    above_099: np.ndarray
    solid_fraction: np.ndarray
    coordination: np.ndarray
    fabric_eps: np.ndarray
    strain_v: np.ndarray


def _identity(pr):
    prm = pr.parameters
    if prm.get("kind") != "triaxial":
        raise ValueError(f"{pr.path}: a {prm.get('kind')!r} product, not a triaxial one")
    return (str(prm.get("packing", "unknown")), int(prm.get("seed", -1)), float(prm["P"]),
            int(prm.get("confine_ramp_steps", 0)))


def confinement_path(path):
    """The confinement path of a triaxial product (:class:`Path`).

    Raises
    ------
    NoConfinementRecord
        If the product has no ``confine_*`` series (made before they were recorded, or with
        ``confine_record_every = 0``).
    """
    with Product(path) as pr:
        ident = _identity(pr)
        if not pr.has("confine_mean_pressure"):
            raise NoConfinementRecord(f"{path}: no confinement path recorded (a product made before the "
                                      f"confine_* series, or with confine_record_every = 0); its confined "
                                      f"state alone is in the shear's first record (confined_state)")
        step = pr.series("confine_mean_pressure")[0]
        got = {f: pr.series(k)[2] for k, f in CONFINE_SERIES.items()}
        strain = pr.series("confine_strain")[2]
    return Path(*ident, step, strain_v=-np.sum(strain, axis=1), **got)


def confined_state(path):
    """The confined state of any triaxial product: the shear's first record (:class:`Path`
    of one row; the mobilisation, not recorded there, is NaN)."""
    with Product(path) as pr:
        ident = _identity(pr)
        if not pr.has("sliding_fraction"):
            raise NoConfinementRecord(f"{path}: no shear record (sliding_fraction) to read the confined state from")
        step = pr.series("sliding_fraction")[0][:1]
        one = {f: pr.series(n)[2][:1] for n, f in (("mean_pressure", "p"), ("sliding_fraction", "sliding_fraction"),
                                                  ("solid_fraction", "solid_fraction"),
                                                  ("coordination", "coordination"), ("fabric_eps", "fabric_eps"))}
    nan = np.full(1, np.nan)
    return Path(*ident, step, mobilisation_mean=nan, above_090=nan, above_099=nan, strain_v=nan, **one)


@dataclass(frozen=True)
class EMTPrediction:
    """The EMT's consolidation at q = 0 for one fabric anisotropy (Eqs. 4–9).

    Attributes
    ----------
    eps : float
    p1 : float
        The model's own first-sliding pressure [Pa]: inf (never) for ε*₋ < ε < ε*, 0 (from
        the first load) otherwise (:func:`emt.sliding_threshold`, docs/emt.md §4).
    eps_star : tuple
        (ε*₋, ε*) of μ, ν.
    sliding_fraction, mobilisation_mean, above_090, above_099 : float
        Of the contact-by-contact affine solver at the end of the consolidation (weighted
        by the contact density a(θ)); the path is proportional, so the same at every p.
    """

    eps: float
    p1: float
    eps_star: tuple
    sliding_fraction: float
    mobilisation_mean: float
    above_090: float
    above_099: float


def emt_prediction(eps, mu=0.2, nu=0.2, p=8e5, n_consolidation=20):
    """:class:`EMTPrediction` at anisotropy ``eps``, friction ``mu``, Poisson ratio ``nu``.

    ``p`` [Pa] only sets the scale of the solver's path (its mobilisation does not depend on
    it: ``tests/postprocess/test_mobilisation.py`` checks that).
    """

    th = emt.sliding_threshold(mu, nu)
    slides = th.slides(eps)
    sp = emt.Specimen.make(eps=float(eps), mu=float(mu), nu=float(nu))
    r = emt.AffineAssembly(sp).compute(p=float(p), gamma_t_max=-1e-9, n_triaxial=0,
                                       n_consolidation=int(n_consolidation))
    i = r.consolidation_end
    st = measures.mobilisation_stats(r.mobilization[i], weights=r.weight)
    return EMTPrediction(float(eps), 0.0 if slides else math.inf, (th.eps_minus, th.eps_plus),
                         float(r.sliding_fraction[i]), st["mean"], *st["above"])


def _rows(path, source, max_records=None):
    out = []
    n = len(path.step)
    keep = range(n) if not max_records or n <= max_records else np.unique(
        np.round(np.linspace(0, n - 1, int(max_records))).astype(int))      # evenly, first and last kept
    for k in keep:
        out.append({"source": source, "packing": path.packing, "seed": path.seed, "P_Pa": path.P,
                    "confine_ramp_steps": path.ramp_steps, "step": int(path.step[k]), "p_Pa": float(path.p[k]),
                    "sliding_fraction": float(path.sliding_fraction[k]),
                    "mobilisation_mean": float(path.mobilisation_mean[k]),
                    "mobilisation_above_090": float(path.above_090[k]),
                    "mobilisation_above_099": float(path.above_099[k]),
                    "solid_fraction": float(path.solid_fraction[k]), "coordination": float(path.coordination[k]),
                    "fabric_eps": float(path.fabric_eps[k]), "strain_v": float(path.strain_v[k])})
    return out


def table(paths, mu=0.2, nu=0.2, max_records=None):
    """Rows of :data:`postprocess.contract.tables.SLIDING_TABLE` from triaxial products.

    Every product gives its confined state (source ``confined``); a product with the
    confinement path gives its records too (``confinement``); each packing gets the EMT's
    prediction at its products' mean ε (``emt``, p_Pa NaN: the same at every p). A record
    given twice (the same run's product in two places) is kept once; ``max_records`` thins each
    confinement path to that many records, evenly (its first and last kept).
    """
    rows, eps, seen = [], {}, set()
    for f in paths:
        c = confined_state(f)
        key = (c.packing, c.seed, c.P, c.ramp_steps, int(c.step[0]))
        if key in seen:
            continue
        seen.add(key)
        rows += _rows(c, "confined")
        eps.setdefault(c.packing, []).append(float(c.fabric_eps[0]))
        try:
            rows += _rows(confinement_path(f), "confinement", max_records)
        except NoConfinementRecord:
            pass
    for packing, e in sorted(eps.items()):
        pr = emt_prediction(float(np.mean(e)), mu=mu, nu=nu)
        rows.append({"source": "emt", "packing": packing, "seed": -1, "P_Pa": float("nan"), "confine_ramp_steps": -1,
                     "step": -1,
                     "p_Pa": float("nan"), "sliding_fraction": pr.sliding_fraction,
                     "mobilisation_mean": pr.mobilisation_mean, "mobilisation_above_090": pr.above_090,
                     "mobilisation_above_099": pr.above_099, "solid_fraction": float("nan"),
                     "coordination": float("nan"), "fabric_eps": pr.eps, "strain_v": float("nan")})
    return rows


def write_csv(rows, path):
    """The table as CSV, columns of :data:`postprocess.contract.tables.SLIDING_TABLE` (written whole)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = [c.name for c in SLIDING_TABLE]
    w.writerow(names)
    for r in rows:
        w.writerow([(f"{r[n]:.5g}" if isinstance(r[n], float) else r[n]) for n in names])
    atomic_write_text(path, buf.getvalue())


def read_csv(path):
    """Rows of a table written by :func:`write_csv` (numbers as floats/ints)."""
    types = {c.name: c.dtype for c in SLIDING_TABLE}
    with open(path, newline="") as fh:
        rd = csv.DictReader(fh)
        missing = set(types) - set(rd.fieldnames or ())
        if missing:
            raise ValueError(f"{path}: not a sliding table (columns {sorted(missing)} missing)")
        conv = {"f": float, "i": int, "s": str}
        return [{k: conv[types[k]](v) for k, v in r.items() if k in types} for r in rd]


def summary_lines(rows):
    """Plain-text summary: per packing and P, the confined sliding fraction over seeds, and the
    confinement path's range; the EMT's prediction."""
    out = []
    by = {}
    for r in rows:
        if r["source"] == "confined" and r["confine_ramp_steps"] == 0:
            by.setdefault((r["packing"], r["P_Pa"]), []).append(r["sliding_fraction"])
    for (pk, P), v in sorted(by.items()):
        v = np.asarray(v)
        se = v.std(ddof=1) / math.sqrt(len(v)) if len(v) > 1 else float("nan")
        out.append(f"confined  {pk:6s} P = {P / 1e3:6g} kPa: sliding fraction {v.mean():.3f} ± {se:.3f} (SE), "
                   f"n = {len(v)} seeds")
    paths = {}
    for r in rows:
        if r["source"] == "confinement":
            paths.setdefault((r["packing"], r["seed"], r["P_Pa"], r["confine_ramp_steps"]), []).append(r)
    for (pk, seed, P, ramp), rr in sorted(paths.items()):
        s = np.array([x["sliding_fraction"] for x in rr])
        m = np.array([x["mobilisation_mean"] for x in rr])
        a9 = np.array([x["mobilisation_above_090"] for x in rr])
        out.append(f"path      {pk:6s} s{seed} P = {P / 1e3:6g} kPa, ramp {ramp} steps ({len(rr)} records, p {rr[0]['p_Pa'] / 1e3:.0f} → "
                   f"{rr[-1]['p_Pa'] / 1e3:.0f} kPa): sliding {s[0]:.3f} → {s[-1]:.3f} (max {s.max():.3f}), "
                   f"mean m {m[0]:.3f} → {m[-1]:.3f}, m ≥ 0.9 {a9[0]:.3f} → {a9[-1]:.3f}")
    for r in rows:
        if r["source"] == "emt":
            out.append(f"EMT       {r['packing']:6s} ε = {r['fabric_eps']:.4f}: sliding fraction "
                       f"{r['sliding_fraction']:.3f}, mean m {r['mobilisation_mean']:.4f}, m ≥ 0.9 "
                       f"{r['mobilisation_above_090']:.3f} at every p (p₁ = ∞ below ε* = 0.371)")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.mobilisation", description=__doc__.split("\n")[0])
    ap.add_argument("products", nargs="+", help="triaxial products (.h5; never a running .part)")
    ap.add_argument("--csv", help="write the table there (docs/figures/fig_sliding.csv)")
    ap.add_argument("--mu", type=float, default=0.2, help="friction of the EMT's prediction (default %(default)s)")
    ap.add_argument("--nu", type=float, default=0.2, help="Poisson ratio of the EMT's prediction")
    ap.add_argument("--max-records", type=int, default=None, help="thin each confinement path to this many records")
    a = ap.parse_args(argv)
    if a.max_records is not None and a.max_records < 2:
        ap.error(f"--max-records={a.max_records}: allowed ≥ 2 (the first and the last record)")
    bad = [p for p in a.products if p.endswith(".part")]
    if bad:
        ap.error(f"products: {bad[0]} is a running product (.part); give finished .h5 files")
    rows = table(a.products, mu=a.mu, nu=a.nu, max_records=a.max_records)
    print("\n".join(summary_lines(rows)))
    if a.csv:
        write_csv(rows, a.csv)
        print(f"wrote {a.csv} ({len(rows)} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
