"""Figs. 5–8 and the DEM-vs-EMT figure from their committed tables (``make figures``): the tables
written from the runs give the same figures as the runs themselves, need no run, are written
whole, and the figures keep the house rules (column width, embedded fonts, the q definition)."""
import os
import subprocess

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from postprocess import dem_vs_emt, loci  # noqa: E402

from postprocess import loci_io
from tests.postprocess.test_paper_figures import NEEDS_THE_PAPER_CAMPAIGN  # noqa: E402
from postprocess.figures import all as all_figures  # noqa: E402
from postprocess.figures import fig8, fig_dem_vs_emt, fig_partition, style  # noqa: E402
from postprocess.figures.cli import lines_by_gid  # noqa: E402
from tests.postprocess.fixtures import triax_path, write_triaxial  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """Two seeds of both packings at 100, 800 and 5000 kPa, their loci, and the tables from them."""
    root = tmp_path_factory.mktemp("figtab")
    runs = root / "runs"
    for packing, M in (("aniso", 0.30), ("iso", 0.25)):
        for seed in (1, 2):
            for P in (100e3, 800e3, 5000e3):
                qT = 0.15 * P
                Ms = M * (1 + 0.02 * (seed - 1.5))
                write_triaxial(triax_path(runs, packing, P, seed=seed), P=P, packing=packing, seed=seed,
                               model="hertz", N=2000, qT_inf=qT, qN_inf=Ms * P / (1 - 2 * Ms / 3) - qT,
                               x_n=0.002, noise=0.01, noise_seed=seed, n=150)
    os.makedirs(root / "results")
    tables = loci.build(loci.find_triaxial(str(runs)))
    loci_h5 = loci_io.write_hdf5(tables, str(root / "results" / "loci.h5"))
    folder = root / "tables"
    written = all_figures.write_tables(str(folder), str(runs), loci_h5, log=lambda m: None)
    return {"root": root, "runs": runs, "loci": loci_h5, "tables": tables, "folder": folder, "written": written}


def test_tables_are_the_ones_listed(lab):
    names = sorted(os.path.basename(p) for p in lab["written"])
    assert names == sorted(["partition.csv", "dem_vs_emt.csv"] + [f"loci_{t}.csv" for t in
                                                                 ("runs", "points", "fits", "curvature", "trend")])
    assert sorted(os.listdir(lab["folder"])) == names      # no temporary file left


def test_partition_figures_from_the_table_equal_those_from_the_runs(lab):
    curves = fig_partition.read_table(str(lab["folder"] / fig_partition.TABLE))
    assert len(curves) == 8                                 # 2 packings x 2 pressures (800, 5000) x 2 seeds
    for packing, P in fig_partition.PAPER_FIGURES.values():
        a = fig_partition.paper_figure(packing, P, root=str(lab["runs"]))
        b = fig_partition.paper_figure(packing, P, loaded=curves)
        La, Lb = lines_by_gid(a), lines_by_gid(b)
        assert sorted(La) == sorted(Lb) and "onset:0" in Lb and "compare_q_over_p:0" in Lb
        for gid in La:
            np.testing.assert_array_equal(La[gid][0], Lb[gid][0], err_msg=gid)
            np.testing.assert_array_equal(La[gid][1], Lb[gid][1], err_msg=gid)
        assert a.axes[0].get_ylim() == b.axes[0].get_ylim()
        assert style.Q_DEF in b.axes[0].get_ylabel()
    plt.close("all")


def test_fig8_and_dem_vs_emt_from_the_tables_equal_those_from_the_runs(lab):
    a, b = fig8.make_figure(lab["tables"]), fig8.make_figure(fig8.load_tables(str(lab["folder"])))
    La, Lb = lines_by_gid(a), lines_by_gid(b)
    assert sorted(La) == sorted(Lb)
    for gid in La:
        np.testing.assert_allclose(Lb[gid][1], La[gid][1], rtol=1e-14, err_msg=gid)
    c = fig_dem_vs_emt.make_figure(dem_vs_emt.build(lab["tables"]))
    d = fig_dem_vs_emt.make_figure(fig_dem_vs_emt.load_table(str(lab["folder"])))
    Lc, Ld = lines_by_gid(c), lines_by_gid(d)
    assert sorted(Lc) == sorted(Ld) and "emt:aniso" in Ld and "omega" in Ld
    for gid in Lc:
        np.testing.assert_allclose(Ld[gid][1], Lc[gid][1], rtol=1e-14, err_msg=gid)
    plt.close("all")


def test_figures_from_tables_need_no_run(lab, tmp_path, monkeypatch):
    """In a folder with no runs and no loci file: every table figure is drawn (those of the
    paper's conditions skip this lab's tables, which have no elastic limit), one column wide,
    with TrueType fonts embedded whole (no Type 3) and the q definition on its q axes."""
    monkeypatch.chdir(tmp_path)
    made = []
    save = style.save
    monkeypatch.setattr(style, "save", lambda fig, prefix, **kw: made.append(fig) or save(fig, prefix, **kw))
    out = tmp_path / "out"
    assert all_figures.main(["--tables", str(lab["folder"]), "--outdir", str(out)]) == 0
    drawn = [n for n in all_figures.TABLE_FIGURES if n not in NEEDS_THE_PAPER_CAMPAIGN]
    assert sorted(os.listdir(out)) == sorted(f"{n}.{e}" for n in drawn for e in ("pdf", "png"))
    assert not os.path.exists(tmp_path / "runs") and not os.path.exists(tmp_path / "results")
    assert len(made) == len(drawn)
    for fig in made:
        assert fig.get_figwidth() == pytest.approx(style.COLUMN_WIDTH)
        assert any(style.Q_DEF in a.get_ylabel() for a in fig.axes)
    for name in drawn:
        pdf = (out / f"{name}.pdf").read_bytes()
        assert b"/FontFile2" in pdf and b"/Type3" not in pdf, name


def test_a_failed_table_write_keeps_the_previous_table(lab, tmp_path, monkeypatch):
    """A crash while a table is written leaves the table that was there, whole, and no temporary."""
    folder = tmp_path / "t"
    all_figures.write_tables(str(folder), str(lab["runs"]), lab["loci"], log=lambda m: None)
    before = {p: (folder / p).read_bytes() for p in os.listdir(folder)}
    import csv

    class Broken:
        def __init__(self, fh):
            self.fh, self.n = fh, 0

        def writerow(self, row):
            self.n += 1
            if self.n > 3:
                raise OSError("disk full")
            self.fh.write(",".join(map(str, row)) + "\n")
    monkeypatch.setattr(csv, "writer", Broken)
    with pytest.raises(OSError, match="disk full"):
        all_figures.write_tables(str(folder), str(lab["runs"]), lab["loci"], log=lambda m: None)
    assert {p: (folder / p).read_bytes() for p in os.listdir(folder)} == before


def test_make_figures_reads_only_the_tables(lab):
    """``make -n figures``: each table figure drawn from FIG_TABLES, nothing read from the runs."""
    r = subprocess.run(["make", "-n", "--no-print-directory", "figures", f"FIG_TABLES={lab['folder']}",
                        "RUNS=/nonexistent"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    for name in all_figures.TABLE_FIGURES:
        assert f"--tables {lab['folder']} --outdir {lab['folder']} --only {name}" in r.stdout, name
    assert "postprocess.loci" not in r.stdout and "is missing" not in r.stdout
