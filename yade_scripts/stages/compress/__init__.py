"""Preparation of the tested state from a settled packing (Sec. III C of the paper).

    python -m yade_scripts.stages.compress --settled runs/aniso-N2000-s1/hertz/settled.h5 \\
        --model hertz --out runs/aniso-N2000-s1/hertz/compressed.h5 [--preparation handover|dense|compaction]
    python -m yade_scripts.stages.compress --report runs/aniso-N2000-s1/hertz/compressed.h5

Three preparations (``preparation``; docs/compress.md has the measurements
behind every choice):

``handover`` (default) — the load hand-over, friction kept at the material's μ:

1. *load* — the top wall is moved onto the settled heap; with the settling's gravity still
   on and the floor fixed, the top wall's stress goal rises linearly from 0 to
   ``p_handover`` (200 kPa) over ``load_steps``, the lateral walls' from their settled
   stress, never above the mean vertical wall stress (a lateral stress that runs ahead of
   the vertical one erases the fabric). Walls at TSC's full speed (``wall_speed`` = 1 m/s:
   slow walls that lag their goals erase it too).
2. *fade* — gravity falls linearly to 0 over ``fade_steps`` under the servo at
   ``p_handover``; then the floor is released.
3. *hold* — all six walls stress-controlled at ``p_handover`` until the unbalanced force
   is below ``ub_tol`` with every wall stress within ``servo_tol`` of the goal.

A packing settled without gravity (the isotropic cube) takes the same route with all six
walls moving from the start and nothing to fade.

``dense`` — the hand-over, then *densify*: frictionless (μ = 0) under the same servo
until the bulk solid fraction reaches ``phi_bulk_target`` (0.636), then *hold* with μ
restored. Reaches the paper's φ ≈ 0.64 in the bulk and erases the fabric: density and
fabric can be varied apart.

``compaction`` — the earlier strain-rate compaction, kept for comparison:

1. *compact* — all six walls move at one strain rate (TriaxialStressController,
   ``stressMask=0``, ``internalCompaction=False``), gravity off, with the friction lowered
   to ``mu_compaction`` (default 0: the reduced-friction compaction of YADE's triaxial
   examples, ``examples/triax-tutorial/script-session1.py``). The wall rate is scaled by
   ``max(0, 1 − p/p_cap)`` so that the pressure stays below ``p_cap`` and the assembly
   rearranges instead of building a dynamic pressure. Ends at φ ≥ ``phi_target``, or
   *jammed* (over a window in which the unthrottled walls would compact by 0.5 %, p stayed
   above p_cap/2 and φ grew by less than a tenth of that), or at the *creep limit*
   (``creep_strain`` of nominal volumetric strain since p first reached p_cap/2). In a
   walled box φ = 0.64 is out of reach even for frictionless spheres (docs/compress.md); the
   φ reached is reported.
2. *relax* — ``relax="walls"`` (Hertz's default): the walls stop and the assembly relaxes
   at fixed volume until the unbalanced force is small. ``relax="servo"`` (the linear
   model's default): the walls are stress-controlled at ``p_cap`` instead (``stressMask=7``),
   so the network stays loaded while it relaxes. A frictionless assembly below isostaticity
   (k < 6) unjams at fixed volume: the linear model's does (k 4.06 → 0.20, docs/compress.md),
   Hertz's keeps its contacts but loses most of its pressure; under the servo both keep
   their load.
3. friction restored to the material's μ, a last record, the checkpoint
   ``compressed.yade.gz`` for the triaxial stage, and the product ``compressed.h5``.

The strain rate is set by an inertial number at the reference pressure ``p_cap``:
ε̇ = I sqrt(p_cap / ρ) / d.

Every record carries φ of the box (``solid_fraction``) and of the bulk
(``solid_fraction_bulk``, :func:`postprocess.contract.measures.bulk_solid_fraction`); the summary
``preparation``, ``phi_reached`` (box), ``phi_bulk_final``, ``fabric_eps_final``,
``coordination_final``, ``p_final`` and each phase's stop reason.

The modules, each building on the ones before it:

* :mod:`~yade_scripts.stages.compress.config` — :class:`CompressConfig` (the knobs) and its validation;
* :mod:`~yade_scripts.stages.compress.handover` — :class:`Load`, :class:`Fade`, :class:`Hold`
  (the hand-over; ``Hold(densify=True)`` is the dense preparation's *densify*);
* :mod:`~yade_scripts.stages.compress.compaction` — :class:`Compact`, :class:`Relax`;
* :mod:`~yade_scripts.stages.compress.stage` — :class:`CompressStage` and :func:`run_compress`;
* :mod:`~yade_scripts.stages.compress.report` — :func:`report_line` (``--report``, no YADE);
* :mod:`~yade_scripts.stages.compress.cli` — :func:`main`, the command line (``__main__``).
"""
from __future__ import annotations

# the public names importers use (``from yade_scripts.stages.compress import run_compress``),
# and the skeleton's names the single module re-exported
from yade_scripts.stages.compress.cli import main
from yade_scripts.stages.compress.compaction import Compact, Relax
from yade_scripts.stages.compress.config import CompressConfig
from yade_scripts.stages.compress.handover import Fade, Hold, Load
from yade_scripts.stages.compress.report import report_line
from yade_scripts.stages.compress.stage import CompressStage, run_compress, settled_gravity
from yade_scripts.stages.skeleton import (CARRIED_PARAMETERS, Instability, Interrupted, Phase, RunControl,  # noqa: F401
                                          Stage, at_first_tick, exit_status, input_checkpoint, input_parameters)

__all__ = ["Compact", "CompressConfig", "CompressStage", "Fade", "Hold", "Load", "Relax", "input_checkpoint", "main",
           "report_line", "run_compress", "settled_gravity"]
