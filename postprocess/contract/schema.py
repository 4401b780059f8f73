"""The HDF5 contract between ``yade_scripts/`` (writers) and ``postprocess/`` (readers).

Every group and dataset a product may hold is named here once, with its shape
(after the leading time axis, for time series), its unit, and a description.
Writers (:mod:`postprocess.contract.writer`) refuse names not in this module; readers
validate a file against it before reading. The layout follows H5MD: each time
series is a group ``{step, time, value}``.

Layout (schema version :data:`SCHEMA_VERSION`)::

    /h5md                          attrs: version, creator, creator_version
    /parameters                    attrs: run parameters in SI, schema_version, kind,
                                          git_commit, yade_version, command, seed, date
    /particles/spheres/id          (N,)        int
    /particles/spheres/radius      (N,)        [m]
    /particles/spheres/position/{step,time,value}   value (T, N, 3) [m]
    /particles/spheres/velocity/{step,time,value}   value (T, N, 3) [m/s]   (optional)
    /particles/spheres/box         attrs: dimension=3, periodic (3 bools)
    /particles/spheres/box/edges/{step,time,value}  value (T, 3, 2) [m]: (lo, hi) per axis
    /observables/<name>/{step,time,value}           see OBSERVABLES
    /observables/contacts/wall_id  (3, 2)      int: YADE body id of the wall at [axis, side]
    /observables/contacts/<state>/<column>      the contact table of a named state (STATES,
                                   CONTACT_COLUMNS); attrs STATE_ATTRS; its positions are the
                                   frame of /particles/spheres/position at its step
    /summary                       attrs: scalar results of the stage (SI, unit in name)

Stresses are stored tension-positive, exactly as YADE gives them; the one place
they are converted is :mod:`postprocess.contract.conventions`.
"""
from __future__ import annotations

from dataclasses import dataclass

#: bump when a name, shape or unit changes; readers refuse other versions
SCHEMA_VERSION = 1
H5MD_VERSION = (1, 1)

#: product kinds; ``/parameters`` attribute ``kind``
KINDS = ("packing", "settle", "compress", "triaxial")


@dataclass(frozen=True)
class Series:
    """A time series ``/<group>/<name>/{step, time, value}``.

    Attributes
    ----------
    name : str
        Dataset group name.
    shape : tuple
        Shape of one record (``value`` has shape ``(T,) + shape``); ``"N"`` stands
        for the number of particles.
    unit : str
        Unit of ``value`` (a key of :data:`postprocess.contract.units.TO_SI`); ``"1"`` if
        dimensionless.
    description : str
        What it is, with sign convention.
    """

    name: str
    shape: tuple
    unit: str
    description: str


OBSERVABLES = {s.name: s for s in (
    Series("stress", (3, 3), "Pa",
           "Cauchy stress from wall forces / box dimensions, tension-positive (YADE)"),
    Series("stress_contact", (3, 3), "Pa",
           "Love–Weber stress from all contact forces and branch vectors, tension-positive"),
    Series("stress_normal", (3, 3), "Pa",
           "normal-force part of stress_contact (Thornton–Antony), tension-positive"),
    Series("stress_tangential", (3, 3), "Pa",
           "tangential-force part of stress_contact (Thornton–Antony), tension-positive"),
    Series("strain", (3,), "1",
           "principal logarithmic strains ln(L_i/L0_i) of the box, tension-positive, "
           "L0 at the start of the stage"),
    Series("box_size", (3,), "m", "box edge lengths between wall faces"),
    Series("solid_fraction", (), "1", "solid volume / box volume (φ_box)"),
    Series("solid_fraction_bulk", (), "1",
           "φ_bulk: sphere volume inside the inner box 2 mean diameters from every wall "
           "(spheres cut exactly at its faces) / its volume (postprocess.contract.measures.bulk_solid_fraction)"),
    Series("coordination", (), "1", "2 × contacts / particles (all particles, walls excluded)"),
    Series("coordination_nonrattler", (), "1",
           "coordination over particles with ≥ 2 particle contacts, rattlers removed iteratively"),
    Series("fabric", (3, 3), "1", "fabric tensor <n_i n_j> of particle contacts (unit trace)"),
    Series("fabric_eps", (), "1", "anisotropy ε = (15/4)(A_zz − 1/3) of the paper"),
    Series("sliding_fraction", (), "1", "fraction of contacts with |F_t| ≥ (1 − 1e-6) μ F_n"),
    Series("unbalanced_force", (), "1", "YADE unbalancedForce(): mean resultant / mean contact force"),
    Series("kinetic_energy", (), "J", "translational + rotational kinetic energy"),
    Series("kinetic_energy_translational", (), "J", "translational kinetic energy Σ ½ m v²"),
    Series("gravity", (), "m/s^2", "magnitude of the gravity acting along −z"),
    Series("inertial_number", (), "1", "I = ε̇_zz d sqrt(ρ / p)"),
    Series("dt", (), "s", "time step"),
    Series("mean_pressure", (), "Pa", "p = −tr(stress)/3 (compression-positive), for monitoring"),
    # the triaxial product's confinement path (from the compressed state to P); products made
    # before it was recorded have none of these
    Series("confine_stress", (3, 3), "Pa", "confinement: wall stress (as stress), tension-positive"),
    Series("confine_mean_pressure", (), "Pa", "confinement: p = −tr(confine_stress)/3, compression-positive"),
    Series("confine_strain", (3,), "1",
           "confinement: ln(L_i/L_i0) of the box, tension-positive, L0 at the start of the confinement"),
    Series("confine_solid_fraction", (), "1", "confinement: solid volume / box volume (φ_box)"),
    Series("confine_coordination", (), "1", "confinement: 2 × particle contacts / particles (walls excluded)"),
    Series("confine_fabric_eps", (), "1", "confinement: anisotropy ε = (15/4)(A_zz − 1/3) of particle contacts"),
    Series("confine_sliding_fraction", (), "1",
           "confinement: fraction of loaded particle contacts with |F_t| ≥ (1 − 1e-6) μ F_n"),
    Series("confine_mobilisation_mean", (), "1",
           "confinement: mean over loaded particle contacts of m = |F_t|/(μ F_n) (postprocess.contract.measures)"),
    Series("confine_mobilisation_above_090", (), "1", "confinement: fraction of loaded particle contacts with m ≥ 0.9"),
    Series("confine_mobilisation_above_099", (), "1", "confinement: fraction of loaded particle contacts with m ≥ 0.99"),
    Series("confine_friction_dissipation", (), "J",
           "confinement: energy dissipated by contact sliding since the equilibration began (the contact "
           "law's accounting, yade_scripts.scene.fine.friction_dissipation); NaN before it"),
    # the shear's fine records, geometric in ε_q from fine_from until the regular records take over
    # (yade_scripts.scene.fine.FineProbe: YADE's C++ sums); products made before them have none
    Series("fine_strain", (3,), "1", "fine record: ln(L_i/L0_i) of the box, tension-positive (as strain)"),
    Series("fine_stress", (3, 3), "Pa", "fine record: wall stress (as stress), tension-positive"),
    Series("fine_stress_normal", (3, 3), "Pa",
           "fine record: normal-force part of the contact stress (YADE normalShearStressTensors, wall "
           "contacts' lever arm centre to mid-overlap as stress_normal's), tension-positive"),
    Series("fine_stress_tangential", (3, 3), "Pa",
           "fine record: tangential-force part of the contact stress (YADE normalShearStressTensors, "
           "lever arm r1 + r2; frictionless walls add none), tension-positive"),
    Series("fine_sliding_fraction", (), "1",
           "fine record: fraction of particle contacts that slid at the last step (Hertz–Mindlin isSliding; "
           "NaN for the linear law)"),
    Series("fine_friction_dissipation", (), "J",
           "fine record: energy dissipated by contact sliding since the shear started (Mindlin "
           "frictionDissipation with calcEnergy; linear plasticDissipation); NaN once its accounting is off"),
    Series("fine_sliding_interior", (), "1",
           "fine record: fraction of loaded particle contacts with both spheres interior_depth mean diameters "
           "from every wall at |F_t| ≥ (1 − 1e-6) μ F_n; NaN if not recorded (interior_depth = 0)"),
)}

PARTICLE_SERIES = {s.name: s for s in (
    Series("position", ("N", 3), "m", "sphere centres"),
    Series("velocity", ("N", 3), "m/s", "sphere velocities"),
)}

BOX_EDGES = Series("edges", (3, 2), "m", "(lo, hi) position of the wall faces (or periodic cell) per axis")

#: fixed particle datasets: name -> (unit, description)
PARTICLE_STATIC = {
    "id": ("1", "YADE body id"),
    "radius": ("m", "sphere radius"),
}

#: required /parameters attributes of every product
REQUIRED_PARAMETERS = ("schema_version", "kind", "git_commit", "command", "date")

#: paths
H5MD = "/h5md"
PARAMETERS = "/parameters"
SPHERES = "/particles/spheres"
BOX = SPHERES + "/box"
OBS = "/observables"
SUMMARY = "/summary"
CONTACTS = OBS + "/contacts"
WALL_ID = CONTACTS + "/wall_id"


# ==========================================================================================
# STATES — the positions and contacts of the states a product names (docs/states.md)
# ==========================================================================================
# A named state is a frame of /particles/spheres/position (the spheres' centres at its step)
# and a contact table /observables/contacts/<state>: one row per contact YADE has, particle
# and wall contacts alike. With the radii and the state's box, it is everything φ, Z, ε and
# the sliding fraction are measured on (postprocess.state recomputes them).

#: the states a product may name; kind -> {state: what it is}
STATES = {
    "settle": {"final": "the settled state (equilibrium under the settling's gravity)"},
    "compress": {"final": "the compressed state the triaxial test starts from (friction restored)"},
    "triaxial": {
        "confined": "the end of the confinement to P: the shear's first record",
        "elastic_limit": "the first shear record at or past /summary's elastic_limit_eps_q (docs/states.md)",
        "peak": "the shear record of the largest q/p (the paper's q over p, wall stress); the summary's "
                "peak_q_over_p is the largest control tick, within one record spacing of it",
        "final": "the state the shear ended in (one step after its last record)",
    },
}


@dataclass(frozen=True)
class Field:
    """A column of a contact table: ``(M,) + shape`` rows, its unit, dtype and description."""

    name: str
    shape: tuple
    unit: str
    dtype: str  # "i8" int64, "u1" uint8, "f8" float64
    description: str


CONTACT_COLUMNS = {c.name: c for c in (
    Field("id", (2,), "1", "i8",
          "YADE body ids (id1, id2); a wall contact has the wall's own body id (wall_id) as id1 and the sphere "
          "as id2; a particle contact is listed as YADE lists it (id1 < id2 for contacts made by the collider)"),
    Field("force_normal", (3,), "N", "f8",
          "normal force on body id2 from id1 (YADE phys.normalForce; along the normal id1 → id2 when it pushes)"),
    Field("force_tangential", (3,), "N", "f8", "tangential (shear) force on body id2 from id1 (YADE phys.shearForce)"),
    Field("overlap", (), "m", "f8",
          "r1 + r2 − |x2 − x1 + shift| of two spheres; r − |face − x| of a sphere and a wall (its inner face); "
          "> 0 in compression"),
    Field("sliding", (), "1", "u1",
          "1 if |F_t| ≥ (1 − sliding_tol) μ |F_n| with |F_n| > 0 (μ, sliding_tol: the group's attributes, μ the "
          "interparticle friction), else 0; frictionless walls' contacts are 0"),
    Field("shift", (3,), "m", "f8",
          "periodic cell only: the offset of id2's image, added to x2 − x1 for the branch vector (hSize · cellDist)"),
)}

#: attributes of a state's contact group: name -> (unit, description)
STATE_ATTRS = {
    "step": ("1", "YADE step of the state (the position frame of the same step holds its centres)"),
    "time": ("s", "simulated time of the state"),
    "mu": ("1", "interparticle friction coefficient in force at the state (for sliding)"),
    "sliding_tol": ("1", "relative tolerance of the sliding test"),
    "description": ("1", "what the state is (STATES)"),
}
#: the state's box, a dataset of its contact group: (lo, hi) of the wall faces (or the cell) per axis
STATE_EDGES = Field("edges", (3, 2), "m", "f8", "(lo, hi) of the wall faces (or periodic cell) per axis at the state")

#: the measures of a state (postprocess.state) -> the observable that records them
STATE_MEASURES = {"phi_box": "solid_fraction", "phi_bulk": "solid_fraction_bulk", "coordination": "coordination",
                  "coordination_nonrattler": "coordination_nonrattler", "fabric_eps": "fabric_eps",
                  "sliding_fraction": "sliding_fraction"}
#: the /summary entries that are a named state's measures: kind -> state -> {measure: summary key}
STATE_SUMMARY = {
    "settle": {"final": {"phi_box": "phi_box", "coordination": "coordination",
                         "coordination_nonrattler": "coordination_nonrattler", "fabric_eps": "eps"}},
    "compress": {"final": {"phi_box": "phi_reached", "phi_bulk": "phi_bulk_final", "coordination": "coordination_final",
                           "coordination_nonrattler": "coordination_nonrattler_final",
                           "fabric_eps": "fabric_eps_final"}},
    "triaxial": {"confined": {"phi_box": "phi_confined", "coordination": "confine_coordination"}},
}

#: the /summary entry of a settle, compress or triaxial product made with a parameter outside its tested
#: range (yade_scripts.scene.params.TESTED): the reasons, one per parameter, joined by TESTED_SEPARATOR;
#: "" if every parameter was inside. Such a result is a run, not yet physics: it carries a warning
#: wherever it is shown, and `make loci` leaves it out of the fits unless asked
OUTSIDE_TESTED = "outside_tested_range"
#: what joins the reasons of OUTSIDE_TESTED (a reason itself may hold a semicolon)
TESTED_SEPARATOR = " | "


def untested_reasons(summary: dict) -> list:
    """The reasons a product's ``/summary`` gives for being outside the tested ranges
    (:data:`OUTSIDE_TESTED`); empty if it is inside them or was made before the entry existed."""
    text = summary.get(OUTSIDE_TESTED, "")
    return [r for r in str(text).split(TESTED_SEPARATOR) if r.strip()] if text else []


def untested_warning(summary: dict) -> str:
    """The one warning line of a result outside the tested ranges (``""`` if it is inside them)."""
    reasons = untested_reasons(summary)
    if not reasons:
        return ""
    return ("WARNING: outside the tested range, a run and not yet physics: " + TESTED_SEPARATOR.join(reasons))


def untested_tag(summary: dict) -> str:
    """A short clause for a stage's one-line result outside the tested ranges, naming the values
    (``"outside the tested range: N=300"``; ``""`` if inside): the reasons are in the product and
    in the warning line of ``make triaxial``."""
    names = [r.split(" is outside", 1)[0] for r in untested_reasons(summary)]
    return f"outside the tested range: {', '.join(names)}" if names else ""


def state_path(state: str) -> str:
    """HDF5 path of the contact group of ``state`` (a name of some kind's :data:`STATES`)."""
    if not any(state in s for s in STATES.values()):
        raise KeyError(f"{state!r} is not a named state of schema v{SCHEMA_VERSION}; allowed: "
                       f"{sorted({k for s in STATES.values() for k in s})}")
    return f"{CONTACTS}/{state}"


def series_spec(group: str, name: str) -> Series:
    """Return the :class:`Series` for ``name`` in ``group``.

    Parameters
    ----------
    group : {"observables", "particles", "box"}
    name : str

    Raises
    ------
    KeyError
        With the list of allowed names, if ``name`` is not in the schema.
    """
    table = {"observables": OBSERVABLES, "particles": PARTICLE_SERIES,
             "box": {"edges": BOX_EDGES}}
    if group not in table:
        raise KeyError(f"unknown series group {group!r}; allowed: {sorted(table)}")
    if name not in table[group]:
        raise KeyError(f"{name!r} is not a {group} series of schema v{SCHEMA_VERSION}; "
                       f"allowed: {sorted(table[group])}")
    return table[group][name]


def series_path(group: str, name: str) -> str:
    """HDF5 path of the group holding ``step``/``time``/``value`` of a series."""
    series_spec(group, name)
    return {"observables": f"{OBS}/{name}", "particles": f"{SPHERES}/{name}",
            "box": f"{BOX}/{name}"}[group]
