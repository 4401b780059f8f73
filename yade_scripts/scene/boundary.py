"""The boundary of the DEM cell: how a scene is closed, loaded and measured.

A boundary builds its part of a scene from a packing, finds itself again in a loaded
scene, gives the cell's edges, the stress it exerts and the strain rate it imposes, and
drives the cell: each axis either stress-controlled (a goal in Pa, tension-positive) or
strain-rate-controlled (a goal in 1/s). The stages see only these methods.

:class:`Walls` — six rigid frictionless walls driven by YADE's TriaxialStressController
(the paper's experiment, Sec. III D) — is the first boundary. A periodic cell is the
second (:data:`yade_scripts.core.layout.BOUNDARIES`).

Wall placement (the paper: the periodic faces become rigid walls "at a distance larger
than the initial box (plus almost one radius)", overlapping no sphere): along a periodic
axis of the product the walls go to ``min(x − r)`` and ``max(x + r)``; along a
non-periodic axis they stay at the product's edges, moved out only if a sphere crosses
them (for a Powell packing: the floor at z = 0; the top wall at the top of the highest
sphere plus ``top_gap``).
"""
from __future__ import annotations

import json

import numpy as np

from yade_scripts.core.yadeenv import import_yade
from yade_scripts.scene import observe

#: label of the wall controller (TriaxialStressController) in the scene's engines
TSC_LABEL = "lab_tsc"
AXES = "xyz"


def wall_faces(centres, radius, edges, periodic, top_gap=0.0):
    """Inner faces ``(3, 2)`` [m] of the six walls for a packing (see module docstring).

    Parameters
    ----------
    centres : ndarray (N, 3) [m]
    radius : ndarray (N,) [m]
    edges : ndarray (3, 2) [m]
        Box of the product (periodic cell along periodic axes).
    periodic : sequence of 3 bool
    top_gap : float
        Extra clearance above the highest sphere [m] (top wall only).
    """
    c = np.asarray(centres, float)
    r = np.asarray(radius, float)
    e = np.asarray(edges, float)
    lo = np.min(c - r[:, None], axis=0)
    hi = np.max(c + r[:, None], axis=0)
    faces = np.empty((3, 2))
    for ax in range(3):
        if periodic[ax]:
            faces[ax] = lo[ax], hi[ax]
        else:
            faces[ax] = min(e[ax, 0], lo[ax]), max(e[ax, 1], hi[ax])
    faces[2, 1] += top_gap
    return faces


class Walls:
    """The six axis-aligned box walls of a scene.

    Attributes
    ----------
    ids : ndarray (3, 2) int
        Body id of the wall ``[axis, side]`` (side 0 = lo, 1 = hi).
    half_thickness : ndarray (3, 2)
        Half thickness of each wall along its normal [m].
    lookup : dict
        Body id → ``(axis, side)``.
    """

    name = "walls"

    def __init__(self, ids, half_thickness):
        self.ids = np.asarray(ids, int)
        self.half_thickness = np.asarray(half_thickness, float)
        self.lookup = {int(self.ids[a, s]): (a, s) for a in range(3) for s in range(2)}
        # plain ints and floats for the control tick (numpy scalar indexing costs ~0.1 µs each)
        self._id_list = [[int(i) for i in row] for row in self.ids]
        self._ht_list = self.half_thickness.tolist()
        self._st = None
        self._tsc = None

    # -- building and finding --------------------------------------------------------------
    @classmethod
    def add(cls, O, faces, thickness, material):
        """Append six walls with inner faces ``faces`` (3, 2) [m] to the scene; return them."""
        utils = import_yade().utils
        # aabbWalls: boxes outside the given extrema, in the order xmin, xmax, ymin, ymax, zmin, zmax
        boxes = utils.aabbWalls([tuple(faces[:, 0]), tuple(faces[:, 1])], thickness=thickness,
                                material=material)
        ids = np.array(O.bodies.append(boxes), int).reshape(3, 2)
        return cls(ids, np.full((3, 2), 0.5 * thickness))

    @classmethod
    def detect(cls, O):
        """Find the walls of a loaded scene: the ``Box`` bodies, each thin along its normal axis.

        Raises
        ------
        RuntimeError
            If the scene does not have exactly two boxes per axis.
        """
        boxes = [b for b in O.bodies if b is not None and b.shape.__class__.__name__ == "Box"]
        found = {a: [] for a in range(3)}
        for b in boxes:
            ext = np.array(b.shape.extents)
            found[int(np.argmin(ext))].append(b)
        if any(len(v) != 2 for v in found.values()) or len(boxes) != 6:
            raise RuntimeError(f"expected 6 axis-aligned walls (2 per axis); found "
                               f"{ {AXES[a]: len(v) for a, v in found.items()} }")
        ids = np.zeros((3, 2), int)
        ht = np.zeros((3, 2))
        for a, (b0, b1) in found.items():
            lo, hi = sorted((b0, b1), key=lambda b: b.state.pos[a])
            ids[a] = lo.id, hi.id
            ht[a] = lo.shape.extents[a], hi.shape.extents[a]
        return cls(ids, ht)

    def thickness(self):
        """Wall thickness for TSC (it assumes one value for all walls) [m]."""
        t = 2.0 * self.half_thickness
        if np.ptp(t) > 1e-12 * max(1.0, t.max()):
            raise RuntimeError(f"walls of unequal thickness {t.tolist()}: TriaxialStressController "
                               f"assumes one thickness")
        return float(t.mean())

    # -- the controller ----------------------------------------------------------------------
    def controller(self):
        """A new TriaxialStressController on these walls, idle (``stressMask = 0``, zero goals).

        ``internalCompaction=False``: the walls move, the particles do not grow.
        """
        i = self.ids
        # TSC's names for the walls (x: left/right, y: bottom/top, z: back/front), whatever the gravity axis
        return import_yade().TriaxialStressController(
            label=TSC_LABEL, internalCompaction=False, stressMask=0, goal1=0.0, goal2=0.0, goal3=0.0,
            thickness=self.thickness(), computeStressStrainInterval=1, stiffnessUpdateInterval=10,
            wall_left_id=int(i[0, 0]), wall_right_id=int(i[0, 1]), wall_bottom_id=int(i[1, 0]),
            wall_top_id=int(i[1, 1]), wall_back_id=int(i[2, 0]), wall_front_id=int(i[2, 1]))

    def tsc(self, O):
        """The scene's TriaxialStressController (found once per loaded scene)."""
        if self._tsc is None:
            self._tsc = next((e for e in O.engines if getattr(e, "label", "") == TSC_LABEL), None)
            if self._tsc is None:
                raise RuntimeError(f"no engine labelled {TSC_LABEL!r} in the scene")
        return self._tsc

    def drive(self, O, stress_axes, goals):
        """Drive the cell: axis ``a`` stress-controlled if ``stress_axes[a]`` (goal [Pa],
        tension-positive), else at the strain rate ``goals[a]`` [1/s] (negative: compression).

        TSC moves a strain-controlled pair of walls at ∓½ goal × edge each.
        """
        t = self.tsc(O)
        t.stressMask = int(sum(1 << a for a in range(3) if stress_axes[a]))
        t.goal1, t.goal2, t.goal3 = (float(g) for g in goals)

    def set_goals(self, O, goals):
        """Change the three goals, keeping which axes are stress-controlled."""
        t = self.tsc(O)
        t.goal1, t.goal2, t.goal3 = (float(g) for g in goals)

    def after_resume(self, O):
        """Make a controller loaded from a checkpoint continue as if it had not stopped.

        TSC does not save its wall stiffnesses; it recomputes them when ``iter %
        stiffnessUpdateInterval == 0``, and a checkpoint is taken at ``iter % 10 == 1``.
        With zero stiffness a stress-controlled wall moves at ``max_vel`` (1 m/s): for up to
        nine steps that is hundreds of nanometres, i.e. the size of the overlaps (a 30 % jump
        of p was measured). So update the stiffness every step until the first tick.

        Returns
        -------
        callable
            What the stage runs at its first tick (:func:`yade_scripts.stages.skeleton.at_first_tick`):
            the controller's own stiffness interval restored.
        """
        t = self.tsc(O)
        interval = int(t.stiffnessUpdateInterval)
        t.stiffnessUpdateInterval = 1

        def restore():
            t.stiffnessUpdateInterval = interval
        return restore

    # -- measuring -----------------------------------------------------------------------------
    def _states(self, O):
        # the walls' State objects, looked up once (O.bodies[i] costs ~15 µs); a Walls is
        # made for one loaded scene (``detect`` after every O.load)
        if self._st is None:
            self._st = [[O.bodies[int(self.ids[a, s])].state for s in range(2)] for a in range(3)]
        return self._st

    def faces(self, O):
        """Inner-face positions ``(3, 2)`` [m]."""
        st = self._states(O)
        ht = self._ht_list
        return np.array([[st[a][0].pos[a] + ht[a][0], st[a][1].pos[a] - ht[a][1]] for a in range(3)])

    def forces(self, O):
        """Forces on the walls ``(3, 2, 3)`` [N] (current step's contact forces)."""
        f = O.forces.f
        return np.array([[(v[0], v[1], v[2]) for v in [f(i, sync=True) for i in row]] for row in self._id_list],
                        float)

    def stress(self, O, faces=None):
        """Stress the walls exert [Pa] (3, 3), tension-positive (:func:`observe.wall_stress`)."""
        return observe.wall_stress(self.faces(O) if faces is None else faces, self.forces(O))

    def velocities(self, O):
        """Normal velocities of the walls ``(3, 2)`` [m/s]."""
        st = self._states(O)
        return np.array([[st[a][s].vel[a] for s in range(2)] for a in range(3)])

    def strain_rate(self, O, faces=None):
        """Principal strain rates ``d ln L_i / dt`` of the box from the wall velocities [1/s]."""
        f = self.faces(O) if faces is None else faces
        v = self.velocities(O)
        return (v[:, 1] - v[:, 0]) / (f[:, 1] - f[:, 0])

    def goals(self, O):
        """The three goals now in force (stress [Pa] or strain rate [1/s] per axis)."""
        t = self.tsc(O)
        return (float(t.goal1), float(t.goal2), float(t.goal3))


# ------------------------------------------------------------------------------------------
# the periodic cell
# ------------------------------------------------------------------------------------------
#: label of the cell servo (a PyRunner) in the scene's engines, and its ``O.tags`` key
CELL_LABEL = "lab_cell"
CELL_COMMAND = "import yade_scripts.scene.boundary as _lab_b; _lab_b.cell_servo()"
#: the periodic cell of the scene being run (one scene per process), found by :func:`cell_servo`
_CELL = None


def voigt_moduli(O):
    """Affine (Voigt) axial moduli ``M_a = (1/V) Σ_c k_n ℓ² n_a⁴`` of the contact network [Pa].

    The stiffness ``dσ_aa/dε_aa`` of the assembly if every contact followed the affine
    strain (ℓ = r₁ + r₂ − δ the branch length, n the contact normal, k_n the normal
    stiffness of the contact law now in force). An upper bound of the real stiffness: the
    servo that divides by it reacts no faster than designed.
    """
    M = np.zeros(3)
    for it in O.interactions:
        p = it.phys
        if p is None:
            continue
        g = it.geom
        n = g.normal
        ell = g.refR1 + g.refR2 - g.penetrationDepth
        w = p.kn * ell * ell
        M[0] += w * n[0] ** 4
        M[1] += w * n[1] ** 4
        M[2] += w * n[2] ** 4
    return M / O.cell.volume


class PeriodicCell:
    """YADE's periodic cell (``O.periodic``) as the boundary: no walls, no wall layer.

    The cell is a box ``[0, L_a]`` (``O.cell.hSize`` diagonal, never sheared here). It is
    driven through its velocity gradient by a servo of this module (:func:`cell_servo`, a
    PyRunner every ``servo_every`` steps, before the integrator): a strain-rate axis
    approaches its goal as TriaxialStressController's walls do (``strainDamping`` = 0.99:
    ``velGrad_aa ← 0.99 velGrad_aa + 0.01 goal_a`` per step, ~100 steps; a step change of
    the axial rate would push p up by 1.3 % before the lateral goals follow it, measured
    on 300 spheres at 800 kPa); a stress axis a proportional–integral law on its error
    e_a = goal_a − σ_aa,

    ``velGrad_aa = clip(e_a / (M_a τ) + (1 / (M_a τ τ_i)) ∫ e_a dt, ±max_rate)``,

    σ the contact stress (``utils.getStress``), M_a the affine modulus
    (:func:`voigt_moduli`, refreshed every ``modulus_every`` steps), τ = ``tau_steps`` and
    τ_i = ``integral_steps`` time steps. For σ̇ = M ε̇ the error obeys
    ë + ė/τ + e/(τ τ_i) = 0: critically damped at τ_i = 4τ, and without the steady lag
    M τ ε̇₀ of a proportional law when the axis must follow a rate ε̇₀ (the lateral axes of
    a constant-p shear: a proportional law with τ = 100 steps let p drift 5 % within
    500 steps). M_a bounds the real stiffness from above, so the loop is never faster than
    designed.
    The servo's state — mask, goals, integral terms, current rates, moduli — is written to
    ``O.tags['lab_cell']`` at every call (saved with every checkpoint), so a loaded scene
    continues under the same servo; the gains are the code's (class attributes).

    YADE's ``PeriTriaxController`` is not used: with its defaults it stalled at 36 of
    50 kPa for 400 000 steps (its gain uses one contact's stiffness; its tolerances never
    fire ``doneHook``) — docs/periodic.md.
    """

    name = "periodic"
    #: no wall bodies: nothing for :func:`yade_scripts.scene.observe.extract` to look up
    lookup = {}

    #: the servo's gains (class attributes: the code's, never a checkpoint's)
    tau_steps = 5.0
    integral_steps = 20.0
    servo_every = 1
    modulus_every = 500
    max_inertial = 1e-2
    strain_damping = 0.99

    def __init__(self):
        # the servo's state (saved in O.tags)
        self.conf = {"mask": [False, False, False], "goals": [0.0, 0.0, 0.0], "integral": [0.0, 0.0, 0.0],
                     "moduli": [0.0, 0.0, 0.0], "moduli_iter": -1, "rates": [0.0, 0.0, 0.0]}
        self._sig = None          # (iter, stress) of the last servo call
        self._scale = None        # (d, rho) of the spheres, for the rate cap

    # -- building and finding --------------------------------------------------------------
    @classmethod
    def add(cls, O, edges):
        """Make the scene periodic with the box ``edges`` (3, 2) [m]; the cell spans
        ``[0, L_a]``, so the caller puts the spheres at ``x − edges[:, 0]``. Return the cell."""
        e = np.asarray(edges, float)
        L = e[:, 1] - e[:, 0]
        if np.any(L <= 0):
            raise ValueError(f"periodic cell: box edges {e.tolist()} have a non-positive length")
        O.periodic = True
        O.cell.setBox(float(L[0]), float(L[1]), float(L[2]))
        cell = cls()
        cell._save(O)
        return cell

    @classmethod
    def detect(cls, O):
        """The periodic cell of a loaded scene (its servo settings from ``O.tags``).

        Raises
        ------
        RuntimeError
            If the scene is not periodic, or has walls.
        """
        if not O.periodic:
            raise RuntimeError("expected a periodic scene (O.periodic); this one has walls")
        if any(b is not None and b.shape.__class__.__name__ == "Box" for b in O.bodies):
            raise RuntimeError("a periodic scene with Box bodies: walls and a periodic cell do not mix here")
        cell = cls()
        if CELL_LABEL in O.tags.keys():
            saved = json.loads(O.tags[CELL_LABEL])
            cell.conf.update({k: saved[k] for k in cell.conf if k in saved})
        cell._activate()
        return cell

    def _save(self, O):
        O.tags[CELL_LABEL] = json.dumps(self.conf)
        self._activate()

    def _activate(self):
        global _CELL
        _CELL = self

    # -- the servo ---------------------------------------------------------------------------
    def controller(self):
        """The cell servo's engine (a PyRunner, label ``lab_cell``) for the engine list."""
        self._activate()
        return import_yade().PyRunner(command=CELL_COMMAND, iterPeriod=int(self.servo_every),
                                      label=CELL_LABEL)

    def drive(self, O, stress_axes, goals):
        """Drive the cell: axis ``a`` stress-controlled if ``stress_axes[a]`` (goal [Pa],
        tension-positive), else at the strain rate ``goals[a]`` [1/s] (negative: compression)."""
        mask = [bool(s) for s in stress_axes]
        if mask != self.conf["mask"]:
            self.conf["integral"] = [0.0, 0.0, 0.0]
        self.conf["mask"] = mask
        self.conf["goals"] = [float(g) for g in goals]
        self._save(O)

    def set_goals(self, O, goals):
        """Change the three goals, keeping which axes are stress-controlled."""
        self.conf["goals"] = [float(g) for g in goals]
        self._save(O)

    def goals(self, O):
        """The three goals now in force."""
        return tuple(self.conf["goals"])

    def after_resume(self, O):
        """Nothing to catch up: the servo's state is in ``O.tags``; the moduli are
        recomputed at its first call (a loaded scene has its contacts after one step)."""
        self.conf["moduli_iter"] = -1
        self._save(O)
        return None

    def servo(self, O):
        """One servo update (:func:`cell_servo`): set ``O.cell.velGrad`` from the goals."""
        Matrix3 = import_yade().Matrix3
        c = self.conf
        sig = self.stress(O)
        it = int(O.iter)
        if c["moduli_iter"] < 0 or it - c["moduli_iter"] >= self.modulus_every:
            c["moduli"] = voigt_moduli(O).tolist()
            c["moduli_iter"] = it
        tau = self.tau_steps * O.dt
        # the integral term advances by e/(M τ) × (servo period / τ_i) per call
        k_i = self.servo_every / self.integral_steps
        r = [0.0, 0.0, 0.0]
        damp = self.strain_damping ** self.servo_every
        for a in range(3):
            g = c["goals"][a]
            if not c["mask"][a]:
                r[a] = c["rates"][a] = damp * c["rates"][a] + (1.0 - damp) * g
                continue
            cap = self.max_rate(O, g)
            M = c["moduli"][a]
            if M > 0:
                prop = (g - sig[a, a]) / (M * tau)
                c["integral"][a] = float(min(cap, max(-cap, c["integral"][a] + k_i * prop)))   # no wind-up
                rate = prop + c["integral"][a]
            else:   # no contacts yet: towards the goal at the cap
                rate = -np.sign(sig[a, a] - g) * cap
            r[a] = c["rates"][a] = float(min(cap, max(-cap, rate)))
        O.cell.velGrad = Matrix3(r[0], 0, 0, 0, r[1], 0, 0, 0, r[2])
        O.tags[CELL_LABEL] = json.dumps(c)     # a checkpoint taken now resumes this state

    def max_rate(self, O, goal):
        """Cap of a stress axis' strain rate [1/s]: the inertial number ``max_inertial`` at
        the stress ``|goal|`` (at least 1 kPa), ``I sqrt(|goal|/ρ)/d``."""
        if self._scale is None:
            s = observe.Spheres(O)
            self._scale = (2.0 * float(s.radius.mean()), float(np.sum(s.mass) / s.volume))
        d, rho = self._scale
        return self.max_inertial * float(np.sqrt(max(abs(goal), 1e3) / rho)) / d

    # -- measuring -----------------------------------------------------------------------------
    def faces(self, O):
        """The cell as a box ``(3, 2)`` [m]: ``[0, L_a]`` per axis."""
        h = O.cell.hSize
        return np.array([[0.0, h[0, 0]], [0.0, h[1, 1]], [0.0, h[2, 2]]])

    def forces(self, O):
        """No walls: None (the records take the stress from the contacts)."""
        return None

    def stress(self, O, faces=None):
        """Contact (Love–Weber) stress of the cell [Pa] (3, 3), tension-positive:
        ``utils.getStress()`` (equal to :func:`contact_stress` to rounding). One evaluation
        per step (the servo's and the stage's share it)."""
        it = int(O.iter)
        if self._sig is None or self._sig[0] != it:
            s = import_yade().utils.getStress()
            self._sig = (it, np.array([[s[i, j] for j in range(3)] for i in range(3)]))
        return self._sig[1]

    def strain_rate(self, O, faces=None):
        """Principal strain rates of the cell (diagonal of ``O.cell.velGrad``) [1/s]."""
        v = O.cell.velGrad
        return np.array([v[0, 0], v[1, 1], v[2, 2]])


def cell_servo():
    """Called by the cell's PyRunner in YADE's thread."""
    global _CELL
    O = import_yade().O
    if _CELL is None:
        _CELL = PeriodicCell.detect(O)
    _CELL.servo(O)


def contact_stress(O):
    """The exact contact sum of a periodic scene [Pa] (3, 3), tension-positive:
    ``σ = (1/V) Σ_c f_c ⊗ ℓ_c`` with ℓ the branch vector between the centres *including the
    periodic image shift* (``hSize · cellDist``) and f = normal + shear force on body 2.

    ``utils.normalShearStressTensors`` uses ℓ = (r₁ + r₂) n instead of the overlapped
    branch (0.4 % of P too high at 800 kPa); this sum is the reference.
    """
    h = O.cell.hSize
    H = np.array([[h[i, j] for j in range(3)] for i in range(3)])
    s = np.zeros((3, 3))
    for it in O.interactions:
        p = it.phys
        if p is None:
            continue
        x1, x2 = O.bodies[it.id1].state.pos, O.bodies[it.id2].state.pos
        cd = it.cellDist
        ell = np.array([x2[k] - x1[k] for k in range(3)]) + H @ np.array([cd[0], cd[1], cd[2]], float)
        f = np.array([p.normalForce[k] + p.shearForce[k] for k in range(3)])
        # force on body 2 is f; on body 1 −f; σ_ij = Σ f^{(1)}_i x^{(1)}_j + ... = −f_i ℓ_j / V
        s -= np.outer(f, ell)
    return s / O.cell.volume


#: the boundaries by name (``BOUNDARY=``; :data:`yade_scripts.core.layout.BOUNDARIES`)
KINDS = {"walls": Walls, "periodic": PeriodicCell}


def detect(name, O):
    """The boundary ``name`` of a loaded scene (:meth:`Walls.detect`, :meth:`PeriodicCell.detect`)."""
    return KINDS[name].detect(O)
