"""The contact models and the grains' material: the one place a model is defined.

Materials (Sec. III A of the paper: glass beads, G = 17 GPa, ν = 0.2, μ = 0.2)::

    young = 2 G (1 + ν) = 40.8 GPa,  density = 2500 kg/m³,  frictionAngle = atan(0.2)

Each :class:`ContactModel` says, for one law, what YADE's FrictMat ``poisson`` means to it
(read in YADE's C++ source, pkg/dem/HertzMindlin.cpp and pkg/dem/FrictPhys.cpp), which
functors build and integrate its contacts, how its compaction ends by default, and which
law class identifies it in a loaded scene:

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

The time-step rule is the same for both (:func:`timestepper`): YADE's
``GlobalStiffnessTimeStepper`` at ``dt_safety`` × the critical step, capped by
``dt_safety`` × the Rayleigh step so that a state with few contacts cannot take a huge one.

Every YADE import goes through :func:`yade_scripts.core.yadeenv.import_yade`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from yade_scripts.core.errors import ParameterError
from yade_scripts.core.yadeenv import import_yade


@dataclass(frozen=True)
class Material:
    """Elastic and frictional constants of the grains (SI)."""

    G: float = 17e9          #: shear modulus [Pa]
    nu: float = 0.2          #: Poisson ratio [1]
    mu: float = 0.2          #: interparticle friction coefficient [1]
    density: float = 2500.0  #: [kg/m³]

    @property
    def young(self):
        """Young's modulus E = 2 G (1 + ν) [Pa]."""
        return 2.0 * self.G * (1.0 + self.nu)


#: the paper's glass beads
GLASS = Material()


@dataclass(frozen=True)
class ContactModel:
    """One contact law as the stages use it.

    Attributes
    ----------
    name : str
        The value of ``MODEL=`` (``"hertz"``, ``"linear"``).
    ip, law : str
        YADE class names of the physics functor and the law functor.
    ip_damped : bool
        The Ip2 takes the viscous damping ratios ``betan``/``betas``.
    compaction_end : str
        How its isotropic compaction ends unless told (``"walls"`` or ``"servo"``): the
        frictionless linear assembly below isostaticity unjams at fixed volume (docs/dem.md).
    """

    name: str
    ip: str
    law: str
    ip_damped: bool
    compaction_end: str
    description: str

    def poisson_parameter(self, nu=GLASS.nu):
        """FrictMat ``poisson`` for this model: ν (hertz) or k_t/k_n = 2(1−ν)/(2−ν) (linear)."""
        return nu if self.name == "hertz" else 2.0 * (1.0 - nu) / (2.0 - nu)

    def functors(self, verlet=-0.15, beta=0.0):
        """``(collider, InteractionLoop)`` of this model.

        ``verlet`` is the collider's ``verletDist`` (negative: relative to the smallest
        radius). ``beta`` is the viscous damping ratio of the Hertz–Mindlin contact
        (``betan = betas``, fraction of the critical damping; 0 = elastic contacts, every
        stage's default). The linear law has no dashpot in YADE's FrictPhys and ignores it.
        """
        yade = import_yade()
        coll = yade.InsertionSortCollider([yade.Bo1_Sphere_Aabb(), yade.Bo1_Box_Aabb()], verletDist=verlet)
        ig = [yade.Ig2_Sphere_Sphere_ScGeom(), yade.Ig2_Box_Sphere_ScGeom()]
        ip = getattr(yade, self.ip)(betan=beta, betas=beta) if self.ip_damped else getattr(yade, self.ip)()
        return coll, yade.InteractionLoop(ig, [ip], [getattr(yade, self.law)()])


#: the registry: MODEL= value -> model
MODELS = {m.name: m for m in (
    ContactModel("hertz", "Ip2_FrictMat_FrictMat_MindlinPhys", "Law2_ScGeom_MindlinPhys_Mindlin",
                 ip_damped=True, compaction_end="walls", description="Hertz–Mindlin"),
    ContactModel("linear", "Ip2_FrictMat_FrictMat_FrictPhys", "Law2_ScGeom_FrictPhys_CundallStrack",
                 ip_damped=False, compaction_end="servo", description="linear spring (Cundall–Strack)"),
)}
NAMES = tuple(MODELS)
DEFAULT = "hertz"


def get(name, variable="MODEL"):
    """The model called ``name``; :class:`ParameterError` naming ``variable`` otherwise."""
    try:
        return MODELS[name]
    except (KeyError, TypeError):
        raise ParameterError(f"{variable}={name!r} is unknown; allowed: {', '.join(NAMES)}") from None


def loaded(O):
    """Name of the model whose law runs in a loaded scene's InteractionLoop, or None."""
    by_law = {m.law: m.name for m in MODELS.values()}
    for e in O.engines:
        if e.__class__.__name__ == "InteractionLoop":
            for law in e.lawDispatcher.functors:
                if law.__class__.__name__ in by_law:
                    return by_law[law.__class__.__name__]
    return None


def add_materials(O, model, material=GLASS):
    """Append the grains' and the walls' FrictMat to ``O.materials``; return their ids.

    The walls get the grains' elastic constants and ``frictionAngle = 0`` (frictionless:
    YADE takes the smaller friction angle of the two materials of a contact).
    """
    yade = import_yade()
    pois = get(model).poisson_parameter(material.nu)
    kw = dict(young=material.young, poisson=pois, density=material.density)
    glass = O.materials.append(yade.FrictMat(frictionAngle=math.atan(material.mu), label="glass", **kw))
    wall = O.materials.append(yade.FrictMat(frictionAngle=0.0, label="wall", **kw))
    return glass, wall


def use(O, model):
    """Make a loaded scene's materials and contacts those of ``model``.

    The materials get the model's ``poisson`` (:meth:`ContactModel.poisson_parameter`); if
    the scene ran with the other model its contacts (whose physics objects belong to that
    model) are dropped and recreated by the collider at the next step.

    Returns
    -------
    bool
        True if the contacts were dropped.
    """
    pois = get(model).poisson_parameter()
    for m in O.materials:
        if m.__class__.__name__ == "FrictMat":
            m.poisson = pois
    old = loaded(O)
    if old is not None and old != model:
        O.interactions.clear()
        return True
    return False


def rayleigh_dt():
    """Rayleigh-wave time step of the spheres of the current scene [s]."""
    return float(import_yade().utils.RayleighWaveTimeStep())


def timestepper(dt_safety, max_dt=None):
    """YADE's ``GlobalStiffnessTimeStepper`` (label ``lab_gsts``) at ``dt_safety`` × the
    critical step, updated every 10 steps, capped at ``max_dt`` [s] if given."""
    yade = import_yade()
    kw = dict(timestepSafetyCoefficient=dt_safety, timeStepUpdateInterval=10, label="lab_gsts")
    if max_dt is not None:
        kw["maxDt"] = max_dt
    return yade.GlobalStiffnessTimeStepper(**kw)


def sphere_friction(O):
    """Friction coefficient tan(φ_μ) of the spheres' material (the first dynamic sphere's)."""
    for b in O.bodies:
        if b is not None and b.dynamic and b.shape.__class__.__name__ == "Sphere":
            return math.tan(b.material.frictionAngle)
    raise RuntimeError("no dynamic sphere in the scene")


def set_friction(mu):
    """Set the spheres' friction coefficient in their material and every existing contact
    (``utils.setContactFriction``; the walls keep their zero friction)."""
    import_yade().utils.setContactFriction(math.atan(mu))

