"""Two shear lines on two cores: JOBS=2 (one thread each) against JOBS=1 with OMP_NUM_THREADS=2.

Usage::

    make campaign-bench                     # N = 2000 and 4000
    python benchmarks/bench_campaign.py --N 500 1000 [--P 800 1000] [--I 1e-3]

For each N, a table of two lines sharing one prepared state (aniso, seed 1, Hertz–Mindlin,
P = 800 and 1000 kPa) is written under ``RUNS=runs/bench-campaign``; the prepared state is
built once (not timed), then the two shear lines are run, their products removed between
configurations, as

* ``JOBS=2``, ``OMP_NUM_THREADS=1`` (two processes, the campaign runner), and
* ``JOBS=1``, ``OMP_NUM_THREADS=2`` (one line after the other, two OpenMP threads each),

and the wall seconds of each are printed with their ratio (above 1: JOBS=2 is faster). The figure means something only on
an otherwise idle machine: the load average before and after each run is printed beside it.
"""
import argparse
import glob
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

from yade_scripts.orchestration import campaign as C  # noqa: E402

PY = sys.executable  # make campaign-bench runs it with the Makefile's interpreter
RUNS = os.path.join("runs", "bench-campaign")


def _table(N, Ps, I):
    os.makedirs(RUNS, exist_ok=True)
    path = os.path.join(RUNS, f"bench-N{N}.table")
    with open(path, "w") as fh:
        fh.write("P packing N seed model I\n")
        for P in Ps:
            fh.write(f"{float(P) * 1e3:g} 'aniso' {N} 1 'hertz' {I}\n")
    return path


def _clean(camp):
    for line in camp.lines.values():
        for f in glob.glob(line.node.stem + "*"):
            os.remove(f)


def _timed(table, jobs, threads, env):
    e = dict(env, OMP_NUM_THREADS=str(threads))
    load0 = os.getloadavg()[0]
    t0 = time.monotonic()
    r = subprocess.run([PY, "-m", "yade_scripts.orchestration.runner", "table", table, "--jobs", str(jobs)], env=e,
                       capture_output=True, text=True)
    dt = time.monotonic() - t0
    if r.returncode:
        sys.exit(f"bench_campaign: the runner failed:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}")
    return dt, load0, os.getloadavg()[0]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, nargs="+", default=[2000, 4000])
    ap.add_argument("--P", nargs=2, default=["800", "1000"], help="the two lines' pressures [kPa]")
    ap.add_argument("--I", default="1e-3")
    a = ap.parse_args(argv)
    os.chdir(ROOT)
    env = dict(os.environ, RUNS=RUNS, PYTHONPATH=ROOT, OMP_WAIT_POLICY="PASSIVE")
    os.environ["RUNS"] = RUNS
    print(f"{os.cpu_count()} CPUs; two shear lines per N (P = {a.P[0]}, {a.P[1]} kPa, I = {a.I}), "
          f"prepared state built first (not timed)")
    print(f"{'N':>6} {'JOBS=2 x 1 thread':>18} {'JOBS=1 x 2 threads':>19} {'ratio':>9}   load avg (1 min) before/after")
    for N in a.N:
        table = _table(N, a.P, a.I)
        camp = C.load(table)
        subprocess.run([PY, "-m", "yade_scripts.orchestration.runner", "prepare", table, str(next(iter(camp.lines)))],
                       env=dict(env, OMP_NUM_THREADS="2"), check=True, capture_output=True)
        _clean(camp)
        t2, l0, l1 = _timed(table, 2, 1, env)
        _clean(camp)
        t1, m0, m1 = _timed(table, 1, 2, env)
        print(f"{N:>6} {t2:>16.1f} s {t1:>17.1f} s {t1 / t2:>8.2f}x   "
              f"{l0:.1f}/{l1:.1f}, {m0:.1f}/{m1:.1f}", flush=True)


if __name__ == "__main__":
    main()
