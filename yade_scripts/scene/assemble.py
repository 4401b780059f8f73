"""Build a YADE scene from any packing product: glass spheres between six rigid frictionless walls.

The materials and the contact laws are :mod:`yade_scripts.scene.models`'s; the walls and their
placement are :class:`yade_scripts.scene.boundary.Walls`'s. This module puts them together
(:func:`build`), gives a stage's engine list (:func:`engines`), and pulls the contact
arrays of the current scene for the measures (:func:`contact_arrays`).

Every YADE import goes through :func:`yade_scripts.core.yadeenv.import_yade`.
"""
from __future__ import annotations

import numpy as np

from postprocess.contract.h5md import Product
from yade_scripts.core.yadeenv import import_yade
from yade_scripts.scene import models, observe
from yade_scripts.scene.boundary import PeriodicCell, Walls, wall_faces


def load_packing(path):
    """Read a packing (or any) product: last positions, radii, box edges, periodicity.

    Returns
    -------
    dict
        ``centres`` (N, 3) [m], ``radius`` (N,) [m], ``edges`` (3, 2) [m], ``periodic``
        (3,) bool, ``parameters`` (dict), ``summary`` (dict).
    """
    with Product(path) as p:
        pos, edges, periodic = p.last_positions()
        _, rad = p.particles()
        return dict(centres=pos, radius=rad, edges=edges, periodic=periodic,
                    parameters=p.parameters, summary=p.summary)


def engines(model=models.DEFAULT, gravity=None, damping=0.2, timestepper=True, dt_safety=0.5, extra=(),
            max_dt=None, beta=0.0):
    """Engine list of a stage, for ``O.engines``.

    ``[ForceResetter, InsertionSortCollider, InteractionLoop, GlobalStiffnessTimeStepper,
    *extra, NewtonIntegrator]``.

    Parameters
    ----------
    model : str
        A name of :data:`yade_scripts.scene.models.MODELS`.
    gravity : 3-sequence or None
        Gravity [m/s²] (None: no gravity).
    damping : float
        NewtonIntegrator local (Cundall) damping.
    timestepper : bool
        Include ``GlobalStiffnessTimeStepper`` (label ``lab_gsts``).
    dt_safety : float
        Its ``timestepSafetyCoefficient``.
    extra : sequence
        Engines inserted before the integrator (controllers, PyRunners).
    max_dt : float, optional
        Cap of the stepper's time step [s] (a state with few contacts has a soft
        stiffness estimate; the first step of a scene without forces would otherwise
        take YADE's default, ~1e-4 s, and explode it).
    beta : float
        Contact viscous damping ratio (:meth:`yade_scripts.scene.models.ContactModel.functors`).
    """
    yade = import_yade()
    coll, loop = models.get(model, "model").functors(beta=beta)
    out = [yade.ForceResetter(), coll, loop]
    if timestepper:
        out.append(models.timestepper(dt_safety, max_dt))
    out += list(extra)
    out.append(yade.NewtonIntegrator(damping=damping, gravity=tuple(gravity) if gravity is not None else (0, 0, 0),
                                     label="lab_newton"))
    return out


def build(packing, model=models.DEFAULT, O=None, wall_thickness=None, top_gap=0.0, material=models.GLASS,
          gravity=None, damping=0.2, dt_safety=0.5, beta=0.0, boundary="walls"):
    """Make a fresh YADE scene from a packing.

    Parameters
    ----------
    packing : str or dict
        A product path (any kind: its last positions are used) or a dict with
        ``centres``, ``radius``, ``edges``, ``periodic`` (as :func:`load_packing`).
    model : str
        A name of :data:`yade_scripts.scene.models.MODELS`.
    O : yade.Omega, optional
        Default ``yade.O`` (reset first).
    wall_thickness : float, optional
        Thickness of the wall boxes [m], outside the faces; default one mean diameter
        (a sphere cannot tunnel through).
    top_gap : float
        Clearance between the highest sphere and the top wall [m].
    material : yade_scripts.scene.models.Material
        The grains' constants (the walls get the same, frictionless).
    gravity, damping, dt_safety, beta
        Passed to :func:`engines` (the scene gets a default engine list, its time step
        capped by ``dt_safety`` × the Rayleigh time step).
    boundary : {"walls", "periodic"}
        ``"periodic"``: no walls; the scene is YADE's periodic cell on the packing's box
        (:class:`yade_scripts.scene.boundary.PeriodicCell`), the spheres shifted so that the cell
        starts at the origin; ``wall_ids`` is None.

    Returns
    -------
    dict
        ``O``, ``sphere_ids`` (N,), ``wall_ids`` (3, 2) [axis, side], ``faces`` (3, 2) [m],
        ``packing`` (the dict used).
    """
    yade = import_yade()
    utils = yade.utils
    pk = load_packing(packing) if isinstance(packing, str) else dict(packing)
    c = np.asarray(pk["centres"], float)
    r = np.asarray(pk["radius"], float)
    if c.ndim != 2 or c.shape[1] != 3 or len(r) != len(c) or len(r) == 0:
        raise ValueError(f"packing: centres {c.shape} and radius {r.shape} do not describe N spheres")
    if np.any(r <= 0):
        raise ValueError("packing: every radius must be > 0")
    periodic = np.asarray(pk.get("periodic", (False, False, False)), bool)
    faces = wall_faces(c, r, pk["edges"], periodic, top_gap=top_gap)
    if O is None:
        O = yade.O
    O.reset()
    glass, wallmat = models.add_materials(O, model, material)
    if boundary == "periodic":
        edges = np.asarray(pk["edges"], float)
        PeriodicCell.add(O, edges)
        c = c - edges[:, 0]
        faces, wids = edges - edges[:, :1], None
    else:
        t = 2.0 * float(r.mean()) if wall_thickness is None else float(wall_thickness)
        wids = Walls.add(O, faces, t, wallmat).ids
    sids = np.array(O.bodies.append([utils.sphere(tuple(p), float(rr), material=glass)
                                     for p, rr in zip(c, r)]), int)
    dt = dt_safety * models.rayleigh_dt()
    O.engines = engines(model, gravity=gravity, damping=damping, dt_safety=dt_safety, max_dt=dt, beta=beta)
    O.dt = dt
    return dict(O=O, sphere_ids=sids, wall_ids=wids, faces=faces, packing=pk)


def walled_engines(O, walls, model, dt_safety=0.5, damping=0.2):
    """Engines of a walled, gravity-free stage (compression, triaxial) on a loaded scene.

    :func:`engines` with the walls' TriaxialStressController before the integrator, the
    time step capped by ``dt_safety`` × the Rayleigh step (a state with few contacts cannot
    take a huge step), and **no gravity** (docs/scene.md: gravity is ≈ 1e-3 of the confining
    stress at 100 kPa over a 4 mm box, and would make the state non-uniform for nothing).
    Returns the controller.
    """
    dt = dt_safety * models.rayleigh_dt()
    tsc = walls.controller()
    O.engines = engines(model, gravity=None, damping=damping, dt_safety=dt_safety, extra=[tsc], max_dt=dt)
    if O.dt <= 0 or O.dt > dt:
        O.dt = dt
    return tsc


def contact_arrays(O=None):
    """Contact arrays of the current scene, for :mod:`postprocess.contract.measures` and the recorders.

    Returns
    -------
    dict
        ``sphere_ids`` (N,) body ids (row k of the arrays is sphere ``sphere_ids[k]``),
        ``positions`` (N, 3) [m], ``radius`` (N,) [m];
        particle–particle: ``pairs`` (M, 2) sphere rows (i, j), ``normals`` (M, 3) unit
        i → j, ``fn``, ``fs`` (M, 3) [N] YADE's normal and shear force (force on j),
        ``branch`` (M, 3) [m] ``x_j − x_i``;
        walls: ``wall_sphere`` (K,) sphere rows, ``wall_axis``, ``wall_side`` (K,)
        (side 0 = lo face), ``wall_normals`` (K, 3) unit sphere → wall, ``wall_fn``,
        ``wall_fs`` (K, 3) [N] force on the sphere, ``faces`` (3, 2) [m].
    """
    yade = import_yade()
    O = yade.O if O is None else O
    walls = Walls.detect(O)
    spheres = observe.Spheres(O)
    pos = spheres.positions()
    pp, wall = observe.extract(O, walls, spheres)
    i, j = np.asarray(pp["i"], int), np.asarray(pp["j"], int)
    branch = pos[j] - pos[i]
    dist = np.linalg.norm(branch, axis=1)
    nw = np.zeros((len(wall["i"]), 3))
    if len(wall["i"]):
        nw[np.arange(len(nw)), wall["axis"]] = np.where(wall["side"] == 1, 1.0, -1.0)
    return dict(sphere_ids=spheres.ids, positions=pos, radius=spheres.radius,
                pairs=np.stack([i, j], axis=1).reshape(-1, 2), normals=branch / dist[:, None] if len(dist) else branch,
                fn=np.asarray(pp["fn"], float).reshape(-1, 3), fs=np.asarray(pp["fs"], float).reshape(-1, 3),
                branch=branch, wall_sphere=np.asarray(wall["i"], int), wall_axis=np.asarray(wall["axis"], int),
                wall_side=np.asarray(wall["side"], int), wall_normals=nw,
                wall_fn=np.asarray(wall["fn"], float).reshape(-1, 3),
                wall_fs=np.asarray(wall["fs"], float).reshape(-1, 3), faces=walls.faces(O))

