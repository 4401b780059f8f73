"""Compare the q_T plateau detectors of :mod:`postprocess.plateau` on synthetic records.

Run::

    PYTHONPATH=. /usr/bin/python3 benchmarks/plateau_methods.py [--seeds 50] [--runs 'runs/**/triax_P*.h5']

(``make plateau-bench``). Prints one row per (scenario, method):

* ``reached`` — fraction of records on which a plateau was reported (for ``short``,
  records that end before settling, this is the false-plateau rate: want 0);
* ``onset err`` — detected − true onset strain, mean ± sd over seeds, and the same
  relative to the true onset (the 2 % settling strain of the noise-free curve);
* ``value bias`` — plateau value − true plateau, mean ± sd, in % of the rise;
* ``cover`` — fraction of records with |value − truth| < 2 SE (want ≈ 0.95);
* ``ms`` — mean run time per record.

Then, if triaxial products exist, the onset found by each method on q_T of each run.
"""
from __future__ import annotations

import argparse
import glob
import sys
import time

import numpy as np

from postprocess import plateau as P
from postprocess import synthetic as S

#: scenario name -> keyword arguments of postprocess.synthetic.make
SCENARIOS = {
    "rise AR(1) φ=0.9 σ=3%": dict(kind="rise", phi=0.9, noise=0.03),
    "rise white σ=3%": dict(kind="rise", phi=0.0, noise=0.03),
    "rise AR(1) φ=0.9 σ=1%": dict(kind="rise", phi=0.9, noise=0.01),
    "rise noise-free": dict(kind="rise", phi=0.0, noise=0.0),
    "overshoot 25% φ=0.9 σ=3%": dict(kind="overshoot", phi=0.9, noise=0.03),
    "short (ends at ½ onset)": dict(kind="short", phi=0.9, noise=0.03),
}


def evaluate(scenario, method, seeds):
    kw = SCENARIOS[scenario]
    on_err, rel_err, val_err, cover, t_used, reached = [], [], [], [], 0.0, 0
    for seed in range(seeds):
        s = S.make(seed=seed, **kw)
        t0 = time.perf_counter()
        try:
            r = P.detect_plateau(s.x, s.y, method=method)
        except P.PlateauNotReached:
            t_used += time.perf_counter() - t0
            continue
        t_used += time.perf_counter() - t0
        reached += 1
        if s.onset_strain is None:
            continue
        amp = kw.get("amplitude", 100e3)
        on_err.append(r.strain - s.onset_strain)
        rel_err.append((r.strain - s.onset_strain) / s.onset_strain)
        val_err.append((r.value - s.plateau) / amp)
        cover.append(abs(r.value - s.plateau) < 2 * r.stderr)
    def ms(a, scale=1.0):
        return (f"{scale * np.mean(a):+.4f} ± {scale * np.std(a):.4f}" if a else "—")
    return {
        "reached": reached / seeds,
        "onset": ms(on_err),
        "rel": (f"{100 * np.mean(rel_err):+.0f}% ± {100 * np.std(rel_err):.0f}%" if rel_err else "—"),
        "value": (f"{100 * np.mean(val_err):+.2f}% ± {100 * np.std(val_err):.2f}%" if val_err else "—"),
        "cover": (f"{np.mean(cover):.2f}" if cover else "—"),
        "ms": 1e3 * t_used / seeds,
    }


def table(seeds):
    rows = []
    head = f"{'scenario':<27} {'method':<7} {'reached':>7}  {'onset err (strain)':>20} {'rel':>13} {'value bias':>17} {'cover':>5} {'ms':>5}"
    print(head)
    print("-" * len(head))
    for sc in SCENARIOS:
        s = S.make(seed=0, **SCENARIOS[sc])
        for m in P.METHODS:
            r = evaluate(sc, m, seeds)
            rows.append((sc, m, r))
            print(f"{sc:<27} {m:<7} {r['reached']:>7.2f}  {r['onset']:>20} {r['rel']:>13} {r['value']:>17} "
                  f"{r['cover']:>5} {r['ms']:>5.1f}")
        print(f"{'':<27} true onset strain: {s.onset_strain}")
    return rows


def real_runs(pattern):
    paths = sorted(glob.glob(pattern, recursive=True))
    if not paths:
        print(f"\nno triaxial products match {pattern!r}: real-run comparison skipped")
        return
    from postprocess.runs import load_triaxial
    print(f"\nonset strain of q_T on {len(paths)} triaxial product(s):")
    print(f"{'run':<50} " + " ".join(f"{m:>12}" for m in P.METHODS))
    for path in paths:
        try:
            c = load_triaxial(path)
        except Exception as e:  # a broken product should not stop the comparison
            print(f"{path:<50} unreadable: {e}")
            continue
        cells = []
        for m in P.METHODS:
            try:
                r = P.detect_plateau(c.eps_q, c.q_T, method=m)
                cells.append(f"{r.strain:12.4f}")
            except P.PlateauNotReached as e:
                cells.append(f"{'NR':>12}")
        print(f"{path:<50} " + " ".join(cells))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50, help="records per scenario (default 50)")
    ap.add_argument("--runs", default="runs/**/triax_P*.h5", help="glob of triaxial products")
    a = ap.parse_args(argv)
    print(f"plateau detectors on synthetic records: n=1000, x ∈ [0, 0.1], rise A(1−e^(−x/0.005)), "
          f"A=100 kPa, {a.seeds} seeds; truth = 2 % settling strain\n")
    table(a.seeds)
    real_runs(a.runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
