"""The end of a triaxial test: its ``/summary`` (how it stopped, how well p was held, the
yield point and the peak), the JSON beside the product, and the printed yield line.
"""
from __future__ import annotations

import math

import numpy as np

from postprocess.contract import schema, units
from postprocess.contract.atomic import atomic_write_json
from postprocess.yieldpoint import elastic
from postprocess.yieldpoint import peak as PK
from postprocess.yieldpoint import plateau
from yade_scripts.scene import params as PRM
from yade_scripts.stages.provenance import input_parameters
from yade_scripts.stages.triaxial import creep
from yade_scripts.stages.triaxial.records import detect, pstats_summary


def summary(st, reasons):
    """The ``/summary`` of the triaxial stage ``st`` whose phases stopped for ``reasons``."""
    yp, reached, why_not = yield_point(st)
    s = run_entries(st, reasons, reached)
    s.update(PK.summary(st.meta.get("peak", PK.start())))
    s.update(creep.summary(st.meta))
    if st.fine is not None:
        s.update(st.fine.summary())
    if why_not:
        s["yield_not_reached_reason"] = why_not
    if yp is not None:
        s.update(yield_entries(yp))
    s[schema.OUTSIDE_TESTED] = outside_tested_range(st.cfg, st.spheres.ids.size)
    return s


def outside_tested_range(cfg, n):
    """The ``/summary`` entry :data:`~postprocess.contract.schema.OUTSIDE_TESTED` of a run of ``cfg`` on
    ``n`` spheres: why its P, I or N lie outside the tested ranges (``""`` if they do not).

    N is the packing's (the make variable; a periodic cell shears a slab of fewer spheres) and
    only counts for a prepared state: its tested range is where the preparation keeps its
    fabric, which says nothing of a packing tested as it is (``PREP=none``).
    """
    N = None if cfg.preparation == "none" else input_parameters(cfg.compressed).get("N", n)
    return PRM.outside_tested_range(P=cfg.P, inertial_number=cfg.inertial_number, N=N)


def yield_point(st):
    """The yield point of the stage's curves: the one that stopped the shear, else the
    detector's final answer or its partial estimate.

    Returns
    -------
    yp : postprocess.yieldpoint.plateau.YieldPoint or None
    reached : bool
        The plateau was found.
    why_not : str or None
        Why it was not.
    """
    if st.yield_point is not None:
        return st.yield_point, True, None
    try:
        return detect(st.curves), True, None
    except plateau.PlateauNotReached as e:
        return e.partial, False, str(e)
    except ValueError as e:
        return None, False, str(e)


def run_entries(st, reasons, reached):
    """How the run went: stop reasons, steps, p's deviation from P (every tick and at the
    records), whether the yield point was ``reached``, the confinement and the cost of the
    shear (this run's part of it)."""
    c, meta, cfg = st.curves, st.meta, st.cfg
    ps = pstats_summary(meta["pstats"])
    p_rec = np.asarray(c["p"][1:] if len(c["p"]) > 1 else c["p"], float)
    dev_rec = (p_rec - cfg.P) / cfg.P if len(p_rec) else np.array([np.nan])
    timing = meta.get("shear_timing", {})
    confine = meta.get("confine", {})
    return {"stop_reason": reasons.get("shear", ""), "confine_stop": reasons.get("confine", ""),
            "confine_steps": confine.get("steps"), "phi_confined": confine.get("phi"),
            "shear_records": len(c["eq"]), "eps_q_final": c["eq"][-1] if c["eq"] else None,
            "p_dev_max": ps["max"], "p_dev_rms": ps["rms"], "p_dev_mean": ps["mean"], "p_dev_samples": ps["n"],
            "p_dev_max_records": float(np.max(np.abs(dev_rec))),
            "p_dev_rms_records": float(np.sqrt(np.mean(dev_rec ** 2))),
            "steps_total": int(st.O.iter - meta["iter0"]), "yield_reached": bool(reached),
            "shear_steps_last_run": timing.get("steps"), "shear_seconds_last_run": timing.get("seconds"),
            "shear_hook_seconds_last_run": timing.get("hook_seconds"),
            "shear_record_seconds_last_run": timing.get("record_seconds"),
            "shear_plateau_seconds_last_run": timing.get("plateau_seconds"),
            "particle_steps_per_second": (timing["steps"] * st.spheres.ids.size / timing["seconds"])
            if timing else None,
            "confine_eps_v": confine.get("eps_v"),
            "confine_records": meta.get("confine_records", 0),
            "confine_coordination": confine.get("coordination")}


def yield_entries(yp):
    """The ``yield_*`` entries of a yield point: strain, q_T, p, q, q/p and their errors."""
    p, q = yp.p, yp.q
    ps_, qs_ = yp.p_stderr or 0.0, yp.q_stderr or 0.0
    ratio = q / p if p else float("nan")
    # the detector's error of q/p: the window errors and the onset's share, with p and q
    # correlated through the onset (postprocess.yieldpoint.plateau.YieldPoint.q_over_p_stderr)
    ratio_se = yp.q_over_p_stderr if yp.q_over_p_stderr is not None else (
        abs(ratio) * math.sqrt((qs_ / q) ** 2 + (ps_ / p) ** 2) if p and q else float("nan"))
    return {"yield_criterion": yp.criterion, "yield_eps_q": yp.strain, "yield_qT": yp.value,
            "yield_qT_stderr": yp.stderr, "yield_p": p, "yield_p_stderr": ps_, "yield_q": q,
            "yield_q_stderr": qs_, "yield_q_over_p": ratio, "yield_q_over_p_stderr": ratio_se,
            "yield_index": yp.index, "yield_eps_q_stderr": yp.onset_stderr,
            "yield_eps_q_lo": yp.onset_lo, "yield_eps_q_hi": yp.onset_hi}


def yield_line(s, P):
    """What the stage prints at its end: the elastic limit (the yield point), the q_T plateau
    at ``P`` [Pa], the peak and how well p was held (``s`` its ``/summary``), and on a second
    line the warning of a run outside the tested ranges (:func:`postprocess.contract.schema.untested_warning`)."""
    limit = elastic.text(s)
    warning = schema.untested_warning(s)
    return (limit + "; " if limit else "") + plateau_line(s, P) + (f"\n{warning}" if warning else "")


def plateau_line(s, P):
    """The q_T plateau at ``P`` [Pa], the peak and how well p was held, in words."""
    peak = PK.text(s)
    if "yield_p" not in s:
        return (f"no yield point ({s.get('yield_not_reached_reason', 'too few records')})"
                + (f"; {peak}" if peak else ""))
    tag = "" if s["yield_reached"] else " (PLATEAU NOT REACHED: partial estimate)"
    return (f"q_T plateau at P = {units.kPa(P):g} kPa{tag}: p = {units.kPa(s['yield_p']):.2f} ± "
            f"{units.kPa(s['yield_p_stderr']):.2f} kPa, q = {units.kPa(s['yield_q']):.2f} ± "
            f"{units.kPa(s['yield_q_stderr']):.2f} kPa, q/p = {s['yield_q_over_p']:.4f} ± "
            f"{s['yield_q_over_p_stderr']:.4f} (q_T plateau from ε_q = {s['yield_eps_q']:.4f}); "
            f"{peak + '; ' if peak else ''}p held within max {s['p_dev_max']:.2%}, rms {s['p_dev_rms']:.2%}")


def jsonable(v):
    """``v`` with numpy arrays and scalars turned into lists and Python numbers (for JSON)."""
    if isinstance(v, dict):
        return {k: jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def write_json(path, product, parameters, s):
    """The JSON summary beside the product: its path, ``/parameters`` and ``/summary``."""
    atomic_write_json(path, {"product": product, "parameters": jsonable(parameters), "summary": s},
                      default=jsonable)
