"""The writer of the project's HDF5 products: :class:`RunWriter`, built so that a crash cannot defeat it.

Each time series is a chunked, resizable ``{step, time, value}`` triple that grows along
its first axis and is flushed at every :meth:`RunWriter.flush`; the file is written under
``<path>.part`` and renamed to ``<path>`` only by :meth:`RunWriter.finish`, so a product at
its final name is always whole, and a ``.part`` left by a crash is still readable up to its
last flush (and can be reopened to resume).

``/h5md`` carries ``complete = False`` until :meth:`RunWriter.finish` sets it, so a file that
was not finished is refused as a whole product by :func:`postprocess.contract.h5md.validate`
even under another name. A write or flush that fails (a full disk: ENOSPC, or any other
``OSError``) raises one :class:`WriteError` naming the file, the reason and the free space;
the writer then stops touching the file and moves it to ``<path>.part.failed``, which no
resume and no reader takes for a product. A writer that finds its file locked by another
process says which process holds it (:class:`~postprocess.contract.h5md.FileBusyError`).

The reading side — opening a file without blocking its writer, the schema check, the
read-only :class:`~postprocess.contract.h5md.Product` — is :mod:`postprocess.contract.h5md`.
"""
from __future__ import annotations

import datetime as _dt
import errno as _errno
import functools
import json
import os
import re
import subprocess
import sys

import h5py
import numpy as np

from postprocess.contract import schema
from postprocess.contract.atomic import DiskSpaceError, free_bytes
from postprocess.contract.contacts import COMPRESSION
from postprocess.contract.h5md import FileBusyError, SchemaError, decode_attr, open_h5, validate


class WriteError(OSError):
    """Writing a product failed (full disk, I/O error); one message for the whole failure."""


class NotResumable(SchemaError):
    """The ``.part`` to resume is unreadable or broken; it was moved to ``<path>.part.broken``."""


def _append_row(ds, i, x, shape):
    """``ds[i] = x`` after growing the chunked dataset ``ds`` to ``i + 1`` rows of ``shape``.

    h5py's low-level calls (extent, hyperslab, write): the same bytes as ``ds.resize`` and
    ``ds[i] = x`` at a third of their cost (those build a selection per call; a triaxial
    record makes 57 of them). ``x`` has the dataset's dtype.
    """
    row = (1,) + shape
    ds.id.set_extent((i + 1,) + shape)
    fs = ds.id.get_space()
    fs.select_hyperslab((i,) + (0,) * len(shape), row)
    ds.id.write(h5py.h5s.create_simple(row), fs, np.ascontiguousarray(x).reshape(row))


#: bytes kept free beyond the unflushed data: HDF5 must never meet a full disk itself
#: (after a failed flush its metadata cache is corrupt, it cannot close the file, and the
#: process dies in a segmentation fault at exit), so the writer stops first
RESERVE_BYTES = 1 << 20
#: unflushed bytes between two free-space checks (one statvfs per this much data)
CHECK_EVERY_BYTES = 64 << 10


def _guarded(what):
    """Turn an ``OSError`` of a :class:`RunWriter` method into one :class:`WriteError`."""
    def deco(method):
        @functools.wraps(method)
        def wrapper(self, *a, **kw):
            if self.failed:  # the file is closed and moved aside: the same error, no h5py call
                raise WriteError(self.failed_errno, self.failed)
            try:
                return method(self, *a, **kw)
            except (WriteError, FileBusyError):
                raise
            except (OSError, RuntimeError) as e:  # h5py raises RuntimeError for some failed writes
                self._fail(what, e)
        return wrapper
    return deco


def git_commit(default: str = "unknown") -> str:
    """Commit of the checkout this code runs from (with ``-dirty``), for provenance."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        rev = subprocess.run(["git", "-C", here, "describe", "--always", "--dirty", "--abbrev=12"],
                             capture_output=True, text=True, timeout=5)
        return rev.stdout.strip() or default
    except (OSError, subprocess.SubprocessError):
        return default


def _attr_value(v):
    """Make a parameter value storable as an HDF5 attribute."""
    if v is None:
        return "None"
    if isinstance(v, (bool, np.bool_)):
        return np.bool_(v)
    if isinstance(v, (int, float, str, np.integer, np.floating)):
        return v
    if isinstance(v, (list, tuple, np.ndarray)):
        arr = np.asarray(v)
        if arr.dtype.kind in "iufb":
            return arr
    return json.dumps(v)


def _resolve_shape(shape, n):
    """A schema shape with its ``"N"`` entries replaced by the particle count ``n``."""
    return tuple(n if s == "N" else s for s in shape)


def _error_code(err):
    """The errno of a failed write: the exception's own, else the one h5py's RuntimeError names in its text."""
    code = getattr(err, "errno", None)
    if not code:  # h5py's RuntimeError carries the errno in its text
        m = re.search(r"errno = (\d+)", str(err))
        code = int(m.group(1)) if m else None
    return code


class RunWriter:
    """Write one product (packing, settle, compress or triaxial stage).

    Parameters
    ----------
    path : str
        Final path of the product; data go to ``path + '.part'`` until :meth:`finish`.
    kind : str
        One of :data:`postprocess.contract.schema.KINDS`.
    parameters : dict
        Run parameters in SI (stored as ``/parameters`` attributes).
    creator : str
        Program that writes the file.
    resume : bool
        Reopen an existing ``.part`` (after a crash) instead of starting anew.
    n_particles : int, optional
        Particle count of the ``(N, ...)`` series (else set by :meth:`write_particles`).

    Raises
    ------
    WriteError
        The file cannot be created or written (a full disk); it is moved to ``.part.failed``.
    NotResumable
        ``resume`` and the ``.part`` is unreadable or broken (moved to ``.part.broken``).
    FileBusyError
        Another process holds the file's HDF5 lock.
    """

    def __init__(self, path, kind, parameters=None, creator="granular-lab", resume=False,
                 n_particles=None):
        if kind not in schema.KINDS:
            raise ValueError(f"kind={kind!r} not allowed; allowed: {schema.KINDS}")
        self.path = str(path)
        self.part = self.path + ".part"
        self.n = n_particles
        self._handles = {}
        self.failed, self.failed_errno = None, None
        self._pending, self._checked = 0, 0
        self._chunks = {}  # series -> chunk geometry: writing a chunk's first row allocates it
        self.f = None
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        if resume and os.path.exists(self.part):
            self._reopen()
            if self.n is None and schema.SPHERES in self.f and "radius" in self.f[schema.SPHERES]:
                self.n = len(self.f[schema.SPHERES]["radius"])   # an (N, ...) series may begin after the resume
            try:
                self.f[schema.H5MD].attrs["complete"] = False
            except OSError as e:
                self._fail("reopening to resume", e)
            return
        try:
            self._create(kind, parameters, creator)
        except OSError as e:
            if isinstance(e, (WriteError, FileBusyError)):
                raise
            self._fail("creating the file", e)

    def _create(self, kind, parameters, creator):
        """Create the ``.part`` with its ``/h5md`` and ``/parameters`` (provenance) groups."""
        # default libver: "latest" marks open files inconsistent, so a crashed .part would need h5clear
        self.f = open_h5(self.part, "w")
        h = self.f.create_group(schema.H5MD)
        h.attrs["complete"] = False
        h.attrs["version"] = np.array(schema.H5MD_VERSION)
        h.attrs["creator"] = creator
        h.attrs["creator_version"] = git_commit()
        prm = self.f.create_group(schema.PARAMETERS)
        prm.attrs["schema_version"] = schema.SCHEMA_VERSION
        prm.attrs["kind"] = kind
        prm.attrs["git_commit"] = git_commit()
        prm.attrs["command"] = " ".join(sys.argv)
        prm.attrs["date"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        for k, v in (parameters or {}).items():
            prm.attrs[k] = _attr_value(v)
        self.f.flush()

    @staticmethod
    def _check(f):
        """Refuse to resume a file of another schema version."""
        v = f[schema.PARAMETERS].attrs.get("schema_version")
        if v != schema.SCHEMA_VERSION:
            raise SchemaError(f"cannot resume {f.filename}: schema_version {v} != {schema.SCHEMA_VERSION}")

    def _reopen(self):
        """Open the ``.part`` to resume; a broken one is moved aside (:class:`NotResumable`)."""
        try:
            self.f = open_h5(self.part, "a")
        except FileBusyError:
            raise
        except OSError as e:
            self._not_resumable(f"not a readable HDF5 file ({str(e).splitlines()[0]})")
        try:
            self._check(self.f)
            validate(self.f, partial=True)
            self.f.visititems(lambda name, obj: None)  # every object reachable (truncate walks them)
        except (SchemaError, OSError, KeyError, RuntimeError, ValueError) as e:
            self._not_resumable(str(e).splitlines()[0] if str(e) else type(e).__name__)

    def _not_resumable(self, why):
        """Close and move the ``.part`` aside to ``.part.broken``; raise :class:`NotResumable`."""
        if self.f is not None:
            try:
                self.f.close()
            except Exception:  # noqa: BLE001 - a broken file may fail to close cleanly
                pass
            self.f = None
        aside = self.part + ".broken"
        os.replace(self.part, aside)
        raise NotResumable(f"cannot resume from {self.part}: {why}; moved it to {aside}. "
                           f"Rerun: the stage starts afresh")

    def _fail(self, what, err):
        """Stop writing after an I/O error: one :class:`WriteError`, the file moved aside.

        Parameters
        ----------
        what : str
            What the writer was doing (``"appending a record"``), for the message.
        err : OSError or RuntimeError
            The error (h5py raises RuntimeError for some failed writes).

        Raises
        ------
        WriteError
            Always: naming the file, the reason and the free space.
        """
        code = _error_code(err)
        reason = os.strerror(code) if code else (str(err).splitlines() or [type(err).__name__])[0]
        # stopped by _ensure_space: HDF5 met no error, the file can be closed whole
        early = bool(getattr(err, "strerror", None)) and str(err.strerror).startswith("stopped before")
        try:
            free = err.strerror if early else f"{free_bytes(self.part)} bytes free on its file system"
        except OSError:
            free = "free space unknown"
        failed = self.part + ".failed"
        self.failed = (f"{self.part}: {what} failed: {reason} ({free}); the partial file is kept as "
                       f"{failed} and is neither a product nor resumable; free space (or send the "
                       f"outputs elsewhere, RUNS=...) and rerun")
        if self.f is not None:
            self._abandon(early)
        self._handles.clear()
        try:
            if os.path.exists(self.part):
                os.replace(self.part, failed)
        except OSError:
            pass
        self.failed_errno = code or _errno.EIO
        raise WriteError(self.failed_errno, self.failed) from None

    def _abandon(self, early):
        """Mark the open file ``write_failed`` and close it without HDF5 retrying a full disk.

        ``early``: stopped by :meth:`_ensure_space` before HDF5 met an error (the file closes whole).
        """
        try:
            self.f[schema.H5MD].attrs["write_failed"] = self.failed
        except Exception:  # noqa: BLE001 - the disk that failed may refuse this too
            pass
        # HDF5 keeps the unwritable cache and retries at every close, then at exit, where a
        # full disk ends in a segmentation fault: point the file's descriptor at /dev/null
        # so the library can close it; what reached the disk stays as it is
        try:
            if not early:
                fd = self.f.id.get_vfd_handle()
                nul = os.open(os.devnull, os.O_RDWR)
                os.dup2(nul, fd)
                os.close(nul)
        except Exception:  # noqa: BLE001 - not the sec2 driver: close as it can
            pass
        try:
            self.f.close()
        except Exception:  # noqa: BLE001 - flushing to a full disk fails again
            pass
        self.f = None

    # -- static data -------------------------------------------------------------------------
    @_guarded("writing the particles")
    def write_particles(self, ids, radius):
        """Write the fixed particle datasets (ids and radii [m])."""
        g = self.f.require_group(schema.SPHERES)
        self.n = len(radius)
        for name, data in (("id", np.asarray(ids, dtype=np.int64)),
                           ("radius", np.asarray(radius, dtype=float))):
            if name in g:
                del g[name]
            d = g.create_dataset(name, data=data)
            d.attrs["unit"] = schema.PARTICLE_STATIC[name][0]

    @_guarded("writing the box")
    def set_box(self, periodic=(False, False, False)):
        """Write the box group: three dimensions, ``periodic`` (3 bools) the periodic axes."""
        g = self.f.require_group(schema.BOX)
        g.attrs["dimension"] = 3
        g.attrs["periodic"] = np.array(periodic, dtype=bool)

    @_guarded("writing the summary")
    def summary(self, **kw):
        """Store scalar results as ``/summary`` attributes (SI, unit in the key)."""
        g = self.f.require_group(schema.SUMMARY)
        for k, v in kw.items():
            g.attrs[k] = _attr_value(v)

    # -- time series -------------------------------------------------------------------------
    def _series(self, group, name):
        """The group of series ``name``, created (chunked, resizable, units set) on first use."""
        spec = schema.series_spec(group, name)
        path = schema.series_path(group, name)
        if path in self.f:
            return self.f[path]
        if "N" in spec.shape and self.n is None:
            raise ValueError(f"series {name!r} needs the particle count: call write_particles first")
        shape = _resolve_shape(spec.shape, self.n)
        g = self.f.create_group(path)
        g.create_dataset("step", shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(256,))
        t = g.create_dataset("time", shape=(0,), maxshape=(None,), dtype=float, chunks=(256,))
        t.attrs["unit"] = "s"
        if "N" in spec.shape:   # a frame per chunk, compressed: a state's frame is ~50 kB at N = 2000
            rows, filters = 1, COMPRESSION
        else:
            rows, filters = max(1, min(256, 2 ** 20 // (8 * max(1, int(np.prod(shape)))))), {}
        v = g.create_dataset("value", shape=(0,) + shape, maxshape=(None,) + shape, dtype=float,
                             chunks=(rows,) + shape, **filters)
        v.attrs["unit"] = spec.unit
        return g

    @_guarded("appending a record")
    def append(self, name, step, time, value, group="observables"):
        """Append one record to a time series (created on first use).

        The three dataset handles of a series and the record's shape are cached: the h5py
        group lookups were a quarter of a record's cost (~12 ms of ~45 ms for 19 series on a
        2000-sphere scene); the rows are written by h5py's low-level calls (:func:`_append_row`).
        """
        key = (group, name)
        h = self._handles.get(key)
        if h is None:
            g = self._series(group, name)
            h = self._handles[key] = (g["step"], g["time"], g["value"], g["value"].shape[1:])
        s, t, v, shape = h
        value = np.asarray(value, dtype=float)
        if value.shape != shape:
            raise ValueError(f"{name}: record shape {value.shape} != schema {shape}")
        i = s.shape[0]
        geo = self._chunks.get(key)
        if geo is None:  # (rows, bytes) of each dataset's chunk, read once (h5py reads them per call)
            geo = self._chunks[key] = [(ds.chunks[0], int(np.prod(ds.chunks)) * ds.dtype.itemsize)
                                       for ds in (s, t, v)]
        self._ensure_space(sum(b for rows, b in geo if i % rows == 0))
        _append_row(s, i, np.array(step, dtype=np.int64), ())
        _append_row(t, i, np.array(time, dtype=float), ())
        _append_row(v, i, value, shape)

    def append_many(self, step, time, values: dict, group="observables"):
        """Append one record to each of several series sharing ``step`` and ``time``."""
        for k, v in values.items():
            self.append(k, step, time, v, group=group)

    @_guarded("writing the walls' ids")
    def write_wall_ids(self, wall_id):
        """Store the YADE body ids of the six walls, ``(3, 2)`` [axis, side] (the contact tables' wall ids)."""
        if schema.WALL_ID in self.f:
            del self.f[schema.WALL_ID]
        self.f.require_group(schema.CONTACTS).create_dataset("wall_id", data=np.asarray(wall_id, np.int64).reshape(3, 2))
        self.f[schema.WALL_ID].attrs["unit"] = "1"

    @_guarded("writing a state")
    def write_state(self, state, step, time, table, edges, mu, sliding_tol, description=None, attrs=None):
        """Store the contact table of the named state ``state`` (its positions are a frame of
        ``particles/spheres/position``: :meth:`append` them at the same ``step``).

        Parameters
        ----------
        state : str
            A name of :data:`postprocess.contract.schema.STATES`.
        step : int
            YADE step of the state.
        time : float
            Its simulated time [s].
        table : dict
            Columns of :data:`postprocess.contract.schema.CONTACT_COLUMNS` of equal length
            (:func:`postprocess.contract.contacts.contact_table`).
        edges : ndarray (3, 2)
            The box at the state [m].
        mu, sliding_tol : float
            Friction coefficient and relative tolerance of the sliding column [1].
        description : str, optional
            What the state is (default the schema's).
        attrs : dict, optional
            Further attributes (``eps_q``, ``q_over_p``: dimensionless, as the summary's keys).

        A state written before (a resumed run that passed it again) is replaced.
        """
        path = schema.state_path(state)
        unknown = sorted(set(table) - set(schema.CONTACT_COLUMNS))
        if unknown:
            raise KeyError(f"{unknown} are not contact columns of schema v{schema.SCHEMA_VERSION}; allowed: "
                           f"{sorted(schema.CONTACT_COLUMNS)}")
        n = {len(v) for v in table.values()}
        if len(n) != 1:
            raise ValueError(f"state {state!r}: columns of unequal length {n}")
        if path in self.f:
            del self.f[path]
        g = self.f.require_group(path)
        m = n.pop()
        for name, data in table.items():
            spec = schema.CONTACT_COLUMNS[name]
            arr = np.asarray(data, dtype=spec.dtype).reshape((m,) + spec.shape)
            self._ensure_space(arr.nbytes)
            chunks = (min(m, 1 << 16),) + spec.shape if m else None     # one chunk up to 65 536 contacts
            d = g.create_dataset(name, data=arr, chunks=chunks, **(COMPRESSION if m else {}))
            d.attrs["unit"] = spec.unit
        e = g.create_dataset("edges", data=np.asarray(edges, float).reshape(3, 2))
        e.attrs["unit"] = schema.STATE_EDGES.unit
        kinds = [s[state] for s in schema.STATES.values() if state in s]
        g.attrs.update(step=int(step), time=float(time), mu=float(mu), sliding_tol=float(sliding_tol),
                       description=description or kinds[0])
        for k, v in (attrs or {}).items():
            g.attrs[k] = _attr_value(v)

    @_guarded("truncating for a resume")
    def truncate(self, last_step):
        """Drop every record and named state with ``step > last_step`` (resume from a checkpoint)."""
        self._handles.clear()
        if schema.CONTACTS in self.f:
            for name in [k for k, g in self.f[schema.CONTACTS].items()
                         if hasattr(g, "keys") and int(g.attrs.get("step", -1)) > last_step]:
                del self.f[schema.CONTACTS][name]
        def visit(name, obj):
            if hasattr(obj, "keys") and {"step", "time", "value"} <= set(obj.keys()):
                keep = int(np.count_nonzero(obj["step"][()] <= last_step))
                for key in ("step", "time", "value"):
                    obj[key].resize(keep, axis=0)
        self.f.visititems(visit)

    @property
    def parameters(self) -> dict:
        """The ``/parameters`` written so far, decoded (as :attr:`postprocess.contract.h5md.Product.parameters`)."""
        return {k: decode_attr(v) for k, v in self.f[schema.PARAMETERS].attrs.items()}

    def series(self, name, group="observables"):
        """``(step, value [schema unit])`` recorded so far of a series, or None if it has none."""
        path = schema.series_path(group, name)
        if path not in self.f:
            return None
        return self.f[path]["step"][()], self.f[path]["value"][()]

    def last_step(self, name="mean_pressure"):
        """The last step recorded in the observable ``name``, or None if it has no record."""
        path = schema.series_path("observables", name)
        if path not in self.f or self.f[path]["step"].shape[0] == 0:
            return None
        return int(self.f[path]["step"][-1])

    @_guarded("flushing")
    def flush(self):
        """Write every record so far to disk (a crash keeps them); checks the free space first."""
        self._ensure_space(0, force=True)
        self.f.flush()
        self._pending = self._checked = 0

    def _ensure_space(self, nbytes, force=False):
        """Raise :class:`~postprocess.contract.atomic.DiskSpaceError` before the disk is too full to flush.

        Keeps the bytes the records since the last flush occupy on disk (whole chunks:
        HDF5 allocates a chunk when its first row is written) plus :data:`RESERVE_BYTES`
        free, so the file can still be closed whole after the error.
        """
        self._pending += nbytes
        if not force and self._pending - self._checked < CHECK_EVERY_BYTES:
            return
        self._checked = self._pending
        free = free_bytes(self.part)
        need = self._pending + RESERVE_BYTES
        if free < need:
            raise DiskSpaceError(_errno.ENOSPC, f"stopped before the disk is full: {free} bytes free, "
                                                f"{need} needed to flush and close the file")

    @_guarded("closing")
    def close(self):
        """Close the file (still a ``.part``: :meth:`finish` makes the product)."""
        if self.f:
            f, self.f = self.f, None
            self._handles.clear()
            f.close()

    @_guarded("finishing")
    def finish(self):
        """Mark the file complete, close it and rename ``.part`` to the final name: the product is
        whole (an earlier run's ``.part.failed`` is removed)."""
        if self.f is None:  # closed already (close() then finish()): reopen to mark it
            self.f = open_h5(self.part, "a")
        self.f[schema.H5MD].attrs["complete"] = True
        self.f.flush()
        self.close()
        os.replace(self.part, self.path)
        if os.path.exists(self.part + ".failed"):   # an earlier run's leftover (a full disk): the product is whole now
            os.remove(self.part + ".failed")
        return self.path

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
