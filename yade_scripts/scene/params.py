"""Validation of the compression and triaxial parameters — pure, no YADE.

Every check runs before any YADE work, so a bad ``make triaxial P=-1`` fails in a
fraction of a second with the parameter's name and its allowed range. SI inside:
the CLI converts kPa with :func:`postprocess.contract.units.from_kPa` before calling here.

Messages name a parameter as the caller's user typed it: the validators take
``labels`` (internal name → shown name), :data:`MAKE_NAMES` for the make command line
(``I``, ``PACKING``, ``MODEL``), a table's column names for a yade-batch table.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import sys

import numpy as np

from postprocess.contract import schema
from postprocess.contract.h5md import SchemaError, open_h5, validate
from postprocess.contract.units import from_kPa
from yade_scripts.core import layout, preparations
from yade_scripts.core.errors import ParameterError  # noqa: F401  (the front doors' error, re-exported)
from yade_scripts.scene import models

#: contact models (docs/scene.md: "Contact models")
MODELS = models.NAMES
#: how the isotropic compaction ends (yade_scripts/stages/compress/): walls at rest, or a stress servo at p_cap
COMPACTION_ENDS = ("walls", "servo")
#: named packings of the packings engineer (a path to an ``.h5`` product is also allowed)
PACKINGS = ("aniso", "iso")

#: allowed ranges (inclusive bounds unless noted); name -> (lo, hi, unit, why)
RANGES = {
    "P": (1.0e3, 1.0e8, "Pa", "1 kPa .. 100 MPa: glass beads stay elastic and the time step finite"),
    "inertial_number": (1.0e-6, 0.1, "1", "I > 0.1 is no longer quasi-static; I < 1e-6 never ends"),
    "N": (200, 2_000_000, "1", "Powell deposition needs N >= 200 (its neighbour grid, powell.N_MIN); "
          "iso packings of N = 50 and 100 compress to no contact network (coordination 1.2 and "
          "0.9 < 2, make compress PACKING=iso, measured), N = 150 to Z = 3.3 only"),
    "seed": (0, 2 ** 31 - 1, "1", "a non-negative 32-bit integer"),
    "dt_safety": (1.0e-3, 1.0, "1", "fraction of the critical time step (≤ 1 is stable)"),
    "max_strain": (1.0e-3, 0.5, "1", "deviatoric-strain limit of the shear stage"),
    "phi_target": (0.4, 0.74, "1", "below 0.4 is a gas, 0.74 is the densest sphere packing"),
    "mu_compaction": (0.0, 1.0, "1", "friction coefficient during the isotropic compaction"),
    "record_strain": (1.0e-5, 0.05, "1", "deviatoric strain between two records"),
    "p_handover": (1.0e4, 1.0e7, "Pa", "wall stress at which the gravity fades (docs/compress.md, "
                   "\"Why the route is what it is\"): at 10 kPa the fabric is lost (ε 0.013, measured); above 10 MPa "
                   "glass overlaps are no longer small"),
    "load_steps": (1000, 1_000_000, "1", "steps of the wall ramp to p_handover; fewer than 1000 is an impact"),
    "fade_steps": (0, 1_000_000, "1", "steps over which gravity fades to 0 (0: switched off at once)"),
    "wall_speed": (1.0e-3, 10.0, "m/s", "TriaxialStressController max_vel; its walls move at ≈ 3.75× it, "
                   "and slow walls that lag their goals erase the fabric (docs/compress.md)"),
    "phi_bulk_target": (0.55, 0.66, "1", "bulk solid fraction of the dense preparation; frictionless "
                        "spheres jam at ≈ 0.64 (random close packing)"),
    "strain_ratio": (-3.0, 20.0, "1", "lateral / vertical strain rate of the strain route's densification "
                     "(compression-positive, at a fixed volumetric rate: r < −1/2 moves the vertical walls out); "
                     "beyond −3 and 20 the ratio only adds a lateral (vertical) rate of its own sign"),
    "strain_mu": (0.0, 1.0, "1", "friction coefficient during the strain route's densification (0: docs/"
                  "preparations.md; 0.05 already lets the packing jam at several MPa and unload its fabric)"),
    "strain_inertial_number": (1.0e-5, 1.0e-2, "1", "volumetric inertial number of the strain route's densification "
                               "at p_handover; above 1e-2 it is a shock, below 1e-5 it never ends"),
    "strain_p_cap": (1.0e4, 1.0e7, "Pa", "mean wall stress at which the strain route's densification rate has "
                     "fallen to its floor (rate × max(floor, 1 − p/p_cap))"),
    "strain_throttle_min": (0.01, 1.0, "1", "floor of the strain route's rate throttle (1: no throttle)"),
    "iso_mu": (0.0, 1.0, "1", "friction coefficient while the strain route's isotropization unloads the "
               "deviator; the hold after it restores the material's μ"),
    "iso_steps": (100, 1_000_000, "1", "steps of the geometric ramp of the wall goals to p_handover after the "
                  "strain route's densification; fewer than 100 is an impact"),
    "ramp_steps_per_decade": (100, 1_000_000, "steps", "the consolidation ramp's steps per decade of pressure: "
                              "fewer than 100 is a step (the servo itself needs ~50), more than 10⁶ never ends"),
    "loose_stir_steps": (100, 1_000_000, "1", "steps of the loose route's stirring of its dilated gas (or 0: none)"),
    "loose_stir_speed": (1e-3, 10.0, "m/s", "rms velocity per component of the loose route's stirring; above 10 m/s "
                         "a collision overlaps glass beads by more than 1 %"),
    "loose_phi_bulk": (0.40, 0.62, "1", "bulk solid fraction the loose route dilates the packing to (a gas: below "
                       "the frictional jamming fraction, ≈ 0.6 for μ = 0.2; 0.40 is a dilation by 1.17 of 0.64)"),
}

#: default deviatoric-strain limit of the shear. The q_T plateau onset moves out with the
#: pressure as the Hertz elastic strain does, ∝ P^(2/3) (ε_q ≈ 0.020 at 800 kPa, 0.069 at
#: 5000 kPa; docs/study.md), and MSER needs a steady tail at least as long as the transient,
#: so 0.3 covers P up to ≈ 10 MPa. A run stops as soon as its plateau is found, so the limit
#: only costs runs that have not reached one.
MAX_STRAIN = 0.3

#: steps per decade of pressure of the default consolidation's ramp: doubled, the state at P moved
#: by less than its seed scatter (docs/consolidation.md)
RAMP_STEPS_PER_DECADE = 10_000

#: inertial number above which the shear is no longer quasi-static: the strength it
#: measures is rate-dependent (docs/study.md charts q/p against I)
I_QUASI_STATIC = 3.0e-3

#: tested ranges, inside the allowed ones: a run outside them goes ahead, prints one warning line
#: and its product says ``outside_tested_range`` (the reasons); name -> (lo, hi, unit, why)
TESTED = {
    "N": (2000, 8000, "1", "the anisotropic preparation keeps its fabric from N = 2000 (ε = 0.036 ± 0.003; "
          "at N = 300 it compresses to ε = −0.037, the opposite sign), and the study's largest N is 8000"),
    "inertial_number": (1.0e-5, I_QUASI_STATIC, "1", "above I = 3e-3 the shear is not quasi-static (q/p "
                        "overestimates the quasi-static strength, docs/study.md); below 1e-5 nothing was run"),
    "P": (1.0e5, 5.0e6, "Pa", "the paper's and the campaign's pressures are 100-5000 kPa"),
}


def untested(**values):
    """Why ``values`` (SI; names of :data:`TESTED`, others ignored) are outside the tested ranges.

    Returns
    -------
    list of str
        One reason per value outside its tested range, empty if all are inside.
    """
    out = []
    for name, v in values.items():
        if name not in TESTED or v is None:
            continue
        lo, hi, unit, why = TESTED[name]
        if not lo <= float(v) <= hi:
            shown = f"{float(v) / 1e3:g} kPa" if unit == "Pa" else f"{float(v):g}"
            rng = f"{lo / 1e3:g}-{hi / 1e3:g} kPa" if unit == "Pa" else f"{lo:g}-{hi:g}"
            out.append(f"{MAKE_NAMES.get(name, name)}={shown} is outside the tested {rng}: {why}")
    return out


def outside_tested_range(**values):
    """The ``/summary`` entry :data:`postprocess.contract.schema.OUTSIDE_TESTED` of a product made with
    ``values`` (SI, as :func:`untested`): its reasons joined, ``""`` if every value is inside its tested range."""
    return schema.TESTED_SEPARATOR.join(untested(**values))


#: smallest box edge in mean particle diameters (wall layering dominates below it)
MIN_BOX_DIAMETERS = 4.0
#: solid fraction below which the spheres are too few for their box
MIN_SOLID_FRACTION = 0.20
#: fewest spheres of any scene (a user's packing, a crystal); RANGES["N"] is the floor of the
#: generated packings, whose N the make variable sets
MIN_SCENE_SPHERES = 50


#: the make variable of each parameter (``make triaxial I=... PACKING=...``)
MAKE_NAMES = {"P": "P", "inertial_number": "I", "model": "MODEL", "packing": "PACKING", "N": "N",
              "seed": "SEED"}


def _label(name, labels):
    return (labels or {}).get(name, name)


def _in_range(name, value, lo=None, hi=None, label=None):
    rlo, rhi, unit, why = RANGES[name]
    lo = rlo if lo is None else lo
    hi = rhi if hi is None else hi
    shown = label or name
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{shown}={value!r} is not a number; allowed {lo:g} ≤ {shown} ≤ {hi:g} "
                             f"[{unit}] ({why})") from None
    if not math.isfinite(v) or v < lo or v > hi:
        raise ParameterError(f"{shown}={value!r} [{unit}] is outside the allowed range "
                             f"{lo:g} ≤ {shown} ≤ {hi:g} ({why})")
    return v


def quasi_static_warning(inertial_number):
    """The warning to print when ``inertial_number`` exceeds :data:`I_QUASI_STATIC`, else ``None``.

    Such a run is allowed (a study needs it) but its q/p overestimates the
    quasi-static strength; docs/study.md gives the measured overestimate against I.
    """
    I = float(inertial_number)
    if I <= I_QUASI_STATIC:
        return None
    return (f"WARNING: inertial_number={I:g} > {I_QUASI_STATIC:g}: the shear is not quasi-static and "
            f"q/p will overestimate the quasi-static yield strength (see docs/study.md, inertial number); "
            f"use I <= {I_QUASI_STATIC:g}")


def validate_model(model, label="model"):
    """Return ``model`` if it is one of :data:`MODELS`, else raise :class:`ParameterError`."""
    return validate_choice(label, model, MODELS)


def validate_choice(name, value, allowed):
    """Return ``value`` if it is one of ``allowed``, else raise :class:`ParameterError` naming ``name``."""
    if value not in allowed:
        raise ParameterError(f"{name}={value!r} is unknown; allowed: {', '.join(allowed)}")
    return value


def validate_packing(packing, label="packing"):
    """A named packing (:data:`PACKINGS`) or the path of a packing product ending in ``.h5``.

    A path is opened with h5py (no YADE) and must follow :mod:`postprocess.contract.schema` with
    ``kind = "packing"`` and hold radii and positions: a settled, compressed or sheared
    product, a corrupt file or any other file is refused here, before a stage imports YADE.
    """
    if packing in PACKINGS:
        return packing
    what = f"{label}={packing!r}"
    if not isinstance(packing, str) or not packing:
        raise ParameterError(f"{what} is unknown; allowed: {', '.join(PACKINGS)} "
                             f"or the path of a packing product ending in .h5")
    if not os.path.exists(packing):
        if packing.endswith(".h5") or os.sep in packing:
            raise ParameterError(f"{what}: no such file; allowed: {', '.join(PACKINGS)} "
                                 f"or an existing packing product ending in .h5 (make it first: `make crystal "
                                 f"LATTICE=fcc CELLS=3` writes runs/packings/crystal-fcc-c3.h5; "
                                 f"yade_scripts/packing/import_xyzr.py converts an x y z r text)")
        raise ParameterError(f"{what} is unknown; allowed: {', '.join(PACKINGS)} "
                             f"or the path of a packing product ending in .h5")
    problem = packing_problem(packing)
    if problem:
        raise ParameterError(f"{what} is not a packing product: {problem}; allowed: "
                             f"{', '.join(PACKINGS)} or a packing product (kind 'packing', "
                             f"postprocess/contract/schema.py) ending in .h5")
    if not packing.endswith(".h5"):
        raise ParameterError(f"{what}: a packing product's name must end in .h5 (the Makefile "
                             f"recognises a user's packing by it); rename or link it")
    return packing


def packing_problem(path):
    """Why the file at ``path`` is not a packing product, or ``None`` if it is one.

    Pure h5py: the file must open as HDF5, pass :func:`postprocess.contract.h5md.validate` (schema
    version, provenance, units), have ``kind = "packing"`` and hold
    ``particles/spheres/radius`` and a ``position`` series.
    """
    if os.path.isdir(path):
        return "a directory"
    try:
        with open_h5(path, "r") as f:
            try:
                validate(f)
            except SchemaError as e:
                return str(e).replace(f"{f.filename}: ", "")
            kind = f[schema.PARAMETERS].attrs.get("kind")
            kind = kind.decode() if isinstance(kind, bytes) else kind
            if kind != "packing":
                return f"its kind is {kind!r} (a {kind} stage's output), not 'packing'"
            sph = f.get(schema.SPHERES)
            if sph is None or "radius" not in sph:
                return f"no {schema.SPHERES}/radius"
            if schema.series_path("particles", "position") not in f:
                return "no particle position series"
    except OSError as e:
        return f"not a readable HDF5 file ({e})"
    return None


def validate_int(name, value, label=None):
    v = _in_range(name, value, label=label)
    if v != int(v):
        raise ParameterError(f"{label or name}={value!r} must be an integer")
    return int(v)


def validate_parameter(name, value, label=None):
    """Check one parameter of a run by its name (``P`` [Pa], ``inertial_number``,
    ``dt_safety``, ``model``, ``packing``, ``N``, ``seed``); return its value. Messages show
    ``label``."""
    if name in ("P", "inertial_number", "dt_safety"):
        return _in_range(name, value, label=label)
    if name in ("N", "seed"):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{label or name}={value!r} is not a number; allowed "
                                 f"{RANGES[name][0]:g} ≤ {label or name} ≤ {RANGES[name][1]:g}")
        return validate_int(name, value, label=label)
    if name == "model":
        return validate_model(value, label or name)
    if name == "packing":
        return validate_packing(value, label or name)
    raise KeyError(f"no parameter {name!r}")


def validate_make_integer(name, text):
    """An integer make variable (``N``, ``SEED``) written as digits: it is part of file names.

    ``N=1e3`` or ``N=+300`` would name another run folder than ``N=1000``, ``N=300``.
    """
    label = MAKE_NAMES[name]
    if not re.fullmatch(r"0|[1-9][0-9]*", str(text)):
        try:
            hint = f" (e.g. {label}={int(float(text))})" if float(text) == int(float(text)) else ""
        except (ValueError, OverflowError):
            hint = ""
        lo, hi = RANGES[name][:2]
        raise ParameterError(f"{label}={text!r} must be written as a whole number in plain digits"
                             f"{hint}, {lo:g} ≤ {label} ≤ {hi:g}: the number is part of the run's file names")
    return validate_int(name, int(text), label=label)


def validate_triaxial(P, inertial_number=1e-3, model="hertz", packing=None, N=None, seed=None,
                      dt_safety=0.5, max_strain=MAX_STRAIN, record_strain=1e-3, labels=None):
    """Check the parameters of a triaxial run; return them as a dict (SI).

    Parameters
    ----------
    P : float
        Mean pressure held during shear [Pa] (> 0).
    inertial_number : float
        Target inertial number I = ε̇ d sqrt(ρ/P) of the shear (0 < I ≤ 0.1).
    model : {"hertz", "linear"}
    packing : str, optional
        ``"aniso"``, ``"iso"`` or a path to an ``.h5`` packing product.
    N, seed : int, optional
    dt_safety : float
        Time step as a fraction of the critical one (GlobalStiffnessTimeStepper).
    max_strain : float
        Deviatoric-strain limit of the shear stage (:data:`MAX_STRAIN`).
    record_strain : float
        Deviatoric strain between records.
    labels : dict, optional
        Names to show for parameters in messages (:data:`MAKE_NAMES` from make).

    Raises
    ------
    ParameterError
        Naming the parameter and its allowed range.
    """
    L = labels or {}
    out = {"P": _in_range("P", P, label=_label("P", L)),
           "inertial_number": _in_range("inertial_number", inertial_number, label=_label("inertial_number", L)),
           "model": validate_model(model, _label("model", L)), "dt_safety": _in_range("dt_safety", dt_safety),
           "max_strain": _in_range("max_strain", max_strain),
           "record_strain": _in_range("record_strain", record_strain)}
    if out["record_strain"] * 20 > out["max_strain"]:
        raise ParameterError(f"record_strain={record_strain!r} gives fewer than 20 records up to "
                             f"max_strain={max_strain!r}; the plateau detector needs more")
    if packing is not None:
        out["packing"] = validate_packing(packing, _label("packing", L))
    if N is not None:
        out["N"] = validate_int("N", N, label=_label("N", L))
    if seed is not None:
        out["seed"] = validate_int("seed", seed, label=_label("seed", L))
    return out


def validate_compress(phi_target=0.64, mu_compaction=0.0, inertial_number=1e-3, model="hertz",
                      dt_safety=0.5, p_cap=50e3, relax="walls"):
    """Check the parameters of the isotropic compaction; return them as a dict (SI).

    ``p_cap`` [Pa] is the mean pressure at which compaction stops if ``phi_target`` is
    out of reach (1 kPa .. 100 MPa).
    """
    return {"phi_target": _in_range("phi_target", phi_target),
            "mu_compaction": _in_range("mu_compaction", mu_compaction),
            "inertial_number": _in_range("inertial_number", inertial_number),
            "model": validate_model(model), "dt_safety": _in_range("dt_safety", dt_safety),
            "p_cap": _in_range("P", p_cap), "relax": validate_choice("relax", relax, COMPACTION_ENDS)}


#: preparations of the compressed state (yade_scripts/stages/compress/, docs/preparations.md): the named
#: preparations (:mod:`yade_scripts.core.preparations`) and the strain-rate compaction
PREPARATIONS = preparations.NAMES + ("compaction",)
#: how the triaxial test loads the prepared state to P (the first the default; docs/preparations.md)
CONSOLIDATIONS = layout.CONSOLIDATIONS


def validate_knobs(labels=None, **values):
    """Check knobs of :data:`RANGES` by name (SI; None skipped); return them as a dict.

    A knob whose range is in steps must be a whole number.
    """
    out = {}
    for name, v in values.items():
        if v is None:
            continue
        if name.endswith(("steps", "per_decade")) and (
                isinstance(v, bool) or not isinstance(v, (int, float)) or float(v) != int(v)):
            raise ParameterError(f"{_label(name, labels)}={v!r} must be a whole number of steps")
        out[name] = _in_range(name, v, label=_label(name, labels))
    return out


def validate_strain_ratio(r, label="strain_ratio"):
    """The strain route's lateral strain ratio: in :data:`RANGES` and away from −1/2, where the
    volume does not change and the walls would have to move infinitely fast."""
    v = _in_range("strain_ratio", r, label=label)
    if abs(1.0 + 2.0 * v) < 0.1:
        raise ParameterError(f"{label}={r!r}: allowed |1 + 2 {label}| ≥ 0.1 (at {label} = −1/2 the "
                             f"densification changes no volume: the vertical rate ε̇_v/(1 + 2r) diverges)")
    return v


def validate_preparation(preparation, p_handover, load_steps, fade_steps, wall_speed, phi_bulk_target,
                         labels=None):
    """Check the preparation and its knobs (:data:`RANGES`); return them as a dict (SI)."""
    steps = {}
    for name, v in (("load_steps", load_steps), ("fade_steps", fade_steps)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or float(v) != int(v):
            raise ParameterError(f"{_label(name, labels)}={v!r} must be a whole number of steps")
        steps[name] = int(_in_range(name, v, label=_label(name, labels)))
    return {"preparation": validate_choice(_label("preparation", labels), preparation, PREPARATIONS),
            "p_handover": _in_range("p_handover", p_handover, label=_label("p_handover", labels)),
            "wall_speed": _in_range("wall_speed", wall_speed, label=_label("wall_speed", labels)),
            "phi_bulk_target": _in_range("phi_bulk_target", phi_bulk_target, label=_label("phi_bulk_target", labels)),
            **steps}


def validate_scene(box_size, radii, solid_fraction=None):
    """Check that a scene fills its box: enough diameters per edge and enough solid.

    Parameters
    ----------
    box_size : array_like, shape (3,)
        Edge lengths between the wall faces [m].
    radii : array_like
        Sphere radii [m].
    solid_fraction : float, optional
        Solid volume / box volume; computed from ``radii`` if omitted.

    Raises
    ------
    ParameterError
        If an edge is shorter than :data:`MIN_BOX_DIAMETERS` mean diameters, or the solid
        fraction is below :data:`MIN_SOLID_FRACTION` (too few spheres for the box).
    """

    L = np.asarray(box_size, dtype=float)
    r = np.asarray(radii, dtype=float)
    if L.shape != (3,) or not np.all(np.isfinite(L)) or np.any(L <= 0):
        raise ParameterError(f"box_size={L.tolist()} must be three positive edge lengths [m]")
    if r.size < MIN_SCENE_SPHERES:
        raise ParameterError(f"N={r.size} spheres: allowed N ≥ {MIN_SCENE_SPHERES} (fewer are no assembly)")
    d = 2.0 * float(r.mean())
    if L.min() < MIN_BOX_DIAMETERS * d:
        raise ParameterError(f"box edge {L.min():.4g} m is {L.min() / d:.2f} mean diameters; allowed "
                             f"≥ {MIN_BOX_DIAMETERS:g} diameters (the walls would dominate)")
    phi = float(4.0 / 3.0 * np.pi * np.sum(r ** 3) / np.prod(L)) if solid_fraction is None else solid_fraction
    if phi < MIN_SOLID_FRACTION:
        raise ParameterError(f"solid fraction {phi:.3f} of {r.size} spheres in a box of "
                             f"{L.tolist()} m: the scene is too small for its box "
                             f"(allowed φ ≥ {MIN_SOLID_FRACTION:g})")
    return phi


def validate_make(P_kPa, N, packing, seed, model, I, preparation=preparations.DEFAULT, consolidation="ramp"):
    """Check make's variables as typed (strings; P in kPa); messages name P, N, PACKING, ...

    ``preparation`` must be a named preparation that starts from ``packing``
    (:func:`yade_scripts.core.preparations.check_packing`), ``consolidation`` one of
    :data:`CONSOLIDATIONS`.

    Returns
    -------
    dict
        The values in SI (:func:`validate_triaxial`).
    """
    validate_choice("CONSOLIDATION", consolidation, CONSOLIDATIONS)
    preparations.check_packing(preparation, packing)

    lo, hi = RANGES["P"][0] / 1e3, RANGES["P"][1] / 1e3
    try:
        P = float(P_kPa)
    except ValueError:
        raise ParameterError(f"P={P_kPa!r} [kPa] is not a number; allowed {lo:g} ≤ P ≤ {hi:g} kPa") from None
    if not (math.isfinite(P) and lo <= P <= hi):
        raise ParameterError(f"P={P_kPa} [kPa] is outside the allowed range {lo:g} ≤ P ≤ {hi:g} kPa "
                             f"({RANGES['P'][3]})")
    if any(c.isspace() for c in packing):
        raise ParameterError(f"PACKING={packing!r} contains a blank: make splits file names at blanks; "
                             f"link the file under a name without one (ln -s {packing!r} pk.h5) and use "
                             f"PACKING=pk.h5")
    n = validate_make_integer("N", N)
    sd = validate_make_integer("seed", seed)
    return validate_triaxial(from_kPa(P), inertial_number=I, model=model, packing=packing, N=n, seed=sd,
                             labels=MAKE_NAMES)


def main(argv=None):
    """``python -m yade_scripts.scene.params --P-kPa 800 ...``: check make's variables before any stage runs.

    Exit status 2 with the parameter and its allowed range on the first bad value.
    """

    ap = argparse.ArgumentParser(prog="python -m yade_scripts.scene.params", description=main.__doc__.split("\n")[0])
    ap.add_argument("--P-kPa", required=True)
    ap.add_argument("--N", required=True)
    ap.add_argument("--packing", required=True)
    ap.add_argument("--seed", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--I", required=True)
    ap.add_argument("--runs", help="RUNS: the output root, checked writable")
    ap.add_argument("--preparation", default=preparations.DEFAULT)
    ap.add_argument("--consolidation", default=CONSOLIDATIONS[0])
    a = ap.parse_args(argv)
    try:
        validate_make(a.P_kPa, a.N, a.packing, a.seed, a.model, a.I, a.preparation, a.consolidation)
        if a.runs is not None:
            layout.check_root(a.runs)
    except ParameterError as e:
        print(f"make: bad parameter: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
