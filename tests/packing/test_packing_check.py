"""Acceptance checks of a user's packing (yade_scripts/packing/check.py): one test per refusal,
each also showing that the same packing just inside the limit is accepted."""
import itertools

import h5py
import numpy as np
import pytest

from yade_scripts.packing import crystal
from yade_scripts.packing import check as PC
from yade_scripts.scene.params import ParameterError

D = crystal.D_DEFAULT


def write(path, centres, radius, lo, hi, periodic=(False, False, False), kind="packing"):
    from postprocess.contract.writer import RunWriter
    w = RunWriter(str(path), kind=kind, parameters=dict(algorithm="test", N=len(radius)),
                  n_particles=len(radius))
    w.write_particles(np.arange(len(radius)), radius)
    w.set_box(periodic=periodic)
    w.append("position", 0, 0.0, centres, group="particles")
    w.append("edges", 0, 0.0, np.column_stack([lo, hi]), group="box")
    return w.finish()


def fcc():
    """The 172-sphere fcc block (touching spheres, walls tangent): accepted as it is."""
    c, r, lo, hi = crystal.generate("fcc", 3)
    return c.copy(), r.copy(), lo, hi


def sc_block(nx, ny, nz, spacing=1.0):
    c = np.array(list(itertools.product(range(nx), range(ny), range(nz))), float) * spacing * D + D / 2
    r = np.full(len(c), D / 2)
    lo = np.zeros(3)
    hi = np.array([nx, ny, nz], float) * spacing * D
    return c, r, lo, hi


def refused(path, *words, **kw):
    with pytest.raises(PC.PackingError) as e:
        PC.check(str(path), **kw)
    msg = str(e.value)
    assert msg.startswith(f"PACKING={path}"), msg
    for w in words:
        assert w in msg, msg
    return msg


def test_crystal_is_accepted_with_its_measures(tmp_path):
    p = write(tmp_path / "fcc.h5", *fcc())
    m = PC.check(p)
    assert m["N"] == 172
    assert m["max_overlap_D"] < 1e-12
    np.testing.assert_allclose(m["box_diameters"], 3 * np.sqrt(2) + 1, rtol=1e-12)
    assert m["phi"] == pytest.approx(172 * np.pi / 6 / (3 * np.sqrt(2) + 1) ** 3, rel=1e-12)


# -- 1. not a valid packing product --------------------------------------------------------
def test_missing_file_is_refused(tmp_path):
    refused(tmp_path / "nothing.h5", "not a valid packing product", "no such product")


def test_plain_hdf5_is_refused(tmp_path):
    p = tmp_path / "plain.h5"
    with h5py.File(p, "w") as f:
        f["x"] = np.zeros((3, 3))
    refused(p, "not a valid packing product", "/h5md")


def test_text_file_is_refused(tmp_path):
    p = tmp_path / "text.h5"
    p.write_text("0 0 0 1e-4\n")
    refused(p, "not a valid packing product", "not a readable HDF5 file")


def test_other_kind_is_refused(tmp_path):
    p = write(tmp_path / "settled.h5", *fcc(), kind="settle")
    refused(p, "kind='settle'", "kind 'packing'")


def test_product_without_box_is_refused(tmp_path):
    p = write(tmp_path / "nobox.h5", *fcc())
    with h5py.File(p, "a") as f:
        del f["particles/spheres/box/edges"]
    refused(p, "no /particles/spheres/box/edges")


def test_wrong_unit_is_refused(tmp_path):
    p = write(tmp_path / "mm.h5", *fcc())
    with h5py.File(p, "a") as f:
        f["particles/spheres/position/value"].attrs["unit"] = "mm"
    refused(p, "not a valid packing product", "unit")


# -- 2. box edge under 4 D, φ under 0.2 ------------------------------------------------------
def test_thin_box_is_refused(tmp_path):
    # 10 × 10 × 3 simple cubic columns: 300 spheres, a 3 D thin box
    refused(write(tmp_path / "slab.h5", *sc_block(10, 10, 3)), "z edge of the box is 3.00 mean diameters", "≥ 4 diameters")
    PC.check(write(tmp_path / "slab4.h5", *sc_block(10, 10, 4)))


def test_dilute_box_is_refused(tmp_path):
    # simple cubic at spacing s D: φ = (π/6)/s³; s = 1.4 gives 0.191, s = 1.35 gives 0.213
    msg = refused(write(tmp_path / "gas.h5", *sc_block(4, 4, 4, spacing=1.4)), "φ ≥ 0.2")
    assert "solid fraction 0.191" in msg
    PC.check(write(tmp_path / "dense.h5", *sc_block(4, 4, 4, spacing=1.35)))


# -- 3. overlaps -----------------------------------------------------------------------------
def _pushed(step):
    """The fcc block with the centre sphere moved by ``step`` D towards one of its neighbours."""
    c, r, lo, hi = fcc()
    mid = np.argmin(np.linalg.norm(c - c.mean(axis=0), axis=1))
    nb = np.argsort(np.linalg.norm(c - c[mid], axis=1))[1]
    u = (c[nb] - c[mid]) / np.linalg.norm(c[nb] - c[mid])
    c[mid] += step * D * u
    return c, r, lo, hi


def test_overlap_above_limit_is_refused(tmp_path):
    msg = refused(write(tmp_path / "ov.h5", *_pushed(2e-3)), "overlap by 0.002 D", f"≤ {PC.OVERLAP_MAX:g} D")
    assert "spheres" in msg


def test_overlap_below_limit_is_accepted(tmp_path):
    m = PC.check(write(tmp_path / "ov_ok.h5", *_pushed(0.5e-3)))
    assert m["max_overlap_D"] == pytest.approx(0.5e-3, rel=1e-6)


def test_max_overlap_closed_form():
    c = np.array([[0, 0, 0], [1.9, 0, 0], [5, 0, 0]], float)
    r = np.array([1.0, 1.0, 1.0])
    ov, pair = PC.max_overlap(c, r)
    assert ov == pytest.approx(0.1) and pair == (0, 1)
    assert PC.max_overlap(c * 10, r) == (0.0, None)


# -- 4. centres outside, spheres through a wall ------------------------------------------------
def test_centre_outside_box_is_refused(tmp_path):
    c, r, lo, hi = fcc()
    c[0, 2] = lo[2] - 0.1 * D
    refused(write(tmp_path / "out.h5", c, r, lo, hi), "1 sphere centres outside the box", "sphere 0")


def _face_sphere_out(step):
    c, r, lo, hi = fcc()
    k = int(np.argmax(c[:, 0]))                 # a sphere touching the x wall at hi
    c[k, 0] += step * D
    return c, r, lo, hi


def test_sphere_through_a_wall_is_refused(tmp_path):
    refused(write(tmp_path / "cross.h5", *_face_sphere_out(0.01)), "crosses the x wall by 0.01 D",
            f"≤ {PC.OVERLAP_MAX:g} D")
    PC.check(write(tmp_path / "cross_ok.h5", *_face_sphere_out(0.5e-3)))


def test_periodic_axis_may_be_crossed(tmp_path):
    # across a periodic face a sphere may stick out: its image is inside; walls go to the outermost
    c, r, lo, hi = _face_sphere_out(0.3)
    p = write(tmp_path / "per_cross.h5", c, r, lo, hi, periodic=(True, False, False))
    m = PC.check(p, periodic="walls")
    assert m["faces"][0, 1] == pytest.approx(c[:, 0].max() + D / 2)


# -- 5. periodic axes --------------------------------------------------------------------------
def test_periodic_axes_are_refused_unless_allowed(tmp_path):
    p = write(tmp_path / "per.h5", *fcc(), periodic=(True, True, False))
    refused(p, "periodic along x, y", "PERIODIC=walls")
    assert PC.check(p, periodic="walls")["N"] == 172


def test_unknown_periodic_choice_names_the_variable(tmp_path):
    p = write(tmp_path / "fcc.h5", *fcc())
    with pytest.raises(ParameterError, match="PERIODIC='maybe'.*refuse, walls"):
        PC.check(p, periodic="maybe")


# -- identity and command line -----------------------------------------------------------------
def test_content_hash_is_the_run_folder_key(tmp_path):
    from yade_scripts.core import layout
    a = write(tmp_path / "a.h5", *fcc())
    assert PC.check(a)["content_hash"] == layout.content_hash(a)
    c = write(tmp_path / "c.h5", *_pushed(1e-4))
    assert PC.check(c)["content_hash"] != PC.check(a)["content_hash"]


def test_command_line_exit_status(tmp_path, capsys):
    assert PC.main([write(tmp_path / "fcc.h5", *fcc())]) == 0
    assert "accepted" in capsys.readouterr().out
    assert PC.main([write(tmp_path / "ov.h5", *_pushed(2e-3))]) == 2
    assert "refused: PACKING=" in capsys.readouterr().err


# -- the make front door -----------------------------------------------------------------------
def _make(*args):
    import os
    import subprocess
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return subprocess.run(["make", "--no-print-directory", *args], cwd=root, capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("var, bad, allowed", [("PREP", "settle", "settle+compress none"),
                                               ("ROTATIONS", "fixed", "free blocked"),
                                               ("PERIODIC", "yes", "refuse walls")])
def test_make_refuses_unknown_choices_by_name(var, bad, allowed):
    r = _make("-n", "triaxial", f"{var}={bad}")
    assert r.returncode != 0
    assert f"{var}={bad} is unknown; allowed: {allowed}" in r.stderr, r.stderr


def test_make_check_packing_refuses_with_the_number(tmp_path):
    p = write(tmp_path / "ov.h5", *_pushed(2e-3))
    r = _make("check-packing", f"PACKING={p}")
    assert r.returncode != 0 and "overlap by 0.002 D" in r.stderr, r.stderr
    r = _make("check-packing", f"PACKING={write(tmp_path / 'fcc.h5', *fcc())}")
    assert r.returncode == 0 and "accepted" in r.stdout, r.stderr


def test_every_failed_check_is_reported_at_once(tmp_path):
    """The check stopped at the first failed check after the spheres' faults: a thin, dilute, periodic
    box with an overlap said "periodic along x, y" only; now each failure, by kind, with its value."""
    c, r, lo, hi = sc_block(10, 10, 2, spacing=1.5)       # 2 × 1.5 D thin, φ = 0.17
    c[1] = c[0] + [0, 0, 0.5 * D]                          # spheres 0 and 1 overlap by 0.5 D
    msg = refused(write(tmp_path / "all.h5", c, r, lo, hi, periodic=(True, True, False)), "4 failed checks")
    for part in ("spheres 0 and 1 overlap by 0.5 D", "periodic along x, y", "z edge of the box is",
                 "solid fraction 0.1"):
        assert part in msg, (part, msg)
    assert "hint" not in msg                               # not one of the lab's own packings


def test_the_labs_own_packing_refused_as_periodic_says_what_it_is_for(tmp_path):
    """``make check-packing`` on the lab's aniso packing was refused "periodic along x, y" with no
    word of what to do: it is a Powell deposit made for the walled route, which settles it first,
    or for BOUNDARY=periodic."""
    from postprocess.contract.writer import RunWriter
    c, r, lo, hi = fcc()
    p = str(tmp_path / "aniso-N172-s1.h5")
    w = RunWriter(p, kind="packing", parameters=dict(algorithm="powell-sequential-deposition", N=len(r)),
                  n_particles=len(r))
    w.write_particles(np.arange(len(r)), r)
    w.set_box(periodic=(True, True, False))
    w.append("position", 0, 0.0, c, group="particles")
    w.append("edges", 0, 0.0, np.column_stack([lo, hi]), group="box")
    w.finish()
    msg = refused(p, "periodic along x, y", "hint: this is the lab's own PACKING=aniso, a Powell deposit")
    assert "the walled route settles it first" in msg and "BOUNDARY=periodic" in msg and "PERIODIC=walls" in msg
    assert PC.check(p, periodic="walls")["N"] == 172


def test_make_check_packing_without_packing_checks_the_labs_own(tmp_path):
    """Without PACKING it said "no such product: aniso"; it checks the lab's own packing of N, SEED
    (the layout's path) or says how to make it."""
    runs = tmp_path / "runs"
    r = _make("check-packing", f"RUNS={runs}", "N=300")
    want = f"{runs}/packings/aniso-N300-s1.h5"
    assert r.returncode == 2 and f"PACKING=aniso is the lab's own packing of N=300, SEED=1 ({want})" in r.stderr, r.stderr
    assert f"make it first (make {want})" in r.stderr and "no such product: aniso" not in r.stderr
    (runs / "packings").mkdir(parents=True)
    write(runs / "packings" / "aniso-N300-s1.h5", *fcc())
    r = _make("check-packing", f"RUNS={runs}", "N=300")
    assert r.returncode == 0 and f"{want}: N = 172" in r.stdout and "accepted" in r.stdout, r.stderr


def _faulty(tmp_path):
    """The fcc block with a NaN radius (sphere 5), a negative one (sphere 7) and two spheres
    overlapping by 0.8 D (100 pushed onto its neighbour)."""
    c, r, lo, hi = fcc()
    r[5], r[7] = np.nan, -1e-4
    k = 100
    d = np.linalg.norm(c - c[k], axis=1)
    d[[k, 5, 7]] = np.inf
    j = int(np.argmin(d))
    c[k] += 0.8 * D * (c[j] - c[k]) / d[j]
    return write(tmp_path / "faulty.h5", c, r, lo, hi), j


def test_every_route_refuses_a_faulty_packing_before_any_yade_work(tmp_path):
    """The default route (settle, then compress) started YADE on a NaN radius and died on
    "expected 6 axis-aligned walls", gave a traceback on a negative one and settled two spheres
    overlapping by 0.8 D without a word; now every route refuses, naming every fault at once."""
    import os
    p, j = _faulty(tmp_path)
    runs = tmp_path / "runs"
    for route in (["settle"], ["triaxial"], ["triaxial", "PREP=none"], ["compress", "BOUNDARY=periodic"]):
        r = _make(*route, f"PACKING={p}", f"RUNS={runs}")
        msg = r.stderr
        assert r.returncode != 0 and "Traceback" not in msg, (route, msg[-2000:])
        assert f"PACKING={p}" in msg and "failed checks (every one, by kind)" in msg, (route, msg[-2000:])
        assert "2 radii not finite or ≤ 0" in msg and "sphere 5 (nan m)" in msg and "sphere 7 (-0.0001 m)" in msg
        assert f"spheres {min(100, j)} and {max(100, j)} overlap by 0.8 D" in msg, msg
        left = [f for _, _, fs in os.walk(runs) for f in fs if f.endswith((".part", ".yade.gz"))]
        assert not left, (route, left)        # no YADE work: nothing half-made
