"""The contact table of a named state, from contact arrays (pure numpy, no YADE).

A product's named state (:data:`postprocess.contract.schema.STATES`) stores the spheres'
centres and one row per contact: the body ids, the normal and tangential force, the overlap
and whether the contact slides (:data:`postprocess.contract.schema.CONTACT_COLUMNS`). The
recorders hand their contact arrays here (:func:`contact_table`) and the writer stores the
result (:meth:`postprocess.contract.writer.RunWriter.write_state`); ``postprocess.state``
reads it back and measures the state from it alone.

The arrays are the recorders' (``yade_scripts.scene.observe.extract``): particle contacts
``pp`` with sphere rows ``i``, ``j``, YADE's ``fn``, ``fs`` (force on ``j``) and, in a periodic
cell, ``shift``; wall contacts ``wall`` with the sphere row ``i``, the wall's ``axis`` and
``side`` and the force on the sphere.
"""
from __future__ import annotations

import numpy as np

#: HDF5 storage filter of the contact columns and the position frames: gzip (readable by any
#: HDF5 tool, unlike lzf) on byte-shuffled data; measured in docs/states.md
COMPRESSION = {"compression": "gzip", "compression_opts": 4, "shuffle": True}


def sliding_flags(fn, fs, mu, tol):
    """1 where a contact slides, |F_t| ≥ (1 − tol) μ |F_n| with |F_n| > 0, else 0.

    Parameters
    ----------
    fn, fs : ndarray (M, 3)
        Normal and tangential contact forces [N].
    mu : float
        Friction coefficient [1].
    tol : float
        Relative tolerance of the test [1].

    Returns
    -------
    ndarray (M,) uint8
    """
    fnm = np.linalg.norm(np.asarray(fn, float).reshape(-1, 3), axis=1)
    fsm = np.linalg.norm(np.asarray(fs, float).reshape(-1, 3), axis=1)
    return ((fnm > 0) & (fsm >= (1.0 - tol) * mu * fnm)).astype(np.uint8)


def contact_table(sphere_ids, radius, pos, faces, pp, wall, wall_id, mu, tol):
    """The contact table of one state: particle contacts first (in the order given), then wall contacts.

    Parameters
    ----------
    sphere_ids : ndarray (N,) int
        YADE body id of each sphere row.
    radius : ndarray (N,)
        Radii [m].
    pos : ndarray (N, 3)
        Sphere centres [m].
    faces : ndarray (3, 2)
        Inner faces (lo, hi) of the walls per axis [m] (the cell's edges in a periodic cell).
    pp : dict
        Particle contacts: ``i``, ``j`` (sphere rows), ``fn``, ``fs`` (M, 3) [N], force on ``j``;
        optional ``shift`` (M, 3) [m] (periodic cell).
    wall : dict
        Wall contacts: ``i`` (sphere row), ``axis``, ``side`` (0 = lo), ``fn``, ``fs`` (K, 3) [N],
        force on the sphere.
    wall_id : ndarray (3, 2) int or None
        YADE body id of the wall at ``[axis, side]`` (None: no walls, then ``wall`` is empty).
    mu : float
        Interparticle friction coefficient [1].
    tol : float
        Relative tolerance of the sliding test [1].

    Returns
    -------
    dict
        The columns of :data:`postprocess.contract.schema.CONTACT_COLUMNS` (``shift`` only if
        ``pp`` has one), M + K rows.
    """
    ids = np.asarray(sphere_ids, np.int64)
    r = np.asarray(radius, float)
    pos = np.asarray(pos, float)
    i, j = np.asarray(pp["i"], int), np.asarray(pp["j"], int)
    branch = pos[j] - pos[i]
    if "shift" in pp:
        branch = branch + np.asarray(pp["shift"], float).reshape(-1, 3)
    ov_pp = r[i] + r[j] - np.sqrt(np.einsum("ij,ij->i", branch, branch))
    wi, wax, wside = (np.asarray(wall[k], int) for k in ("i", "axis", "side"))
    if len(wi) and wall_id is None:
        raise ValueError("wall contacts given without the walls' ids")
    face = np.asarray(faces, float)[wax, wside]
    ov_w = r[wi] - np.abs(face - pos[wi, wax])
    wid = np.asarray(wall_id, np.int64)[wax, wside] if len(wi) else np.zeros(0, np.int64)
    fn = np.vstack([np.asarray(pp["fn"], float).reshape(-1, 3), np.asarray(wall["fn"], float).reshape(-1, 3)])
    fs = np.vstack([np.asarray(pp["fs"], float).reshape(-1, 3), np.asarray(wall["fs"], float).reshape(-1, 3)])
    out = {"id": np.concatenate([np.stack([ids[i], ids[j]], axis=1).reshape(-1, 2),
                                 np.stack([wid, ids[wi]], axis=1).reshape(-1, 2)]).astype(np.int64),
           "force_normal": fn, "force_tangential": fs, "overlap": np.concatenate([ov_pp, ov_w]),
           "sliding": sliding_flags(fn, fs, mu, tol)}
    if "shift" in pp:
        out["shift"] = np.vstack([np.asarray(pp["shift"], float).reshape(-1, 3), np.zeros((len(wi), 3))])
    return out


def table_arrays(table, sphere_ids):
    """Split a stored contact table into particle and wall contacts, as sphere rows.

    Parameters
    ----------
    table : dict
        Columns of :data:`postprocess.contract.schema.CONTACT_COLUMNS` (``id`` at least).
    sphere_ids : ndarray (N,) int
        The product's ``particles/spheres/id``.

    Returns
    -------
    is_pp : ndarray (M,) bool
        Rows that are particle contacts (both ids spheres).
    rows : ndarray (M, 2) int
        Sphere rows of the two ids (−1 for a body that is not a sphere: a wall).
    """
    ids = np.asarray(sphere_ids, np.int64)
    pair = np.asarray(table["id"], np.int64).reshape(-1, 2)
    lookup = np.full(int(max(ids.max(initial=0), pair.max(initial=0))) + 1, -1, int)
    lookup[ids] = np.arange(len(ids))
    rows = lookup[pair]
    return (rows[:, 0] >= 0) & (rows[:, 1] >= 0), rows
