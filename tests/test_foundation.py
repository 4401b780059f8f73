"""The HDF5 contract, the units table and the sign conventions."""
import os
import subprocess
import sys

import numpy as np
import pytest

h5py = pytest.importorskip("h5py")

from postprocess.contract import conventions  # noqa: E402
from postprocess.contract import schema
from postprocess.contract import units
from postprocess.contract.h5md import Product, SchemaError, validate  # noqa: E402
from postprocess.contract.writer import RunWriter  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _write(path, n=4, records=3):
    w = RunWriter(path, kind="triaxial", parameters={"P": 8e5, "N": n, "model": "hertz",
                                                      "seed": 3, "nested": {"a": 1}})
    w.write_particles(np.arange(n), np.full(n, 1.5e-4))
    w.set_box(periodic=(True, True, False))
    for k in range(records):
        sig = -8e5 * np.eye(3) - k * 1e4 * np.diag([0, 0, 1.0])
        w.append_many(k * 10, k * 1e-6, {"stress": sig, "mean_pressure": -np.trace(sig) / 3,
                                         "strain": [0.0, 0.0, -1e-3 * k]})
        w.append("position", k * 10, k * 1e-6, np.random.default_rng(k).random((n, 3)), group="particles")
        w.append("edges", k * 10, k * 1e-6, [[0, 1e-3], [0, 1e-3], [0, 1e-3]], group="box")
        w.flush()
    w.summary(q_over_p=0.3)
    return w


def test_round_trip(tmp_path):
    path = tmp_path / "run.h5"
    w = _write(str(path))
    assert not path.exists() and os.path.exists(str(path) + ".part")  # whole only when finished
    w.finish()
    assert path.exists() and not os.path.exists(str(path) + ".part")
    with Product(path) as run:
        prm = run.parameters
        assert prm["kind"] == "triaxial" and prm["P"] == 8e5 and prm["schema_version"] == schema.SCHEMA_VERSION
        assert prm["nested"] == '{"a": 1}'
        step, time, sig = run.series("stress")
        assert step.tolist() == [0, 10, 20] and sig.shape == (3, 3, 3)
        np.testing.assert_allclose(time, [0, 1e-6, 2e-6])
        np.testing.assert_allclose(sig[2, 2, 2], -8e5 - 2e4)
        ids, radius = run.particles()
        assert ids.tolist() == [0, 1, 2, 3] and np.all(radius == 1.5e-4)
        pos, edges, periodic = run.last_positions()
        assert pos.shape == (4, 3) and edges.shape == (3, 2) and periodic.tolist() == [True, True, False]
        assert run.summary["q_over_p"] == 0.3


def test_part_file_readable_after_crash(tmp_path):
    """A writer killed mid-run (no close, no atexit) leaves a .part readable up to its last flush."""
    path = str(tmp_path / "run.h5")
    code = (f"import sys, os; sys.path.insert(0, {ROOT!r}); sys.path.insert(0, {os.path.dirname(__file__)!r})\n"
            "from test_foundation import _write\n"
            f"w = _write({path!r}, records=4)\n"
            "w.append('mean_pressure', 99, 1.0, 1.0)  # not flushed: may be lost, must not corrupt\n"
            "os._exit(9)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 9, out.stderr
    assert not os.path.exists(path)
    with Product(path + ".part") as run:
        step = run.series("stress")[0]
        assert step.tolist() == [0, 10, 20, 30]
        assert run.series("mean_pressure")[0][:4].tolist() == [0, 10, 20, 30]


def test_resume_truncates_to_checkpoint(tmp_path):
    path = str(tmp_path / "run.h5")
    _write(path, records=5).close()
    w = RunWriter(path, kind="triaxial", resume=True)
    w.truncate(20)
    assert w.last_step() == 20
    w.append("mean_pressure", 30, 3e-6, 8e5)
    w.finish()
    with Product(path) as run:
        assert run.series("mean_pressure")[0].tolist() == [0, 10, 20, 30]
        assert run.series("stress")[0].tolist() == [0, 10, 20]


def test_reader_refuses_missing_unit(tmp_path):
    path = str(tmp_path / "run.h5")
    _write(path).finish()
    with h5py.File(path, "a") as f:
        del f["/observables/stress/value"].attrs["unit"]
    with pytest.raises(SchemaError, match=r"observables/stress/value has no 'unit' attribute.*'Pa'"):
        Product(path)


def test_reader_refuses_wrong_unit(tmp_path):
    path = str(tmp_path / "run.h5")
    _write(path).finish()
    with h5py.File(path, "a") as f:
        f["/observables/stress/value"].attrs["unit"] = "kPa"
    with pytest.raises(SchemaError, match=r"unit 'kPa', schema says 'Pa'"):
        Product(path)


def test_reader_refuses_wrong_schema_version(tmp_path):
    path = str(tmp_path / "run.h5")
    _write(path).finish()
    with h5py.File(path, "a") as f:
        f["/parameters"].attrs["schema_version"] = schema.SCHEMA_VERSION + 1
    with pytest.raises(SchemaError, match=r"schema_version .* is not the supported version"):
        Product(path)


def test_reader_refuses_foreign_file(tmp_path):
    path = str(tmp_path / "foreign.h5")
    with h5py.File(path, "w") as f:
        f["x"] = 1
    with pytest.raises(SchemaError, match="not a product"):
        Product(path)
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    with pytest.raises(SchemaError, match="not a readable HDF5"):
        Product(str(tmp_path / "junk.h5"))


def test_writer_refuses_unknown_series_and_bad_shape(tmp_path):
    w = RunWriter(str(tmp_path / "r.h5"), kind="settle")
    with pytest.raises(KeyError, match="not a observables series"):
        w.append("stres", 0, 0.0, np.eye(3))
    with pytest.raises(ValueError, match="record shape"):
        w.append("stress", 0, 0.0, np.eye(2))
    with pytest.raises(ValueError, match="kind="):
        RunWriter(str(tmp_path / "s.h5"), kind="shear")
    w.close()


def test_every_schema_unit_is_in_the_units_table():
    for table in (schema.OBSERVABLES, schema.PARTICLE_SERIES):
        for spec in table.values():
            assert spec.unit in units.TO_SI, spec


def test_units_convert_at_the_edge():
    assert units.kPa(8e5) == pytest.approx(800.0)
    assert units.from_kPa(800) == pytest.approx(8e5)
    assert units.convert(17, "GPa", "Pa") == pytest.approx(1.7e10)
    with pytest.raises(ValueError, match="different dimensions"):
        units.convert(1, "Pa", "m")
    with pytest.raises(ValueError, match="unknown unit"):
        units.convert(1, "psi", "Pa")


def test_sign_conversion_triaxial_compression():
    """Tension-positive YADE stress of a triaxial compression along z: σ_zz most negative."""
    lateral, axial = 800e3, 1400e3  # compressive magnitudes
    sig_t = -np.diag([lateral, lateral, axial])
    assert conventions.mean_pressure(sig_t) == pytest.approx((2 * lateral + axial) / 3)
    q = conventions.deviator_q(sig_t)
    assert q == pytest.approx((axial - lateral) / 2) and q > 0  # paper's q, half the soil deviator
    assert conventions.deviator_q_soil(sig_t) == pytest.approx(axial - lateral)
    assert conventions.stress_ratio(sig_t) == pytest.approx(q / ((2 * lateral + axial) / 3))
    np.testing.assert_allclose(conventions.compression_positive(sig_t), np.diag([lateral, lateral, axial]))
    # a stack of tensors and a vector of principal values give the same answers
    stack = np.stack([sig_t, 2 * sig_t])
    np.testing.assert_allclose(conventions.deviator_q(stack), [q, 2 * q])
    assert conventions.mean_pressure(np.diag(sig_t)) == pytest.approx(conventions.mean_pressure(sig_t))


def test_deviatoric_strain_sign():
    # z shortens by 1 %, volume kept: ε_q = 2/3 (ε_x − ε_z) > 0
    e = np.array([0.005, 0.005, -0.01])
    assert conventions.deviatoric_strain(e) == pytest.approx(0.01)
    assert conventions.volumetric_strain(e) == pytest.approx(0.0)


def test_three_records_of_strain_are_three_strains_not_a_tensor():
    """A product's strain series is principal strains, shape (n, 3): at n = 3 it is still three
    records (it was read as one tensor's diagonal, which stopped a running shear at its third
    fine record)."""
    e = np.array([[0.0, 0.0, 0.0], [0.005, 0.005, -0.01], [0.01, 0.0, 0.0]])
    np.testing.assert_allclose(conventions.deviatoric_strain(e), [0.0, 0.01, 1 / 300], rtol=1e-12)
    np.testing.assert_allclose(conventions.volumetric_strain(e), [0.0, 0.0, -0.01], rtol=1e-12)
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        conventions.deviatoric_strain(np.zeros((2, 2)))


def test_emt_imports_without_yade_h5py_matplotlib():
    """emt must work with numpy and scipy alone."""
    blocker = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('yade', 'h5py', 'matplotlib', 'postprocess', 'yade_scripts'):\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        f"sys.path = [p for p in sys.path if 'yade' not in p]; sys.path.insert(0, {ROOT!r})\n"
        "import emt, emt.cli\n"
        "assert emt.cli.main(['omega', '--eps', '0.2', '--json']) in (0, None)\n"
        "print('ok', sorted(m for m in sys.modules if m.split('.')[0] in ('yade','h5py','matplotlib')))\n"
    )
    out = subprocess.run([sys.executable, "-c", blocker], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok []"), out.stdout


def test_yade_double_is_imported_even_when_its_folder_is_on_sys_path(tmp_path):
    """With yade-double's folder already on sys.path, import_yade loads it, not the next flavour."""
    import subprocess
    import sys
    from yade_scripts.core import yadeenv
    first = next((d for d in yadeenv.YADE_PY_DIRS if os.path.isdir(os.path.join(d, "yade"))), None)
    if first is None:
        pytest.skip("no YADE installed")
    code = (f"import sys; sys.path.append({first!r})\n"
            "from yade_scripts.core.yadeenv import import_yade\n"
            "y = import_yade(); print(y.__file__)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert r.returncode == 0 and r.stdout.strip().splitlines()[-1].startswith(first), r.stdout + r.stderr
