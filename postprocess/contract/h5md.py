"""The validating reader of the project's HDF5 products (H5MD-like), and the schema check.

A product is read through :class:`Product`, which opens it read-only and checks it against
:mod:`postprocess.contract.schema` (:func:`validate`) first: a file whose writer failed, or
one not finished (``/h5md`` ``complete = False``) is refused as a whole product, unless it
is the ``.part`` of a running or interrupted run, read as such. Readers open files with
``locking=False`` (HDF5 ≥ 1.10.7; Debian 12 has 1.10.8), so reading a live ``.part`` never
blocks its writer; a writer that finds its file locked by another process says which
process holds it (:class:`FileBusyError`).

The products are written by :class:`postprocess.contract.writer.RunWriter`, which opens its
files with :func:`open_h5` and checks a ``.part`` it resumes with :func:`validate`.
"""
from __future__ import annotations

import errno as _errno
import os

import h5py
import numpy as np

from postprocess.contract import schema
from postprocess.contract.units import TO_SI


class SchemaError(ValueError):
    """A file does not follow :mod:`postprocess.contract.schema`."""


class FileBusyError(OSError):
    """Another process holds the HDF5 file lock of a file the writer must open."""


def _holders(path):
    """``pid (command)`` of the processes of this host that have ``path`` open (Linux /proc)."""
    target = os.path.realpath(path)
    out = []
    for pid in (p for p in os.listdir("/proc") if p.isdigit()) if os.path.isdir("/proc") else ():
        if int(pid) == os.getpid():
            continue
        try:
            fds = os.listdir(f"/proc/{pid}/fd")
        except OSError:
            continue
        for fd in fds:
            try:
                if os.readlink(f"/proc/{pid}/fd/{fd}") == target:
                    with open(f"/proc/{pid}/cmdline", "rb") as fh:
                        cmd = fh.read().replace(b"\0", b" ").decode(errors="replace").strip()
                    out.append(f"pid {pid} ({cmd[:120]})")
                    break
            except OSError:
                continue
    return out


def open_h5(path, mode="r"):
    """``h5py.File(path, mode)``; readers without HDF5 file locking, so a live writer is never blocked.

    Raises
    ------
    FileBusyError
        The file is locked by another process (a writer opening a file a reader holds
        with locking); the message names the processes that have it open.
    """
    kw = {"locking": False} if mode == "r" else {}
    try:
        try:
            return h5py.File(path, mode, **kw)
        except OSError as e:
            if kw and "locking flag" in str(e):  # open in this process with locking already
                return h5py.File(path, mode)
            raise
    except BlockingIOError as e:
        who = ", ".join(_holders(path)) or "another process (not found on this host: another node?)"
        raise FileBusyError(_errno.EAGAIN,
                            f"{path} is locked by HDF5 in another process: {who}. A reader that opened "
                            f"it with file locking blocks any writer; close it (our readers use "
                            f"locking=False) or set HDF5_USE_FILE_LOCKING=FALSE for that reader ({e})") from None


def validate(f, partial=False):
    """Check an open ``h5py.File`` against the schema; raise :class:`SchemaError`.

    Checks the ``/h5md`` and ``/parameters`` groups, the schema version, the
    required provenance attributes, that every series has ``step``, ``time`` and
    ``value`` of equal length, and that every dimensional dataset carries the
    ``unit`` attribute the schema gives it. A file whose writer failed is refused; a
    file not finished (``complete = False``) is refused unless ``partial`` (reading
    the ``.part`` of a running or interrupted run).

    Parameters
    ----------
    f : h5py.File
        The open file.
    partial : bool
        Accept an unfinished file (``complete = False``).

    Raises
    ------
    SchemaError
        The first rule the file breaks, naming the file and the object.
    """
    name = f.filename
    _check_header(f, name, partial)
    groups = {"observables": schema.OBS, "particles": schema.SPHERES, "box": schema.BOX}
    for gname, gpath in groups.items():
        if gpath not in f:
            continue
        for key, obj in f[gpath].items():
            if not hasattr(obj, "keys") or "value" not in obj:
                continue
            try:
                spec = schema.series_spec(gname, key)
            except KeyError as e:
                raise SchemaError(f"{name}: {gpath}/{key}: {e.args[0]}") from None
            _check_series(obj, spec, f"{name}: {gpath}/{key}")
    if schema.SPHERES in f and "radius" in f[schema.SPHERES]:
        got = f[schema.SPHERES]["radius"].attrs.get("unit")
        if got != "m":
            raise SchemaError(f"{name}: {schema.SPHERES}/radius unit {got!r}, schema says 'm'")
    if schema.CONTACTS in f:
        for key, obj in f[schema.CONTACTS].items():
            if hasattr(obj, "keys"):
                _check_state(obj, key, f"{name}: {schema.CONTACTS}/{key}")


def _check_header(f, name, partial):
    """The ``/h5md`` and ``/parameters`` part of :func:`validate`: a whole product of this schema."""
    if schema.H5MD not in f or schema.PARAMETERS not in f:
        raise SchemaError(f"{name}: not a product of this project (no /h5md or /parameters group)")
    h5md = f[schema.H5MD].attrs
    if "write_failed" in h5md or str(name).endswith(".failed"):
        raise SchemaError(f"{name}: its writer failed ({decode_attr(h5md.get('write_failed', 'renamed .failed'))}); "
                          f"not a product")
    if not partial and not bool(h5md.get("complete", True)):
        raise SchemaError(f"{name}: unfinished (complete = False: its run did not finish); not a product")
    prm = f[schema.PARAMETERS].attrs
    ver = prm.get("schema_version")
    if ver is None or int(ver) != schema.SCHEMA_VERSION:
        raise SchemaError(f"{name}: schema_version {ver} is not the supported version "
                          f"{schema.SCHEMA_VERSION}; regenerate the file or use a matching release")
    missing = [k for k in schema.REQUIRED_PARAMETERS if k not in prm]
    if missing:
        raise SchemaError(f"{name}: /parameters lacks required attributes {missing}")


def _check_series(obj, spec, where):
    """One series of :func:`validate`: equal ``step``/``time``/``value`` lengths, the schema's units."""
    lens = {k: obj[k].shape[0] for k in ("step", "time", "value") if k in obj}
    if len(lens) != 3 or len(set(lens.values())) != 1:
        raise SchemaError(f"{where}: step/time/value lengths differ: {lens}")
    for k, want in (("value", spec.unit), ("time", "s")):
        got = obj[k].attrs.get("unit")
        if got is None:
            raise SchemaError(f"{where}/{k} has no 'unit' attribute "
                              f"(schema says {want!r})")
        got = got.decode() if isinstance(got, bytes) else str(got)
        if got not in TO_SI:
            raise SchemaError(f"{where}/{k} has unknown unit {got!r}")
        if got != want:
            raise SchemaError(f"{where}/{k} has unit {got!r}, schema says {want!r}")


def _check_state(g, state, where):
    """One named state's contact group of :func:`validate`: a schema state, its columns, their units."""
    try:
        schema.state_path(state)
    except KeyError as e:
        raise SchemaError(f"{where}: {e.args[0]}") from None
    if "step" not in g.attrs:
        raise SchemaError(f"{where} has no 'step' attribute")
    specs = dict(schema.CONTACT_COLUMNS, edges=schema.STATE_EDGES)
    lens = set()
    for col, d in g.items():
        if col not in specs:
            raise SchemaError(f"{where}/{col} is not a contact column of schema v{schema.SCHEMA_VERSION}; "
                              f"allowed: {sorted(specs)}")
        got = decode_attr(d.attrs.get("unit"))
        if got != specs[col].unit:
            raise SchemaError(f"{where}/{col} has unit {got!r}, schema says {specs[col].unit!r}")
        if col != "edges":
            lens.add(d.shape[0])
    if len(lens) > 1:
        raise SchemaError(f"{where}: columns of unequal length {sorted(lens)}")


class Product:
    """A validated, read-only view of one product file.

    Parameters
    ----------
    path : str
        A product (``.h5``), or the ``.part`` of an interrupted run.
    partial : bool, optional
        Accept an unfinished file (default: only if ``path`` ends in ``.part``).

    Examples
    --------
    >>> run = Product("runs/aniso-N2000-s1/triax_P800.h5")       # doctest: +SKIP
    >>> step, time, sigma = run.series("stress")                   # doctest: +SKIP
    """

    def __init__(self, path, partial=None):
        self.path = str(path)
        if not os.path.exists(self.path):
            raise FileNotFoundError(f"no such product: {self.path}")
        try:
            self.f = open_h5(self.path, "r")
        except OSError as e:
            raise SchemaError(f"{self.path}: not a readable HDF5 file ({e})") from None
        try:
            validate(self.f, partial=self.path.endswith(".part") if partial is None else partial)
        except Exception:
            self.f.close()
            raise

    @property
    def parameters(self) -> dict:
        return {k: decode_attr(v) for k, v in self.f[schema.PARAMETERS].attrs.items()}

    @property
    def summary(self) -> dict:
        if schema.SUMMARY not in self.f:
            return {}
        return {k: decode_attr(v) for k, v in self.f[schema.SUMMARY].attrs.items()}

    @property
    def kind(self) -> str:
        return self.parameters["kind"]

    def has(self, name, group="observables") -> bool:
        return schema.series_path(group, name) in self.f

    def series(self, name, group="observables"):
        """Return ``(step, time [s], value [schema unit])`` arrays of a time series."""
        path = schema.series_path(group, name)
        if path not in self.f:
            raise KeyError(f"{self.path} has no series {path}")
        g = self.f[path]
        return g["step"][()], g["time"][()], g["value"][()]

    def particles(self):
        """Return ``(ids, radius [m])``."""
        g = self.f[schema.SPHERES]
        return g["id"][()], g["radius"][()]

    def last_positions(self):
        """Return ``(positions [m] (N, 3), edges [m] (3, 2), periodic (3,))`` of the last snapshot."""
        pos = self.series("position", "particles")[2][-1]
        edges = self.series("edges", "box")[2][-1]
        periodic = self.f[schema.BOX].attrs.get("periodic", np.zeros(3, bool))
        return pos, edges, np.asarray(periodic, dtype=bool)

    def states(self):
        """Names of the states the product stores (positions and contacts), in step order."""
        if schema.CONTACTS not in self.f:
            return []
        g = self.f[schema.CONTACTS]
        names = [k for k, v in g.items() if hasattr(v, "keys")]
        return sorted(names, key=lambda k: int(g[k].attrs["step"]))

    def state(self, name):
        """One named state, read back whole.

        Returns
        -------
        dict
            ``step``, ``time`` [s], ``positions`` (N, 3) [m] (the position frame of its step),
            ``ids`` (N,), ``radius`` (N,) [m], ``edges`` (3, 2) [m], ``periodic`` (3,) bool,
            ``wall_id`` ((3, 2) or None), ``contacts`` (the columns of
            :data:`postprocess.contract.schema.CONTACT_COLUMNS` it has), ``attrs`` (the group's
            attributes: ``mu``, ``sliding_tol``, ``description``, ...).

        Raises
        ------
        KeyError
            No such state, or no position frame at its step.
        """
        path = schema.state_path(name)
        if path not in self.f:
            raise KeyError(f"{self.path} stores no state {name!r}; it has {self.states()}")
        g = self.f[path]
        attrs = {k: decode_attr(v) for k, v in g.attrs.items()}
        steps, _, pos = self.series("position", "particles")
        at = np.flatnonzero(steps == attrs["step"])
        if not len(at):
            raise KeyError(f"{self.path}: state {name!r} at step {attrs['step']} has no position frame "
                           f"(frames at steps {steps.tolist()})")
        ids, radius = self.particles()
        wall = self.f[schema.WALL_ID][()] if schema.WALL_ID in self.f else None
        return {"step": int(attrs["step"]), "time": float(attrs["time"]), "positions": pos[at[0]], "ids": ids,
                "radius": radius, "edges": g["edges"][()], "wall_id": wall,
                "periodic": np.asarray(self.f[schema.BOX].attrs.get("periodic", np.zeros(3, bool)), bool),
                "contacts": {k: g[k][()] for k in g if k != "edges"}, "attrs": attrs}

    def close(self):
        self.f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def decode_attr(v):
    """An HDF5 attribute value as Python: bytes as str, numpy scalars as Python scalars."""
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.generic):
        return v.item()
    return v
