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
    (the paper's DEM law, its Sec. III's "Spring-Dashpot", without dashpot: damping is
    NewtonIntegrator's). ``k_n = 2 E R_1 R_2/(R_1 + R_2)`` and ``k_t = poisson · k_n``: here
    ``poisson`` is the stiffness *ratio* k_t/k_n, not ν. The material gets ``poisson =
    2(1−ν)/(2−ν) = 0.889``, the ratio of the Mindlin to the Hertz stiffness, and ``young`` =
    :func:`linear_young` (1.69 GPa), the value at which k_n equals Hertz's tangent normal
    stiffness of the mean contact of an isotropic packing at :data:`LINEAR_MATCH_PRESSURE`
    (800 kPa): so both laws have the same contact stiffnesses there, and μ.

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

#: the pressure at which the linear law's k_n equals Hertz's tangent k_n of the mean contact [Pa]:
#: the paper's Figs. 5-6 and ``make triaxial``'s P; the campaign's 100-5000 kPa lie within a
#: factor 8 of it, where the Hertz stiffness differs from it by at most 2 (∝ p^(1/3))
LINEAR_MATCH_PRESSURE = 800e3
#: Z φ of the isotropic packing the match assumes (Z ≈ 4.5 contacts per sphere, φ ≈ 0.62: the
#: prepared states, docs/preparations.md); it enters as its cube root (±10 % → ∓3 % in k_n)
LINEAR_MATCH_ZPHI = 2.8


def mean_contact_force(p, d, zphi=LINEAR_MATCH_ZPHI):
    """Mean normal contact force [N] of an isotropic packing of spheres of diameter ``d`` [m] at
    mean stress ``p`` [Pa] with Z φ = ``zphi``: p = (1/3V) Σ f d over N Z/2 contacts of branch
    length d, N/V = 6φ/(π d³), so f = π d² p/(Z φ)."""
    return math.pi * d * d * p / zphi


def hertz_normal_stiffness(f, d, material=GLASS):
    """Hertz's tangent normal stiffness dF/dδ [N/m] of two equal spheres of diameter ``d`` [m]
    carrying the normal force ``f`` [N]: F = (4/3) E* √R* δ^{3/2} with E* = E/(2(1 − ν²)),
    R* = d/4, so k_n = 2 E* √(R* δ) = (3/2) F/δ = (6 E*² R* F)^{1/3}."""
    e_star = material.young / (2.0 * (1.0 - material.nu ** 2))
    return (6.0 * e_star ** 2 * (d / 4.0) * f) ** (1.0 / 3.0)


def linear_young(material=GLASS, p=LINEAR_MATCH_PRESSURE, zphi=LINEAR_MATCH_ZPHI):
    """FrictMat ``young`` [Pa] of the linear law: the E at which its k_n = E d/2 (two equal
    spheres of diameter d, ``Ip2_FrictMat_FrictMat_FrictPhys``) equals
    :func:`hertz_normal_stiffness` of :func:`mean_contact_force` at ``p`` [Pa].

    Closed form (d cancels: the stiffness number κ = k_n/(p d) is the same for every size)::

        E_lin = 2 κ p,   κ = (3π/(2 Z φ))^{1/3} (E*/p)^{2/3}

    1.69 GPa for the glass beads at 800 kPa (κ = 1058), 24 times softer than E = 40.8 GPa.
    """
    d = 1.0     # any diameter: the ratio k_n/d does not depend on it
    return 2.0 * hertz_normal_stiffness(mean_contact_force(p, d, zphi), d, material) / d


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
        frictionless linear assembly below isostaticity unjams at fixed volume (docs/compress.md).
    strain_p_cap, strain_throttle_min : float
        The strain route's densification throttle unless told, max(floor, 1 − p/cap) [Pa, 1]
        (:mod:`yade_scripts.stages.compress.strain`): the linear law's densification must end
        below the 200 kPa hand-over, so that the isotropization loads the walls instead of
        unloading them and the fabric survives (150 kPa, 0.02: ε 0.043 ± 0.006 on seeds 1–3;
        300 kPa, 0.1: −0.021 on seed 1; docs/contact-law.md).
    """

    name: str
    ip: str
    law: str
    ip_damped: bool
    compaction_end: str
    description: str
    strain_p_cap: float
    strain_throttle_min: float

    def poisson_parameter(self, nu=GLASS.nu):
        """FrictMat ``poisson`` for this model: ν (hertz) or k_t/k_n = 2(1−ν)/(2−ν) (linear)."""
        return nu if self.name == "hertz" else 2.0 * (1.0 - nu) / (2.0 - nu)

    def young_parameter(self, material=GLASS):
        """FrictMat ``young`` for this model [Pa]: E = 2G(1 + ν) (hertz) or :func:`linear_young` (linear)."""
        return material.young if self.name == "hertz" else linear_young(material)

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
                 ip_damped=True, compaction_end="walls", description="Hertz–Mindlin",
                 strain_p_cap=300e3, strain_throttle_min=0.1),
    ContactModel("linear", "Ip2_FrictMat_FrictMat_FrictPhys", "Law2_ScGeom_FrictPhys_CundallStrack",
                 ip_damped=False, compaction_end="servo", description="linear spring (Cundall–Strack)",
                 strain_p_cap=150e3, strain_throttle_min=0.02),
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
    m = get(model)
    kw = dict(young=m.young_parameter(material), poisson=m.poisson_parameter(material.nu), density=material.density)
    glass = O.materials.append(yade.FrictMat(frictionAngle=math.atan(material.mu), label="glass", **kw))
    wall = O.materials.append(yade.FrictMat(frictionAngle=0.0, label="wall", **kw))
    return glass, wall


def use(O, model):
    """Make a loaded scene's materials and contacts those of ``model``.

    The materials get the model's ``poisson`` (:meth:`ContactModel.poisson_parameter`) and
    ``young`` (:meth:`ContactModel.young_parameter`); if the scene ran with the other model
    its contacts (whose physics objects belong to that model) are dropped and recreated by the
    collider at the next step.

    Returns
    -------
    bool
        True if the contacts were dropped.

    Raises
    ------
    ParameterError
        A scene of this model whose material has another ``young``: its contacts hold the
        stiffness of that one (a linear state made before the linear law was matched to Hertz).
    """
    cm = get(model)
    pois, young = cm.poisson_parameter(), cm.young_parameter()
    old = loaded(O)
    for m in O.materials:
        if m.__class__.__name__ == "FrictMat":
            if old == model and not math.isclose(m.young, young, rel_tol=1e-9):
                raise ParameterError(f"MODEL={model}: the loaded scene's material has young = {m.young:.4g} Pa, the "
                                     f"model's is {young:.4g} Pa (yade_scripts/scene/models.py); its contacts "
                                     f"keep the old stiffness: remove the state and its settled.h5 and remake them")
            m.poisson, m.young = pois, young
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

