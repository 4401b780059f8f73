"""The yield-locus tables on disk: ``results/loci.h5`` (one HDF5 dataset per column, unit and
description attributes) and its CSV companions ``<stem>_<table>.csv`` (columns of
:mod:`postprocess.contract.tables`), each written whole.
"""
from __future__ import annotations

import csv
import datetime as _dt
import json
import sys

import h5py
import numpy as np

from postprocess.contract import tables as TBL
from postprocess.contract.atomic import atomic_write
from postprocess.contract.h5md import SchemaError
from postprocess.contract.writer import git_commit


def write_hdf5(tables, path, meta=None):
    """Write the loci tables to ``path`` (layout in :mod:`postprocess.contract.tables`)."""
    def w(tmp):
        with h5py.File(tmp, "w") as f:
            f.attrs["loci_version"] = TBL.LOCI_VERSION
            f.attrs["kind"] = "loci"
            f.attrs["git_commit"] = git_commit()
            f.attrs["date"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
            f.attrs["command"] = " ".join(sys.argv)
            for k, v in (meta or {}).items():
                f.attrs[k] = v if isinstance(v, (str, int, float)) else json.dumps(v)
            for tname, spec in TBL.LOCI_TABLES.items():
                g = f.create_group(f"{TBL.LOCI}/{tname}")
                cols = tables[tname]
                for c in spec:
                    data = cols[c.name]
                    if c.dtype == "s":
                        d = g.create_dataset(c.name, data=np.array(data, dtype=object),
                                             dtype=h5py.string_dtype("utf-8"))
                    else:
                        d = g.create_dataset(c.name, data=data)
                    d.attrs["unit"] = c.unit
                    d.attrs["description"] = c.description
    return atomic_write(path, w, ".h5")


def read_hdf5(path):
    """Read and check a loci file; return ``(tables, attrs)``.

    Raises
    ------
    postprocess.contract.h5md.SchemaError
        If the version, a column, a unit or a length does not match the schema.
    """
    with h5py.File(path, "r") as f:
        if f.attrs.get("kind") != "loci" or int(f.attrs.get("loci_version", -1)) != TBL.LOCI_VERSION:
            raise SchemaError(f"{path}: not a loci file of version {TBL.LOCI_VERSION}")
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        tables = {}
        for tname, spec in TBL.LOCI_TABLES.items():
            g = f.get(f"{TBL.LOCI}/{tname}")
            if g is None:
                raise SchemaError(f"{path}: no {TBL.LOCI}/{tname}")
            cols, n = {}, None
            for c in spec:
                if c.name not in g:
                    raise SchemaError(f"{path}: {TBL.LOCI}/{tname} lacks column {c.name!r}")
                d = g[c.name]
                if d.attrs.get("unit") != c.unit:
                    raise SchemaError(f"{path}: {tname}/{c.name} unit {d.attrs.get('unit')!r} != {c.unit!r}")
                v = d.asstr()[()] if c.dtype == "s" else d[()]
                if c.dtype == "s":
                    v = np.array(v, dtype=object)
                n = len(v) if n is None else n
                if len(v) != n:
                    raise SchemaError(f"{path}: {tname} columns have different lengths")
                cols[c.name] = v
            tables[tname] = cols
    return tables, attrs


def _fmt(v, dtype):
    if dtype == "f":
        return "nan" if np.isnan(v) else repr(float(v))  # inf: a one-seed interval's dof
    return str(v)


def write_csv_table(cols, spec, path):
    """Write one column table (``{column: array}``, columns ``spec``) to ``path`` whole: a
    temporary file renamed when complete, so a reader never sees half a table."""
    n = len(cols[spec[0].name])

    def w(tmp):
        with open(tmp, "w", newline="") as fh:
            wr = csv.writer(fh)
            wr.writerow([c.name for c in spec])
            for i in range(n):
                wr.writerow([_fmt(cols[c.name][i], c.dtype) for c in spec])
    return atomic_write(path, w, ".csv")


def read_csv_table(path, spec):
    """Read a table written by :func:`write_csv_table` (its header must be ``spec``'s columns,
    but for those of :data:`~postprocess.contract.tables.ADDED_SINCE_7` a table of version 7
    lacks: they read as the value it gives)."""
    with open(path, newline="") as fh:
        rd = csv.reader(fh)
        head = next(rd)
        if head not in ([c.name for c in spec], [c.name for c in spec if c.name not in TBL.ADDED_SINCE_7]):
            raise ValueError(f"{path}: columns {head} != schema {[c.name for c in spec]}")
        rows = list(rd)
    cols = {}
    for c in spec:
        if c.name not in head:
            fill = TBL.ADDED_SINCE_7[c.name]
            cols[c.name] = np.array([fill] * len(rows), dtype=float if c.dtype == "f" else object)
            continue
        j = head.index(c.name)
        vals = [r[j] for r in rows]
        if c.dtype == "f":
            cols[c.name] = np.array([float(v) for v in vals], float)
        elif c.dtype == "i":
            cols[c.name] = np.array([int(v) for v in vals], np.int64)
        else:
            cols[c.name] = np.array(vals, dtype=object)
    return cols


def rows(cols):
    """The rows of a table of columns ``{name: array}`` as dicts of Python scalars, in order."""
    n = len(next(iter(cols.values()))) if cols else 0
    return [{k: (v[i].item() if hasattr(v[i], "item") else v[i]) for k, v in cols.items()} for i in range(n)]


def read_rows(path, spec):
    """The rows of a table written by :func:`write_csv_table` (columns ``spec``) as dicts of
    Python scalars, in file order."""
    return rows(read_csv_table(path, spec))


def write_csv(tables, stem):
    """Write ``<stem>_runs.csv``, ``<stem>_points.csv``, ... (every loci table; SI, schema order)."""
    return [write_csv_table(tables[tname], spec, f"{stem}_{tname}.csv") for tname, spec in TBL.LOCI_TABLES.items()]


def read_csv(stem):
    """Read the CSV companions back into the same ``{table: {col: array}}`` structure."""
    return {tname: read_csv_table(f"{stem}_{tname}.csv", spec) for tname, spec in TBL.LOCI_TABLES.items()}
