"""postprocess.loci: locus table from synthetic products, fits, schema round trip."""
import os
import numpy as np
import pytest

from postprocess import loci

from postprocess import loci_io
from postprocess import locus_stats as LS
from postprocess.contract import tables as TBL
from postprocess.contract.h5md import SchemaError
from postprocess.yieldpoint import elastic as EL
from postprocess.yieldpoint.synthetic import elastic_limit_record
from tests.postprocess.fixtures import triax_path, write_triaxial

M_TRUE = 0.4  # q = M p on the synthetic locus


def _sweep(root, packing="iso", pressures=(100e3, 400e3, 1600e3), seeds=(1, 2), noise=0.02):
    """Products whose q at the q_T onset lies on q ≈ M p (q_T∞ + q_N(onset) chosen so)."""
    truths = []
    for P in pressures:
        for s in seeds:
            # q = q_N + q_T; with x_n ≪ onset the normal part is at its plateau as well
            qT = 0.15 * P
            qN = M_TRUE * P / (1 - 2 * M_TRUE / 3) - qT  # p = P + 2q/3 → q/p = M
            truths.append(write_triaxial(triax_path(root, packing, P, seed=s), P=P, packing=packing,
                                         seed=s, qT_inf=qT, qN_inf=qN, x_n=0.002, noise=noise,
                                         noise_seed=s, n=400))
    return truths


def test_build_points_fits_and_roundtrip(tmp_path):
    truths = _sweep(tmp_path / "runs")
    short = write_triaxial(triax_path(tmp_path / "runs", "iso", 800e3, seed=9), P=800e3,
                           packing="iso", seed=9, eps_max=0.008, n=200, noise=0.02)
    paths = loci.find_triaxial(str(tmp_path / "runs"))
    assert len(paths) == 7
    t = loci.build(paths)
    runs, pts, fits = t["runs"], t["points"], t["fits"]
    assert sorted(runs["status"]) == ["not_reached"] + ["ok"] * 6
    i = list(runs["path"]).index(short["path"])
    assert runs["reason"][i] and np.isfinite(runs["eps_q_yield"][i])  # partial estimate kept
    # three sweep points, two seeds each, error bars from the seed scatter
    assert list(pts["P_Pa"]) == [100e3, 400e3, 1600e3] and list(pts["n_seeds"]) == [2, 2, 2]
    assert list(pts["seeds"]) == ["1;2"] * 3
    np.testing.assert_allclose(pts["q_over_p"], M_TRUE, rtol=0.03)
    assert (pts["q_err_Pa"] > 0).all()
    origin = {k: fits[k][0] for k in fits}
    assert origin["fit"] == "origin" and origin["M"] == pytest.approx(M_TRUE, rel=0.03)
    assert np.sin(np.radians(origin["phi_deg"])) == pytest.approx(3 * origin["M"] / (3 + origin["M"]))
    icpt = {k: fits[k][1] for k in fits}
    assert icpt["fit"] == "intercept" and abs(icpt["c_Pa"]) < 0.03 * 1600e3
    np.testing.assert_allclose(pts["q_Pa"] - origin["M"] * pts["p_Pa"], pts["resid_origin_Pa"], atol=1e-6)
    # sliding and peak alternatives were evaluated (the fixture's q rises monotonically: no peak)
    assert np.isfinite(runs["eps_q_sliding"][runs["status"] == "ok"]).all()
    assert np.isnan(runs["eps_q_peak"]).all()

    # HDF5 and CSV round trips: same columns, units, values
    h5 = loci_io.write_hdf5(t, str(tmp_path / "out" / "loci.h5"), meta={"criterion": "plateau:mser"})
    back, attrs = loci_io.read_hdf5(h5)
    assert attrs["kind"] == "loci" and attrs["loci_version"] == TBL.LOCI_VERSION
    loci_io.write_csv(t, str(tmp_path / "out" / "loci"))
    back_csv = loci_io.read_csv(str(tmp_path / "out" / "loci"))
    for b in (back, back_csv):
        for tname, spec in TBL.LOCI_TABLES.items():
            assert set(b[tname]) == {c.name for c in spec}
            for c in spec:
                got, want = b[tname][c.name], t[tname][c.name]
                if c.dtype == "f":
                    np.testing.assert_array_equal(np.asarray(got, float), np.asarray(want, float))
                else:
                    assert list(got) == list(want), (tname, c.name)
    text = loci.format_table(t)
    assert "kPa" in text and "origin" in text


def test_schema_loci_section_is_consistent():
    for tname, spec in TBL.LOCI_TABLES.items():
        names = [c.name for c in spec]
        assert len(names) == len(set(names)), tname
        for c in spec:
            assert c.dtype in "fis"
            assert c.unit in ("1", "Pa")
            # SI inside files: a Pa column says so in its name, nothing in kPa
            assert (c.unit == "Pa") == c.name.endswith("_Pa") and "kPa" not in c.name


def test_read_refuses_a_wrong_unit(tmp_path):
    import h5py
    t = loci.build([write_triaxial(tmp_path / "triax_P800.h5", n=300)["path"]])
    h5 = loci_io.write_hdf5(t, str(tmp_path / "loci.h5"))
    with h5py.File(h5, "a") as f:
        f["/loci/points/q_Pa"].attrs["unit"] = "kPa"
    with pytest.raises(SchemaError, match="unit"):
        loci_io.read_hdf5(h5)


def test_fit_line_exact_and_weighted():
    p = np.array([1e5, 2e5, 4e5, 8e5])
    f = LS.fit_line(p, 0.5 * p + 1e4, intercept=True)
    assert f["M"] == pytest.approx(0.5) and f["c_Pa"] == pytest.approx(1e4)
    f0 = LS.fit_line(p, 0.5 * p, q_err=np.full(4, 1e3))
    assert f0["M"] == pytest.approx(0.5) and f0["chi2_red"] == pytest.approx(0, abs=1e-12)
    # an outlier with a huge error bar barely moves the weighted fit
    q = 0.5 * p
    q[0] += 5e4
    fw = LS.fit_line(p, q, q_err=np.array([1e6, 1e3, 1e3, 1e3]))
    assert fw["M"] == pytest.approx(0.5, rel=1e-3)


def test_main_writes_files(tmp_path, capsys):
    write_triaxial(triax_path(tmp_path / "runs", "aniso", 800e3), P=800e3, n=300)
    rc = loci.main(["--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "res" / "loci")])
    assert rc == 0
    assert (tmp_path / "res" / "loci.h5").exists() and (tmp_path / "res" / "loci_points.csv").exists()
    assert "1/1 runs reached" in capsys.readouterr().out
    assert loci.main(["--runs", str(tmp_path / "nothing")]) == 1


def test_compaction_ends_are_separate_points(tmp_path):
    """Runs that differ only in how their compression ended are two sweep points, not two
    seeds of one; a product without the key counts as the walls-at-rest end."""
    root = tmp_path / "runs"
    write_triaxial(triax_path(root, "aniso", 800e3, seed=1), P=800e3, qT_inf=0.15 * 800e3, n=400)
    servo = os.path.join(str(root), "aniso-N500-s1", "servo", "triax_P800.h5")
    write_triaxial(servo, P=800e3, qT_inf=0.10 * 800e3, n=400,
                   extra_parameters={"compaction_end": "servo"})
    t = loci.build(loci.find_triaxial(str(root)))
    pts = t["points"]
    assert sorted(pts["compaction_end"]) == ["servo", "walls"] and list(pts["n_seeds"]) == [1, 1]
    by_end = {e: q for e, q in zip(pts["compaction_end"], pts["q_Pa"])}
    assert by_end["walls"] - by_end["servo"] == pytest.approx(0.05 * 800e3, rel=0.1)
    assert sorted(t["fits"]["compaction_end"]) == ["servo", "servo", "walls", "walls"]


# -- preparation, packing identity, the peak of the control ticks ------------------------------
def _set_summary(path, **kw):
    import h5py
    with h5py.File(path, "a") as f:
        for k, v in kw.items():
            f["/summary"].attrs[k] = v


def test_preparation_and_user_packings_are_never_averaged(tmp_path):
    root = tmp_path / "runs"
    P = 400e3
    # two seeds of a generated packing: averaged, whatever their content hashes
    for s in (1, 2):
        write_triaxial(triax_path(root, "iso", P, seed=s), P=P, packing="iso", seed=s, n=300,
                       extra_parameters={"packing_hash": f"h{s}"})
    # the same generated packing tested as it is: its own point
    write_triaxial(os.path.join(root, "iso-N500-s1", "hertz-none", "triax_P400.h5"), P=P, packing="iso",
                   seed=1, n=300, extra_parameters={"preparation": "none"})
    # two different user packings of the same N, both as they are: one point each
    for h in ("aaaa", "bbbb"):
        write_triaxial(os.path.join(root, f"user-pk-{h}", "linear-none", "triax_P400.h5"), P=P,
                       packing="user", seed=0, n=300,
                       extra_parameters={"preparation": "none", "packing_hash": h})
    # and one of them again with the rotations blocked (a verification aid): apart again
    write_triaxial(os.path.join(root, "user-pk-aaaa", "linear-none-rotations-blocked", "triax_P400.h5"), P=P,
                   packing="user", seed=0, n=300,
                   extra_parameters={"preparation": "none", "packing_hash": "aaaa", "rotations": "blocked"})
    t = loci.build(loci.find_triaxial(str(root)))
    pts = t["points"]
    got = sorted(zip(pts["packing"], pts["preparation"], pts["packing_id"], pts["rotations"], pts["n_seeds"]))
    assert got == [("iso", "none", "", "free", 1), ("iso", "settle+compress", "", "free", 2),
                   ("user", "none", "aaaa", "blocked", 1), ("user", "none", "aaaa", "free", 1),
                   ("user", "none", "bbbb", "free", 1)]
    fits = t["fits"]
    assert len(set(zip(fits["packing"], fits["preparation"], fits["packing_id"], fits["rotations"]))) == 5


def test_walled_and_periodic_runs_are_never_averaged(tmp_path):
    """Two seeds per boundary at one sweep point: two points of two seeds each, never one of
    four; a product without a ``boundary`` parameter (made before the cell) counts as walled."""
    root = tmp_path / "runs"
    P = 800e3
    for s in (1, 2):
        write_triaxial(triax_path(root, "iso", P, seed=s), P=P, packing="iso", seed=s, n=300)
        write_triaxial(os.path.join(root, f"iso-N300-s{s}-periodic", "hertz", "triax_P800.h5"), P=P, packing="iso",
                       seed=s, n=300, extra_parameters={"boundary": "periodic"})
    t = loci.build(loci.find_triaxial(str(root)))
    pts = t["points"]
    assert sorted(zip(pts["boundary"], pts["n_seeds"])) == [("periodic", 2), ("walls", 2)]
    assert sorted(t["fits"]["boundary"]) == ["periodic", "periodic", "walls", "walls"]


def test_peak_from_the_ticks_when_the_product_has_it(tmp_path):
    root = tmp_path / "runs"
    a = write_triaxial(triax_path(root, "iso", 800e3, seed=1), P=800e3, packing="iso", seed=1,
                       n=300, overshoot=0.5, x_n=5e-4)["path"]
    b = write_triaxial(triax_path(root, "iso", 800e3, seed=2), P=800e3, packing="iso", seed=2,
                       n=300, overshoot=0.5, x_n=5e-4)["path"]
    # a: the stage's tick peak (a value no record holds); b: an older product without it
    _set_summary(a, peak_q_over_p=0.6, peak_stress_ratio=3.0, eps_q_peak=5e-4, peak_p=800e3, peak_q=480e3)
    t = loci.build([a, b])
    r = t["runs"]
    ia, ib = list(r["path"]).index(a), list(r["path"]).index(b)
    assert r["peak_source"][ia] == "ticks" and r["peak_q_over_p"][ia] == 0.6
    assert r["peak_stress_ratio"][ia] == 3.0 and r["eps_q_peak"][ia] == 5e-4
    assert r["peak_source"][ib] == "records"
    qp = r["q_peak_Pa"][ib] / r["p_peak_Pa"][ib]
    assert r["peak_q_over_p"][ib] == pytest.approx(qp)
    # axisymmetric identity: σ'_zz/σ'_lat = (p + 4q/3)/(p − 2q/3)
    assert r["peak_stress_ratio"][ib] == pytest.approx((1 + 4 * qp / 3) / (1 - 2 * qp / 3))
    pts = t["points"]
    assert pts["n_seeds"][0] == 2
    assert pts["peak_q_over_p"][0] == pytest.approx((0.6 + qp) / 2)
    assert pts["peak_q_over_p_err"][0] == pytest.approx(abs(0.6 - qp) / 2)


def test_a_copy_under_another_name_is_one_run_not_two_seeds(tmp_path):
    """A product copied as triax_P800.0_I1e-3.h5 made the point "n 3" from two seeds, seed 1 listed
    twice; a run is its content (parameters, seed, input), so the copy is counted once, warned about."""
    import shutil
    root = tmp_path / "runs"
    for s in (1, 2):
        write_triaxial(triax_path(root, "iso", 800e3, seed=s), P=800e3, packing="iso", seed=s, qT_inf=0.15 * 800e3,
                       qN_inf=0.3 * 800e3, x_n=0.002, noise=0.02, noise_seed=s, n=400)
    one = triax_path(root, "iso", 800e3, seed=1)
    copy = os.path.join(os.path.dirname(one), "triax_P800.0_I1e-3.h5")
    shutil.copy(one, copy)
    said = []
    t = loci.build(loci.find_triaxial(str(root)), log=said.append)
    pts, runs = t["points"], t["runs"]
    assert list(pts["n_seeds"]) == [2] and list(pts["seeds"]) == ["1;2"]
    assert sorted(runs["status"]) == ["duplicate", "ok", "ok"]
    dup = list(runs["status"]).index("duplicate")
    assert "same parameters, seed and input" in runs["reason"][dup] and "counted once" in runs["reason"][dup]
    assert any("WARNING" in m and "counted once" in m for m in said)


# -- runs made outside the tested ranges ---------------------------------------------------------
UNTESTED = ("N=300 is outside the tested 2000-8000: the anisotropic preparation keeps its fabric from N = 2000 "
            "(ε = 0.036 ± 0.003; at N = 300 it compresses to ε = −0.037, the opposite sign)")


def test_a_run_outside_the_tested_range_is_left_out_of_the_fits_and_said_once(tmp_path, capsys):
    """A run whose product says outside_tested_range is a run, not yet physics: it is no point of the
    locus (one line says so) unless --include-untested puts it back."""
    root = tmp_path / "runs"
    _sweep(root)
    odd = write_triaxial(triax_path(root, "iso", 400e3, seed=3), P=400e3, packing="iso", seed=3,
                         qT_inf=0.4 * 400e3, n=400)["path"]       # a q far off the locus
    _set_summary(odd, outside_tested_range=UNTESTED)
    said = []
    t = loci.build(loci.find_triaxial(str(root)), log=said.append)
    runs, pts = t["runs"], t["points"]
    i = list(runs["path"]).index(odd)
    assert runs["status"][i] == "untested" and runs["reason"][i] == f"outside the tested range: {UNTESTED}"
    assert list(pts["n_seeds"]) == [2, 2, 2] and "3" not in ";".join(pts["seeds"])
    assert t["fits"]["M"][0] == pytest.approx(M_TRUE, rel=0.03)
    left = [m for m in said if odd in m]
    assert len(left) == 1 and "left out of the fits" in left[0] and "N=300" in left[0]
    assert "--include-untested" in left[0]
    # put back: the 400 kPa point has three seeds
    back = loci.build(loci.find_triaxial(str(root)), include_untested=True)
    assert "untested" not in list(back["runs"]["status"]) and sorted(back["points"]["n_seeds"]) == [2, 2, 3]
    # the command line: one line on stderr, the flag puts it back
    out = str(tmp_path / "res" / "loci")
    assert loci.main(["--runs", str(root), "--out", out]) == 0
    err = capsys.readouterr().err
    assert err.count("left out of the fits") == 1
    assert loci.main(["--runs", str(root), "--out", out, "--include-untested"]) == 0
    assert "left out" not in capsys.readouterr().err
    assert "untested" not in list(loci_io.read_csv(out)["runs"]["status"])


def test_the_elastic_limit_is_measured_again_on_the_fine_records(tmp_path):
    """A product whose stage wrote another elastic limit (an earlier measure) is read with
    today's: the runs table holds the measure on its fine records, net of the confined creep
    its hold measured (share × level / t_ref), not the stored value."""
    rec = elastic_limit_record(seed=2, noise_q=1e-3, noise_p=3e-4, noise_w=3e-7, phi=0.3, G0_over_p=300.0,
                               q_over_p_yield=0.05)
    stored = {"elastic_limit_q_over_p": 0.5, "elastic_limit_q_over_p_stderr": 0.01, "elastic_limit_p": 8e5,
              "elastic_limit_eps_q": 1e-3, "elastic_limit_method": "dissipation:0.0001",
              "confine_creep_share": 0.004, "confine_creep_t_ref": 2e-3}
    path = triax_path(tmp_path, "iso", 800e3)
    write_triaxial(path, P=800e3, packing="iso", fine=rec, summary=stored)
    row = loci.run_row(loci.load_triaxial(path))
    w_c = 0.004 * 1e-4 / 2e-3
    want = EL.product_limit(rec.eps_q, rec.q, rec.p, rec.eps_q, rec.dissipation, np.full(rec.eps_q.size, rec.volume),
                            creep_rate=w_c)
    assert row["q_elastic_Pa"] / row["p_elastic_Pa"] == pytest.approx(want.value, rel=1e-6)
    assert row["q_elastic_err_Pa"] / row["p_elastic_Pa"] == pytest.approx(want.stderr, rel=1e-6)
    no_creep = EL.product_limit(rec.eps_q, rec.q, rec.p, rec.eps_q, rec.dissipation, np.full(rec.eps_q.size, rec.volume))
    assert want.value != pytest.approx(no_creep.value, rel=1e-4)     # the creep rate was used
    assert abs(want.value - 0.5) > 0.3                                # not the stored value


def test_each_point_names_its_prepared_states_density(tmp_path):
    """φ_bulk of the state a test started from comes from the compressed product beside its input
    checkpoint (as ``input_file`` names it); points and curvature rows average it over seeds; a
    test whose compressed product is not there says NaN, not another state's value."""
    from postprocess.contract.writer import RunWriter
    root = tmp_path / "runs"
    phis = {1: 0.636, 2: 0.638}
    for seed, phi in phis.items():
        for P in (100e3, 400e3, 1600e3):
            path = triax_path(root, "aniso", P, seed=seed)
            write_triaxial(path, P=P, packing="aniso", seed=seed, qT_inf=0.15 * P, qN_inf=0.2 * P, n=400,
                           noise_seed=seed, extra_parameters={"input_file": "compressed-aniso-dense.yade.gz",
                                                              "compaction_end": "aniso-dense"})
        w = RunWriter(os.path.join(os.path.dirname(path), "compressed-aniso-dense.h5"), kind="compress",
                      parameters={"n_particles": 2})
        w.write_particles(np.arange(2), np.full(2, 1e-4))
        w.set_box()
        w.summary(phi_bulk_final=phi)
        w.finish()
    lone = triax_path(tmp_path / "lone", "aniso", 800e3, seed=1)
    write_triaxial(lone, P=800e3, packing="aniso", qT_inf=0.1 * 800e3, n=400,
                   extra_parameters={"input_file": "compressed-aniso-dense.yade.gz"})
    assert np.isnan(loci.run_row(loci.load_triaxial(lone))["phi_bulk_state"])
    t = loci.build(loci.find_triaxial(str(root)))
    assert sorted(set(np.round(t["runs"]["phi_bulk_state"], 6))) == [0.636, 0.638]
    pts = t["points"]
    np.testing.assert_allclose(pts["phi_bulk_state"], 0.637)
    np.testing.assert_allclose(pts["phi_bulk_state_err"], 0.001)      # SD/sqrt(2) of 0.636, 0.638
    assert list(pts["compaction_end"]) == ["aniso-dense"] * 3
    np.testing.assert_allclose(t["curvature"]["phi_bulk_state"], 0.637)


def test_a_table_of_the_previous_version_reads_its_new_columns_as_unknown(tmp_path):
    """The committed tables of version 7 have no phi_bulk_state (their runs are gone): NaN; a
    table missing any other column is still refused, naming the file."""
    import csv
    committed = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "figures", "loci_points.csv")
    pts = loci_io.read_csv_table(committed, TBL.LOCI_POINTS)
    assert len(pts["packing"]) and np.isnan(pts["phi_bulk_state"]).all() and np.isfinite(pts["q_Pa"]).all()
    with open(committed, newline="") as fh:
        rows = list(csv.reader(fh))
    cut = tmp_path / "cut.csv"
    with open(cut, "w", newline="") as fh:
        csv.writer(fh).writerows([r[:-1] for r in rows])       # fabric_eps0_err dropped
    with pytest.raises(ValueError, match="cut.csv: columns"):
        loci_io.read_csv_table(str(cut), TBL.LOCI_POINTS)


def test_a_ramped_and_a_stepped_confinement_are_two_points_not_a_duplicate(tmp_path):
    """The same state, P and seed confined by a ramp and by a step (docs/consolidation.md's
    comparison) are two sweep points; a product that records no consolidation was stepped."""
    root = tmp_path / "runs"
    ramp = triax_path(root, "aniso", 800e3, seed=1)
    write_triaxial(ramp, P=800e3, qT_inf=0.15 * 800e3, n=400, extra_parameters={"consolidation": "ramp"})
    write_triaxial(ramp.replace(".h5", "_step.h5"), P=800e3, qT_inf=0.10 * 800e3, n=400)
    t = loci.build(loci.find_triaxial(str(root)))
    assert sorted(t["runs"]["status"]) == ["ok", "ok"]
    pts = t["points"]
    assert sorted(pts["consolidation"]) == ["ramp", "step"] and list(pts["n_seeds"]) == [1, 1]
    by = {c: q for c, q in zip(pts["consolidation"], pts["q_Pa"])}
    assert by["ramp"] - by["step"] == pytest.approx(0.05 * 800e3, rel=0.1)
    committed = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "figures", "loci_fits.csv")
    assert set(loci_io.read_csv_table(committed, TBL.LOCI_FITS)["consolidation"]) == {"step"}
