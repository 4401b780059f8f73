"""Confinement to P and triaxial compression at constant mean pressure (Sec. III D).

    python -m yade_scripts.stages.triaxial --compressed runs/aniso-N2000-s1/hertz/compressed.h5 \\
        --P-kPa 800 --I 1e-3 --out runs/aniso-N2000-s1/hertz/triax_P800_I1e-3.h5

A packing tested as it is (no settling, no compression; docs/own-packing.md, "Bringing your own
packing")::

    python -m yade_scripts.stages.triaxial --packing runs/packings/crystal-fcc-c3.h5 --prep none \
        --P-kPa 100 --I 1e-5 [--rotations blocked] --out runs/user-.../hertz-none/triax_P100_I1e-5.h5

A table line runs through the table runner (``python -m yade_scripts.batch``), which builds
its prepared state first; the stage refuses to run with ``YADE_BATCH`` set.

Protocol (docs/triaxial.md, "Protocol"):

1. *confine* — the six walls stress-controlled (TriaxialStressController,
   ``stressMask=7``, goals −P, tension-positive) until every wall stress is within
   ``confine_tol`` of P and the unbalanced force is below ``ub_tol``.
2. *shear* — z (gravity, loading axis) strain-rate controlled, ``goal3 = −ε̇`` (negative:
   compression in YADE's tension-positive convention; TSC moves the z walls at
   ∓½ goal3 × depth), ε̇ = I sqrt(P/ρ)/d; x and y stress-controlled with
   ``goal1 = goal2 = σ_lat = (−3P − σ_zz)/2`` updated every ``control_every`` steps from the
   wall stress, so that p = −(σ_xx + σ_yy + σ_zz)/3 stays at P. Records every
   ``record_strain`` of deviatoric strain; stops once :func:`postprocess.yieldpoint.plateau.detect_plateau`
   finds the q_T plateau and the strain is ``plateau_margin`` past its onset, once q/p has
   peaked and keeps softening with no plateau found (:mod:`~yade_scripts.stages.triaxial.softening`),
   or at ``max_strain``.

The modules, each building on the ones before it:

* :mod:`~yade_scripts.stages.triaxial.config` — :class:`TriaxialConfig` (the knobs) and its validation;
* :mod:`~yade_scripts.stages.triaxial.records` — when a record is due, the curves, the p statistics;
* :mod:`~yade_scripts.stages.triaxial.softening` — the softening stop's verdict (pure numpy);
* :mod:`~yade_scripts.stages.triaxial.checks` — the instability checks and the as-is refusal;
* :mod:`~yade_scripts.stages.triaxial.phases` — :class:`Confine` and :class:`Shear`;
* :mod:`~yade_scripts.stages.triaxial.summary` — the ``/summary``, its JSON and the yield line;
* :mod:`~yade_scripts.stages.triaxial.stage` — :class:`TriaxialStage` and :func:`run_triaxial`;
* :mod:`~yade_scripts.stages.triaxial.cli` — :func:`main`, the command line (``__main__``).
"""
from __future__ import annotations

# the public names importers use (``from yade_scripts.stages.triaxial import run_triaxial``),
# and the skeleton's names the single module re-exported
from yade_scripts.stages.skeleton import (CARRIED_PARAMETERS, Instability, Interrupted, Phase, RunControl,  # noqa: F401
                                          Stage, at_first_tick, exit_status, input_checkpoint, input_parameters)
from yade_scripts.stages.triaxial.cli import main
from yade_scripts.stages.triaxial.config import PREPARATIONS, ROTATIONS, TriaxialConfig, input_pressure
from yade_scripts.stages.triaxial.phases import Confine, Shear
from yade_scripts.stages.triaxial.records import EARLY_STRAINS, next_record_strain
from yade_scripts.stages.triaxial.stage import VTK_LABEL, TriaxialStage, run_triaxial
from yade_scripts.stages.triaxial.summary import yield_line

__all__ = ["EARLY_STRAINS", "PREPARATIONS", "ROTATIONS", "VTK_LABEL", "Confine", "Shear", "TriaxialConfig",
           "TriaxialStage", "input_pressure", "main", "next_record_strain", "run_triaxial", "yield_line"]
