"""The periodic cell (BOUNDARY=periodic): its servo holds the stress, its stress is the
exact contact sum, its sample keeps no seam overlap, a bad BOUNDARY is refused first.

A 250-sphere Jodrey–Tory cube (φ = 0.64, contacts at the generator's gap tolerance) in
YADE's periodic cell; each YADE test takes a few seconds.
"""
import os
import subprocess
import sys

import numpy as np
import pytest

from yade_scripts.scene import params as PRM

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
P = 800e3


def jt_cube(n=250, seed=3):
    from yade_scripts.packing import jodrey_tory
    c, r, L, _ = jodrey_tory.generate(n, seed)
    return dict(centres=c, radius=r, edges=np.array([[0.0, L]] * 3), periodic=np.ones(3, bool))


@pytest.fixture
def cell_scene():
    """A fresh periodic scene with the cell servo in its engines; reset afterwards."""
    from yade_scripts.scene import assemble as scene
    from yade_scripts.scene.boundary import PeriodicCell
    b = scene.build(jt_cube(), O=None, boundary="periodic")
    O = b["O"]
    cell = PeriodicCell.detect(O)
    scene.walled_engines(O, cell, "hertz")
    yield O, cell
    O.reset()
    O.periodic = False


def run(O, n):
    O.run(n, True)


@pytest.mark.yade
def test_servo_holds_isotropic_stress_then_lateral_stress_under_axial_strain(cell_scene):
    """All three axes at −P: each normal stress within 0.5 % of P; then z at a constant
    compression rate (I = 1e-3) with x, y at −P: the lateral stresses stay within 1 % of
    their goal while σ_zz doubles, and on average within 0.2 % (the integral term removes
    the steady lag M τ ε̇₀ of a proportional law: 0.67 % of P here without it, 0.004 % with
    it); the axial rate reaches its goal."""
    O, cell = cell_scene
    cell.drive(O, (True, True, True), (-P, -P, -P))
    run(O, 4000)
    s = -np.diag(cell.stress(O))
    assert np.all(np.abs(s / P - 1.0) < 5e-3), s
    from yade_scripts.scene.observe import Spheres
    sp = Spheres(O)
    rate = 1e-3 * np.sqrt(P * sp.volume / sp.mass.sum()) / (2.0 * sp.radius.mean())
    cell.drive(O, (True, True, False), (-P, -P, -rate))
    run(O, 400)                                  # the axial rate ramps up over ~100 steps
    errs = []
    for _ in range(40):
        run(O, 50)
        s = -np.diag(cell.stress(O))
        errs.append(s[:2] / P - 1.0)
    errs = np.array(errs)
    assert s[2] > 1.5 * P, s                     # the axial stress did rise
    assert np.abs(errs).max() < 1e-2, errs
    assert abs(errs.mean()) < 2e-3, errs.mean()
    assert cell.strain_rate(O)[2] == pytest.approx(-rate, rel=1e-3)


@pytest.mark.yade
def test_stress_is_the_exact_contact_sum(cell_scene):
    """utils.getStress, the exact sum with periodic image shifts (boundary.contact_stress)
    and the recorded stress (observe.state: branch vectors with hSize · cellDist) agree to
    rounding; YADE's normal/shear partition uses r1 + r2 as the lever arm and differs."""
    from yade import utils
    from yade_scripts.scene import observe
    from yade_scripts.scene.boundary import contact_stress
    from yade_scripts.scene.observe import Spheres
    O, cell = cell_scene
    cell.drive(O, (True, True, True), (-P, -P, -1.2 * P))   # anisotropic: off-diagonal-free but unequal
    run(O, 2000)
    exact = contact_stress(O)
    g = cell.stress(O)
    assert np.abs(exact - g).max() < 1e-9 * P
    sp = Spheres(O)
    obs = observe.state(O, cell, sp, cell.faces(O)[:, 1], 0.2)
    n_cross = int(np.sum([np.any(np.array(it.cellDist) != 0) for it in O.interactions if it.phys is not None]))
    assert n_cross > 0                              # the seam is crossed: the image shift matters
    assert np.abs(obs["stress"] - exact).max() < 1e-9 * P
    assert np.abs(obs["stress_normal"] + obs["stress_tangential"] - exact).max() < 1e-9 * P
    assert obs["mean_pressure"] == pytest.approx(-np.trace(exact) / 3.0, rel=1e-12)
    sn, st = utils.normalShearStressTensors()
    # compression-positive in YADE's partition: change the sign
    yade_sum = -np.array([[sn[i, j] + st[i, j] for j in range(3)] for i in range(3)])
    rel = np.abs(yade_sum - exact).max() / P
    assert 1e-5 < rel < 1e-2, rel                   # the r1 + r2 lever arm: off by a fraction of a per cent


def test_periodic_sample_slab_has_no_seam_overlap():
    """A Powell deposit's bulk slab: floor layer and free surface gone, and no sphere
    overlaps another's image across any face of the cell."""
    from scipy.spatial import cKDTree
    from yade_scripts.packing import powell
    from yade_scripts.stages.cell import periodic_sample
    c, r, lo, hi = powell.generate(400, 2)
    s = periodic_sample(c, r, np.column_stack([lo, hi]), (True, True, False))
    e = s["edges"]
    L = e[:, 1] - e[:, 0]
    x = np.mod(s["centres"] - e[:, 0], L)
    d = 2.0 * r.mean()
    assert s["centres"][:, 2].min() >= c[:, 2].min() + d - 1e-12
    assert s["centres"][:, 2].max() <= c[:, 2].max() - d + 1e-12
    assert 0.5 * len(r) < len(s["radius"]) < len(r)
    pairs = cKDTree(x, boxsize=L).query_pairs(2.2 * r.max(), output_type="ndarray")
    dx = x[pairs[:, 0]] - x[pairs[:, 1]]
    dx -= L * np.round(dx / L)
    gap = np.linalg.norm(dx, axis=1) - s["radius"][pairs[:, 0]] - s["radius"][pairs[:, 1]]
    assert gap.min() > -1e-6 * d


def test_bad_boundary_refused_by_the_config_before_any_work(tmp_path):
    from yade_scripts.stages.triaxial import TriaxialConfig
    cfg = TriaxialConfig(str(tmp_path / "none.h5"), str(tmp_path / "t.h5"), P, model="hertz", boundary="perodic")
    with pytest.raises(PRM.ParameterError, match=r"BOUNDARY='perodic' is unknown; allowed: walls, periodic"):
        cfg.validate()
    assert not os.listdir(tmp_path)


def test_bad_boundary_refused_by_make_before_any_work(tmp_path):
    r = subprocess.run(["make", "-C", ROOT, "triaxial", "BOUNDARY=cell", f"RUNS={tmp_path}"],
                       capture_output=True, text=True)
    assert r.returncode != 0
    assert "BOUNDARY=cell is unknown; allowed: walls periodic" in r.stderr
    assert not os.listdir(tmp_path)


@pytest.mark.yade
def test_walled_scene_refused_as_periodic(compressed, tmp_path):
    """BOUNDARY=periodic on a walled compressed state: a ParameterError naming BOUNDARY,
    exit status 2 from the command line, no product."""
    out = tmp_path / "t.h5"
    r = subprocess.run([sys.executable, "-m", "yade_scripts.stages.triaxial", "--compressed", compressed, "--boundary",
                        "periodic", "--out", str(out)], capture_output=True, text=True, cwd=ROOT,
                       env=dict(os.environ, PYTHONPATH=ROOT))
    assert r.returncode == 2, r.stderr
    assert "BOUNDARY=periodic" in r.stderr and "does not have that boundary" in r.stderr
    assert not out.exists()


def test_bad_lateral_ratio_refused_before_any_work(tmp_path):
    """The cell compaction's x, y rate relative to z's is a fraction in [0, 1]; outside it the
    configuration is refused, naming lateral_ratio and its range, before any file is made."""
    from yade_scripts.stages.cell import CellConfig
    for bad in (-0.1, 1.5):
        cfg = CellConfig(str(tmp_path / "none.h5"), str(tmp_path / "c.h5"), lateral_ratio=bad)
        with pytest.raises(PRM.ParameterError, match=r"lateral_ratio=.*allowed 0 ≤ lateral_ratio ≤ 1"):
            cfg.validate()
    from yade_scripts.packing.check import PackingError
    with pytest.raises(PackingError, match="none.h5"):   # the ratio accepted, the packing is checked next
        CellConfig(str(tmp_path / "none.h5"), str(tmp_path / "c.h5"), lateral_ratio=0.0).validate()
    assert not os.listdir(tmp_path)
