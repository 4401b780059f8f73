"""The triaxial test's knobs: :class:`TriaxialConfig`, its validation, and what the input
product says about itself (its contact model, its last mean pressure).

No YADE here: the configuration is built and checked before any step (a bad value is
refused before YADE boots).
"""
from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass

import numpy as np

from postprocess.contract.h5md import Product
from yade_scripts.core.layout import BOUNDARIES
from yade_scripts.packing import check as packing_check
from yade_scripts.scene import models
from yade_scripts.scene import params as PRM
from yade_scripts.stages.triaxial import softening

#: how the tested state was made (``PREP=``): settled and compressed, or the packing as it is
PREPARATIONS = ("settle+compress", "none")
#: the spheres' rotations (``ROTATIONS=``): free, or blocked (a verification aid, not physics)
ROTATIONS = ("free", "blocked")
#: steps per decade of pressure of the default consolidation's ramp (its one definition: params)
RAMP_STEPS_PER_DECADE = PRM.RAMP_STEPS_PER_DECADE


@dataclass(frozen=True)
class TriaxialConfig:
    """What the triaxial test does (SI); built once from the command line, validated, frozen.

    Attributes
    ----------
    compressed : str
        Compressed product (``compressed.h5``; checkpoint ``compressed.yade.gz`` beside it),
        or a ``.yade.gz`` scene with six walls.
    out : str
        Triaxial product ``.h5``.
    P : float
        Confining and mean pressure [Pa].
    inertial_number : float
        Target I = ε̇ d sqrt(ρ/P) of the shear.
    model : str or None
        Contact model (None: the compressed product's).
    dt_safety : float
        GlobalStiffnessTimeStepper safety coefficient (fraction of the critical step).
    damping : float
        NewtonIntegrator local damping.
    record_strain : float
        Deviatoric strain between records.
    max_strain : float
        Deviatoric-strain limit (:data:`yade_scripts.scene.params.MAX_STRAIN`).
    plateau_margin : float
        Deviatoric strain the record must extend past the plateau onset before stopping.
    control_every : int
        Steps between two updates of the lateral stress goals.
    p_tol : float
        Relative deviation of p from P that stops the run as unstable.
    p_gain : float
        Integral gain of the lateral-stress control (per tick, on 3/2 (p − P)).
    vtk : tuple of float
        Deviatoric strains of the VTK snapshots.
    labels : tuple of (str, value)
        Extra ``/parameters`` (provenance of a sweep line, e.g. ``("packing", "aniso")``).
    summary_json : str, optional
        JSON summary path (default: the product path with ``.json``).
    confined_checkpoint : str, optional
        Also save the confined state there (``.yade.gz``; the benchmark starts from it).
    preparation : {"settle+compress", "none"}
        ``"none"``: ``compressed`` is a packing product, checked
        (:func:`yade_scripts.packing.check.check`) and confined and sheared as it is.
    rotations : {"free", "blocked"}
        ``"blocked"`` fixes every sphere's rotations (``blockedDOFs = "XYZ"``): the closed
        forms of rigid lattices (Thornton's fcc peak) assume it; not the physics of beads.
    periodic : {"refuse", "walls"}
        A packing tested as it is with periodic axes: refused, or walled at the outermost spheres.
    mu : float, optional
        Interparticle friction of a packing tested as it is (default the glass beads' 0.2).
    max_confine_strain : float
        A packing tested as it is is refused after confinement if its volumetric strain
        |ε_v| exceeded this (the confined state would no longer be the user's) ...
    min_coordination : float
        ... or if its coordination number (particle contacts) is below this.
    confine_record_every : int
        Steps between two records of the confinement path (``confine_*`` series: p, φ,
        Z, ε, sliding fraction, mobilised friction); a multiple of ``control_every``; the
        first control tick and the confined state are always recorded; 0 records nothing.
    consolidation : {"ramp", "step"}
        How the walls load the prepared state to P (``CONSOLIDATION=``). ``"ramp"`` (default):
        the wall goals go geometrically from the compressed state's mean pressure (its last
        record) to P, ``ramp_steps_per_decade`` steps per decade of pressure, a slow isotropic
        loading whose path the confinement record follows. ``"step"``: the goals are set to −P
        at once (the servo loads within ~50 steps and the packing settles after). A packing
        tested as it is (``preparation="none"``) has no prepared pressure and takes the step.
    ramp_steps_per_decade : int
        The ramp's rate (:data:`RAMP_STEPS_PER_DECADE`).
    confine_ramp_steps : int or None
        None (default): the consolidation's (0 for the step, the ramp's length from its rate);
        0: a step; > 0: a ramp of this many steps whatever the pressures (the earlier knob).
    soften_drop, soften_strain, soften_steady : float
        The softening stop (:mod:`yade_scripts.stages.triaxial.softening`): with no q_T plateau
        found, the shear stops once q/p has fallen steadily, over the last ``soften_strain``
        after its peak, to at least ``soften_drop`` below it, by ``soften_steady`` times the
        records' scatter.
    creep_tol, creep_window, creep_strain, creep_max_steps
        The confinement's equilibration (:mod:`~yade_scripts.stages.triaxial.creep`): after the
        wall stresses and the unbalanced force have settled, hold at P until the creep's
        dissipation over the time the shear takes to ``creep_strain`` is below ``creep_tol`` of
        the elastic-limit level (read every ``creep_window`` steps; given up after
        ``creep_max_steps``); ``creep_tol = 0``: no hold.
    confine_frictionless : bool
        Confine with the spheres' friction 0, then switch it on for the shear
        (:func:`yade_scripts.scene.models.set_friction`): the shear starts with no tangential
        force (the crystal's closed form assumes it; docs/yield.md).
    fine_ratio, fine_from : float
        The fine records (:func:`~yade_scripts.stages.triaxial.schedule.next_fine_strain`):
        geometric in ε_q with this ratio − 1 (0: none) from ``fine_from``.
    energy_to : float
        The contact law's dissipation accounting (+9 % per step) is on from the shear's start
        to this ε_q (the fine records' ``fine_friction_dissipation``, NaN after).
    interior_depth : float
        The fine records' ``fine_sliding_interior``: the contacts of spheres this many mean
        diameters from every wall (a Python pass: for small packings; 0: not recorded).
    start_factor, start_from, start_to : float
        The slow start (:func:`~yade_scripts.stages.triaxial.schedule.rate_factor`): the shear
        at ``start_factor`` × its rate to ε_q = ``start_from``, geometric in ε_q to the rate at
        ``start_to`` (``start_factor = 1``: none).
    boundary : {"walls", "periodic"}
        The boundary of the compressed scene (:data:`yade_scripts.core.layout.BOUNDARIES`): six
        walls (TriaxialStressController) or the periodic cell
        (:class:`yade_scripts.scene.boundary.PeriodicCell`; stress from the contacts).
    """

    compressed: str
    out: str
    P: float
    inertial_number: float = 1e-3
    model: str = None
    dt_safety: float = 0.5
    damping: float = 0.2
    record_strain: float = 1e-3
    max_strain: float = PRM.MAX_STRAIN
    plateau_margin: float = 0.01
    control_every: int = 10
    p_tol: float = 0.05
    p_gain: float = 0.05
    vtk: tuple = ()
    labels: tuple = ()
    summary_json: str = None
    confined_checkpoint: str = None
    #: records between two plateau checks, and the fewest records a plateau is looked for in
    plateau_every: int = 5
    plateau_min_records: int = 40
    #: the p drift check starts at this deviatoric strain
    p_tol_after: float = 0.0
    #: instability: E_kin above ke_max P V, unbalanced force above ub_max
    ke_max: float = 0.05
    ub_max: float = 5.0
    #: confinement ends with every wall stress within confine_tol of P and the unbalanced
    #: force below ub_tol, after confine_min_steps and before confine_max_steps
    ub_tol: float = 0.01
    confine_tol: float = 0.005
    confine_min_steps: int = 500
    confine_max_steps: int = 400000
    preparation: str = PREPARATIONS[0]
    rotations: str = ROTATIONS[0]
    periodic: str = "refuse"
    mu: float = None
    max_confine_strain: float = 0.01
    min_coordination: float = 2.0
    boundary: str = "walls"
    confine_record_every: int = 50
    confine_ramp_steps: int = None
    consolidation: str = "ramp"
    ramp_steps_per_decade: int = RAMP_STEPS_PER_DECADE
    soften_drop: float = softening.SOFTEN_DROP
    soften_strain: float = softening.SOFTEN_STRAIN
    soften_steady: float = softening.SOFTEN_STEADY
    creep_tol: float = 0.01
    creep_window: int = 500
    creep_strain: float = 2e-3
    creep_max_steps: int = 20000
    confine_frictionless: bool = False
    fine_ratio: float = 0.02
    fine_from: float = 1e-5
    energy_to: float = 5e-3
    interior_depth: float = 0.0
    start_factor: float = 0.1
    start_from: float = 8e-4
    start_to: float = 2e-3

    def __post_init__(self):
        if self.model is None:  # the compressed product's
            object.__setattr__(self, "model", _input_model(self.compressed) or models.DEFAULT)
        if self.preparation == "none" and self.confine_ramp_steps is None:
            object.__setattr__(self, "consolidation", "step")     # no prepared pressure to ramp from
        if self.confine_ramp_steps is not None and self.consolidation == "ramp":
            object.__setattr__(self, "consolidation", "ramp" if self.confine_ramp_steps else "step")
        object.__setattr__(self, "vtk", tuple(sorted(float(x) for x in self.vtk)))

    def validate(self):
        """Check the ranges (:data:`yade_scripts.scene.params.RANGES`); return ``self``."""
        PRM.validate_triaxial(self.P, self.inertial_number, self.model, dt_safety=self.dt_safety,
                              max_strain=self.max_strain, record_strain=self.record_strain)
        PRM.validate_choice("BOUNDARY", self.boundary, BOUNDARIES)
        PRM.validate_choice("PREP", self.preparation, PREPARATIONS)
        if self.boundary != "walls" and self.preparation == "none":
            raise PRM.ParameterError(f"BOUNDARY={self.boundary}: a packing tested as it is (PREP=none) is walled; "
                                     f"the periodic cell takes a prepared state (python -m yade_scripts.stages.cell)")
        PRM.validate_choice("ROTATIONS", self.rotations, ROTATIONS)
        self._validate_confinement()
        self._validate_softening()
        self._validate_small_strain()
        self._validate_input()
        return self

    def _validate_softening(self):
        """The softening stop's stated fraction, strain window and steadiness."""
        for name, ok, allowed in (("soften_drop", 0 < self.soften_drop < 1, "0 < soften_drop < 1"),
                                  ("soften_strain", 0 < self.soften_strain <= 1, "0 < soften_strain ≤ 1"),
                                  ("soften_steady", self.soften_steady > 0, "soften_steady > 0")):
            if not ok:
                raise PRM.ParameterError(f"{name}={getattr(self, name)!r}: allowed {allowed} (the softening stop, "
                                         f"yade_scripts/stages/triaxial/softening.py)")

    def _validate_confinement(self):
        """The confinement record's period and the confining ramp."""
        cre = self.confine_record_every
        if not isinstance(cre, (int, np.integer)) or cre < 0 or cre % self.control_every:
            raise PRM.ParameterError(f"CONFINE_RECORD_EVERY={cre!r}: allowed 0 (no confinement record) or a "
                                     f"positive multiple of control_every = {self.control_every} steps")
        PRM.validate_choice("CONSOLIDATION", self.consolidation, PRM.CONSOLIDATIONS)
        PRM.validate_knobs(ramp_steps_per_decade=self.ramp_steps_per_decade)
        ramp = 0 if self.confine_ramp_steps is None else self.confine_ramp_steps
        if not isinstance(ramp, (int, np.integer)) or not 0 <= ramp <= self.confine_max_steps // 2:
            raise PRM.ParameterError(f"CONFINE_RAMP_STEPS={ramp!r}: allowed 0 (a step to P) to "
                                     f"{self.confine_max_steps // 2} (half the confinement's step limit)")
        if ramp and self.consolidation == "step":
            raise PRM.ParameterError(f"CONFINE_RAMP_STEPS={ramp} with CONSOLIDATION=step: a ramp is the ramp "
                                     f"consolidation; allowed: CONSOLIDATION=ramp, or 0 steps")
        if self.consolidation == "ramp" and self.preparation == "none":
            raise PRM.ParameterError("CONSOLIDATION=ramp: a ramp starts from a prepared state's pressure; "
                                     "a packing tested as it is (PREP=none) has none (allowed: CONSOLIDATION=step)")
        if ramp and self.preparation == "none":
            raise PRM.ParameterError(f"CONFINE_RAMP_STEPS={ramp}: a ramp starts from a prepared state's pressure; "
                                     f"a packing tested as it is (PREP=none) has none")

    def _validate_small_strain(self):
        """The equilibration, the fine records and the slow start (docs/yield.md)."""
        checks = (("CREEP_TOL", self.creep_tol, 0 <= self.creep_tol, "≥ 0 (0: no hold at P)"),
                  ("CREEP_WINDOW", self.creep_window, self.creep_window >= self.control_every,
                   f"≥ control_every = {self.control_every} steps"),
                  ("CREEP_STRAIN", self.creep_strain, 0 < self.creep_strain <= 0.1, "0 < creep_strain ≤ 0.1"),
                  ("CREEP_MAX_STEPS", self.creep_max_steps, 0 <= self.creep_max_steps <= self.confine_max_steps,
                   f"0 to confine_max_steps = {self.confine_max_steps}"),
                  ("FINE_RATIO", self.fine_ratio, 0 <= self.fine_ratio <= 1, "0 (none) to 1"),
                  ("FINE_FROM", self.fine_from, 0 < self.fine_from < self.record_strain,
                   f"0 < fine_from < record_strain = {self.record_strain:g}"),
                  ("ENERGY_TO", self.energy_to, 0 <= self.energy_to <= 1, "0 to 1"),
                  ("INTERIOR_DEPTH", self.interior_depth, 0 <= self.interior_depth <= 10, "0 (off) to 10 diameters"),
                  ("START_FACTOR", self.start_factor, 0 < self.start_factor <= 1, "0 < start_factor ≤ 1 (1: none)"),
                  ("START_FROM, START_TO", (self.start_from, self.start_to), 0 < self.start_from < self.start_to,
                   "0 < start_from < start_to"))
        for name, value, ok, allowed in checks:
            if not ok:
                raise PRM.ParameterError(f"{name}={value!r}: allowed {allowed}")

    def _validate_input(self):
        """A packing tested as it is: checked before any step, its friction in range; a
        prepared state keeps its own friction."""
        if self.preparation == "none":
            packing_check.check(self.compressed, periodic=self.periodic)   # before any step
            if self.mu is not None and not 0.0 <= float(self.mu) <= 1.0:
                raise PRM.ParameterError(f"mu={self.mu!r}: allowed 0 ≤ mu ≤ 1")
        elif self.mu is not None:
            raise PRM.ParameterError(f"mu={self.mu!r}: a prepared state keeps the friction it was compressed "
                                     f"with; mu is for a packing tested as it is (PREP=none)")

    def ramp_steps(self, p0):
        """Steps of the consolidation's ramp from the prepared pressure ``p0`` [Pa] to P (0: a step).

        The ramp's own length if ``confine_ramp_steps`` is given, else ``ramp_steps_per_decade``
        × |log10(P/p0)|, capped at half the confinement's step limit.
        """
        if self.consolidation == "step":
            return 0
        if self.confine_ramp_steps is not None:
            return int(self.confine_ramp_steps)
        n = int(round(self.ramp_steps_per_decade * abs(math.log10(self.P / p0))))
        return min(n, self.confine_max_steps // 2)

    def material(self):
        """The glass beads' material of a packing tested as it is, at ``mu`` if given."""
        return models.GLASS if self.mu is None else dataclasses.replace(models.GLASS, mu=float(self.mu))


def product_of(path):
    """The product ``.h5`` beside a checkpoint ``x.yade.gz`` (a ``.h5`` is returned as is)."""
    return path if path.endswith(".h5") else path[: -len(".yade.gz")] + ".h5"


def input_pressure(path):
    """Mean pressure [Pa] of the last record of the compressed product beside ``path``."""
    h5 = product_of(path)
    try:
        with Product(h5) as p:
            p0 = float(p.series("mean_pressure")[2][-1])
    except (FileNotFoundError, KeyError, IndexError) as e:
        raise PRM.ParameterError(f"CONFINE_RAMP_STEPS: the ramp starts from the compressed state's pressure, "
                                 f"and {h5} has none ({e})") from None
    if not p0 > 0:
        raise PRM.ParameterError(f"CONFINE_RAMP_STEPS: the compressed state {h5} has p = {p0} Pa; a ramp needs p > 0")
    return p0


def _input_model(path):
    """The contact model the input was made with: its product's ``/parameters`` model, else
    the name of its folder (``runs/<run>/<model>/``), else None."""
    h5 = product_of(path)
    if os.path.exists(h5):
        with Product(h5) as p:
            m = p.parameters.get("model")
        if m in models.MODELS:
            return m
    d = os.path.basename(os.path.dirname(os.path.abspath(path)))
    return d if d in models.MODELS else None
