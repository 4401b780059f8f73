"""``make -n`` runs nothing, and nothing in the Makefile depends on a file's name.

* every target of ``make help`` under ``make -n`` leaves the checkout and ``RUNS`` as they
  were, the parse-time ``$(shell ...)`` calls included (a ``PACKING=…/crystal-*.h5`` that did
  not exist was made at parse time, even under ``-n``);
* ``make loci`` writes the figures' tables into ``results/figures`` unless told otherwise; the
  paper's committed ``docs/figures`` tables are rewritten only by ``make paper-tables`` (or
  ``FIG_TABLES=docs/figures``);
* a packing called ``crystal-*.h5`` is sheared with the same settings as the same file under
  another name (I, MAX_STRAIN and RECORD_STRAIN changed with the name).
"""
import os
import re
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SKIP = {".git", ".venv", "__pycache__", ".pytest_cache", ".stamps"}


def _targets():
    text = open(os.path.join(ROOT, "Makefile")).read()
    return re.findall(r"^([a-zA-Z0-9_.-]+):.*## ", text, re.M)


def _tree(*roots):
    """``{path: (size, mtime_ns)}`` of every file under ``roots`` (the checkout's caches aside)."""
    out = {}
    for root in roots:
        for dp, dirs, files in os.walk(root):
            dirs[:] = [d for d in dirs if d not in SKIP]
            for f in files:
                p = os.path.join(dp, f)
                st = os.lstat(p)
                out[p] = (st.st_size, st.st_mtime_ns)
    return out


def _make_n(*args, cwd=ROOT):
    return subprocess.run(["make", "-n", "--no-print-directory", "-C", cwd, *args], capture_output=True,
                          text=True, timeout=120)


def _crystal(path):
    subprocess.run([sys.executable, "-m", "yade_scripts.packing.crystal", "--lattice", "fcc", "--cells", "2",
                    "--out", str(path)], check=True, cwd=ROOT, capture_output=True,
                   env=dict(os.environ, PYTHONPATH=ROOT))
    return str(path)


def test_make_n_of_every_target_runs_nothing(tmp_path):
    runs = tmp_path / "runs"
    missing_crystal = runs / "packings" / "crystal-fcc-c2.h5"
    targets = _targets()
    assert {"batch", "triaxial", "loci", "paper", "study", "crystal"} <= set(targets)
    before = _tree(ROOT, str(tmp_path))
    for target in targets:
        for extra in ([], [f"PACKING={missing_crystal}", "PREP=none"]):
            r = _make_n(target, f"RUNS={runs}", "TABLE=tests/campaign/tiny.table", "N=300", *extra)
            assert r.returncode in (0, 2), (target, extra, r.stdout[-1500:], r.stderr[-1500:])
            after = _tree(ROOT, str(tmp_path))
            changed = sorted(p for p in set(before) | set(after) if before.get(p) != after.get(p))
            assert not changed, (f"make -n {target} {' '.join(extra)} changed files", changed[:10])
    assert not runs.exists()


def test_make_loci_writes_the_figure_tables_into_results_unless_asked(tmp_path):
    out = _make_n("loci", f"RUNS={tmp_path}").stdout
    assert "--write-tables results/figures" in out and "--out results/figures/loci_measures.csv" in out, out
    assert "docs/figures" not in out, out
    paper = _make_n("paper-tables", f"RUNS={tmp_path}").stdout
    assert "--write-tables docs/figures/paper" in paper and "--out docs/figures/paper/loci_measures.csv" in paper, paper
    assert "--csv docs/figures/paper/consolidation.csv" in paper, paper
    assert "--out docs/figures/paper/elastic_level.csv" in paper, paper
    mine = _make_n("loci", f"RUNS={tmp_path}", "FIG_TABLES=mine").stdout
    assert "--write-tables mine" in mine


def test_a_crystal_is_sheared_as_the_same_file_under_another_name(tmp_path):
    """The name ``crystal-*.h5`` set I = 1e-5, MAX_STRAIN = 0.02, RECORD_STRAIN = 2.5e-4; the
    same crystal under another name got the defaults (and ran to ε_q = 0.3 for 40 minutes)."""
    named = _crystal(tmp_path / "crystal-fcc-c2.h5")
    other = str(tmp_path / "sample.h5")
    shutil.copy(named, other)

    def command(packing):
        r = _make_n("triaxial", f"PACKING={packing}", "PREP=none", f"RUNS={tmp_path / 'runs'}")
        assert r.returncode == 0, r.stderr
        recipe = r.stdout[r.stdout.index("yade_scripts.stages.triaxial"):].split("\n\n")[0]
        return recipe.replace(packing, "PK").replace("crystal-fcc-c2", "X").replace("sample", "X")

    a, b = command(named), command(other)
    assert a == b
    assert "--I 1e-3" in a and "--max-strain" not in a and "--record-strain" not in a


def test_batch_dry_run_is_passed_to_the_runner():
    """``make batch DRY_RUN=1`` prints the builds and runs none, as ``make slurm DRY_RUN=1`` does
    (the variable was ignored and a campaign of hours started)."""
    r = _make_n("batch", "TABLE=tests/campaign/tiny.table", "DRY_RUN=1")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.replace("\\\n", " ").splitlines()  # a recipe's continuation lines, joined
    runner = [ln for ln in lines if "orchestration.runner table" in ln]
    assert runner and all("--dry-run" in ln for ln in runner), r.stdout
    r = _make_n("batch", "TABLE=tests/campaign/tiny.table", "DRY_RUN=0")
    assert "--dry-run" not in r.stdout
