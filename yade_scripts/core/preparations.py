"""The named preparations of the tested state (``PREPARATION=``, a table's ``preparation`` column).

A named preparation says which packing it starts from, which route of the compression stage
(:mod:`yade_scripts.stages.compress`) makes it, and the one lever its route takes (the lateral
strain ratio of a strain-controlled densification). Two names that make the same state name one
product: ``aniso-loose`` is ``PACKING=aniso PREPARATION=handover`` and ``iso-dense`` is
``PACKING=iso PREPARATION=handover``, so the campaign's states are the corner states. The routes
and their measured states are in docs/preparations.md.

``handover`` (the default) and ``dense`` take either packing, as before; every other name fixes
its packing (``PACKING`` defaults to it, another one is refused).

No YADE here: :mod:`yade_scripts.core.layout` names the products from it and the Makefile asks
``python -m yade_scripts.core.layout`` before any work.
"""
from __future__ import annotations

from dataclasses import dataclass

from yade_scripts.core.errors import ParameterError

#: the compression stage's routes (phases in ``CompressConfig.phases``)
ROUTES = ("handover", "dense", "strain", "loose")


@dataclass(frozen=True)
class Preparation:
    """One named preparation.

    Attributes
    ----------
    name : str
        The ``PREPARATION=`` value.
    route : str
        One of :data:`ROUTES`.
    packing : str or None
        The named packing it starts from (``"aniso"``, ``"iso"``); None: whichever is given.
    product : str
        The name its products carry (``compressed-<product>.h5``, ``triax_..._<product>.h5``);
        ``"handover"`` is unnamed (``compressed.h5``).
    lateral_ratio : float or None
        The strain route's lever r = ε̇_lateral / ε̇_vertical (compression-positive) of the
        frictionless densification at a fixed volumetric rate (r < −1/2: the vertical walls
        move out); None for the other routes.
    description : str
        One line for ``make help`` and the docs.
    """

    name: str
    route: str
    packing: str | None
    product: str
    lateral_ratio: float | None = None
    description: str = ""


def _series(r, product=None):
    name = f"series-r{r:g}"
    return Preparation(name, "strain", "aniso", product or name, float(r),
                       f"aniso hand-over, then frictionless densification to φ_bulk 0.636 at lateral strain "
                       f"ratio r = {r:g}, μ restored, isotropised at 200 kPa (the fabric series)")


#: the lateral strain ratio of the anisotropic dense corner (docs/preparations.md: the most ε
#: of the ratios tried, with its φ_bulk on target)
ANISO_DENSE_RATIO = -0.4
#: the fabric series' lateral strain ratios, ANISO_DENSE_RATIO among them (docs/preparations.md)
SERIES_RATIOS = (-0.4, 0.0, 1.0, 3.0, -1.0)

#: every named preparation, by name; the first is the default
PREPARATIONS = {p.name: p for p in (
    Preparation("handover", "handover", None, "handover",
                description="the load hand-over to 200 kPa, μ = 0.2 (the default; either packing)"),
    Preparation("dense", "dense", None, "dense",
                description="the hand-over, then frictionless under the 200-kPa servo to φ_bulk ≥ 0.636 "
                            "(fabric erased; either packing)"),
    Preparation("aniso-loose", "handover", "aniso", "handover",
                description="the anisotropic loose corner: PACKING=aniso PREPARATION=handover"),
    Preparation("aniso-dense", "strain", "aniso", "aniso-dense", ANISO_DENSE_RATIO,
                description=f"the anisotropic dense corner: hand-over, frictionless densification at lateral "
                            f"strain ratio {ANISO_DENSE_RATIO:g} to φ_bulk 0.636, μ restored, isotropised"),
    Preparation("iso-loose", "loose", "iso", "iso-loose",
                description="the isotropic loose corner: the Jodrey–Tory cube dilated to a gas, compacted "
                            "with friction, held at 200 kPa"),
    Preparation("iso-dense", "handover", "iso", "handover",
                description="the isotropic dense corner: PACKING=iso PREPARATION=handover"),
    *(_series(r, "aniso-dense" if r == ANISO_DENSE_RATIO else None) for r in SERIES_RATIOS),
)}
NAMES = tuple(PREPARATIONS)
DEFAULT = NAMES[0]
#: the four corner states (density × fabric), in the order of docs/preparations.md
CORNERS = ("aniso-loose", "aniso-dense", "iso-loose", "iso-dense")
#: the fabric series' names, in the order of their ratios
SERIES = tuple(p.name for p in PREPARATIONS.values() if p.name.startswith("series-"))


def get(name, variable="PREPARATION"):
    """The named preparation ``name``; :class:`ParameterError` naming ``variable`` and the names otherwise."""
    try:
        return PREPARATIONS[name]
    except (KeyError, TypeError):
        raise ParameterError(f"{variable}={name!r} is unknown; allowed: {', '.join(NAMES)}") from None


def packing_of(name):
    """The packing the preparation ``name`` starts from (None: either), or the default packing for an unknown name."""
    p = PREPARATIONS.get(name)
    return p.packing if p is not None else None


def check_packing(name, packing, variable="PREPARATION"):
    """Refuse a named preparation with a packing it does not start from (a user's packing included).

    Raises
    ------
    ParameterError
        Naming ``variable``, the packing it needs and the preparations that take ``packing``.
    """
    need = get(name, variable).packing
    if need is not None and packing != need:
        fits = [p.name for p in PREPARATIONS.values() if p.packing in (None, packing)]
        raise ParameterError(f"{variable}={name} starts from PACKING={need} (got PACKING={packing}); "
                             f"allowed with PACKING={packing}: {', '.join(fits)}")
    return name
