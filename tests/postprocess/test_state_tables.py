"""Named states in a product: the contact table, its writing and reading, its recomputation, no YADE."""
import itertools
import json

import h5py
import numpy as np
import pytest

from postprocess import compare, state
from postprocess.contract import contacts, measures, schema
from postprocess.contract.h5md import Product, SchemaError
from postprocess.contract.writer import RunWriter
from yade_scripts.stages import states as stage_states

R = 1.5e-4
MU, TOL = 0.2, 1e-6


def cubic_scene(n=3, squeeze=1e-6):
    """A simple cubic stack of n³ spheres, pressed by ``squeeze`` × D, between six walls (YADE ids 0–5),
    spheres YADE ids 6..; every contact loaded, one in two sliding."""
    D = 2 * R
    a = D * (1 - squeeze)
    pos = np.array([(i, j, k) for i, j, k in itertools.product(range(n), repeat=3)], float) * a + R
    radius = np.full(len(pos), R)
    faces = np.array([[R - R * (1 - squeeze), (n - 1) * a + R + R * (1 - squeeze)]] * 3)
    ids = np.arange(len(pos)) + 6
    pairs = [(p, q) for p, q in itertools.combinations(range(len(pos)), 2)
             if abs(np.linalg.norm(pos[q] - pos[p]) - a) < 1e-12]
    i, j = np.array(pairs).T
    nrm = (pos[j] - pos[i]) / a
    fn = 1e-3 * nrm
    t = np.cross(nrm, [0.3, 0.5, 0.7])
    t /= np.linalg.norm(t, axis=1)[:, None]
    fs = t * (MU * 1e-3) * np.where(np.arange(len(i)) % 2 == 0, 1.0, 0.5)[:, None]
    wi, wax, wside = [], [], []
    for row, p in enumerate(pos):
        for ax in range(3):
            for side in range(2):
                if abs(p[ax] - faces[ax, side]) < R:
                    wi.append(row)
                    wax.append(ax)
                    wside.append(side)
    wi, wax, wside = np.array(wi), np.array(wax), np.array(wside)
    wfn = np.zeros((len(wi), 3))
    wfn[np.arange(len(wi)), wax] = np.where(wside == 1, -1e-3, 1e-3)
    pp = {"i": i, "j": j, "fn": fn, "fs": fs}
    wall = {"i": wi, "axis": wax, "side": wside, "fn": wfn, "fs": np.zeros_like(wfn)}
    wall_id = np.arange(6).reshape(3, 2)
    return dict(pos=pos, radius=radius, faces=faces, ids=ids, pp=pp, wall=wall, wall_id=wall_id)


def test_contact_table_columns():
    s = cubic_scene()
    t = contacts.contact_table(s["ids"], s["radius"], s["pos"], s["faces"], s["pp"], s["wall"], s["wall_id"], MU, TOL)
    m, k = len(s["pp"]["i"]), len(s["wall"]["i"])
    assert set(t) == set(schema.CONTACT_COLUMNS) - {"shift"}
    assert t["id"].shape == (m + k, 2) and t["id"].dtype == np.int64
    assert np.array_equal(t["id"][:m], s["ids"][np.stack([s["pp"]["i"], s["pp"]["j"]], 1)])
    assert np.array_equal(t["id"][m:, 0], s["wall_id"][s["wall"]["axis"], s["wall"]["side"]])   # the wall, then the sphere
    assert np.allclose(t["overlap"], 2 * R * 1e-6, rtol=1e-6)            # the same squeeze everywhere
    assert t["sliding"].tolist() == [1 - (n % 2) for n in range(m)] + [0] * k   # frictionless walls never slide
    shifted = dict(s["pp"], shift=np.zeros((m, 3)))
    t2 = contacts.contact_table(s["ids"], s["radius"], s["pos"], s["faces"], shifted, s["wall"], s["wall_id"], MU, TOL)
    assert t2["shift"].shape == (m + k, 3)
    with pytest.raises(ValueError, match="walls' ids"):
        contacts.contact_table(s["ids"], s["radius"], s["pos"], s["faces"], s["pp"], s["wall"], None, MU, TOL)


def _product(path, s, kind="compress", summary=None, record=True):
    """A product with one named state "final" at step 100 (and, if ``record``, a record there)."""
    w = RunWriter(str(path), kind=kind, parameters={"N": len(s["ids"])})
    w.write_particles(s["ids"], s["radius"])
    w.set_box()
    w.write_wall_ids(s["wall_id"])
    t = contacts.contact_table(s["ids"], s["radius"], s["pos"], s["faces"], s["pp"], s["wall"], s["wall_id"], MU, TOL)
    stage_states.write(w, "final", 100, 1e-3, s["pos"], s["faces"], t, MU)
    if record:
        w.append("solid_fraction", 100, 1e-3, 4 / 3 * np.pi * np.sum(s["radius"] ** 3) / np.prod(np.diff(s["faces"])))
        pairs = np.stack([s["pp"]["i"], s["pp"]["j"]], 1)
        w.append("coordination", 100, 1e-3, measures.coordination(pairs, len(s["ids"])))
    w.summary(**(summary or {}))
    w.finish()
    return str(path)


def test_a_state_written_and_read_back(tmp_path):
    s = cubic_scene()
    path = _product(tmp_path / "c.h5", s)
    with Product(path) as p:
        assert p.states() == ["final"]
        st = p.state("final")
        assert st["step"] == 100 and np.array_equal(st["positions"], s["pos"]) and np.array_equal(st["edges"], s["faces"])
        assert np.array_equal(st["wall_id"], s["wall_id"]) and st["attrs"]["mu"] == MU
        assert st["contacts"]["force_normal"].dtype == float and st["contacts"]["sliding"].dtype == np.uint8
        assert p.f[schema.state_path("final")]["force_normal"].compression == "gzip"
        with pytest.raises(KeyError, match="stores no state 'peak'"):
            p.state("peak")
    with h5py.File(path, "a") as f:
        f[schema.state_path("final")]["overlap"].attrs["unit"] = "mm"
    with pytest.raises(SchemaError, match="overlap has unit 'mm'"):
        Product(path)


def test_truncate_drops_the_states_past_the_checkpoint(tmp_path):
    s = cubic_scene(2)
    w = RunWriter(str(tmp_path / "t.h5"), kind="triaxial")
    w.write_particles(s["ids"], s["radius"])
    w.set_box()
    t = contacts.contact_table(s["ids"], s["radius"], s["pos"], s["faces"], s["pp"], s["wall"], s["wall_id"], MU, TOL)
    stage_states.write(w, "confined", 10, 0.0, s["pos"], s["faces"], t, MU)
    stage_states.write(w, "peak", 50, 0.0, s["pos"], s["faces"], t, MU)
    w.truncate(20)
    assert sorted(w.f[schema.CONTACTS]) == ["confined"]
    stage_states.write(w, "confined", 10, 0.0, s["pos"], s["faces"], t, MU, frame=False)   # replaced, not refused
    with pytest.raises(KeyError, match="not a named state"):
        w.write_state("loose", 30, 0.0, t, s["faces"], MU, TOL)
    with pytest.raises(KeyError, match="not contact columns"):
        w.write_state("peak", 30, 0.0, dict(t, colour=t["overlap"]), s["faces"], MU, TOL)
    w.close()


def test_recomputed_measures_match_the_reported_ones(tmp_path, capsys):
    s = cubic_scene()
    pairs = np.stack([s["pp"]["i"], s["pp"]["j"]], 1)
    z = measures.coordination(pairs, len(s["ids"]))
    path = _product(tmp_path / "c.h5", s, summary={"coordination_final": z, "phi_reached": 0.5})
    (r,) = state.check(path)
    got = r["recomputed"]
    assert got["coordination"] == z == 2 * 54 / 27 and got["coordination_nonrattler"] == z
    assert got["sliding_fraction"] == pytest.approx(0.5, abs=1 / 54) and got["sliding_column_agrees"]
    assert got["fabric_eps"] == pytest.approx(0.0, abs=1e-15)        # a cubic stack is isotropic in A
    assert r["summary"]["coordination"] == z and r["record"]["phi_box"] == got["phi_box"]
    assert state.failures([r]) == ["final: phi_box differs by {:.3g} > 1e-06".format(abs(got["phi_box"] - 0.5))]
    assert state.main([path]) == 1 and "phi_box differs" in capsys.readouterr().out
    ok = _product(tmp_path / "ok.h5", s, summary={"coordination_final": z})
    assert state.main([ok]) == 0
    out = capsys.readouterr().out
    assert "every reported value recomputed within tolerance" in out and "final" in out


def test_pack_is_exact():
    a = np.random.default_rng(1).normal(size=(7, 3))
    for x in (a, a.astype(np.uint8), np.arange(6, dtype=np.int64).reshape(3, 2)):
        y = stage_states.unpack(json.loads(json.dumps(stage_states.pack(x))))
        assert y.dtype == x.dtype and np.array_equal(x, y)


def test_compare_lists_additions_apart(tmp_path, capsys):
    s = cubic_scene(2)
    a = _product(tmp_path / "a.h5", s, record=False)
    b = str(tmp_path / "b.h5")
    w = RunWriter(b, kind="compress", parameters={"N": len(s["ids"])})
    w.write_particles(s["ids"], s["radius"])
    w.set_box()
    w.write_wall_ids(s["wall_id"])
    t = contacts.contact_table(s["ids"], s["radius"], s["pos"], s["faces"], s["pp"], s["wall"], s["wall_id"], MU, TOL)
    stage_states.write(w, "confined", 50, 5e-4, s["pos"] * 1.01, s["faces"], t, MU)
    stage_states.write(w, "final", 100, 1e-3, s["pos"], s["faces"], t, MU)
    w.finish()
    added = []
    assert compare.compare(a, b, added=added) == []
    assert "particles/spheres/position: frames added at steps [50]" in added
    assert any(x.startswith("observables/contacts/confined/id: only in B") for x in added)
    assert compare.main([a, b]) == 0 and "equal apart from" in capsys.readouterr().out
    assert compare.main([a, b, "--strict"]) == 1
    assert compare.main([b, a]) == 1            # what A lacks is a difference the other way round


class _Scene:
    """What :func:`yade_scripts.stages.states.keep` reads of a scene: the step, time, spheres and walls."""

    def __init__(self, s, step):
        self.iter, self.time = step, step * 1e-8
        self.ids, self.radius, self.wall_id = s["ids"], s["radius"], s["wall_id"]


def test_a_kept_state_survives_the_checkpoint_json_and_is_written_in_step_order(tmp_path):
    s = cubic_scene(2)
    scene = _Scene(s, 70)
    walls = type("W", (), {"ids": s["wall_id"]})()
    obs = {"_pos": s["pos"], "_faces": s["faces"], "_pp": s["pp"], "_wall": s["wall"]}
    meta = {}
    stage_states.keep(meta, "peak", scene, obs, scene, walls, MU, {"q_over_p": 0.31})
    stage_states.keep(meta, "elastic_limit", _Scene(s, 40), obs, scene, walls, MU)
    meta = json.loads(json.dumps(meta))                 # what a checkpoint's O.tags hold, and a resume reads
    w = RunWriter(str(tmp_path / "t.h5"), kind="triaxial")
    w.write_particles(s["ids"], s["radius"])
    w.set_box()
    w.write_wall_ids(s["wall_id"])
    t = contacts.contact_table(s["ids"], s["radius"], s["pos"], s["faces"], s["pp"], s["wall"], s["wall_id"], MU, TOL)
    stage_states.write(w, "confined", 40, 0.0, s["pos"], s["faces"], t, MU)
    assert stage_states.write_kept(w, meta) == ["elastic_limit", "peak"] and meta[stage_states.KEPT] == {}
    w.finish()
    with Product(str(tmp_path / "t.h5")) as p:
        assert p.states() == ["confined", "elastic_limit", "peak"]
        assert p.series("position", "particles")[0].tolist() == [40, 70]     # the elastic limit shares a frame
        peak = p.state("peak")
        assert peak["attrs"]["q_over_p"] == 0.31
        for k, v in t.items():
            assert np.array_equal(peak["contacts"][k], v)


def test_a_resumed_writer_knows_the_particle_count(tmp_path):
    """A compressed product's first position frame comes at its end, after any resume."""
    s = cubic_scene(2)
    w = RunWriter(str(tmp_path / "r.h5"), kind="compress")
    w.write_particles(s["ids"], s["radius"])
    w.close()
    w = RunWriter(str(tmp_path / "r.h5"), kind="compress", resume=True)
    w.append("position", 5, 0.0, s["pos"], group="particles")
    w.finish()
