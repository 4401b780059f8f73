"""The named states of a stage's product: positions and contacts, written where a stage names a state.

A stage calls :func:`write_record` where it ends (the settled, compressed and final states)
or names a state it is in (the triaxial test's confined state), with the record it made
there; the state's centres become a frame of ``particles/spheres/position`` and its contacts
the table ``observables/contacts/<state>`` (:mod:`postprocess.contract.schema`, docs/states.md).

A state known only later (the shear record of the largest q/p) is kept with :func:`keep`:
packed into the stage's JSON ``meta``, so a checkpoint carries it over a resume, and written
by :func:`write_kept` at the end, in step order, before the final frame.
"""
from __future__ import annotations

import base64

import numpy as np

from postprocess.contract import contacts
from yade_scripts.scene import observe

#: the stage ``meta`` key of the kept states
KEPT = "kept_states"


def write(writer, state, step, time, pos, faces, table, mu, frame=True, attrs=None):
    """Write one named state and flush.

    Parameters
    ----------
    writer : postprocess.contract.writer.RunWriter
    state : str
        A name of :data:`postprocess.contract.schema.STATES`.
    step : int
        YADE step of the state.
    time : float
        Simulated time [s].
    pos : ndarray (N, 3)
        Sphere centres [m].
    faces : ndarray (3, 2)
        The box [m].
    table : dict
        Its contact table (:func:`postprocess.contract.contacts.contact_table`).
    mu : float
        Interparticle friction coefficient of the sliding column [1].
    frame : bool
        Append ``pos`` as the position frame of ``step`` (False: the product has that frame).
    attrs : dict, optional
        Further attributes of the state (``eps_q``, ``q_over_p``).
    """
    if frame:
        writer.append("position", step, time, pos, group="particles")
    writer.write_state(state, step, time, table, faces, mu, observe.SLIDE_TOL, attrs=attrs)
    writer.flush()


def write_record(writer, O, state, obs, spheres, walls, mu, frame=True, attrs=None):
    """Write the state of the record ``obs`` just made (:func:`yade_scripts.scene.observe.state`
    with contacts) at the scene's current step as ``state``."""
    table = observe.contact_table(obs, spheres, walls, mu)
    write(writer, state, int(O.iter), float(O.time), obs["_pos"], obs["_faces"], table, mu, frame, attrs)


def write_now(writer, O, state, spheres, walls, mu, frame=True, attrs=None):
    """Write the scene as it is now as ``state`` (one pass over the interactions)."""
    pos, faces, table = observe.current_table(O, walls, spheres, mu)
    write(writer, state, int(O.iter), float(O.time), pos, faces, table, mu, frame, attrs)


def table_of_arrays(a, wall_id, mu):
    """The contact table of :func:`yade_scripts.scene.assemble.contact_arrays` output ``a``."""
    pp = {"i": a["pairs"][:, 0], "j": a["pairs"][:, 1], "fn": a["fn"], "fs": a["fs"]}
    wall = {"i": a["wall_sphere"], "axis": a["wall_axis"], "side": a["wall_side"], "fn": a["wall_fn"],
            "fs": a["wall_fs"]}
    return contacts.contact_table(a["sphere_ids"], a["radius"], a["positions"], a["faces"], pp, wall, wall_id, mu,
                                  observe.SLIDE_TOL)


# ------------------------------------------------------------------------------------------
# states known later: kept in the stage's meta (JSON, saved with every checkpoint)
# ------------------------------------------------------------------------------------------
def pack(a):
    """An array as JSON-able text (dtype, shape, base64 of its bytes): exact, ~1.4 bytes per byte."""
    a = np.ascontiguousarray(a)
    return {"dtype": a.dtype.str, "shape": list(a.shape), "data": base64.b64encode(a.tobytes()).decode()}


def unpack(d):
    """The array :func:`pack` made."""
    return np.frombuffer(base64.b64decode(d["data"]), dtype=np.dtype(d["dtype"])).reshape(d["shape"]).copy()


def keep(meta, state, O, obs, spheres, walls, mu, attrs=None):
    """Keep the record ``obs`` (made at the current step) as ``state`` in ``meta``, replacing
    an earlier one; :func:`write_kept` writes it."""
    table = observe.contact_table(obs, spheres, walls, mu)
    meta.setdefault(KEPT, {})[state] = {
        "step": int(O.iter), "time": float(O.time), "mu": float(mu), "attrs": dict(attrs or {}),
        "pos": pack(obs["_pos"]), "faces": pack(obs["_faces"]), "table": {k: pack(v) for k, v in table.items()}}


def write_kept(writer, meta):
    """Write the states :func:`keep` kept, in step order (a state at the step of a frame the product
    has shares it), and forget them; return their names."""
    kept = meta.get(KEPT, {})
    got = writer.series("position", "particles")
    frames = set() if got is None else {int(s) for s in got[0]}
    names = sorted(kept, key=lambda k: kept[k]["step"])
    for name in names:
        d = kept[name]
        write(writer, name, d["step"], d["time"], unpack(d["pos"]), unpack(d["faces"]),
              {k: unpack(v) for k, v in d["table"].items()}, d["mu"], frame=d["step"] not in frames,
              attrs=d["attrs"])
        frames.add(d["step"])
    meta[KEPT] = {}
    return names
