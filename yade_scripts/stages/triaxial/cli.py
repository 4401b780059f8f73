"""Confinement to P and triaxial compression at constant mean pressure (Sec. III D).

The command line of the triaxial stage (``python -m yade_scripts.stages.triaxial``, the
Makefile's ``make triaxial``): the arguments become one :class:`TriaxialConfig` (SI), run by
:func:`run_triaxial`; errors become the skeleton's exit statuses.
"""
from __future__ import annotations

import argparse
import os

from postprocess.contract import units
from yade_scripts.scene import models
from yade_scripts.scene import params as PRM
from yade_scripts.stages.skeleton import exit_status
from yade_scripts.stages.triaxial import softening
from yade_scripts.stages.triaxial.config import PREPARATIONS, RAMP_STEPS_PER_DECADE, ROTATIONS, TriaxialConfig
from yade_scripts.stages.triaxial.stage import run_triaxial


def parser():
    """The argument parser of ``python -m yade_scripts.stages.triaxial``."""
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.stages.triaxial", description=__doc__.split("\n")[0])
    ap.add_argument("--compressed", help="compressed product .h5 (checkpoint .yade.gz beside it)")
    ap.add_argument("--packing", help="packing product .h5 to confine and shear as it is (with --prep none)")
    ap.add_argument("--prep", default=PREPARATIONS[0], help=f"{' | '.join(PREPARATIONS)} (default %(default)s)")
    ap.add_argument("--boundary", default="walls",
                    help="walls | periodic: the compressed scene's boundary (default %(default)s)")
    ap.add_argument("--rotations", default=ROTATIONS[0],
                    help="free | blocked (blocked: a verification aid, docs/own-packing.md; default %(default)s)")
    ap.add_argument("--periodic", default="refuse",
                    help="periodic axes of a packing tested as it is: refuse | walls (default %(default)s)")
    ap.add_argument("--mu", type=float, default=None,
                    help="interparticle friction of a packing tested as it is (default 0.2, glass)")
    ap.add_argument("--out", help="triaxial product .h5")
    ap.add_argument("--P-kPa", type=float, default=800.0, help="confining = mean pressure [kPa]")
    ap.add_argument("--I", dest="inertial_number", type=float, default=1e-3, help="inertial number of the shear")
    ap.add_argument("--model", default=None, help=f"{' | '.join(models.NAMES)} (default: the compressed product's)")
    ap.add_argument("--dt-safety", type=float, default=0.5)
    ap.add_argument("--damping", type=float, default=0.2)
    ap.add_argument("--record-strain", type=float, default=1e-3)
    ap.add_argument("--max-strain", type=float, default=PRM.MAX_STRAIN,
                    help="deviatoric-strain limit (default %(default)s; docs/study.md)")
    ap.add_argument("--plateau-margin", type=float, default=0.01)
    ap.add_argument("--soften-drop", type=float, default=softening.SOFTEN_DROP,
                    help="softening stop: q/p at least this fraction below its peak (default %(default)s)")
    ap.add_argument("--soften-strain", type=float, default=softening.SOFTEN_STRAIN,
                    help="... falling steadily over this deviatoric strain after it (default %(default)s)")
    ap.add_argument("--control-every", type=int, default=10)
    ap.add_argument("--confine-record-every", type=int, default=50,
                    help="steps between records of the confinement path (0: none; default %(default)s)")
    ap.add_argument("--consolidation", default="ramp",
                    help="ramp | step: the loading from the compressed state's p to P (default %(default)s: a "
                         "geometric ramp of the wall goals; docs/preparations.md)")
    ap.add_argument("--ramp-steps-per-decade", type=int, default=RAMP_STEPS_PER_DECADE,
                    help="the ramp's steps per decade of pressure (default %(default)s)")
    ap.add_argument("--confine-ramp-steps", type=int, default=None,
                    help="steps of the ramp whatever the pressures (0: a step to P; default: from the rate)")
    small_strain_arguments(ap)
    ap.add_argument("--vtk", default="", help='deviatoric strains of VTK snapshots, e.g. "0 0.01 0.05"')
    ap.add_argument("--checkpoint-minutes", type=float, default=3.0)
    ap.add_argument("--progress-seconds", type=float, default=10.0)
    ap.add_argument("--no-result", action="store_true",
                    help="print no result at the end (make triaxial prints the product's: postprocess/figures/fig_run.py --print)")
    return ap


def small_strain_arguments(ap):
    """The equilibration, the fine records and the slow start (docs/yield.md); their defaults
    are :class:`TriaxialConfig`'s."""
    d = TriaxialConfig.__dataclass_fields__
    for flag, kind, text in (
            ("--creep-tol", float, "hold the confined state at P until its creep over the elastic range is below this "
                                   "share of the elastic-limit level (0: no hold)"),
            ("--creep-max-steps", int, "steps at P after which the hold gives up"),
            ("--fine-ratio", float, "geometric ratio − 1 of the fine records' ε_q spacing (0: none)"),
            ("--energy-to", float, "ε_q to which the contact law's dissipation accounting is on"),
            ("--interior-depth", float, "record the sliding of the contacts this many mean diameters from the walls "
                                        "(0: not; for small crystals)"),
            ("--start-factor", float, "slow start: the shear's rate over its target's at the start (1: none)"),
            ("--start-from", float, "slow start: ε_q to which the start rate holds"),
            ("--start-to", float, "slow start: ε_q at which the target rate is reached")):
        name = flag[2:].replace("-", "_")
        ap.add_argument(flag, type=kind, default=d[name].default, help=f"{text} (default %(default)s)")
    ap.add_argument("--confine-frictionless", action="store_true",
                    help="confine with friction 0, switched on for the shear (no tangential force at its start)")


def small_strain_knobs(a):
    """The parsed small-strain arguments as :class:`TriaxialConfig` fields."""
    names = ("creep_tol", "creep_max_steps", "fine_ratio", "energy_to", "interior_depth", "start_factor",
             "start_from", "start_to", "confine_frictionless")
    return {k: getattr(a, k) for k in names}


def source(ap, a):
    """The input of the parsed arguments ``a``: ``--packing`` with ``--prep none``, else
    ``--compressed`` (a wrong combination is a usage error of ``ap``)."""
    if a.prep == "none":
        if not a.packing or a.compressed:
            ap.error("--prep none takes --packing (a packing product), not --compressed")
        src = a.packing
    else:
        if a.packing:
            ap.error("--packing is for --prep none; a prepared state is given by --compressed")
        src = a.compressed
    if not src or not a.out:
        ap.error("--compressed (or --packing with --prep none) and --out are required")
    return src


def main(argv=None):
    """Run the triaxial stage from the command line; return its exit status."""
    ap = parser()
    a = ap.parse_args(argv)

    def run():
        if os.environ.get("YADE_BATCH"):
            raise PRM.ParameterError("YADE_BATCH is set: a table line runs through the table runner, "
                                     "`YADE_BATCH=TABLE:LINE python -m yade_scripts.batch` (or make batch LINES=...)")
        src = source(ap, a)
        vtk = tuple(float(x) for x in a.vtk.replace(",", " ").split())
        run_triaxial(src, a.out, units.from_kPa(a.P_kPa), inertial_number=a.inertial_number,
                     preparation=a.prep, rotations=a.rotations, periodic=a.periodic, mu=a.mu, boundary=a.boundary,
                     model=a.model, dt_safety=a.dt_safety, damping=a.damping, record_strain=a.record_strain,
                     max_strain=a.max_strain, plateau_margin=a.plateau_margin, control_every=a.control_every,
                     soften_drop=a.soften_drop, soften_strain=a.soften_strain,
                     confine_record_every=a.confine_record_every, confine_ramp_steps=a.confine_ramp_steps,
                     consolidation=a.consolidation, ramp_steps_per_decade=a.ramp_steps_per_decade, vtk=vtk,
                     checkpoint_seconds=60 * a.checkpoint_minutes, progress_seconds=a.progress_seconds,
                     report=not a.no_result, **small_strain_knobs(a))
    return exit_status("triaxial", run)
