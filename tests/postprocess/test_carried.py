"""A committed table carried into its rebuild (postprocess/carried.py): a campaign run in parts on
machines that keep no runs gives the tables one run of the whole campaign would."""
import csv
import shutil

import numpy as np
import pytest

from postprocess import consolidation as K
from postprocess import elastic_level as EV
from postprocess import loci, loci_io
from postprocess.carried import carry
from postprocess.contract import tables as TBL
from postprocess.figures import fig_partition as FP
from tests.postprocess.fixtures import triax_path, write_triaxial

PRESSURES = (100e3, 400e3, 1600e3)


def _products(root, seeds):
    """Synthetic triaxial products on q ≈ 0.4 p (as tests/postprocess/test_loci.py's sweep)."""
    for P in PRESSURES:
        for s in seeds:
            qT = 0.15 * P
            write_triaxial(triax_path(root, "iso", P, seed=s), P=P, packing="iso", seed=s, qT_inf=qT,
                           qN_inf=0.4 * P / (1 - 0.8 / 3) - qT, x_n=0.002, noise=0.02, noise_seed=s, n=400)


def _table(stem, name):
    return loci_io.read_csv_table(f"{stem}_{name}.csv", TBL.LOCI_TABLES[name])


def test_a_campaign_built_in_two_parts_gives_the_tables_of_one_build(tmp_path):
    _products(tmp_path / "all", (1, 2, 3))
    _products(tmp_path / "part1", (1,))
    _products(tmp_path / "part2", (2, 3))
    whole, first, second = (str(tmp_path / "out" / n) for n in ("whole", "first", "second"))
    assert loci.main(["--runs", str(tmp_path / "all"), "--out", whole]) == 0
    assert loci.main(["--runs", str(tmp_path / "part1"), "--out", first]) == 0
    shutil.rmtree(tmp_path / "part1")               # the first machine is gone, its table is not
    assert loci.main(["--runs", str(tmp_path / "part2"), "--out", second, "--keep", first + "_runs.csv"]) == 0
    for name in ("points", "fits", "curvature"):
        a, b = _table(whole, name), _table(second, name)
        for c in TBL.LOCI_TABLES[name]:
            if c.dtype == "f":
                np.testing.assert_allclose(b[c.name], a[c.name], rtol=1e-12, atol=1e-12, err_msg=f"{name}.{c.name}")
            elif c.name != "path":
                assert list(b[c.name]) == list(a[c.name]), f"{name}.{c.name}"
    runs = _table(second, "runs")
    assert sorted(runs["seed"]) == [1, 1, 1, 2, 2, 2, 3, 3, 3] and set(runs["status"]) == {"ok"}


def test_a_run_at_hand_supersedes_its_committed_row_and_errors_are_not_carried(tmp_path):
    _products(tmp_path / "runs", (1, 2))
    t = loci.build(loci.find_triaxial(str(tmp_path / "runs")))
    rows = loci_io.rows(t["runs"])
    committed = [dict(r, q_Pa=-1.0) for r in rows]     # an older measurement of the same runs
    committed.append(dict(rows[0], status="error", P_Pa=np.nan, seed=7, path="gone.h5"))
    path = str(tmp_path / "committed_runs.csv")
    loci_io.write_csv_table(loci.table_columns(committed, TBL.LOCI_RUNS), TBL.LOCI_RUNS, path)
    at_hand = [r for r in rows if r["seed"] == 1]
    got = loci.carried_runs(path, at_hand)
    assert len(got) == len(rows)
    assert [r["q_Pa"] for r in got if r["seed"] == 1] == [r["q_Pa"] for r in at_hand]      # the runs at hand win
    assert {r["q_Pa"] for r in got if r["seed"] == 2} == {-1.0}                             # the others are carried
    assert all(r["status"] != "error" for r in got)


def test_keep_refuses_a_table_of_another_criterion_before_reading_any_run(tmp_path, capsys):
    _products(tmp_path / "runs", (1,))
    stem = str(tmp_path / "old")
    assert loci.main(["--runs", str(tmp_path / "runs"), "--out", stem, "--method", "pwlin"]) == 0
    shutil.rmtree(tmp_path / "runs")
    with pytest.raises(SystemExit):
        loci.main(["--runs", str(tmp_path / "nothing"), "--keep", stem + "_runs.csv"])
    err = capsys.readouterr().err
    assert "--keep" in err and "plateau:pwlin" in err and "plateau:mser" in err
    with pytest.raises(SystemExit):
        loci.main(["--keep", str(tmp_path / "no_such.csv")])
    assert "no such runs table" in capsys.readouterr().err


def _consolidation_row(seed, sliding, P=8e5):
    r = {k: 0.1 for k in K.STATE + K.STRENGTH}
    r.update(preparation="aniso-dense", model="hertz", N=2000, seed=seed, P_Pa=P, consolidation="ramp",
             ramp_steps=6021, ramp_steps_per_decade=10000, confine_steps=7000, path=f"s{seed}.h5",
             sliding_fraction=sliding)
    return r


def test_the_consolidation_table_reads_back_typed_and_carries_by_run(tmp_path):
    rows = [_consolidation_row(1, 0.01), _consolidation_row(2, 0.02), _consolidation_row(1, 0.03, P=5e6)]
    path = tmp_path / "consolidation.csv"
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=K.KEYS)
        w.writeheader()
        w.writerows(rows)
    back = K.read_csv(path)
    assert back == rows                                           # the types of row(), not strings
    got = carry([_consolidation_row(1, 0.5)], back, K.run_key)
    assert sorted((r["seed"], r["P_Pa"], r["sliding_fraction"]) for r in got) == \
        [(1, 8e5, 0.5), (1, 5e6, 0.03), (2, 8e5, 0.02)]


def test_the_elastic_levels_of_a_run_without_its_product_are_carried_level_by_level(tmp_path):
    def run(seed, q):
        r = loci._blank(TBL.LOCI_RUNS)
        r.update(packing="aniso", P_Pa=8e5, model="hertz", N=2000, inertial_number=1e-3, compaction_end="aniso-dense",
                 preparation="settle+compress", packing_id="", rotations="free", boundary="walls",
                 consolidation="ramp", seed=seed, path=f"s{seed}.h5", status="ok", q_elastic_Pa=q)
        return r
    committed = {3e-5: [run(1, 1.0), run(2, 2.0)], 1e-4: [run(1, 3.0), run(2, 4.0)]}
    path = str(tmp_path / "elastic_level_runs.csv")
    loci_io.write_csv_table(EV.runs_columns(committed), TBL.ELASTIC_LEVEL_RUNS, path)
    got = EV.carried_levels(path, {3e-5: [run(1, 10.0)], 1e-4: [run(1, 30.0)], 3e-4: []})
    q = {lv: sorted((r["seed"], r["q_elastic_Pa"]) for r in rows) for lv, rows in got.items()}
    assert q == {3e-5: [(1, 10.0), (2, 2.0)], 1e-4: [(1, 30.0), (2, 4.0)], 3e-4: []}


def test_partition_curves_carry_by_run():
    def curve(seed, v):
        e = np.linspace(0, 0.01, 5)
        return FP.Curve("aniso", 8e5, "hertz", 2000, "handover", seed, e, e + v, e, e, np.nan)
    got = carry([curve(1, 9.0)], [curve(1, 0.0), curve(2, 0.0)], FP.curve_key)
    assert [(c.seed, c.q_over_p[0]) for c in got] == [(1, 9.0), (2, 0.0)]
