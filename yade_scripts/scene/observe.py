"""What the compression and triaxial stages record: walls, contact arrays, observables.

Two layers:

* :func:`observables` — **pure numpy**: arrays in (sphere centres and radii, wall faces
  and forces, contact arrays), the schema's observables out. Tested without YADE.
* :class:`Spheres`, :func:`extract`, :func:`state` — the YADE side: index the spheres,
  pull the contact forces out of ``O.interactions`` in one Python pass (the only
  per-contact Python loop of a record; its cost is what ``benchmarks/bench_triaxial.py``
  measures), and put a record together from the boundary's measurements
  (:class:`yade_scripts.scene.boundary.Walls`).

Contacts with walls (docs/triaxial.md, "Contact stress, its partition, and wall contacts"):

* excluded from the fabric, the coordination and the sliding fraction (particle
  contacts only);
* **included** in the Love–Weber sum as the boundary term, with the branch vector from
  the sphere centre to the contact point. With that term the contact stress equals the
  wall stress in static equilibrium (``postprocess.contract.partition``); the walls are
  frictionless, so their contacts add to ``stress_normal`` only.
"""
from __future__ import annotations

import numpy as np

from postprocess.contract import conventions as C
from postprocess.contract import contacts, measures
from postprocess.contract.partition import partition
from yade_scripts.core.yadeenv import import_yade

#: |F_t| ≥ (1 − SLIDE_TOL) μ F_n counts as sliding (schema: sliding_fraction)
SLIDE_TOL = 1e-6
AXES = "xyz"


# ------------------------------------------------------------------------------------------
# pure part
# ------------------------------------------------------------------------------------------
def wall_stress(faces, wall_forces):
    """Cauchy stress from the wall forces [Pa], tension-positive (as TriaxialStressController).

    Parameters
    ----------
    faces : ndarray (3, 2)
        Inner-face positions (lo, hi) of the walls per axis [m].
    wall_forces : ndarray (3, 2, 3)
        Force the particles exert on each wall [N], indexed ``[axis, side]``.

    Returns
    -------
    ndarray (3, 3)
        ``σ_ij`` = mean over the two walls normal to ``j`` of (force on the particles)_i / area;
        diagonal = −(outward push)/area, negative in compression. Off-diagonal terms carry
        wall friction (zero for frictionless walls).
    """
    faces = np.asarray(faces, float)
    F = np.asarray(wall_forces, float)
    L = faces[:, 1] - faces[:, 0]
    area = np.array([L[1] * L[2], L[0] * L[2], L[0] * L[1]])
    # the lo wall's outward normal is −e_j: traction on the packing = −F_lo (reaction);
    # σ·n = t  ⇒  σ_ij = (F_lo)_i / A_j  on the lo face, −(F_hi)_i / A_j on the hi face
    return np.ascontiguousarray((0.5 * (F[:, 0] - F[:, 1]) / area[:, None]).T)


def observables(pos, radius, faces, wall_forces, pp, wall, mu, L0=None):
    """The schema observables of one state, computed from arrays (no YADE).

    Parameters
    ----------
    pos : ndarray (N, 3)
        Sphere centres [m].
    radius : ndarray (N,)
        Radii [m].
    faces : ndarray (3, 2)
        Wall inner faces [m].
    wall_forces : ndarray (3, 2, 3) or None
        Forces on the walls [N]; None for a periodic cell (the stress is then the contact
        stress, ``pp`` carries the image shifts, and φ_bulk is φ: no wall layer).
    pp : dict
        Particle–particle contacts: ``i``, ``j`` (indices into ``pos``), ``fn``, ``fs``
        (YADE's ``phys.normalForce`` / ``shearForce``: force on ``j``, (M, 3) [N]);
        in a periodic cell also ``shift`` (M, 3) [m], added to ``pos[j] − pos[i]``.
    wall : dict
        Particle–wall contacts: ``i`` (sphere index), ``axis``, ``side`` (0 = lo, 1 = hi),
        ``fn``, ``fs`` (force on the sphere, (K, 3) [N]).
    mu : float
        Interparticle friction coefficient (for the sliding fraction).
    L0 : ndarray (3,), optional
        Box edges at the start of the stage [m], for the strain.

    Returns
    -------
    dict
        Observable name -> value, as in :data:`postprocess.contract.schema.OBSERVABLES` (all but
        ``unbalanced_force``, ``kinetic_energy``, ``inertial_number``, ``dt``, which need
        the simulation).
    """
    pos = np.asarray(pos, float)
    radius = np.asarray(radius, float)
    faces = np.asarray(faces, float)
    L = faces[:, 1] - faces[:, 0]
    V = float(np.prod(L))
    out = {"box_size": L}
    periodic = wall_forces is None
    if not periodic:
        sig_w = wall_stress(faces, wall_forces)
        out["stress"] = sig_w
        out["mean_pressure"] = float(C.mean_pressure(sig_w))
    if L0 is not None:
        out["strain"] = np.log(L / np.asarray(L0, float))
    out["solid_fraction"] = float(4.0 / 3.0 * np.pi * np.sum(radius ** 3) / V)
    # away from the wall layer: the φ comparable to the paper's 0.64 (docs/compress.md)
    out["solid_fraction_bulk"] = (out["solid_fraction"] if periodic   # no wall layer in a cell
                                  else measures.bulk_solid_fraction(pos, radius, faces))
    branch = particle_branches(pos, pp)
    sig, sn, st = contact_stress(pp, wall, branch, wall_branches(pos, radius, faces, wall), V)
    out["stress_contact"], out["stress_normal"], out["stress_tangential"] = sig, sn, st
    if periodic:   # no walls: the stress is the contact stress
        out["stress"] = sig
        out["mean_pressure"] = float(C.mean_pressure(sig))
    out.update(contact_network(pp, branch, len(pos), mu))
    return out


def particle_branches(pos, pp):
    """Branch vectors i → j of the particle contacts ``pp`` (M, 3) [m]; in a periodic cell
    to j's image across the cell (``pp["shift"]``, hSize · cellDist)."""
    i, j = np.asarray(pp["i"], int), np.asarray(pp["j"], int)
    branch = pos[j] - pos[i]
    if "shift" in pp:
        branch = branch + np.asarray(pp["shift"], float).reshape(-1, 3)
    return branch


def wall_branches(pos, radius, faces, wall):
    """Branch vectors of the wall contacts ``wall`` (K, 3) [m]: from the sphere centre to the
    contact point, the middle of the overlap, towards the wall."""
    wi = np.asarray(wall["i"], int)
    wax = np.asarray(wall["axis"], int)
    wside = np.asarray(wall["side"], int)
    b_w = np.zeros((len(wi), 3))
    if len(wi):
        face = faces[wax, wside]
        h = np.abs(face - pos[wi, wax])                 # centre-to-face distance = r − δ
        delta = radius[wi] - h
        b_w[np.arange(len(wi)), wax] = np.where(wside == 1, 1.0, -1.0) * (h + 0.5 * delta)
    return b_w


def contact_stress(pp, wall, branch, b_w, V):
    """Love–Weber stress of the particle and wall contacts in the volume ``V`` and its normal
    and tangential parts (:func:`postprocess.contract.partition.partition`).

    The force on sphere i of a particle contact is −(fn + fs) (YADE's force on j), with the
    branch ``branch`` i → j; of a wall contact +(fn + fs) (YADE id1 = wall), with the branch
    ``b_w`` centre → contact point.
    """
    fn_a = np.vstack([-np.asarray(pp["fn"], float).reshape(-1, 3), np.asarray(wall["fn"], float).reshape(-1, 3)])
    fs_a = np.vstack([-np.asarray(pp["fs"], float).reshape(-1, 3), np.asarray(wall["fs"], float).reshape(-1, 3)])
    return partition(fn_a, fs_a, np.vstack([branch, b_w]), V)


def contact_network(pp, branch, n, mu):
    """The particle contacts' network of ``n`` spheres: coordination (all, non-rattlers),
    fabric tensor and its ε, and the fraction of loaded contacts sliding at friction ``mu``."""
    i, j = np.asarray(pp["i"], int), np.asarray(pp["j"], int)
    pairs = np.stack([i, j], axis=1)
    out = {"coordination": measures.coordination(pairs, n),
           "coordination_nonrattler": measures.coordination(pairs, n, remove_rattlers=True, min_contacts=2)}
    A = measures.fabric_tensor(branch) if len(branch) else np.eye(3) / 3.0
    out["fabric"] = A
    out["fabric_eps"] = float(measures.fabric_eps(A))
    fnm = np.linalg.norm(np.asarray(pp["fn"], float).reshape(-1, 3), axis=1)
    fsm = np.linalg.norm(np.asarray(pp["fs"], float).reshape(-1, 3), axis=1)
    loaded = fnm > 0
    out["sliding_fraction"] = (float(np.mean(fsm[loaded] >= (1.0 - SLIDE_TOL) * mu * fnm[loaded]))
                               if loaded.any() else 0.0)
    return out


# ------------------------------------------------------------------------------------------
# YADE part
# ------------------------------------------------------------------------------------------
class Spheres:
    """Index map of the spheres: body id -> row of the position array."""

    def __init__(self, O):
        every = list(O.bodies)
        self.bodies = [b for b in every if b is not None and b.shape.__class__.__name__ == "Sphere"]
        # body id = list index of YADE's per-body lists (``coordsAndDisplacements``) only
        # if no body was erased; otherwise the positions are read body by body
        self._dense = all(b is not None and b.id == k for k, b in enumerate(every))
        self._n_bodies = len(every)
        self.ids = np.array([b.id for b in self.bodies], int)
        self.radius = np.array([b.shape.radius for b in self.bodies], float)
        self.row = np.full(int(self.ids.max()) + 1 if len(self.ids) else 1, -1, int)
        self.row[self.ids] = np.arange(len(self.ids))
        self.volume = float(4.0 / 3.0 * np.pi * np.sum(self.radius ** 3))
        self.mass = np.array([b.state.mass for b in self.bodies], float)

    def positions(self):
        """Sphere centres (N, 3) [m]: each coordinate of every body listed by YADE in C++
        (``coordsAndDisplacements``, three calls), the spheres' rows taken out; the same
        doubles as :meth:`positions_by_body`, at a tenth of its cost."""
        if not self._dense:
            return self.positions_by_body()
        _utils = import_yade()._utils     # YADE's C++ helpers (utils wraps them)
        xyz = [_utils.coordsAndDisplacements(a)[0] for a in range(3)]
        if len(xyz[0]) != self._n_bodies:   # bodies added since: the id map is stale
            raise RuntimeError(f"the scene has {len(xyz[0])} bodies, {self._n_bodies} when its spheres "
                               f"were indexed")
        return np.array(xyz, float).T[self.ids]

    def positions_by_body(self):
        """Sphere centres (N, 3) [m], read body by body (the reference of :meth:`positions`)."""
        out = []
        ap = out.append
        for b in self.bodies:
            p = b.state.pos
            ap((p[0], p[1], p[2]))
        return np.array(out, float)

    def velocities(self):
        return np.array([(v[0], v[1], v[2]) for v in (b.state.vel for b in self.bodies)], float)


def extract(O, walls, spheres):
    """Contact arrays of the current state, in one pass over ``O.interactions``.

    Returns
    -------
    pp, wall : dict, dict
        As :func:`observables` expects (sphere rows, not body ids).
    """
    rows = []
    ap = rows.append
    periodic = bool(O.periodic)
    if periodic:   # the image cell of id2 too (branch = x2 − x1 + hSize · cellDist)
        for it in O.interactions:
            p = it.phys
            if p is None:
                continue
            a, s, c = p.normalForce, p.shearForce, it.cellDist
            ap((it.id1, it.id2, a[0], a[1], a[2], s[0], s[1], s[2], c[0], c[1], c[2]))
        arr = np.array(rows, float).reshape(-1, 11)
    else:
        for it in O.interactions:
            # potential (collider) interactions have no physics; testing it instead of
            # ``it.isReal`` (one call less per interaction) makes the pass 1.5-2× faster
            p = it.phys
            if p is None:
                continue
            a = p.normalForce
            s = p.shearForce
            ap((it.id1, it.id2, a[0], a[1], a[2], s[0], s[1], s[2]))
        arr = np.array(rows, float).reshape(-1, 8)
    id1 = arr[:, 0].astype(int)
    id2 = arr[:, 1].astype(int)
    nmax = len(spheres.row)
    r1 = np.where(id1 < nmax, spheres.row[np.minimum(id1, nmax - 1)], -1)
    r2 = np.where(id2 < nmax, spheres.row[np.minimum(id2, nmax - 1)], -1)
    is_pp = (r1 >= 0) & (r2 >= 0)
    pp = {"i": r1[is_pp], "j": r2[is_pp], "fn": arr[is_pp, 2:5], "fs": arr[is_pp, 5:8]}
    if periodic:
        h = O.cell.hSize
        H = np.array([[h[a, b] for b in range(3)] for a in range(3)])
        pp["shift"] = arr[is_pp, 8:11] @ H.T
    # wall contacts; YADE orders the box first (id1) when it has the lower id, but do not rely on it
    w1 = ~is_pp & (r2 >= 0)   # id1 = wall: phys force is the force on id2 = sphere
    w2 = ~is_pp & (r1 >= 0)   # id2 = wall: force on the sphere is minus the phys force
    wid = np.concatenate([id1[w1], id2[w2]])
    sph = np.concatenate([r2[w1], r1[w2]])
    sign = np.concatenate([np.ones(w1.sum()), -np.ones(w2.sum())])[:, None]
    fn = np.vstack([arr[w1, 2:5], arr[w2, 2:5]]) * sign
    fs = np.vstack([arr[w1, 5:8], arr[w2, 5:8]]) * sign
    ax_side = np.array([walls.lookup.get(int(w), (-1, -1)) for w in wid], int).reshape(-1, 2)
    if len(ax_side) and (ax_side < 0).any():
        raise RuntimeError("a contact with a body that is neither a sphere nor one of the six walls")
    wall = {"i": sph, "axis": ax_side[:, 0], "side": ax_side[:, 1], "fn": fn, "fs": fs}
    return pp, wall


def state(O, walls, spheres, L0, mu, with_contacts=True):
    """Every schema observable of the current YADE state (see :func:`observables`).

    Parameters
    ----------
    O : yade.Omega
    walls : Walls
    spheres : Spheres
    L0 : ndarray (3,)
        Box edges at the start of the stage [m].
    mu : float
        Interparticle friction coefficient now in force.
    with_contacts : bool
        False skips the contact extraction (cheap monitoring: wall stress, strain, φ).
    """
    utils = import_yade().utils
    faces = walls.faces(O)
    F = walls.forces(O)
    pos = spheres.positions()
    if with_contacts:
        pp, wall = extract(O, walls, spheres)
        out = observables(pos, spheres.radius, faces, F, pp, wall, mu, L0=L0)
        out["_pp"], out["_wall"] = pp, wall   # for a named state's contact table (contact_table)
    else:
        sig = wall_stress(faces, F) if F is not None else walls.stress(O)
        L = faces[:, 1] - faces[:, 0]
        out = {"stress": sig, "mean_pressure": float(C.mean_pressure(sig)), "box_size": L,
               "strain": np.log(L / np.asarray(L0, float)),
               "solid_fraction": spheres.volume / float(np.prod(L))}
    out["unbalanced_force"] = float(utils.unbalancedForce())
    out["kinetic_energy"] = float(utils.kineticEnergy())
    out["dt"] = float(O.dt)
    rate = walls.strain_rate(O, faces)
    d = 2.0 * float(spheres.radius.mean())
    rho = float(np.sum(spheres.mass) / spheres.volume)
    p = out["mean_pressure"]
    out["inertial_number"] = float(abs(rate[2]) * d * np.sqrt(rho / p)) if p > 0 else float("nan")
    out["_faces"] = faces
    out["_pos"] = pos
    return out


def wall_ids(walls):
    """The YADE body ids of the boundary's six walls, (3, 2) [axis, side]; None for a periodic cell."""
    ids = getattr(walls, "ids", None)
    return None if ids is None else np.asarray(ids, int).reshape(3, 2)


def contact_table(obs, spheres, walls, mu):
    """The contact table (:func:`postprocess.contract.contacts.contact_table`) of a record ``obs``
    of :func:`state` with contacts, at friction ``mu``."""
    return contacts.contact_table(spheres.ids, spheres.radius, obs["_pos"], obs["_faces"], obs["_pp"], obs["_wall"],
                                  wall_ids(walls), mu, SLIDE_TOL)


def current_table(O, walls, spheres, mu):
    """Positions (N, 3) [m], box faces (3, 2) [m] and contact table of the scene as it is now
    (one pass over the interactions)."""
    pos, faces = spheres.positions(), walls.faces(O)
    pp, wall = extract(O, walls, spheres)
    obs = {"_pos": pos, "_faces": faces, "_pp": pp, "_wall": wall}
    return pos, faces, contact_table(obs, spheres, walls, mu)


def append(writer, O, obs):
    """Append one record of ``obs`` (names of the schema; ``_``-prefixed keys skipped) and flush."""
    step, t = int(O.iter), float(O.time)
    for k, v in obs.items():
        if not k.startswith("_"):
            writer.append(k, step, t, v)
    writer.append("edges", step, t, obs["_faces"], group="box")
    writer.flush()


# ------------------------------------------------------------------------------------------
# the confinement record (triaxial stage, from the compressed state to P)
# ------------------------------------------------------------------------------------------
#: confinement series -> the :func:`observables` entry it records
CONFINE_FROM_STATE = {"confine_stress": "stress", "confine_mean_pressure": "mean_pressure",
                      "confine_strain": "strain", "confine_solid_fraction": "solid_fraction",
                      "confine_coordination": "coordination", "confine_fabric_eps": "fabric_eps",
                      "confine_sliding_fraction": "sliding_fraction"}
#: confinement series of the mobilised-friction exceedance fractions, in the order of
#: :data:`postprocess.contract.measures.MOBILISATION_LEVELS`
CONFINE_ABOVE = ("confine_mobilisation_above_090", "confine_mobilisation_above_099")


def confinement_observables(obs, pp, mu):
    """The confinement series of one state (pure numpy).

    Parameters
    ----------
    obs : dict
        :func:`observables` of the state (``L0`` the box at the start of the confinement).
    pp : dict
        Its particle–particle contacts (``fn``, ``fs`` [N]).
    mu : float
        Interparticle friction coefficient.

    Returns
    -------
    dict
        ``confine_*`` name -> value (:data:`postprocess.contract.schema.OBSERVABLES`): the state's
        stress, p, strain, φ, Z, ε and sliding fraction, and the mean and exceedance
        fractions of the mobilised friction |F_t|/(μ F_n) of the loaded particle contacts.
    """
    if len(CONFINE_ABOVE) != len(measures.MOBILISATION_LEVELS):
        raise RuntimeError("CONFINE_ABOVE and measures.MOBILISATION_LEVELS disagree")
    out = {k: obs[v] for k, v in CONFINE_FROM_STATE.items()}
    m = measures.mobilised_friction(np.asarray(pp["fn"], float).reshape(-1, 3),
                                    np.asarray(pp["fs"], float).reshape(-1, 3), mu)
    st = measures.mobilisation_stats(m)
    out["confine_mobilisation_mean"] = st["mean"]
    out.update(zip(CONFINE_ABOVE, st["above"]))
    return out


def confinement_state(O, walls, spheres, L0, mu):
    """The confinement series of the current YADE state (:func:`confinement_observables`);
    ``L0`` [m] the box edges at the start of the confinement."""
    pp, wall = extract(O, walls, spheres)
    obs = observables(spheres.positions(), spheres.radius, walls.faces(O), walls.forces(O), pp, wall, mu, L0=L0)
    return confinement_observables(obs, pp, mu)
