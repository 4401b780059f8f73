"""The loose route (``iso-loose``): the packing dilated to a gas, compacted with friction, held.

1. *dilate* (at the start, no steps): every sphere centre and every wall face is moved away
   from the box centre by one factor s, so that the box solid fraction falls to ``loose_phi``
   (0.50): every contact opens, the spheres keep their arrangement up to the scale. A
   Jodrey–Tory cube dilated so is the cube the generator passed through on its way to 0.64,
   without the last rearrangements.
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


def dilation_factor(volume, faces, phi):
    """The linear factor s ≥ 1 that takes the box ``faces`` (3, 2) [m] holding the solid ``volume``
    [m³] to the solid fraction ``phi`` (s = 1 if it is already as loose)."""
    L = faces[:, 1] - faces[:, 0]
    return max(1.0, (volume / float(np.prod(L)) / phi) ** (1.0 / 3.0))


def dilate(O, walls, spheres, phi):
    """Move the spheres and walls of ``O`` away from the box centre so that the box solid
    fraction is ``phi``; drop the contacts (all open) and the velocities. Return the factor s."""
    faces = walls.faces(O)
    s = dilation_factor(spheres.volume, faces, phi)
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
    return s
