"""The q_T plateau's yield point (onset ε_q, q/p and its error) on triaxial products, by two
versions of the detector, and the q/p(p) trend each gives.

    /usr/bin/python3 tools/plateau_before_after.py [--before COMMIT] [GLOB ...]

``--before`` (default ``a77b7cd^``, the detector before the no-silent-wrong-answers work) is
read with ``git show COMMIT:postprocess/plateau.py`` into a temporary file and imported from
there; "after" is ``postprocess.plateau`` of this tree. "live" is what the product's own run
recorded at its live stop (``/summary``: the detector of the commit that ran it). The
default glob is the seed-1 runs of ``make paper`` (aniso and iso, N = 2000, hertz, I = 1e-3);
``.part`` products (still running) are never read.

Per run: onset ε_q [interval], q/p ± error (window errors alone in parentheses for
"after"), or "not reached" with the reason's first clause; and where the triaxial stage's
live stop (every 5 records from the 40th, once the record is 0.01 past the onset) would
have stopped the record with the "after" detector. Per packing and detector: the
trend d(q/p)/d ln p ± its standard error, a weighted least-squares line through the runs the
detector reached (weights 1/error²), and q/p from the lowest to the highest pressure.
"""
from __future__ import annotations

import argparse
import glob
import importlib.util
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if HERE not in sys.path:
    sys.path.insert(0, HERE)

from postprocess import plateau as after  # noqa: E402
from postprocess.runs import load_triaxial  # noqa: E402

DEFAULT_GLOB = "/work/campaign/runs/{aniso,iso}-N2000-s1/hertz/triax_P*_I1e-3.h5"


def load_detector(commit):
    """``postprocess/plateau.py`` of ``commit`` as a module (from a temporary file)."""
    src = subprocess.run(["git", "-C", HERE, "show", f"{commit}:postprocess/plateau.py"],
                         check=True, capture_output=True, text=True).stdout
    fd, path = tempfile.mkstemp(prefix="plateau_before_", suffix=".py")
    with os.fdopen(fd, "w") as f:
        f.write(src)
    spec = importlib.util.spec_from_file_location("plateau_before", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["plateau_before"] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    os.unlink(path)
    return mod


def expand(pattern):
    """Brace expansion ({a,b}) then glob; ``.part`` files never match (they end in .part)."""
    m = re.search(r"\{([^{}]*)\}", pattern)
    if m:
        return sorted({p for alt in m.group(1).split(",")
                       for p in expand(pattern[:m.start()] + alt + pattern[m.end():])})
    return sorted(glob.glob(pattern))


def yield_point(mod, c):
    """(onset, lo, hi, q/p, error, window error) or the refusal's reason."""
    try:
        r = mod.detect_plateau(c.eps_q, c.q_T, p=c.p, q=c.q)
    except mod.PlateauNotReached as e:
        return e.reason
    qp = r.q / r.p
    win = abs(qp) * float(np.hypot((getattr(r, "q_stderr_window", None) or r.q_stderr) / r.q,
                                   (getattr(r, "p_stderr_window", None) or r.p_stderr) / r.p))
    err = getattr(r, "q_over_p_stderr", None) or win
    return (r.strain, getattr(r, "onset_lo", None), getattr(r, "onset_hi", None), qp, err, win)


def replay_stop(mod, c, first=40, every=5, margin=0.01):
    """Where the triaxial stage's live stop (checked every ``every`` records from the
    ``first``, stop once a plateau is found and the record is ``margin`` past its onset)
    would have stopped this record with ``mod``'s detector: the strain, or None if not
    within the record."""
    for cut in range(first, c.eps_q.size + 1, every):
        try:
            r = mod.detect_plateau(c.eps_q[:cut], c.q_T[:cut], p=c.p[:cut], q=c.q[:cut])
        except mod.PlateauNotReached:
            continue
        if c.eps_q[cut - 1] >= r.strain + margin:
            return float(c.eps_q[cut - 1])
    return None


def live(c):
    s = c.summary or {}
    if not s.get("yield_reached") or s.get("yield_q_over_p") is None:
        return "not reached at the live stop"
    return (s["yield_eps_q"], s.get("yield_eps_q_lo"), s.get("yield_eps_q_hi"), s["yield_q_over_p"],
            s.get("yield_q_over_p_stderr") or float("nan"), float("nan"))


def cell(v, window=False):
    if isinstance(v, str):
        return "not reached: " + v.split(":")[0]
    on, lo, hi, qp, err, win = v
    s = f"{on:.4f}" + (f" [{lo:.4f}, {hi:.4f}]" if lo is not None else "") + f", {qp:.4f} ± {err:.4f}"
    return s + (f" (± {win:.4f})" if window else "")


def trend(points):
    """Weighted least-squares d(q/p)/d ln p and its standard error over (p, q/p, error)."""
    if len(points) < 3:
        return None
    lp = np.log([p for p, _, _ in points])
    y = np.array([v for _, v, _ in points])
    w = 1.0 / np.array([e for _, _, e in points]) ** 2
    A = np.column_stack([np.ones_like(lp), lp])
    cov = np.linalg.inv(A.T @ (w[:, None] * A))
    coef = cov @ (A.T @ (w * y))
    return float(coef[1]), float(np.sqrt(cov[1, 1]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("globs", nargs="*", default=[DEFAULT_GLOB])
    ap.add_argument("--before", default="a77b7cd^", help="commit of the 'before' detector")
    a = ap.parse_args(argv)
    before = load_detector(a.before)
    paths = [p for g in a.globs for p in expand(g)]
    if not paths:
        print(f"no finished products match {a.globs}")
        return 1
    rows = []
    for path in paths:
        c = load_triaxial(path)
        P = float(c.parameters.get("P", np.nan))
        packing = c.parameters.get("packing", "?")
        rows.append((packing, P, c.eps_q.size, c.eps_q[-1], yield_point(before, c), live(c), yield_point(after, c),
                     replay_stop(after, c)))
    rows.sort(key=lambda r: (r[0], r[1]))
    print(f"before = {a.before}:postprocess/plateau.py; live = the product's own stop; after = this tree\n")
    print(f"| packing | P [kPa] | records (to ε_q) | before: onset, q/p ± error | live: onset [interval], q/p ± error "
          f"| after: onset [interval], q/p ± error (window errors alone) | after: live stop at ε_q |")
    print("|---|---|---|---|---|---|---|")
    for packing, P, n, last, b, lv, af, stop in rows:
        st = f"{stop:.3f}" if stop is not None else "not within the record"
        print(f"| {packing} | {P / 1e3:.0f} | {n} ({last:.3f}) | {cell(b)} | {cell(lv)} | {cell(af, True)} | {st} |")
    print()
    for packing in sorted({r[0] for r in rows}):
        mine = [r for r in rows if r[0] == packing]
        for name, k in (("before", 4), ("live", 5), ("after", 6)):
            pts = [(r[1], r[k][3], r[k][4]) for r in mine if not isinstance(r[k], str) and np.isfinite(r[k][4])]
            t = trend(pts)
            span = (f"q/p {pts[0][1]:.4f} at {pts[0][0] / 1e3:.0f} kPa → {pts[-1][1]:.4f} at {pts[-1][0] / 1e3:.0f} kPa"
                    if pts else "no yield point")
            ts = "—" if t is None else f"{t[0]:+.4f} ± {t[1]:.4f}"
            print(f"{packing:6s} {name:6s}: {len(pts)} of {len(mine)} reached; d(q/p)/d ln p = {ts}; {span}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
