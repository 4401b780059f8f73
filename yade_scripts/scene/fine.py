"""The shear's fine records: a light record of the current state, summed in YADE's C++.

A full record (:func:`yade_scripts.scene.observe.state`) pulls every contact force into
Python (~100 ms at N = 2000); the small-strain response needs a hundred records below
ε_q = 0.01, so the fine records read what YADE sums itself:

* the stress: the wall stress (as the full record's ``stress``), or the boundary's own
  stress (a periodic cell);
* σ_N, σ_T: ``utils.normalShearStressTensors`` (Thornton's partition, one C++ pass, lever
  arm ``refR1 + refR2`` for the centre-to-centre branch). YADE refuses it in an aperiodic
  scene, so the scene's ``periodic`` flag is raised for that one call and lowered before
  the next step (no engine runs in between; the sum reads forces and normals, the cell's
  ``hSize`` multiplies ``cellDist`` = 0 and its volume divides, undone here). The wall
  contacts' lever arm in YADE's sum is 2 r, the full record's partition takes r − δ/2
  (centre to the middle of the overlap, :func:`yade_scripts.scene.observe.wall_branches`):
  the difference is taken off;
* the sliding fraction of the particle contacts: the Hertz–Mindlin law's
  ``ratioSlidingContacts()`` (C++, every real contact) with the wall contacts taken out;
* the frictional dissipation: the Mindlin law's ``frictionDissipation`` accumulator, which
  counts only while ``calcEnergy`` is on (+9 % per step, measured: :func:`energy_on`); the
  linear law's ``plasticDissipation()`` (``traceEnergy``);
* optionally, the sliding fraction of the *interior* contacts (both spheres at least
  ``interior_depth`` mean diameters from every wall face): a Python pass over those spheres'
  contacts, for a small crystal (the first sliding of its core, docs/yield.md).

The same state gives q_T within 0.09 % and q_N within 3e-5 of the full record (h27's check,
docs/yield.md); positions are bit-identical with and without the probe.
"""
from __future__ import annotations

import numpy as np

from yade_scripts.core.yadeenv import import_yade
from yade_scripts.scene.observe import SLIDE_TOL

#: the fine records' series (postprocess.contract.schema.OBSERVABLES), in the order recorded
FINE_SERIES = ("fine_strain", "fine_stress", "fine_stress_normal", "fine_stress_tangential",
               "fine_sliding_fraction", "fine_friction_dissipation", "fine_sliding_interior")
MINDLIN = "Law2_ScGeom_MindlinPhys_Mindlin"


def contact_law(O):
    """The Law2 functor of the scene's InteractionLoop (None if there is none)."""
    for e in O.engines:
        if e.__class__.__name__ == "InteractionLoop":
            for law in e.lawDispatcher.functors:
                if law.__class__.__name__.startswith("Law2_"):
                    return law
    return None


def energy_on(O, on=True):
    """Switch the contact law's dissipation accounting on (or off); return whether it can count.

    Hertz–Mindlin: ``calcEnergy`` (its ``frictionDissipation`` counts only while on); the
    linear law: ``traceEnergy`` (``plasticDissipation()``).
    """
    law = contact_law(O)
    if law is None:
        return False
    if law.__class__.__name__ == MINDLIN:
        law.calcEnergy = bool(on)
        return True
    if hasattr(law, "traceEnergy"):
        law.traceEnergy = bool(on)
        return True
    return False


def friction_dissipation(O):
    """Energy the contact law has dissipated by sliding while its accounting was on [J] (NaN: none)."""
    law = contact_law(O)
    if law is None:
        return float("nan")
    if law.__class__.__name__ == MINDLIN:
        return float(law.frictionDissipation)
    return float(law.plasticDissipation()) if hasattr(law, "plasticDissipation") else float("nan")


class FineProbe:
    """The fine record of the current state (:data:`FINE_SERIES`), a few ms at N = 2000.

    Parameters
    ----------
    O : yade.Omega
    walls : yade_scripts.scene.boundary.Walls or PeriodicCell
    spheres : yade_scripts.scene.observe.Spheres
    interior_depth : float
        Record the interior contacts' sliding fraction, interior meaning both spheres' centres
        at least this many mean diameters from every wall face at the start (0: not recorded, NaN).
    """

    #: fine records between two passes over the wall contacts; in between, their sliding count
    #: is kept and their lever-arm term scaled with the wall forces
    WALL_EVERY = 10

    def __init__(self, O, walls, spheres, interior_depth=0.0):
        self.O, self.walls, self.spheres = O, walls, spheres
        self.law = contact_law(O)
        self.mindlin = self.law is not None and self.law.__class__.__name__ == MINDLIN
        ids = getattr(walls, "ids", None)
        self.wall_ids = [int(i) for i in np.asarray(ids).ravel()] if ids is not None else []
        self.k = 0
        self._wall = None
        self.interior = self.interior_ids(interior_depth) if interior_depth > 0 and self.wall_ids else None

    def interior_ids(self, depth):
        """Body ids of the spheres whose centres lie ``depth`` mean diameters from every wall face."""
        faces = self.walls.faces(self.O)
        pos = self.spheres.positions()
        d = depth * 2.0 * float(self.spheres.radius.mean())
        inside = np.all((pos > faces[:, 0] + d) & (pos < faces[:, 1] - d), axis=1)
        return set(int(i) for i in self.spheres.ids[inside])

    def partition(self, V):
        """(σ_N, σ_T) [Pa], tension-positive, from YADE's C++ sum over the real contacts in ``V``."""
        O = self.O
        was = bool(O.periodic)
        if not was:
            O.periodic = True
        try:
            vol = float(O.cell.volume)
            sn, st = import_yade().utils.normalShearStressTensors()
        finally:
            if not was:
                O.periodic = False
        scale = vol / V if not was else 1.0
        # YADE's sum comes compression-positive (N = normalForce·n > 0 pushing the spheres apart)
        sn = np.array([[sn[i, j] for j in range(3)] for i in range(3)], float) * -scale
        st = np.array([[st[i, j] for j in range(3)] for i in range(3)], float) * -scale
        return sn, st

    def wall_pass(self):
        """One Python pass over the six walls' contacts (~10 % of the contacts).

        Returns
        -------
        (n_w, s_w, nn)
            Their number, how many slid at the last step (``isSliding``; NaN without it),
            and per wall axis Σ (r + δ/2) |N| [N m]: YADE's lever arm 2 r less the full
            record's r − δ/2.
        """
        O = self.O
        n_w = s_w = 0
        nn = np.zeros(3)
        for w in self.wall_ids:
            a = self.walls.lookup[w][0]
            for it in O.bodies[w].intrs():
                ph = it.phys
                if ph is None:
                    continue
                n_w += 1
                if self.mindlin:
                    s_w += bool(ph.isSliding)
                g = it.geom
                nn[a] += (g.refR1 + 0.5 * g.penetrationDepth) * ph.normalForce.norm()
        return n_w, (s_w if self.mindlin else float("nan")), nn

    def sliding(self, n_w, s_w):
        """Fraction of the particle contacts that slid at the last step (NaN without ``isSliding``)."""
        if not self.mindlin:
            return float("nan")
        n_all = self.O.interactions.countReal()
        n = n_all - n_w
        return float((self.law.ratioSlidingContacts() * n_all - s_w) / n) if n > 0 else 0.0

    def sliding_interior(self):
        """Fraction of the interior particle contacts at the Coulomb limit |F_t| ≥ (1 − 1e-6) μ F_n
        (NaN if not recorded or none)."""
        if not self.interior:
            return float("nan")
        O, inside, tol = self.O, self.interior, 1.0 - SLIDE_TOL
        n = s = 0
        for b in inside:
            for it in O.bodies[b].intrs():
                ph = it.phys
                if ph is None or it.id1 not in inside or it.id2 not in inside or it.id1 != b:
                    continue
                fn = ph.normalForce.norm()
                if fn > 0:
                    n += 1
                    s += ph.shearForce.norm() >= tol * ph.tangensOfFrictionAngle * fn
        return s / n if n else float("nan")

    def record(self, faces, L0, dissipation):
        """The fine-record values (:data:`FINE_SERIES`); ``dissipation`` [J] the frictional
        dissipation since the shear started (NaN once its accounting is off)."""
        L = faces[:, 1] - faces[:, 0]
        V = float(np.prod(L))
        sn, st = self.partition(V)
        if self.wall_ids:
            F = self.walls.forces(self.O)
            Fa = np.abs(F).reshape(3, -1).sum(axis=1)
            if self._wall is None or self.k % self.WALL_EVERY == 0:
                self._wall = self.wall_pass() + (Fa,)
            n_w, s_w, nn, F0 = self._wall
            nn = nn * np.divide(Fa, F0, out=np.ones(3), where=F0 > 0)
            sn = sn + np.diag(nn) / V       # tension-positive: YADE's doubled wall lever arm taken off
            sig = self.walls.stress(self.O, faces)
        else:
            n_w, s_w = 0, 0
            sig = self.walls.stress(self.O)
        self.k += 1
        return {"fine_strain": np.log(L / np.asarray(L0, float)), "fine_stress": sig,
                "fine_stress_normal": sn, "fine_stress_tangential": st,
                "fine_sliding_fraction": self.sliding(n_w, s_w),
                "fine_friction_dissipation": float(dissipation),
                "fine_sliding_interior": self.sliding_interior()}
