"""Scene building and gravity settling in YADE (marked yade; small scenes)."""
import itertools
import math
import os

import numpy as np
import pytest

from postprocess.contract import measures as ms

D = 3e-4
R = D / 2


def _write_packing(path, centres, radius, edges, periodic, algorithm="lattice"):
    from yade_scripts.packing.product import write_product
    lo, hi = np.asarray(edges)[:, 0], np.asarray(edges)[:, 1]
    summ = ms.packing_summary(centres, radius, lo, hi, periodic=periodic)
    write_product(str(path), centres, radius, lo, hi, periodic,
                  dict(algorithm=algorithm, N=len(radius), seed=0, D_mean=2 * float(np.mean(radius))), summ)
    return str(path)


def simple_cubic_stack(n=4, layers=4, periodic=True):
    """Columns of touching spheres on the floor: statically stable under gravity."""
    c = np.array([(i + 0.5, j + 0.5, k + 0.5) for i, j, k in itertools.product(range(n), range(n), range(layers))]) * D
    edges = np.array([[0, n * D], [0, n * D], [0, layers * D]])
    return c, np.full(len(c), R), edges, (periodic, periodic, False)


@pytest.fixture
def lattice_packing(tmp_path):
    c, r, e, per = simple_cubic_stack()
    return _write_packing(tmp_path / "sc.h5", c, r, e, per)


@pytest.mark.yade
def test_scene_walls_and_materials(lattice_packing):
    from yade_scripts.scene import assemble as scene
    s = scene.build(lattice_packing)
    O = s["O"]
    faces = s["faces"]
    pk = s["packing"]
    # the periodic faces moved out to the outermost spheres; floor and top stay
    assert np.allclose(faces[0], [0, 4 * D]) and np.allclose(faces[2], [0, 4 * D])
    c, r = pk["centres"], pk["radius"]
    assert np.all(c - r[:, None] >= faces[:, 0] - 1e-15) and np.all(c + r[:, None] <= faces[:, 1] + 1e-15)
    mats = {m.label: m for m in O.materials}
    assert mats["glass"].young == pytest.approx(2 * 17e9 * 1.2)
    assert mats["glass"].poisson == pytest.approx(0.2)
    assert math.tan(mats["glass"].frictionAngle) == pytest.approx(0.2)
    assert mats["glass"].density == 2500 and mats["wall"].frictionAngle == 0.0
    # the walls' inner faces as the recorder sees them
    from yade_scripts.scene.boundary import Walls
    assert np.allclose(Walls.detect(O).faces(O), faces, atol=1e-15)
    names = [type(e).__name__ for e in O.engines]
    assert names[:3] == ["ForceResetter", "InsertionSortCollider", "InteractionLoop"]
    assert "GlobalStiffnessTimeStepper" in names and names[-1] == "NewtonIntegrator"
    lin = scene.build(lattice_packing, model="linear")
    m = {m.label: m for m in lin["O"].materials}["glass"]
    assert m.poisson == pytest.approx(2 * 0.8 / 1.8)
    with pytest.raises(ValueError, match="model"):
        scene.engines("dashpot")


@pytest.mark.yade
def test_powell_wall_placement_plus_almost_one_radius(tmp_path):
    from yade_scripts.packing import powell
    from yade_scripts.scene import assemble as scene
    c, r, lo, hi = powell.generate(300, 3)
    faces = scene.wall_faces(c, r, np.column_stack([lo, hi]), (True, True, False))
    for ax in (0, 1):
        assert -1.05 * R <= faces[ax, 0] <= -0.5 * R          # moved out by almost one radius
        assert hi[ax] + 0.5 * R <= faces[ax, 1] <= hi[ax] + 1.05 * R
    assert faces[2, 0] == 0.0 and faces[2, 1] == pytest.approx(np.max(c[:, 2] + r))


@pytest.mark.yade
def test_settle_lattice_reaches_equilibrium_and_loses_nothing(lattice_packing, tmp_path):
    from postprocess.contract.h5md import Product
    from yade_scripts.stages import settle
    out = str(tmp_path / "run" / "settled.h5")
    s = settle.run_settle(lattice_packing, out, max_steps=20000, min_steps=500, record_every=250, quiet=True)
    assert s["converged"] and s["stop"] == "equilibrium"
    assert s["unbalanced_force"] < settle.UB_TOL
    assert os.path.exists(settle.checkpoint_path(out))
    from yade_scripts.core.layout import content_hash
    with Product(out) as p:
        assert p.kind == "settle"
        # the packing's identity, carried to the compressed and triaxial products (loci keys)
        assert p.parameters["packing_hash"] == content_hash(lattice_packing)
        pos, edges, _ = p.last_positions()
        ids, rad = p.particles()
        assert len(pos) == len(rad) == 64 and np.all(np.isfinite(pos))
        # elastic overlaps only: the floor contact carries the column of 4 spheres under
        # g_scale × g, a Hertz overlap δ = (3F / (4 E* √R))^(2/3), E* = E / (2(1 − ν²))
        F = 4 * 2500 * 4 / 3 * np.pi * R ** 3 * 9.81 * settle.G_SCALE
        E_star = 2 * 17e9 * 1.2 / (2 * (1 - 0.2 ** 2))
        delta = (3 * F / (4 * E_star * np.sqrt(R))) ** (2 / 3)
        floor_overlap = np.max(edges[2, 0] - (pos[:, 2] - rad))
        assert 0.5 * delta < floor_overlap < 2 * delta
        assert np.all(pos - rad[:, None] >= edges[:, 0] - 2 * delta)
        assert np.all(pos + rad[:, None] <= edges[:, 1] + 2 * delta)
        # columns: elastic shortening only (4 contacts of at most δ each), no rearrangement
        pos0 = p.series("position", "particles")[2][0]
        assert np.max(np.abs(pos - pos0)) < 8 * delta
        st, _, ub = p.series("unbalanced_force")
        assert st[-1] == s["steps"] and ub[-1] < settle.UB_TOL
        _, _, k = p.series("coordination")
        # the 48 loaded vertical contacts of the 16 columns, plus some of the 96 touching
        # horizontal ones that YADE keeps as (force-free) interactions
        assert 2 * 48 / 64 - 1e-9 <= k[-1] <= 2 * 144 / 64 + 1e-9
        for name in ("kinetic_energy", "fabric_eps", "solid_fraction"):
            assert p.has(name)
    # Table I's settled reading (postprocess.table1): the simple-cubic stack has all its 144
    # touching pairs within 1e-4 D (3 axes × 48, the horizontal ones at gap 0, the vertical
    # ones overlapping), so k = 2·144/64 = 4.5 and A = I/3, ε = 0; φ = π/6 up to overlaps
    from postprocess import table1
    t, _ = table1.settled_summary(out)
    assert t["k_tol0.0001"] == pytest.approx(4.5)
    assert t["eps_tol0.0001"] == pytest.approx(0.0, abs=1e-9)
    assert t["phi_heap"] == pytest.approx(np.pi / 6, rel=8 * delta / (4 * D))
    assert t["converged"] and t["g_scale"] == settle.G_SCALE
    assert t["k_dem"] == pytest.approx(k[-1])
    with pytest.raises(ValueError, match="settling product"):
        table1.settled_summary(lattice_packing)
    # the compression stage can load the checkpoint: six walls, the spheres
    from yade_scripts.scene import observe
    from yade_scripts.core.yadeenv import import_yade
    O = import_yade().O
    O.load(settle.checkpoint_path(out))
    assert len(observe.Spheres(O).ids) == 64
    from yade_scripts.scene.boundary import Walls
    Walls.detect(O)


@pytest.mark.yade
def test_no_gravity_writes_the_packing_as_it_is(lattice_packing, tmp_path):
    """The isotropic protocol (no gravity step): zero steps, positions untouched, a loadable checkpoint."""
    from postprocess.contract.h5md import Product
    from yade_scripts.stages import settle
    out = str(tmp_path / "settled.h5")
    s = settle.run_settle(lattice_packing, out, gravity=False, quiet=True)
    assert s["converged"] and "no gravity" in s["stop"] and s["steps"] == 0
    assert s["gravity"] == 0.0 and s["max_displacement_m"] == 0.0
    with Product(lattice_packing) as pk:
        c0 = pk.last_positions()[0]
    with Product(out) as p:
        assert p.parameters["gravity"] == 0.0
        assert np.array_equal(p.last_positions()[0], c0)
    assert os.path.exists(settle.checkpoint_path(out))


@pytest.mark.yade
def test_settle_powell_reaches_equilibrium_and_loses_no_sphere(tmp_path):
    """A deposited packing (N = 300) under the default 1000 g: static, complete, barely overlapping.

    The deposit really rearranges (it is not stable as a whole once its periodic faces
    become walls), so reaching equilibrium at all is the point of the scaled gravity.
    """
    from postprocess.contract.h5md import Product
    from yade_scripts.packing import powell
    from yade_scripts.stages import settle
    pk = str(tmp_path / "aniso.h5")
    assert powell.main(["--n", "300", "--seed", "1", "--out", pk]) == 0
    out = str(tmp_path / "settled.h5")
    s = settle.run_settle(pk, out, quiet=True)
    assert s["converged"] and s["stop"] == "equilibrium"
    assert s["unbalanced_force"] < settle.UB_TOL
    assert s["n_lost"] == 0
    assert s["gravity"] == pytest.approx(9.81 * settle.G_SCALE)
    # rigid-grain regime: self-weight overlaps stay ≪ D (the premise of scaling g)
    assert 0 < s["max_overlap_D"] < 1e-3
    # a static frictional packing: at least the isostatic 4 contacts per non-rattler
    assert s["coordination_nonrattler"] >= 4.0
    with Product(out) as p:
        pos, edges, _ = p.last_positions()
        _, rad = p.particles()
        assert len(pos) == 300 and np.all(np.isfinite(pos))
        assert np.all((pos >= edges[:, 0]) & (pos <= edges[:, 1]))
        assert p.parameters["packing"] == "aniso" and p.parameters["N"] == 300
        _, _, ke = p.series("kinetic_energy_translational")
        _, _, g = p.series("gravity")
        assert np.all(g == pytest.approx(9.81 * settle.G_SCALE))
        mass = 2500 * 4 / 3 * np.pi * np.sum(rad ** 3)
        assert ke[-1] < settle.KE_TOL * mass * g[-1] * 2 * rad.mean()


@pytest.mark.yade
def test_scaled_gravity_changes_the_time_scale_not_the_settled_state(tmp_path):
    """Settling under 1000 g and 3000 g (N = 300): same state within the seed scatter, Hertz overlaps.

    For rigid grains g only sets the time scale √(D/g) (local damping is dimensionless), so
    the settled structure must not depend on g_scale while δ/D ≪ 1; the one thing that does
    scale is the self-weight overlap, δ ∝ F^(2/3) ∝ g^(2/3) for Hertz contacts. Tolerances:
    at N = 500 the seed-to-seed range is 0.02 in k and 0.08 in ε, and k rose by 0.06 from
    100 g to 1000 g (docs/packings.md, "Settling").
    """
    from yade_scripts.packing import powell
    from yade_scripts.stages import settle
    pk = str(tmp_path / "aniso.h5")
    assert powell.main(["--n", "300", "--seed", "2", "--out", pk]) == 0
    s = {lam: settle.run_settle(pk, str(tmp_path / f"g{lam}.h5"), g_scale=lam, quiet=True)
         for lam in (1000.0, 3000.0)}
    assert all(v["converged"] for v in s.values())
    lo, hi = s[1000.0], s[3000.0]
    assert hi["max_overlap_D"] / lo["max_overlap_D"] == pytest.approx(3 ** (2 / 3), rel=0.3)
    assert abs(hi["coordination"] - lo["coordination"]) < 0.15
    assert abs(hi["eps"] - lo["eps"]) < 0.08
    # and the cost does scale: fewer steps under the stronger gravity
    assert hi["steps"] < lo["steps"]


@pytest.mark.yade
def test_unstable_settle_stops_with_diagnosis(tmp_path, monkeypatch):
    """Two spheres overlapping by half a diameter explode: stop, say why, keep the .part readable.

    The packing check refuses such a packing before any YADE work (first assertion); it is set
    aside here so that the stage's own instability stop is what is tested."""
    from postprocess.contract.h5md import Product
    from yade_scripts.packing.check import PackingError
    from yade_scripts.stages import settle
    c, r, e, per = simple_cubic_stack(n=3, layers=2, periodic=False)
    c[1, 0] = c[0, 0] + 0.5 * D                      # overlap of 0.5 D with sphere 0
    c[1, 1] = c[0, 1]
    c[1, 2] = c[0, 2]
    pk = _write_packing(tmp_path / "bad.h5", c, r, e, per)
    out = str(tmp_path / "settled.h5")
    from yade_scripts.stages.skeleton import Instability
    with pytest.raises(PackingError, match="spheres 0 and 1 overlap by 0.5 D"):
        settle.run_settle(pk, out, max_steps=20000, min_steps=10, record_every=10, quiet=True)
    assert not os.path.exists(out) and not os.path.exists(out + ".part")
    monkeypatch.setattr(settle.packing_check, "check_spheres", lambda path: None)
    with pytest.raises(Instability, match="step"):
        settle.run_settle(pk, out, max_steps=20000, min_steps=10, record_every=10, quiet=True)
    assert not os.path.exists(out)
    with Product(out + ".part") as p:
        assert "unstable" in p.summary["stop"]


def test_settle_validates_before_work(tmp_path):
    from yade_scripts.stages import settle

    def check(packing, out, model, ub_tol, ke_tol, max_steps, min_steps, record_every, damping, g_scale=1000.0):
        settle.SettleConfig(packing, out, model, ub_tol, ke_tol, max_steps, min_steps, record_every, damping,
                            g_scale).validate()

    with pytest.raises(ValueError, match="packing="):
        check("nope.h5", "x.h5", "hertz", 1e-3, 1e-6, 10, 0, 1, 0.2)
    good = tmp_path / "p.h5"
    good.write_bytes(b"")
    with pytest.raises(ValueError, match="model="):
        check(str(good), "x.h5", "spring", 1e-3, 1e-6, 10, 0, 1, 0.2)
    with pytest.raises(ValueError, match="ub_tol="):
        check(str(good), "x.h5", "hertz", 0.0, 1e-6, 10, 0, 1, 0.2)
    with pytest.raises(ValueError, match="min_steps="):
        check(str(good), "x.h5", "hertz", 1e-3, 1e-6, 10, 20, 1, 0.2)
    for bad in (0.5, 2e4):
        with pytest.raises(ValueError, match=r"g_scale=.*\[1, 10000\]"):
            check(str(good), "x.h5", "hertz", 1e-3, 1e-6, 10, 0, 1, 0.2, g_scale=bad)
    for bad in (0.0, 1.5):
        with pytest.raises(ValueError, match=r"0.001 ≤ dt_safety ≤ 1"):
            settle.SettleConfig(str(good), "x.h5", dt_safety=bad).validate()
    with pytest.raises(SystemExit):
        settle.main(["--packing", "nope.h5", "--out", "x.h5"])
    with pytest.raises(SystemExit):
        settle.main(["--packing", str(good), "--out", "x.h5", "--dt-safety", "0"])
