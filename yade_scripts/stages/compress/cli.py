"""Preparation of the tested state from a settled packing (Sec. III C of the paper).

The command line of the compression stage (``python -m yade_scripts.stages.compress``, the
Makefile's compressed products): the arguments become one :class:`CompressConfig` (SI),
run by :class:`CompressStage`; ``--report PRODUCT`` prints :func:`report_line` instead.
"""
from __future__ import annotations

import argparse
import sys

from postprocess.contract import units
from yade_scripts.scene import models
from yade_scripts.scene import params as PRM
from yade_scripts.stages.compress.config import CompressConfig
from yade_scripts.stages.compress.report import report_line
from yade_scripts.stages.compress.stage import CompressStage
from yade_scripts.stages.skeleton import RunControl, exit_status


def add_arguments(ap):
    """The arguments of a compression run (``--report`` is read before them, by :func:`main`)."""
    ap.add_argument("--settled", required=True, help="settled product .h5 (checkpoint .yade.gz beside it)")
    ap.add_argument("--out", required=True, help="compressed product .h5")
    ap.add_argument("--model", default=models.DEFAULT, help=" | ".join(models.NAMES))
    ap.add_argument("--phi-target", type=float, default=0.64)
    ap.add_argument("--mu-compaction", type=float, default=None,
                    help="friction coefficient during compaction (restored afterwards; default 0, the loose "
                         "route's 0.2)")
    ap.add_argument("--I", dest="inertial_number", type=float, default=1e-3,
                    help="inertial number at p_cap setting the compaction strain rate")
    ap.add_argument("--p-cap-kPa", type=float, default=None,
                    help="stop compaction at this mean pressure if phi_target is out of reach [kPa] (default 50, "
                         "the loose route's p_handover)")
    ap.add_argument("--creep-strain", type=float, default=0.07,
                    help="compaction limit after p first reaches p_cap/2, as nominal volumetric strain")
    ap.add_argument("--relax", default=None,
                    help="end of compaction: walls (at rest, fixed volume) | servo (stress-controlled at p_cap); "
                         "default walls for hertz, servo for linear")
    ap.add_argument("--preparation", default="handover", help=" | ".join(PRM.PREPARATIONS) +
                    " (default handover: walls loaded under gravity, gravity faded; docs/preparations.md)")
    ap.add_argument("--p-handover-kPa", type=float, default=200.0,
                    help="wall stress of the hand-over and of the compressed state [kPa]")
    ap.add_argument("--load-steps", type=int, default=CompressConfig.load_steps,
                    help="steps of the wall ramp to p_handover")
    ap.add_argument("--fade-steps", type=int, default=CompressConfig.fade_steps, help="steps of the gravity fade")
    ap.add_argument("--wall-speed", type=float, default=1.0, help="TriaxialStressController max_vel [m/s]")
    ap.add_argument("--phi-bulk-target", type=float, default=0.636,
                    help="bulk solid fraction the dense preparation densifies to (frictionless)")
    ap.add_argument("--strain-ratio", type=float, default=None,
                    help="strain route: lateral / vertical strain rate (compression-positive; default the "
                         "preparation's)")
    ap.add_argument("--strain-mu", type=float, default=CompressConfig.strain_mu,
                    help="strain route: friction while densifying")
    ap.add_argument("--strain-I", type=float, default=CompressConfig.strain_inertial_number,
                    help="strain route: volumetric inertial number at p_handover setting the rate")
    ap.add_argument("--strain-p-cap-kPa", type=float, default=None,
                    help="strain route: the rate is scaled by max(floor, 1 - p/p_cap) [kPa] (default the "
                         "model's: 300 hertz, 150 linear)")
    ap.add_argument("--strain-throttle-min", type=float, default=None,
                    help="strain route: the floor of the rate's scale (default the model's: 0.1 hertz, 0.02 linear)")
    ap.add_argument("--iso-steps", type=int, default=CompressConfig.iso_steps,
                    help="strain route: steps of the geometric ramp of the goals to p_handover")
    ap.add_argument("--iso-mu", type=float, default=None,
                    help="strain route: friction during that ramp (default the material's; restored after)")
    ap.add_argument("--loose-phi-bulk", type=float, default=CompressConfig.loose_phi_bulk,
                    help="loose route: bulk solid fraction of the dilated packing")
    ap.add_argument("--loose-stir-steps", type=int, default=CompressConfig.loose_stir_steps,
                    help="loose route: steps of the stirring of the dilated gas (0: none)")
    ap.add_argument("--loose-stir-speed", type=float, default=CompressConfig.loose_stir_speed,
                    help="loose route: rms velocity per component of the stirring [m/s]")
    ap.add_argument("--dt-safety", type=float, default=0.5)
    ap.add_argument("--damping", type=float, default=0.2)
    ap.add_argument("--checkpoint-minutes", type=float, default=3.0)
    ap.add_argument("--progress-seconds", type=float, default=10.0)


def _pa(kpa):
    """An optional pressure option [kPa] in Pa (None: unset, the config's default)."""
    return None if kpa is None else units.from_kPa(kpa)


def config(a):
    """The validated :class:`CompressConfig` of the parsed arguments ``a`` (kPa → Pa)."""
    return CompressConfig(a.settled, a.out, a.model, phi_target=a.phi_target, mu_compaction=a.mu_compaction,
                          inertial_number=a.inertial_number,
                          p_cap=_pa(a.p_cap_kPa),
                          dt_safety=a.dt_safety, damping=a.damping, creep_strain=a.creep_strain,
                          relax=a.relax, preparation=a.preparation, p_handover=units.from_kPa(a.p_handover_kPa),
                          load_steps=a.load_steps, fade_steps=a.fade_steps, wall_speed=a.wall_speed,
                          phi_bulk_target=a.phi_bulk_target, strain_ratio=a.strain_ratio, strain_mu=a.strain_mu,
                          strain_inertial_number=a.strain_I, strain_p_cap=_pa(a.strain_p_cap_kPa),
                          strain_throttle_min=a.strain_throttle_min, iso_steps=a.iso_steps, iso_mu=a.iso_mu,
                          loose_phi_bulk=a.loose_phi_bulk, loose_stir_steps=a.loose_stir_steps,
                          loose_stir_speed=a.loose_stir_speed).validate()


def main(argv=None):
    """Run the compression stage (or ``--report PRODUCT``) from the command line; return its exit status."""
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.stages.compress", description=__doc__.split("\n")[0])
    if argv is None:
        argv = sys.argv[1:]
    if argv[:1] == ["--report"]:
        if len(argv) != 2:
            ap.error("--report takes one compressed product")
        print(report_line(argv[1]))
        return 0
    add_arguments(ap)
    a = ap.parse_args(argv)

    def run():
        cfg = config(a)
        CompressStage(cfg, RunControl(60 * a.checkpoint_minutes, a.progress_seconds)).run()
    return exit_status("compress", run)
