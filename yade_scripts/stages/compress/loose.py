"""The loose route (``iso-loose``): the packing dilated to a gas, compacted with friction, held.

1. *dilate* (at the start, no steps): every sphere centre and every wall face is moved away
   from the box centre by one factor s, so that the bulk solid fraction
   (:func:`postprocess.contract.measures.bulk_solid_fraction`) falls to ``loose_phi_bulk``
   (0.55): every contact opens, the spheres keep their arrangement up to the scale. A
   Jodrey–Tory cube dilated so is close to the cube the generator passed through on its way to
   0.64, without the last rearrangements. (The box fraction would not do: the walled cube's is
   0.50 at a bulk 0.64, its wall layer empty.)
2. *stir* — every sphere gets a random velocity (Gaussian, rms ``loose_stir_speed`` per
   component, seed ``loose_stir_seed``) and the gas runs ``loose_stir_steps`` with the walls at
   rest and the friction ``mu_compaction``: the dilated cube's gaps are all alike, and compacted
   so it closes them all at once into its own dense arrangement (docs/preparations.md); the
   spheres' collisions randomise it first. The velocities are then set to 0.
3. *compact* — the strain-rate compaction of :class:`~yade_scripts.stages.compress.compaction.Compact`
   with friction ``mu_compaction`` (the material's μ = 0.2 by default: frictional spheres that
   meet slowly jam looser than frictionless ones) and the pressure cap ``p_cap`` =
   ``p_handover``, until the assembly jams.
4. *hold* — :class:`~yade_scripts.stages.compress.handover.Hold`, the six walls at
   ``p_handover`` with the material's friction, to equilibrium.

docs/preparations.md has what the dilation and the friction give.
"""
from __future__ import annotations

import numpy as np

from postprocess.contract import units
from yade_scripts.stages.skeleton import StagePhase


def dilation_factor(phi_bulk, phi):
    """The linear factor s ≥ 1 that dilates a packing of bulk solid fraction ``phi_bulk`` to ``phi``
    (s = 1 if it is already as loose)."""
    return max(1.0, (phi_bulk / phi) ** (1.0 / 3.0))


def dilate(O, walls, spheres, s):
    """Move the spheres and walls of ``O`` away from the box centre by the factor ``s``; drop
    the contacts (all open) and the velocities."""
    faces = walls.faces(O)
    c = faces.mean(axis=1)
    for i in spheres.ids:
        st = O.bodies[int(i)].state
        st.pos = tuple(c + s * (np.asarray(st.pos) - c))
        st.vel = st.angVel = (0.0, 0.0, 0.0)
    new = c[:, None] + s * (faces - c[:, None])
    for a in range(3):
        for side, sign in ((0, -1.0), (1, 1.0)):
            st = O.bodies[int(walls.ids[a, side])].state
            pos = list(st.pos)
            pos[a] = new[a, side] + sign * walls.half_thickness[a, side]
            st.pos = tuple(pos)
            st.vel = (0.0, 0.0, 0.0)
    O.interactions.clear()


def stir_velocities(n, speed, seed):
    """``n`` random velocities [m/s] (Gaussian, rms ``speed`` per component, generator ``seed``)."""
    return np.random.default_rng(seed).normal(0.0, speed, size=(n, 3))


class Stir(StagePhase):
    """Loose route 2: the dilated gas stirred by random velocities, walls at rest (module docstring)."""

    name = "stir"

    def setup(self):
        st, cfg, m = self.st, self.cfg, self.st.meta
        st.newton.gravity = (0.0, 0.0, 0.0)
        st.walls.drive(self.O, (False, False, False), (0.0, 0.0, 0.0))
        if "stir_start" not in m:       # a resumed gas keeps the velocities it was saved with
            m["stir_start"] = int(self.O.iter)
            v = stir_velocities(len(st.spheres.ids), cfg.loose_stir_speed, cfg.loose_stir_seed)
            for i, vi in zip(st.spheres.ids, v):
                self.O.bodies[int(i)].state.vel = tuple(vi)
        self.start = m["stir_start"]

    def tick(self):
        st, cfg = self.st, self.cfg
        obs = st.monitor_walls(unbalanced=False)
        if self.O.iter - st.last_record_iter >= cfg.record_steps:
            st.record()
        if self.O.iter - self.start >= cfg.loose_stir_steps:
            for i in st.spheres.ids:
                self.O.bodies[int(i)].state.vel = (0.0, 0.0, 0.0)
            st.record()
            self.stop(f"stirred for {self.O.iter - self.start} steps at {cfg.loose_stir_speed:g} m/s rms "
                      f"(p = {units.kPa(obs['mean_pressure']):.2f} kPa); velocities set to 0")
        self.runner.maybe(self)

    def progress(self):
        return min(1.0, (self.O.iter - self.start) / max(1, self.cfg.loose_stir_steps))

    def status(self):
        return f"p={units.kPa(self.st.last_p):.2f} kPa"
