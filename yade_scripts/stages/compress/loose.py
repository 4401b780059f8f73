"""The loose route (``iso-loose``): the packing dilated to a gas, compacted with friction, held.

1. *dilate* (at the start, no steps): every sphere centre and every wall face is moved away
   from the box centre by one factor s, so that the bulk solid fraction
   (:func:`postprocess.contract.measures.bulk_solid_fraction`) falls to ``loose_phi_bulk``
   (0.55): every contact opens, the spheres keep their arrangement up to the scale. A
   Jodrey–Tory cube dilated so is close to the cube the generator passed through on its way to
   0.64, without the last rearrangements. (The box fraction would not do: the walled cube's is
   0.50 at a bulk 0.64, its wall layer empty.)
2. *compact* — the strain-rate compaction of :class:`~yade_scripts.stages.compress.compaction.Compact`
   with friction ``mu_compaction`` (the material's μ = 0.2 by default: frictional spheres that
   meet slowly jam looser than frictionless ones) and the pressure cap ``p_cap`` =
   ``p_handover``, until the assembly jams.
3. *hold* — :class:`~yade_scripts.stages.compress.handover.Hold`, the six walls at
   ``p_handover`` with the material's friction, to equilibrium.

docs/preparations.md has what the dilation and the friction give.
"""
from __future__ import annotations

import numpy as np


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
