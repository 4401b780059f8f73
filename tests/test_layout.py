"""Product paths: one canonical name per input, a user's packing keyed by its content."""
import os
import subprocess

import pytest

from yade_scripts.core import layout, preparations

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize("a, b", [(800e3, 800.0e3), (812.5e3, 812500.0)])
def test_pressure_text_is_canonical(a, b):
    assert layout.fmt_kPa(a) == layout.fmt_kPa(b)
    assert layout.fmt_kPa(800e3) == "800" and layout.fmt_kPa(812.5e3) == "812.5"


def test_inertial_number_text_is_canonical():
    assert layout.fmt_I(0.001) == layout.fmt_I(1e-3) == "1e-3"
    assert layout.fmt_I(2.5e-4) == "2.5e-4" and layout.fmt_I(0.02) == "2e-2"
    # distinct values stay distinct
    assert layout.fmt_I(1e-3) != layout.fmt_I(1.0001e-3)


def test_named_run_paths():
    run = layout.Run("aniso", 2000, 1, "hertz")
    assert run.packing_file() == os.path.join("runs", "packings", "aniso-N2000-s1.h5")
    assert run.triaxial(800e3, 1e-3) == os.path.join("runs", "aniso-N2000-s1", "hertz", "triax_P800_I1e-3.h5")
    assert run.compressed() == os.path.join("runs", "aniso-N2000-s1", "hertz", "compressed.h5")
    # a strain-rate compaction end is always named: never the preparation's own product
    assert run.compressed("walls").endswith(os.sep + "compressed-walls.h5")
    assert run.compressed("servo").endswith(os.sep + "compressed-servo.h5")
    assert layout.Run("aniso", 2000, 1, "linear").compressed("servo").endswith(os.sep + "compressed-servo.h5")
    assert layout.Run("aniso", 2000, 1, boundary="periodic").dir().endswith("aniso-N2000-s1-periodic")
    assert layout.Run("aniso", 2000, 1, root="/data/x").dir() == os.path.join("/data/x", "aniso-N2000-s1")


def test_user_packings_are_keyed_by_content(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    pa, pb = tmp_path / "a" / "pk.h5", tmp_path / "b" / "pk.h5"
    pa.write_bytes(b"one packing")
    pb.write_bytes(b"another packing")
    da, db = layout.Run(str(pa)).dir(), layout.Run(str(pb)).dir()
    assert da != db and os.path.basename(da).startswith("user-pk-")
    # the same content under another name and place shares the folder's key
    pc = tmp_path / "copy.h5"
    pc.write_bytes(b"one packing")
    assert layout.Run(str(pc)).dir().split("-")[-1] == da.split("-")[-1]
    # edited in place: a new folder
    pa.write_bytes(b"one packing, edited")
    assert layout.Run(str(pa)).dir() != da


def _make_triaxial_product(**variables):
    """The product path ``make -n triaxial`` would write for these make variables."""
    args = ["make", "-n", "--no-print-directory", "triaxial"] + [f"{k}={v}" for k, v in variables.items()]
    out = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, check=True).stdout
    for word in out.split():
        if word.endswith(".h5") and "triax_P" in word:
            return word
    raise AssertionError(f"no triaxial product in:\n{out}")


@pytest.mark.parametrize("variant", [dict(P="800.0"), dict(I="0.001"), dict(N="+2000"), dict(SEED="1.0"),
                                     dict(P="8e2", I="1.0e-3")])
def test_make_names_one_product_per_input(variant):
    assert _make_triaxial_product(**variant) == _make_triaxial_product(P="800", I="1e-3", N="2000", SEED="1")


def test_make_runs_root(tmp_path):
    assert _make_triaxial_product(RUNS=str(tmp_path)).startswith(str(tmp_path) + os.sep)


def test_makefile_defaults_are_the_layouts():
    """The ``VAR ?= value`` lines of the Makefile and :data:`layout.DEFAULTS` say the same."""
    import re
    text = open(os.path.join(ROOT, "Makefile")).read()
    got = {k: v.strip() for k, v in re.findall(r"^([A-Z]+)\s*\?=[ \t]*(.*)$", text, re.M)}
    d = layout.DEFAULTS
    # I may depend on the packing ($(if ...,crystal's,default)): its default is the last branch
    assert float(got["P"]) * 1e3 == d["P"] and float(got["I"].rstrip(")").split(",")[-1]) == d["I"]
    # PACKING depends on the preparation ($(if ...,iso,default)): its default is the last branch
    assert got["PACKING"].rstrip(")").split(",")[-1] == d["packing"]
    assert int(got["N"]) == d["N"] and int(got["SEED"]) == d["seed"]
    assert got["MODEL"] == d["model"]
    for var, key in (("BOUNDARY", "boundary"), ("PREP", "prep"), ("PREPARATION", "preparation"),
                     ("CONSOLIDATION", "consolidation")):
        assert got[var] == d[key]


def test_makefile_preparations_are_the_registrys():
    """The Makefile's PREPARATIONS list is :data:`yade_scripts.core.preparations.NAMES`, and its
    default PACKING for each is the packing the preparation starts from."""
    import re
    text = open(os.path.join(ROOT, "Makefile")).read()
    listed = re.search(r"^PREPARATIONS := (.*)$", text, re.M).group(1).split()
    assert tuple(listed) == preparations.NAMES
    rule = re.search(r"^PACKING \?= \$\(if \$\(filter (\S+),\$\(PREPARATION\)\),(\w+),(\w+)\)$", text, re.M)
    pattern, hit, other = rule.groups()
    for p in preparations.PREPARATIONS.values():
        made = hit if p.name.startswith(pattern.rstrip("%")) else other
        assert p.packing in (None, made), p.name


def test_preparations_never_share_a_product():
    """The dense preparation's compressed state and triaxial products have their own names; the
    settled heap both start from is one."""
    hand, dense = layout.Run("aniso", 2000, 1), layout.Run("aniso", 2000, 1, preparation="dense")
    assert hand.settled() == dense.settled()
    assert hand.compressed().endswith(os.sep + "compressed.h5")
    assert dense.compressed().endswith(os.sep + "compressed-dense.h5")
    assert hand.triaxial(800e3, 1e-3).endswith("triax_P800_I1e-3.h5")
    assert dense.triaxial(800e3, 1e-3).endswith("triax_P800_I1e-3_dense.h5")
    blocked = layout.Run("aniso", 2000, 1, preparation="dense", rotations="blocked")
    assert blocked.triaxial(800e3, 1e-3).endswith("triax_P800_I1e-3_dense_rotations-blocked.h5")
    # a strain-rate compaction end keeps its own name whatever the preparation
    assert dense.compressed("servo").endswith("compressed-servo.h5")
    for bad, why in ((dict(preparation="loose"), r"PREPARATION='loose' is unknown; allowed: handover, dense"),
                     (dict(preparation="dense", boundary="periodic"), r"PREPARATION=dense needs PREP=settle\+compress"),
                     (dict(preparation="dense", prep="none"), r"PREPARATION=dense needs PREP=settle\+compress")):
        with pytest.raises(ValueError, match=why):
            layout.Run("aniso", 2000, 1, **bad)


def _make_n(*variables, root):
    args = ["make", "-n", "--no-print-directory", "triaxial", f"RUNS={root}", "N=200"] + list(variables)
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_make_triaxial_preparation_dense_chain(tmp_path):
    """``make -n triaxial PREPARATION=dense``: settle, the dense compression, the triaxial test of
    the dense state, each into its own product; the default chain names no dense product."""
    r = _make_n("PREPARATION=dense", root=tmp_path)
    assert r.returncode == 0, r.stderr
    run = layout.Run("aniso", 200, 1, root=str(tmp_path), preparation="dense")
    lines = r.stdout.splitlines()
    settle = next(i for i, ln in enumerate(lines) if "yade_scripts.stages.settle" in ln and run.settled() in ln)
    comp = next(i for i, ln in enumerate(lines) if "yade_scripts.stages.compress --settled " + run.settled() in ln)
    assert "--preparation dense" in lines[comp] and f"--out {run.compressed()}" in lines[comp]
    tri = next(i for i, ln in enumerate(lines) if "yade_scripts.stages.triaxial --compressed " + run.compressed() in ln)
    assert settle < comp < tri and run.triaxial(800e3, 1e-3) in r.stdout
    assert f"--report {run.compressed()}" in r.stdout
    default = _make_n(root=tmp_path)
    assert default.returncode == 0 and "dense" not in default.stdout


@pytest.mark.parametrize("variables, why", [
    (("PREPARATION=loose",), "PREPARATION=loose is unknown; allowed: handover dense"),
    (("PREPARATION=dense", "BOUNDARY=periodic"), "PREPARATION=dense needs PREP=settle+compress and BOUNDARY=walls"),
    (("PREPARATION=dense", "PREP=none", "PACKING=x.h5"), "PREPARATION=dense needs PREP=settle+compress")])
def test_make_refuses_a_bad_preparation_before_any_work(tmp_path, variables, why):
    r = _make_n(*variables, root=tmp_path)
    assert r.returncode != 0 and why in r.stderr, r.stderr
    assert "yade_scripts" not in r.stdout and not os.listdir(tmp_path)
