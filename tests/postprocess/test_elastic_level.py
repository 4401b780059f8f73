"""The elastic-limit loci at other irreversibility levels (postprocess.elastic_level)."""
import numpy as np
import pytest

from postprocess import elastic_level as EV
from postprocess import loci
from postprocess.yieldpoint.synthetic import elastic_limit_record
from tests.postprocess.fixtures import triax_path, write_triaxial

PRESSURES = (200e3, 800e3, 3200e3)


def _runs(tmp_path):
    """LOCI_RUNS rows of one seed of aniso-dense and iso-dense at three pressures, each with fine
    records whose planted limit is 0.08 (aniso-dense) or 0.05 (iso-dense) at every pressure."""
    rows = []
    for packing, end, qy in (("aniso", "aniso-dense", 0.08), ("iso", "handover", 0.05)):
        for seed in (1,):
            for P in PRESSURES:
                rec = elastic_limit_record(q_over_p_yield=qy, p0=P, seed=seed + int(P / 1e5))
                path = triax_path(tmp_path, packing, P, seed=seed).replace(".h5", f"_{end}.h5")
                write_triaxial(path, P=P, packing=packing, seed=seed, fine=rec, model="hertz",
                               extra_parameters={"compaction_end": end})
                rows.append(loci.run_row(loci.load_triaxial(path)))
    return rows


def test_the_default_level_is_the_runs_table_and_a_higher_level_a_later_limit(tmp_path):
    rows = _runs(tmp_path)
    rows[0]["status"] = "not_reached"      # its q_T plateau: its elastic limit is a point all the same
    by = EV.level_rows(rows, (3e-5, 1e-4, 3e-4), log=lambda m: None)
    assert [len(v) for v in by.values()] == [len(rows)] * 3
    for r, again in zip(rows, by[1e-4]):          # the default level: the runs table's own limit
        assert again["q_elastic_Pa"] == pytest.approx(r["q_elastic_Pa"], rel=1e-9)
        assert again["q_elastic_err_Pa"] == pytest.approx(r["q_elastic_err_Pa"], rel=1e-9)
    ratio = {L: np.array([r["q_elastic_Pa"] / r["p_elastic_Pa"] for r in v]) for L, v in by.items()}
    assert np.all(ratio[3e-5] < ratio[1e-4]) and np.all(ratio[1e-4] < ratio[3e-4])
    from postprocess import loci_measures as LM
    want = {c["compaction_end"]: c["b"] for c in LM.measure_loci(rows, "elastic")[2]}
    got = {c["compaction_end"]: c["b"] for c in LM.measure_loci(by[1e-4], "elastic")[2]}
    assert got == pytest.approx(want, rel=1e-12)        # make loci's own loci at the default level
    t = EV.table(by)
    states = {(r["level"], r["name"]) for r in t if r["row"] == "state"}
    assert states == {(L, s) for L in (3e-5, 1e-4, 3e-4) for s in ("aniso-dense", "iso-dense")}
    claims = [r for r in t if r["row"] == "claim"]
    assert len(claims) == 3 and all(r["name"] == "aniso-dense − iso-dense" for r in claims)


def test_a_level_outside_its_range_is_refused_by_name(tmp_path, capsys):
    with pytest.raises(SystemExit):
        EV.main([str(tmp_path / "none.csv"), "--levels", "0"])
    assert "--levels 0: allowed 0 < W* < 0.1" in capsys.readouterr().err


def test_the_fabric_series_slope_is_measured_at_every_level(tmp_path):
    """Two states of the fabric series, three seeds each, whose planted onsets of irreversibility
    q_y grow as p^(0.9 + 3 ε) (ε −0.03 and +0.03): every level has a db/dε row, the default
    level's is the runs table's own trend, and it is positive beyond its interval (the crossing
    of W* lies above q_y by a hardening that p does not scale, so it is not the planted 3)."""
    rows = []
    for end, eps in (("series-r-1", -0.03), ("aniso-dense", 0.03)):
        for seed in (1, 2, 3):
            for P in PRESSURES:
                qy = 0.08 * (P / PRESSURES[0]) ** (3 * eps - 0.1)
                rec = elastic_limit_record(q_over_p_yield=qy, p0=P, seed=seed + int(P / 1e5) + (eps > 0) * 50)
                path = triax_path(tmp_path, "aniso", P, seed=seed).replace(".h5", f"_{end}.h5")
                write_triaxial(path, P=P, packing="aniso", seed=seed, fine=rec, model="hertz", fabric_eps0=eps,
                               extra_parameters={"compaction_end": end})
                rows.append(loci.run_row(loci.load_triaxial(path)))
    by = EV.level_rows(rows, (3e-5, 1e-4, 3e-4), log=lambda m: None)
    fabric = {r["level"]: r for r in EV.table(by) if r["row"] == "fabric-series"}
    assert sorted(fabric) == [3e-5, 1e-4, 3e-4]
    from postprocess import loci_measures as LM
    own = next(t for t in LM.fabric_series_trend(rows) if t["measure"] == "elastic")
    assert fabric[1e-4]["b"] == pytest.approx(own["slope"], rel=1e-9) and fabric[1e-4]["n_points"] == 6
    assert fabric[1e-4]["b_lo"] > 0, fabric[1e-4]
