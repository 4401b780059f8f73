"""Compare two products series by series: are two runs the same to the last bit?

    python -m postprocess.compare A.h5 B.h5 [--summary]      # make compare A=... B=...

Every time series (``/observables``, ``/particles``, ``/box``: step, time and value), the
particles' static data and the named states' contact tables are compared with
``numpy.array_equal``; ``--summary`` also compares the numeric ``/summary`` attributes (wall
times and provenance excepted). Prints one line per difference and exits 1 if there is any,
0 if the products agree. What B only adds — a dataset A does not have, or frames of a series
at steps A has none at, with every frame A has equal — is listed apart ("+") and is no
difference: the products are then "equal apart from the additions" (``--strict`` counts
them as differences). Used to show that a change changed no result (docs/architecture.md).
"""
from __future__ import annotations

import argparse
import sys

import h5py
import numpy as np

#: summary entries that differ between identical runs (time, bookkeeping)
VOLATILE = ("wall_seconds", "wall_time", "seconds", "_time_s", "_cpu_s", "resumed_at_steps", "particle_steps_per_second")


def datasets(f):
    """``{path: array}`` of every dataset of an open h5py file."""
    out = {}

    def visit(name, obj):
        if hasattr(obj, "shape") and hasattr(obj, "dtype"):
            out[name] = obj[()]
    f.visititems(visit)
    return out


def added_frames(da, db, group):
    """The steps B's series ``group`` adds to A's, if every frame of A is in B unchanged; else None."""
    sa, sb = da[f"{group}/step"], db[f"{group}/step"]
    at = np.searchsorted(sb, sa)
    if len(sa) >= len(sb) or np.any(at >= len(sb)) or not np.array_equal(sb[np.minimum(at, len(sb) - 1)], sa):
        return None
    for k in ("time", "value"):
        x, y = da[f"{group}/{k}"], db[f"{group}/{k}"]
        if x.shape[1:] != y.shape[1:] or not np.array_equal(x, y[at], equal_nan=x.dtype.kind == "f"):
            return None
    return np.delete(sb, at).tolist()


def compare(a, b, summary=False, added=None):
    """Differences between the products at paths ``a`` and ``b`` (a list of strings).

    ``added``: a list to which what B only adds is appended instead (datasets only B has,
    frames B's series add with A's unchanged); by default they are differences.
    """
    diffs = []
    extra = diffs if added is None else added
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        da, db = datasets(fa), datasets(fb)
        series = {k.rpartition("/")[0] for k in set(da) & set(db) if k.endswith("/step")
                  and k[:-4] + "value" in da and k[:-4] + "value" in db and da[k].shape != db[k].shape}
        for g in sorted(series):
            steps = added_frames(da, db, g)
            if steps is not None:
                extra.append(f"{g}: frames added at steps {steps}")
                for k in ("step", "time", "value"):
                    del da[f"{g}/{k}"], db[f"{g}/{k}"]
        for k in sorted(set(da) | set(db)):
            if k not in da or k not in db:
                (diffs if k in da else extra).append(f"{k}: only in {'A' if k in da else 'B'}")
                continue
            x, y = da[k], db[k]
            if x.shape != y.shape:
                diffs.append(f"{k}: shape {x.shape} vs {y.shape}")
            elif not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
                d = np.max(np.abs(np.asarray(x, float) - np.asarray(y, float)))
                diffs.append(f"{k}: values differ (max |A − B| = {d:.3g})")
        if summary:
            sa = dict(fa["summary"].attrs) if "summary" in fa else {}
            sb = dict(fb["summary"].attrs) if "summary" in fb else {}
            for k in sorted(set(sa) & set(sb)):
                if any(v in k for v in VOLATILE):
                    continue
                x, y = np.asarray(sa[k]), np.asarray(sb[k])
                if x.dtype.kind in "iufb" and y.dtype.kind in "iufb" and not np.array_equal(x, y):
                    diffs.append(f"summary/{k}: {x} vs {y}")
    return diffs


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.compare", description=__doc__.split("\n")[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--summary", action="store_true", help="compare the numeric /summary entries too")
    ap.add_argument("--strict", action="store_true", help="what B only adds is a difference too")
    args = ap.parse_args(argv)
    added = None if args.strict else []
    diffs = compare(args.a, args.b, args.summary, added=added)
    for d in added or ():
        print(f"+ {d}")
    for d in diffs:
        print(d)
    verdict = f"{len(diffs)} difference(s)" if diffs else "equal" + (
        f" apart from {len(added)} addition(s) in B (+)" if added else "")
    print(f"{args.a} vs {args.b}: {verdict}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
