"""Run a yade-batch table one job at a time through ``make triaxial``.

Usage::

    python -m yade_scripts.batch TABLE [--lines 3,5-7] [--dry-run] [--make make]
    make batch TABLE=yade_scripts/tables/fig8.table

Each parameter line of TABLE (see :mod:`yade_scripts.table`; columns ``P`` [Pa],
``packing``, ``N``, ``seed``, ``model``, ``I``) becomes::

    make triaxial P=<kPa> N=<N> PACKING=<packing> SEED=<seed> MODEL=<model> I=<I>

(``P`` goes to make in kPa, the unit of the make command line; a ``*`` cell leaves
the make default; ``!NAME`` columns are put in the job's environment). A line whose
triaxial product already exists is skipped without calling make. Jobs run one at a
time (the machine has about one core). At the end the product path of every line is
printed and written to ``runs/batch/<table>.json``.
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time

from . import table as T

#: table column → make variable (the triaxial target's variables)
MAKE_VARS = {"P": "P", "N": "N", "packing": "PACKING", "seed": "SEED", "model": "MODEL", "I": "I"}
#: Makefile defaults if the Makefile cannot be read
FALLBACK_DEFAULTS = {"P": "800", "N": "2000", "PACKING": "aniso", "SEED": "1", "MODEL": "hertz",
                     "I": "1e-3"}


def makefile_defaults(makefile="Makefile"):
    """The ``VAR ?= value`` defaults of the Makefile (so the expected paths follow it)."""
    out = dict(FALLBACK_DEFAULTS)
    try:
        with open(makefile) as fh:
            for line in fh:
                m = re.match(r"^([A-Z_]+)\s*\?=\s*(\S*)\s*(#.*)?$", line)
                if m and m.group(1) in out:
                    out[m.group(1)] = m.group(2)
    except OSError:
        pass
    return out


def _fmt(v):
    return f"{v:g}" if isinstance(v, float) else str(v)


def make_variables(row):
    """Make variables of one raw table row (``TableParamReader`` strings).

    P is converted from Pa (table) to kPa (make); strings are evaluated (``'aniso'`` →
    ``aniso``); numbers other than P are passed as written (``1e-3`` stays ``1e-3``, so
    the product name is the one a user typing the same make command gets).

    Returns
    -------
    dict
        ``{MAKEVAR: string}`` without the ``*`` (default) cells.
    """
    out = {}
    for col, var in MAKE_VARS.items():
        if col not in row or row[col] == "*":
            continue
        raw = row[col]
        val = T.evaluate({col: raw})[col]
        if col == "P":
            out[var] = _fmt(float(val) / 1e3)
        elif isinstance(val, str):
            out[var] = val
        else:
            out[var] = raw
    unknown = [c for c in row if c not in MAKE_VARS and c != "description" and not c.startswith("!")]
    if unknown:
        raise T.TableError(f"columns {unknown} are not parameters of make triaxial "
                           f"(known: {sorted(MAKE_VARS)})")
    return out


def run_dir(mv, defaults):
    """Run directory of the Makefile: ``runs/<PACKING>-N<N>-s<SEED>`` or ``runs/user-<name>``."""
    v = {**defaults, **mv}
    if v["PACKING"].endswith(".h5"):
        return os.path.join("runs", "user-" + os.path.splitext(os.path.basename(v["PACKING"]))[0])
    return os.path.join("runs", f"{v['PACKING']}-N{v['N']}-s{v['SEED']}")


def expected_product(mv, defaults):
    """Product name of ``make triaxial`` (README): ``<run>/<MODEL>/triax_P<P>_I<I>.h5``."""
    v = {**defaults, **mv}
    return os.path.join(run_dir(mv, defaults), v["MODEL"], f"triax_P{v['P']}_I{v['I']}.h5")


def find_product(mv, defaults):
    """An existing finished triaxial product of these variables, or None.

    The expected name first; then any ``triax_P<P>*.h5`` under the run directory whose
    ``/parameters`` match (P, model, inertial number), so a change of file naming by
    the triaxial stage does not make the batch rerun finished jobs.
    """
    exp = expected_product(mv, defaults)
    if os.path.exists(exp):
        return exp
    v = {**defaults, **mv}
    for path in sorted(glob.glob(os.path.join(run_dir(mv, defaults), "**", f"triax_P{v['P']}*.h5"),
                                 recursive=True)):
        try:
            from postprocess.h5md import Product
            with Product(path) as pr:
                prm = pr.parameters
        except Exception:  # unreadable: not finished as far as we are concerned
            continue
        if _close(prm.get("P"), float(v["P"]) * 1e3) and str(prm.get("model", v["MODEL"])) == v["MODEL"] \
                and _close(prm.get("inertial_number", float(v["I"])), float(v["I"])):
            return path
    return None


def _close(a, b, rtol=1e-6):
    try:
        return abs(float(a) - float(b)) <= rtol * max(abs(float(b)), 1e-300)
    except (TypeError, ValueError):
        return False


def make_command(mv, make="make"):
    return [make, "triaxial"] + [f"{k}={v}" for k, v in mv.items()]


def _write_manifest(path, data):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".json", dir=os.path.dirname(os.path.abspath(path)))
    with os.fdopen(fd, "w") as fh:
        json.dump(data, fh, indent=1)
    os.replace(tmp, path)


def run_table(path, lines=None, dry_run=False, make="make", makefile="Makefile", manifest=None,
              log=print):
    """Run (or skip) every requested line of a table; return ``{line: record}``.

    Each record has ``description``, ``variables``, ``command``, ``status``
    (``done`` | ``skipped`` | ``failed`` | ``dry-run``), ``product`` and ``seconds``.
    """
    reader = T.TableParamReader(path)
    rows = reader.paramDict()
    use = reader.lines
    if lines:
        use, missing = T.parse_lines(lines, reader.lines)
        for ln in missing:
            log(f"batch: skipping line {ln}: not a parameter line of {path} (lines {reader.lines})")
    defaults = makefile_defaults(makefile)
    results = {}
    for ln in use:
        row = rows[ln]
        mv = make_variables(row)
        cmd = make_command(mv, make)
        rec = {"description": row.get("description", ""), "variables": mv,
               "command": " ".join(shlex.quote(c) for c in cmd), "product": None, "seconds": 0.0}
        done = find_product(mv, defaults)
        if done:
            rec.update(status="skipped", product=done)
            log(f"batch: line {ln} ({rec['description']}): finished already: {done}")
        elif dry_run:
            rec.update(status="dry-run", product=expected_product(mv, defaults))
            log(f"batch: line {ln}: {rec['command']}")
        else:
            log(f"batch: line {ln} ({rec['description']}): {rec['command']}")
            env = dict(os.environ)
            env.update({k: str(v) for k, v in T.env_columns(row).items()})
            t0 = time.monotonic()
            rc = subprocess.call(cmd, env=env)
            rec["seconds"] = round(time.monotonic() - t0, 1)
            prod = find_product(mv, defaults)
            if rc == 0 and prod:
                rec.update(status="done", product=prod)
            else:
                rec.update(status="failed", returncode=rc, product=prod)
                log(f"batch: line {ln} FAILED (make exit {rc}, product {prod or 'missing'})")
        results[ln] = rec
        if manifest and not dry_run:  # after every job: a killed batch still tells what it did
            _write_manifest(manifest, {"table": str(path), "lines": {str(k): v for k, v in results.items()}})
    return results


def make_dry_run(makeflags=None):
    """True under ``make -n``: the recipe runs (it calls $(MAKE)) but must only print."""
    flags = os.environ.get("MAKEFLAGS", "") if makeflags is None else makeflags
    first = flags.split()[0] if flags.split() else ""
    # GNU make puts the single-letter flags first ("n", "-n", "ns -j2 ..."), without '='
    return "=" not in first and not first.startswith("--") and "n" in first.lstrip("-")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.batch", description=__doc__.splitlines()[0])
    ap.add_argument("table", help="yade-batch table (e.g. yade_scripts/tables/fig8.table)")
    ap.add_argument("--lines", help="file lines to run, yade-batch syntax: 3,5-7 (default all)")
    ap.add_argument("--dry-run", action="store_true", help="print the make commands only")
    ap.add_argument("--make", default=os.environ.get("MAKE", "make"), help="make program")
    ap.add_argument("--manifest", help="JSON of the results (default runs/batch/<table>.json)")
    a = ap.parse_args(argv)
    a.dry_run = a.dry_run or make_dry_run()
    stem = os.path.splitext(os.path.basename(a.table))[0]
    manifest = a.manifest or os.path.join("runs", "batch", stem + ".json")
    try:
        res = run_table(a.table, a.lines, a.dry_run, a.make, manifest=manifest)
    except (OSError, T.TableError) as e:
        print(f"batch: {e}", file=sys.stderr)
        return 2
    print(f"\nbatch: {a.table}: {len(res)} line(s)")
    for ln, r in res.items():
        print(f"  line {ln:>3}  {r['status']:<8} {r['product'] or '-'}")
    failed = [ln for ln, r in res.items() if r["status"] == "failed"]
    if not a.dry_run:
        print(f"batch: products listed in {manifest}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
