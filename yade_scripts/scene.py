"""Build a YADE scene from any packing product: glass spheres between six rigid frictionless walls.

Materials (Sec. III A of the paper: glass beads, G = 17 GPa, ν = 0.2, μ = 0.2)::

    young = 2 G (1 + ν) = 40.8 GPa,  density = 2500 kg/m³,  frictionAngle = atan(0.2)

The walls get the same elastic constants and ``frictionAngle = 0`` (rigid: fixed boxes;
frictionless: YADE takes the smaller friction angle of the two materials of a contact).

Contact models (``model`` argument), and what YADE does with FrictMat's ``poisson``
(read in YADE's C++ source, pkg/dem/HertzMindlin.cpp and pkg/dem/FrictPhys.cpp):

``"hertz"`` — ``Ip2_FrictMat_FrictMat_MindlinPhys`` + ``Law2_ScGeom_MindlinPhys_Mindlin``.
    ``poisson`` is the true Poisson ratio ν: the Ip2 computes ``G = E/(2(1+ν))`` per
    material and averages G and ν of the pair; normal stiffness ``k_n = 2 E* sqrt(R* δ)``
    (Hertz, ``E* = E/(2(1−ν²))``), tangential ``k_t = 8 G* sqrt(R* δ)`` (Mindlin,
    ``G* = G/(2(2−ν))``), Coulomb slip at ``|F_t| = μ F_n``. So the material gets
    ``poisson = ν = 0.2``.
``"linear"`` — ``Ip2_FrictMat_FrictMat_FrictPhys`` + ``Law2_ScGeom_FrictPhys_CundallStrack``
    (the paper's "spring-dashpot" without dashpot: damping is NewtonIntegrator's).
    ``k_n = 2 E R_1 R_2/(R_1 + R_2)`` and ``k_t = poisson · k_n``: here ``poisson`` is
    the stiffness *ratio* k_t/k_n, not ν. The material gets ``poisson =
    2(1−ν)/(2−ν) = 0.889``, the ratio of the Mindlin to the Hertz stiffness, so both
    models share G, ν through k_t/k_n, and μ.

Wall placement (the paper: the periodic faces become rigid walls "at a distance larger
than the initial box (plus almost one radius)", overlapping no sphere): along a periodic
axis of the product the walls go to ``min(x − r)`` and ``max(x + r)``; along a
non-periodic axis they stay at the product's edges, moved out only if a sphere crosses
them (for a Powell packing: the floor at z = 0; the top wall at the top of the highest
sphere plus ``top_gap``).

Every YADE import goes through :func:`yade_scripts.yadeenv.import_yade`.
"""
from __future__ import annotations

import math

import numpy as np

G_GLASS = 17e9           #: shear modulus [Pa]
NU_GLASS = 0.2           #: Poisson ratio
MU_GLASS = 0.2           #: interparticle friction coefficient
RHO_GLASS = 2500.0       #: density [kg/m³]
MODELS = ("hertz", "linear")
GRAVITY = (0.0, 0.0, -9.81)   #: [m/s²], z = gravity axis


def young(G=G_GLASS, nu=NU_GLASS):
    """Young's modulus E = 2 G (1 + ν) [Pa]."""
    return 2.0 * G * (1.0 + nu)


def poisson_parameter(model, nu=NU_GLASS):
    """FrictMat ``poisson`` for a model: ν (hertz) or k_t/k_n = 2(1−ν)/(2−ν) (linear)."""
    if model == "hertz":
        return nu
    if model == "linear":
        return 2.0 * (1.0 - nu) / (2.0 - nu)
    raise ValueError(f"model={model!r}: allowed {', '.join(MODELS)}")


def load_packing(path):
    """Read a packing (or any) product: last positions, radii, box edges, periodicity.

    Returns
    -------
    dict
        ``centres`` (N, 3) [m], ``radius`` (N,) [m], ``edges`` (3, 2) [m], ``periodic``
        (3,) bool, ``parameters`` (dict), ``summary`` (dict).
    """
    from postprocess.h5md import Product
    with Product(path) as p:
        pos, edges, periodic = p.last_positions()
        _, rad = p.particles()
        return dict(centres=pos, radius=rad, edges=edges, periodic=periodic,
                    parameters=p.parameters, summary=p.summary)


def wall_faces(centres, radius, edges, periodic, top_gap=0.0):
    """Inner faces ``(3, 2)`` [m] of the six walls for a packing (see module docstring).

    Parameters
    ----------
    centres : ndarray (N, 3) [m]
    radius : ndarray (N,) [m]
    edges : ndarray (3, 2) [m]
        Box of the product (periodic cell along periodic axes).
    periodic : sequence of 3 bool
    top_gap : float
        Extra clearance above the highest sphere [m] (top wall only).
    """
    c = np.asarray(centres, float)
    r = np.asarray(radius, float)
    e = np.asarray(edges, float)
    lo = np.min(c - r[:, None], axis=0)
    hi = np.max(c + r[:, None], axis=0)
    faces = np.empty((3, 2))
    for ax in range(3):
        if periodic[ax]:
            faces[ax] = lo[ax], hi[ax]
        else:
            faces[ax] = min(e[ax, 0], lo[ax]), max(e[ax, 1], hi[ax])
    faces[2, 1] += top_gap
    return faces


def materials(O, model="hertz", G=G_GLASS, nu=NU_GLASS, mu=MU_GLASS, rho=RHO_GLASS):
    """Append the glass and wall materials to ``O.materials``; return their ids."""
    yade = _yade()
    E = young(G, nu)
    pois = poisson_parameter(model, nu)
    glass = O.materials.append(yade.FrictMat(young=E, poisson=pois, density=rho,
                                             frictionAngle=math.atan(mu), label="glass"))
    wall = O.materials.append(yade.FrictMat(young=E, poisson=pois, density=rho,
                                            frictionAngle=0.0, label="wall"))
    return glass, wall


def interaction_functors(model="hertz", verlet=-0.15, beta=0.0):
    """``(collider, InteractionLoop)`` of a contact model (the stages' shared definition).

    ``verlet`` is the collider's ``verletDist`` (negative: relative to the smallest radius).
    ``beta`` is the Hertz–Mindlin viscous damping ratio (``betan = betas``, fraction of
    the critical damping of each contact; 0 = elastic contacts, the default of every
    stage). Settling uses it: a tiny glass bead bouncing under its own weight loses
    almost nothing to NewtonIntegrator's local damping while in flight. The linear model
    has no dashpot in YADE's FrictPhys and ignores it.
    """
    yade = _yade()
    if model not in MODELS:
        raise ValueError(f"model={model!r}: allowed {', '.join(MODELS)}")
    coll = yade.InsertionSortCollider([yade.Bo1_Sphere_Aabb(), yade.Bo1_Box_Aabb()], verletDist=verlet)
    ig = [yade.Ig2_Sphere_Sphere_ScGeom(), yade.Ig2_Box_Sphere_ScGeom()]
    if model == "hertz":
        ip = yade.Ip2_FrictMat_FrictMat_MindlinPhys(betan=beta, betas=beta)
        law = yade.Law2_ScGeom_MindlinPhys_Mindlin()
    else:
        ip, law = yade.Ip2_FrictMat_FrictMat_FrictPhys(), yade.Law2_ScGeom_FrictPhys_CundallStrack()
    return coll, yade.InteractionLoop(ig, [ip], [law])


def engines(model="hertz", gravity=GRAVITY, damping=0.2, timestepper=True, dt_safety=0.5, extra=(),
            max_dt=None, beta=0.0):
    """Engine list of a stage, for ``O.engines``.

    ``[ForceResetter, InsertionSortCollider, InteractionLoop, GlobalStiffnessTimeStepper,
    *extra, NewtonIntegrator]``.

    Parameters
    ----------
    model : {"hertz", "linear"}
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
        Contact viscous damping ratio (hertz only, see :func:`interaction_functors`).
    """
    yade = _yade()
    coll, loop = interaction_functors(model, beta=beta)
    out = [yade.ForceResetter(), coll, loop]
    if timestepper:
        kw = dict(timestepSafetyCoefficient=dt_safety, timeStepUpdateInterval=10, label="lab_gsts")
        if max_dt is not None:
            kw["maxDt"] = max_dt
        out.append(yade.GlobalStiffnessTimeStepper(**kw))
    out += list(extra)
    out.append(yade.NewtonIntegrator(damping=damping, gravity=tuple(gravity) if gravity is not None else (0, 0, 0),
                                     label="lab_newton"))
    return out


def build(packing, model="hertz", O=None, wall_thickness=None, top_gap=0.0, G=G_GLASS, nu=NU_GLASS,
          mu=MU_GLASS, rho=RHO_GLASS, gravity=None, damping=0.2, dt_safety=0.5, beta=0.0):
    """Make a fresh YADE scene from a packing.

    Parameters
    ----------
    packing : str or dict
        A product path (any kind: its last positions are used) or a dict with
        ``centres``, ``radius``, ``edges``, ``periodic`` (as :func:`load_packing`).
    model : {"hertz", "linear"}
    O : yade.Omega, optional
        Default ``yade.O`` (reset first).
    wall_thickness : float, optional
        Thickness of the wall boxes [m], outside the faces; default one mean diameter
        (a sphere cannot tunnel through).
    top_gap : float
        Clearance between the highest sphere and the top wall [m].
    gravity, damping, dt_safety, beta
        Passed to :func:`engines` (the scene gets a default engine list, its time step
        capped by ``dt_safety`` × the Rayleigh time step).

    Returns
    -------
    dict
        ``O``, ``sphere_ids`` (N,), ``wall_ids`` (3, 2) [axis, side], ``faces`` (3, 2) [m],
        ``packing`` (the dict used).
    """
    yade = _yade()
    from yade import utils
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
    glass, wallmat = materials(O, model, G, nu, mu, rho)
    t = 2.0 * float(r.mean()) if wall_thickness is None else float(wall_thickness)
    # aabbWalls: boxes outside the given extrema, in the order xmin, xmax, ymin, ymax, zmin, zmax
    walls = utils.aabbWalls([tuple(faces[:, 0]), tuple(faces[:, 1])], thickness=t, material=wallmat)
    wids = np.array(O.bodies.append(walls), int).reshape(3, 2)
    sids = np.array(O.bodies.append([utils.sphere(tuple(p), float(rr), material=glass)
                                     for p, rr in zip(c, r)]), int)
    dt = dt_safety * float(utils.RayleighWaveTimeStep())
    O.engines = engines(model, gravity=gravity, damping=damping, dt_safety=dt_safety, max_dt=dt, beta=beta)
    O.dt = dt
    return dict(O=O, sphere_ids=sids, wall_ids=wids, faces=faces, packing=pk)


def contact_arrays(O=None):
    """Contact arrays of the current scene, for :mod:`postprocess.measures` and the recorders.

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
    yade = _yade()
    from yade_scripts import observe
    O = yade.O if O is None else O
    walls = observe.Walls.detect(O)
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


def _yade():
    from yade_scripts.yadeenv import import_yade
    return import_yade()
