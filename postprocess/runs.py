"""Curves of a triaxial product: ε_q, p, q, q_N, q_T and their ratios, ready to plot.

Reads a product of kind ``"triaxial"`` through :class:`postprocess.contract.h5md.Product` and
turns the stored tension-positive tensors into the paper's measures through
:mod:`postprocess.contract.conventions` (the only place signs change):

* ``eps_q`` — :func:`~postprocess.contract.conventions.deviatoric_strain` of ``strain``;
* ``p`` — :func:`~postprocess.contract.conventions.mean_pressure` of ``stress`` (wall stress;
  ``stress_contact`` if the walls were not recorded) [Pa];
* ``q`` — the paper's :func:`~postprocess.contract.conventions.deviator_q` of the same [Pa];
* ``q_N``, ``q_T`` — the paper's q of ``stress_normal`` / ``stress_tangential`` [Pa]
  (Thornton–Antony partition; ``q_N + q_T`` = q of ``stress_contact``).

All series are put on the common record steps (intersection of the steps of the
series used), so a product whose series were sampled together gives them unchanged.
"""
from __future__ import annotations

import glob
import os
from dataclasses import dataclass, field

import numpy as np

from postprocess.contract import conventions as C
from postprocess.contract.h5md import Product
from postprocess.contract.units import kPa
from postprocess.yieldpoint import elastic as EL
from postprocess.yieldpoint.curves import fine_curves
from postprocess.yieldpoint.results import PlateauNotReached

#: the run parameters that identify a point of the sweep (seeds are averaged over)
GROUP_KEYS = ("packing", "P", "model", "N", "inertial_number", "boundary")

#: default place and glob of triaxial products (``make loci``: runs/**/triax_P*.h5)
RUNS_DIR = "runs"
TRIAXIAL_GLOB = "**/triax_P*.h5"


@dataclass
class TriaxialCurves:
    """The loading curves of one triaxial run (SI; stresses compression-positive p, paper's q).

    Attributes
    ----------
    path : str
    parameters : dict
        ``/parameters`` attributes (``P`` [Pa], ``packing``, ``N``, ``seed``, ``model``,
        ``inertial_number``, ...).
    step, time : ndarray
        Record steps and times [s].
    eps_q : ndarray
        Deviatoric strain (positive in compression along z).
    eps_v : ndarray
        Volumetric strain (positive in compaction).
    p, q : ndarray
        Mean pressure and the paper's q = (σ_xx − σ_zz)/2 [Pa].
    q_N, q_T : ndarray or None
        Normal and tangential contributions to q [Pa] (None if not recorded).
    p_contact : ndarray or None
        Mean pressure of the contact (Love–Weber) stress [Pa].
    series : dict
        Other scalar observables on the same steps (``sliding_fraction``,
        ``coordination``, ``fabric_eps``, ...), if recorded.
    summary : dict
        ``/summary`` attributes of the product (the stage's results: yield point, the peak
        of the control ticks ``peak_q_over_p``, ...), empty if none.
    fine : dict or None
        The shear's fine records (:func:`fine_records`), None if the product has none.
    """

    path: str
    parameters: dict
    step: np.ndarray
    time: np.ndarray
    eps_q: np.ndarray
    eps_v: np.ndarray
    p: np.ndarray
    q: np.ndarray
    q_N: np.ndarray | None = None
    q_T: np.ndarray | None = None
    p_contact: np.ndarray | None = None
    series: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    fine: dict | None = None

    # ratios of Figs. 5–7 (normalised by the wall p)
    @property
    def q_over_p(self):
        return self.q / self.p

    @property
    def qN_over_p(self):
        return None if self.q_N is None else self.q_N / self.p

    @property
    def qT_over_p(self):
        return None if self.q_T is None else self.q_T / self.p

    @property
    def sliding_fraction(self):
        return self.series.get("sliding_fraction")

    @property
    def key(self):
        """Sweep point ``(packing, P [Pa], model, N, I, boundary)`` (see :data:`GROUP_KEYS`)."""
        return run_key(self.parameters)

    @property
    def label(self):
        prm = self.parameters
        return (f"{prm.get('packing', '?')} P={_kpa(prm.get('P'))} kPa "
                f"seed={prm.get('seed', '?')}")


def _kpa(v):
    try:
        return f"{kPa(float(v)):g}"
    except (TypeError, ValueError):
        return "?"


def run_key(prm):
    """Sweep point of a run's parameters: ``(packing, P, model, N, I, boundary)`` with P in Pa."""
    def get(k):
        v = prm.get(k)
        if k == "packing" and isinstance(v, str) and os.sep in v:
            return v  # a packing given as a path stays the path
        if k in ("P", "inertial_number") and v is not None:
            return float(v)
        if k == "N" and v is not None:
            return int(v)
        if k == "boundary":
            return v or "walls"      # products made before the periodic cell are walled
        return v
    return tuple(get(k) for k in GROUP_KEYS)


# observables that are kept (if present) as extra scalar series
_EXTRA = ("sliding_fraction", "coordination", "coordination_nonrattler", "fabric_eps",
          "solid_fraction", "inertial_number", "unbalanced_force", "mean_pressure")


def load_triaxial(path, require_kind=True):
    """Read the loading curves of a triaxial product.

    Parameters
    ----------
    path : str
        Product path (``runs/.../triax_P800.h5``).
    require_kind : bool
        Refuse a product whose kind is not ``"triaxial"``.

    Returns
    -------
    TriaxialCurves

    Raises
    ------
    ValueError
        If the product is not a triaxial one or lacks ``strain`` and a stress.
    """
    with Product(path) as run:
        prm = run.parameters
        summ = run.summary
        if require_kind and prm.get("kind") != "triaxial":
            raise ValueError(f"{path}: kind={prm.get('kind')!r}, expected 'triaxial'")
        if not run.has("strain"):
            raise ValueError(f"{path}: no 'strain' series; cannot build deviatoric strain")
        stress_name = "stress" if run.has("stress") else "stress_contact" if run.has("stress_contact") else None
        if stress_name is None:
            raise ValueError(f"{path}: neither 'stress' nor 'stress_contact' recorded")
        wanted = ["strain", stress_name] + [n for n in ("stress_normal", "stress_tangential",
                                                         "stress_contact") if run.has(n)]
        wanted += [n for n in _EXTRA if run.has(n)]
        data = {n: run.series(n) for n in dict.fromkeys(wanted)}
        fine = fine_records(run)
    # common steps: what every series used here recorded
    steps = None
    for n in ("strain", stress_name):
        s = data[n][0]
        steps = s if steps is None else np.intersect1d(steps, s)
    aligned = {}
    time = None
    for n, (s, t, v) in data.items():
        idx = np.searchsorted(s, steps)
        ok = (idx < s.size) & (s[np.minimum(idx, s.size - 1)] == steps)
        if not ok.all():
            if n in ("strain", stress_name):
                raise ValueError(f"{path}: series {n} misses steps")  # cannot happen after intersect
            continue  # an optional series sampled differently is dropped, not misaligned
        aligned[n] = v[idx]
        if n == "strain":
            time = t[idx]
    sig = aligned[stress_name]
    curves = TriaxialCurves(
        path=str(path), parameters=prm, step=steps, time=time,
        eps_q=C.deviatoric_strain(aligned["strain"]), eps_v=C.volumetric_strain(aligned["strain"]),
        p=C.mean_pressure(sig), q=C.deviator_q(sig),
        q_N=C.deviator_q(aligned["stress_normal"]) if "stress_normal" in aligned else None,
        q_T=C.deviator_q(aligned["stress_tangential"]) if "stress_tangential" in aligned else None,
        p_contact=C.mean_pressure(aligned["stress_contact"]) if "stress_contact" in aligned else None,
        series={n: aligned[n] for n in _EXTRA if n in aligned},
        summary=summ, fine=fine,
    )
    return curves


#: the fine series the elastic limit reads (yade_scripts/scene/fine.py writes them)
FINE_NEEDED = ("fine_strain", "fine_stress", "fine_friction_dissipation")


def fine_records(run):
    """The shear's fine records of an open product ``run``, as the elastic limit reads them
    (:func:`postprocess.yieldpoint.curves.fine_curves` of its series, the conversion the running
    shear makes too), or None if it has none.

    Returns
    -------
    dict or None
        ``eps_q`` [1], ``q``, ``p`` [Pa] (the paper's q, compression-positive p), ``time`` [s],
        ``dissipation`` [J] since the shear started, ``volume`` [m³] (the box at the shear's
        start, ``box_size``'s first record, strained by ``fine_strain``) and
        ``sliding_interior`` [1] (NaN where not recorded).
    """
    if not all(run.has(n) for n in FINE_NEEDED) or not run.has("box_size"):
        return None
    _, t, strain = run.series("fine_strain")
    si = run.series("fine_sliding_interior")[2] if run.has("fine_sliding_interior") else None
    return fine_curves(strain, run.series("fine_stress")[2], run.series("fine_friction_dissipation")[2],
                       run.series("box_size")[2][0], t, si)


def find_triaxial(root=RUNS_DIR, pattern=TRIAXIAL_GLOB):
    """Sorted paths of finished triaxial products matching ``pattern`` under ``root``.

    ``.part`` files (unfinished runs) never match ``*.h5``.
    """
    return sorted(glob.glob(os.path.join(root, pattern), recursive=True))


def duplicate_runs(keys, inputs, paths):
    """Which runs repeat an earlier one, by content, not file name: ``{index: reason}``.

    Parameters
    ----------
    keys : list of tuple
        Each run's identity: its sweep point and seed (what an average over seeds counts once).
    inputs : list of str or None
        Each run's ``input_sha256`` (the state it sheared), None if not recorded.
    paths : list of str
        The products, for the reasons.

    Returns
    -------
    dict
        The index of every run whose identity an earlier one has, and why: a copy (the same
        input too) or the same seed run again from another input; the earlier run is counted.
    """
    first, out = {}, {}
    for i, key in enumerate(keys):
        if key not in first:
            first[key] = i
            continue
        j = first[key]
        if inputs[i] == inputs[j]:
            out[i] = f"the same run as {paths[j]} (same parameters, seed and input): counted once"
        else:
            out[i] = (f"another run of the same seed and parameters as {paths[j]}, from another input "
                      f"(input_sha256 {str(inputs[i])[:12]} vs {str(inputs[j])[:12]}): counted once, {paths[j]} "
                      f"kept; remove the one that is not wanted")
    return out


def select(curves, packing=None, P=None, rtol=1e-6):
    """The curves of a given packing and/or confining pressure ``P`` [Pa]."""
    out = []
    for c in curves:
        prm = c.parameters
        if packing is not None and str(prm.get("packing")) != packing:
            continue
        if P is not None:
            try:
                if not np.isclose(float(prm.get("P")), P, rtol=rtol):
                    continue
            except (TypeError, ValueError):
                continue
        out.append(c)
    return out


def elastic_summary(fine, summary, level=None):
    """The elastic limit's ``/summary`` entries of a product, measured again on its fine records
    ``fine`` (:func:`fine_records`) with the current measure
    (:func:`postprocess.yieldpoint.elastic.product_limit`, the confined creep from the product's
    hold), so that a product made before the measure changed is read as a new one would be; a
    product without fine records keeps the entries its stage wrote (``summary``). ``level``: the
    measure's level W* (default 1e-4)."""
    if fine is None:
        return summary
    try:
        yp, why = EL.product_limit(**fine, creep_rate=EL.summary_creep_rate(summary), level=level), None
    except (PlateauNotReached, ValueError) as e:
        yp, why = None, str(e)
    return EL.summary_entries(yp, why)
