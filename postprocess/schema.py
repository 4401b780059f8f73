"""The HDF5 contract between ``yade_scripts/`` (writers) and ``postprocess/`` (readers).

Every group and dataset a product may hold is named here once, with its shape
(after the leading time axis, for time series), its unit, and a description.
Writers (:mod:`postprocess.h5md`) refuse names not in this module; readers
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
    /summary                       attrs: scalar results of the stage (SI, unit in name)

Stresses are stored tension-positive, exactly as YADE gives them; the one place
they are converted is :mod:`postprocess.conventions`.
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
        Unit of ``value`` (a key of :data:`postprocess.units.TO_SI`); ``"1"`` if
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
    Series("solid_fraction", (), "1", "solid volume / box volume"),
    Series("coordination", (), "1", "2 × contacts / particles (all particles, walls excluded)"),
    Series("coordination_nonrattler", (), "1",
           "coordination over particles with ≥ 2 particle contacts, rattlers removed iteratively"),
    Series("fabric", (3, 3), "1", "fabric tensor <n_i n_j> of particle contacts (unit trace)"),
    Series("fabric_eps", (), "1", "anisotropy ε = (15/4)(A_zz − 1/3) of the paper"),
    Series("sliding_fraction", (), "1", "fraction of contacts with |F_t| ≥ (1 − 1e-6) μ F_n"),
    Series("unbalanced_force", (), "1", "YADE unbalancedForce(): mean resultant / mean contact force"),
    Series("kinetic_energy", (), "J", "translational + rotational kinetic energy"),
    Series("inertial_number", (), "1", "I = ε̇_zz d sqrt(ρ / p)"),
    Series("dt", (), "s", "time step"),
    Series("mean_pressure", (), "Pa", "p = −tr(stress)/3 (compression-positive), for monitoring"),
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
