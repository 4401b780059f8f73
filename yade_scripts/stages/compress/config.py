"""The compression stage's knobs: :class:`CompressConfig` and its validation (no YADE)."""
from __future__ import annotations

from dataclasses import dataclass

from yade_scripts.core import preparations
from yade_scripts.scene import models
from yade_scripts.scene import params as PRM

#: the strain-rate compaction's friction and pressure cap, and the loose route's (docs/preparations.md)
ROUTE_DEFAULTS = {"compaction": {"mu_compaction": 0.0, "p_cap": 50e3},
                  "loose": {"mu_compaction": 0.2, "p_cap": None}}


@dataclass(frozen=True)
class CompressConfig:
    """What the compression does (SI); built once from the command line, validated, frozen.

    Attributes
    ----------
    settled : str
        Settled product (``settled.h5``, its checkpoint ``settled.yade.gz`` beside it) or
        a ``.yade.gz`` scene with six walls.
    out : str
        Product path (``compressed.h5``); ``compressed.yade.gz`` is written beside it.
    model : str
        Contact model (:mod:`yade_scripts.scene.models`).
    phi_target : float
        Solid fraction to reach.
    mu_compaction : float or None
        Friction coefficient during compaction (restored to the material's afterwards); None:
        the route's (:data:`ROUTE_DEFAULTS`).
    inertial_number : float
        Sets the strain rate ε̇ = I sqrt(p_cap/ρ)/d.
    p_cap : float or None
        Pressure at which compaction stops if φ_target is not reached [Pa]; None: the route's
        (the loose route's is ``p_handover``).
    dt_safety : float
        GlobalStiffnessTimeStepper safety coefficient.
    damping : float
        NewtonIntegrator local damping.
    record_phi : float
        Solid-fraction increment between records.
    ub_tol : float
        Unbalanced force that ends the relaxation.
    creep_strain : float
        Limit of the compaction once p has first reached p_cap/2, as the volumetric strain
        the unthrottled walls would have imposed meanwhile (a time limit in units of the
        strain rate, the same for both contact models): near jamming frictionless spheres
        creep for 10⁵ steps and more, φ growing by ~10⁻³ per 10⁴ steps (docs/compress.md);
        0.07 is ~20 000 steps of the Hertz model at 50 kPa.
    relax : {"walls", "servo"} or None
        End of the compaction: walls at rest (fixed volume), or walls stress-controlled at
        ``p_cap`` (the network stays loaded; the frictionless linear model needs it).
        None: the model's (:attr:`yade_scripts.scene.models.ContactModel.compaction_end`).
    relax_max_steps : int
        Step limit of the relaxation.
    require_load : bool
        Raise :class:`~yade_scripts.stages.skeleton.Instability` if the final state is no contact
        network (coordination < 2): a gas is no input for the triaxial stage.
        False for preparation steps whose output is compressed again (test stand-ins).
    preparation : str
        A named preparation (:data:`yade_scripts.core.preparations.NAMES`) or ``"compaction"``.
    strain_ratio : float or None
        The strain route's lateral strain ratio r = ε̇_lateral/ε̇_vertical (compression-positive);
        None: the named preparation's.
    strain_mu : float
        Friction coefficient during the strain route's densification.
    strain_inertial_number : float
        Its volumetric rate ε̇_v = I_v √(p_handover/ρ)/d, shared by every r: ε̇_z = ε̇_v/(1 + 2r),
        ε̇_lateral = r ε̇_z.
    strain_p_cap, strain_throttle_min : float or None
        The rate is scaled by max(strain_throttle_min, 1 − p/strain_p_cap) [Pa, 1]; None: the
        model's (:attr:`yade_scripts.scene.models.ContactModel.strain_p_cap`, 300 kPa and 0.1
        for Hertz, 150 kPa and 0.02 for the linear law).
    iso_steps : int
        Steps of the geometric ramp of the goals to ``p_handover`` after the densification.
    iso_mu : float or None
        Friction coefficient during that ramp; None: the material's μ. The hold after it
        (``rehold``) restores the material's μ in either case.
    loose_phi_bulk : float
        Bulk solid fraction the loose route dilates the packing to before its compaction.
    loose_stir_steps, loose_stir_speed, loose_stir_seed : int, float, int
        Steps, rms velocity per component [m/s] and generator seed of the loose route's stirring
        of the dilated gas (0 steps: not stirred). The stir is what loosens the bulk: unstirred,
        the dilated cube closes its alike gaps back to φ_bulk 0.631 (docs/preparations.md).
    """

    settled: str
    out: str
    model: str = models.DEFAULT
    phi_target: float = 0.64
    mu_compaction: float = None
    inertial_number: float = 1e-3
    p_cap: float = None
    dt_safety: float = 0.5
    damping: float = 0.2
    record_phi: float = 5e-4
    ub_tol: float = 0.01
    creep_strain: float = 0.07
    relax: str = None
    relax_max_steps: int = 3000
    require_load: bool = True
    preparation: str = "handover"
    p_handover: float = 200e3
    #: the short hand-over: an 8000-step load keeps ε, φ and Z of the 20 000 + 10 000 route
    #: within their seed scatter (docs/speed.md, "Speed of the preparation"); a 2000-step fade
    #: those of the 4000-step one within what a one-step change of the protocol moves them by
    #: (docs/speed.md, "A shorter fade")
    load_steps: int = 8000
    fade_steps: int = 2000
    wall_speed: float = 1.0
    phi_bulk_target: float = 0.636
    densify_max_steps: int = 200_000
    hold_max_steps: int = 30000
    #: steps between two records of the hand-over phases
    record_steps: int = 1000
    #: the lateral goal never exceeds this × the mean vertical wall stress while loading
    lateral_ratio: float = 1.0
    #: steps between two ticks (control and checks)
    tick_every: int = 10
    #: steps between two records at most while compacting / while relaxing
    max_record_steps: int = 4000
    relax_record_steps: int = 1000
    relax_min_steps: int = 500
    #: kinetic energy that stops the run as unstable, in units of max(p, p_cap) V
    ke_max: float = 0.05
    #: the servo end holds p within this fraction of p_cap
    servo_tol: float = 0.05
    #: jam test: over a window in which the unthrottled walls would compact by jam_nominal,
    #: φ grew by less than jam_fraction of that
    jam_fraction: float = 0.1
    jam_nominal: float = 5e-3
    strain_ratio: float = None
    strain_mu: float = 0.0
    strain_inertial_number: float = 5e-4
    strain_p_cap: float = None
    strain_throttle_min: float = None
    #: steps between two measurements of φ_bulk while straining (the stop test)
    strain_check_steps: int = 100
    iso_steps: int = 3000
    iso_mu: float = None
    loose_phi_bulk: float = 0.55
    loose_stir_steps: int = 20000
    loose_stir_speed: float = 2.0
    loose_stir_seed: int = 1

    def __post_init__(self):
        # every knob left unset takes the model's value, then the route's (disjoint names)
        unset = {name: self.p_handover if v is None else v
                 for name, v in ROUTE_DEFAULTS.get(self.route, ROUTE_DEFAULTS["compaction"]).items()}
        if self.model in models.MODELS:
            m = models.get(self.model)
            unset.update(relax=m.compaction_end, strain_p_cap=m.strain_p_cap, strain_throttle_min=m.strain_throttle_min)
        if self.route == "strain":
            unset.update(strain_ratio=preparations.get(self.preparation).lateral_ratio)
        for name, v in unset.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, v)

    @property
    def route(self):
        """The route of the preparation: ``"compaction"`` or a named preparation's
        (:data:`yade_scripts.core.preparations.ROUTES`); ``"unknown"`` for a name that is none."""
        if self.preparation == "compaction":
            return "compaction"
        p = preparations.PREPARATIONS.get(self.preparation)
        return p.route if p is not None else "unknown"

    @property
    def product_name(self):
        """The name the product records as its ``preparation`` (and its file carries): two
        names of one state record one (``aniso-loose`` and ``iso-dense`` are ``handover``)."""
        p = preparations.PREPARATIONS.get(self.preparation)
        return p.product if p is not None else self.preparation

    def validate(self):
        """Check the ranges (:data:`yade_scripts.scene.params.RANGES`); return ``self``."""
        PRM.validate_compress(self.phi_target, self.mu_compaction, self.inertial_number, self.model,
                              self.dt_safety, self.p_cap, self.relax)
        PRM.validate_preparation(self.preparation, self.p_handover, self.load_steps, self.fade_steps,
                                 self.wall_speed, self.phi_bulk_target)
        if self.route == "strain":
            PRM.validate_strain_ratio(self.strain_ratio)
            PRM.validate_knobs(strain_mu=self.strain_mu, strain_inertial_number=self.strain_inertial_number,
                               strain_p_cap=self.strain_p_cap, strain_throttle_min=self.strain_throttle_min,
                               iso_steps=self.iso_steps, iso_mu=self.iso_mu)
        if self.route == "loose":
            PRM.validate_knobs(loose_phi_bulk=self.loose_phi_bulk, loose_stir_steps=self.loose_stir_steps or None,
                               loose_stir_speed=self.loose_stir_speed)
        return self

    def phases(self):
        """The phases of the preparation's route (the package docstring)."""
        return {"handover": ("load", "fade", "hold"), "dense": ("load", "fade", "densify", "hold"),
                "strain": ("load", "fade", "hold", "strain", "isotropize", "rehold"),
                "loose": ("stir", "compact", "hold") if self.loose_stir_steps else ("compact", "hold"), "compaction": ("compact", "relax")}[self.route]
