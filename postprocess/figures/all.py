"""Make every figure (``make figures``), or the tables Figs. 5–8, the corner states' and the
fabric series' figures and the DEM-vs-EMT figure are drawn from (``make loci``); skip, with a
message, a figure whose inputs are missing.

    python -m postprocess.figures.all [--outdir figures]                  # from the runs
    python -m postprocess.figures.all --tables docs/figures --outdir docs/figures   # from the tables
    python -m postprocess.figures.all --write-tables docs/figures [--runs runs] [--loci results/loci.h5]

The tables (one folder, committed with the figures): ``partition.csv`` (Figs. 5–7, the curves
of every run drawn), ``loci_{runs,points,fits,curvature,trend}.csv`` (Fig. 8, fig_corners and
fig_fabric, the loci tables of ``make loci``) and ``dem_vs_emt.csv`` (:mod:`postprocess.dem_vs_emt`). Each is written whole
(a temporary file renamed), so a failed ``make loci`` leaves the previous table as it was.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from postprocess import dem_vs_emt
from postprocess import loci_io
from postprocess.carried import carry
from postprocess.figures import fig4, fig8, fig_dem_vs_emt, fig_partition
from postprocess.figures.cli import LOCI_FILE
from postprocess.runs import find_triaxial, load_triaxial

#: the figure modules of this package, in paper order (Figs. 1–3, fig1–fig3, come from
#: `make emt-figures`; Table I from `make table1`)
FIGURES = ("fig4", "fig5", "fig6", "fig7", "fig8", "fig_corners", "fig_fabric", "fig_checks", "fig_dem_vs_emt")
#: the figures drawn from the tables (``--tables``) that ``--write-tables`` writes; Fig. 4 has a
#: table of its own (``fig4 --export``), drawn with ``--tables`` when named (``--only fig4``)
TABLE_FIGURES = ("fig5", "fig6", "fig7", "fig8", "fig_corners", "fig_fabric", "fig_checks", "fig_dem_vs_emt")
#: arguments that make a figure read the runs where its default is another input
RUNS_ARGS = {"fig4": ["--runs"]}


def table_args(name, folder):
    """Arguments that make figure ``name`` draw from the tables in ``folder``."""
    if name == "fig4":
        return ["--table", os.path.join(folder, os.path.basename(fig4.TABLE))]
    return ["--tables", folder]


def write_tables(folder, runs="runs", loci_file=None, log=print, keep=None):
    """Write the figures' tables into ``folder`` from the runs under ``runs`` and the loci
    table ``loci_file`` (default ``results/loci.h5``, ``make loci``); return the paths.

    With ``keep``, a committed ``partition.csv``, its curves of the runs not under ``runs`` are
    drawn too (:mod:`postprocess.carried`); the loci tables carry their own (``loci --keep``)."""
    loci_file = loci_file or LOCI_FILE
    if not os.path.exists(loci_file):
        raise FileNotFoundError(f"no loci table {loci_file} (make loci writes it from the runs)")
    tables = loci_io.read_hdf5(loci_file)[0]
    curves = fig_partition.paper_curves([load_triaxial(p) for p in find_triaxial(runs)])
    if keep:
        curves = fig_partition.paper_curves(carry(curves, fig_partition.read_table(keep), fig_partition.curve_key))
    written = [fig_partition.write_table(curves, os.path.join(folder, fig_partition.TABLE))]
    written += loci_io.write_csv(tables, os.path.join(folder, fig8.TABLE_STEM))
    written.append(dem_vs_emt.write_csv(dem_vs_emt.build(tables), os.path.join(folder, fig_dem_vs_emt.TABLE)))
    log(f"figures: tables from {runs} and {loci_file}: " + ", ".join(written))
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m postprocess.figures.all", description=__doc__.splitlines()[0])
    ap.add_argument("--outdir", default="figures")
    ap.add_argument("--only", nargs="*", choices=FIGURES, help="a subset of the figures")
    ap.add_argument("--tables", help="draw Figs. 5-8 and fig_dem_vs_emt from the tables in this folder")
    ap.add_argument("--write-tables", metavar="FOLDER", help="instead of drawing: write the tables into FOLDER")
    ap.add_argument("--runs", default="runs", help="triaxial products for --write-tables (default runs)")
    ap.add_argument("--loci", help="loci table for --write-tables (default results/loci.h5)")
    ap.add_argument("--keep", metavar="PARTITION_CSV",
                    help="for --write-tables: a committed partition.csv whose curves of the runs not found are kept")
    a = ap.parse_args(argv)
    if a.keep and not os.path.isfile(a.keep):
        ap.error(f"--keep {a.keep}: no such table (a partition.csv of --write-tables)")
    if a.write_tables:
        try:
            write_tables(a.write_tables, a.runs, a.loci, keep=a.keep)
        except FileNotFoundError as e:
            print(f"figures: {e}", file=sys.stderr)
            return 1
        return 0
    names = a.only or (TABLE_FIGURES if a.tables else FIGURES)
    if a.tables:
        bad = [n for n in names if n not in TABLE_FIGURES + ("fig4",)]
        if bad:
            ap.error(f"--tables draws {', '.join(TABLE_FIGURES)}; not {', '.join(bad)}")
    failed = []
    for name in names:
        mod = importlib.import_module(f"postprocess.figures.{name}")
        try:
            rc = mod.main(["--out", os.path.join(a.outdir, name)]
                          + (table_args(name, a.tables) if a.tables else RUNS_ARGS.get(name, [])))
        except Exception as e:  # one broken figure must not hide the others
            print(f"{name}: FAILED: {type(e).__name__}: {e}", file=sys.stderr)
            rc = 1
        if rc:
            failed.append(name)
    if failed:
        print(f"figures: failed: {' '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
