"""The elastic limit's error table (postprocess.elastic_error) on planted runs: seed statistics,
the runs' own relative errors and the paired change between two rates, by hand."""
import csv

import numpy as np
import pytest

from postprocess import elastic_error as EE
from postprocess import loci_io
from postprocess.contract import tables as TBL


def _runs(rows):
    """A loci runs table (every LOCI_RUNS column; NaN, 0 or '' where a row does not say)."""
    fill = {"f": float("nan"), "i": 0, "s": ""}
    return {c.name: np.array([r.get(c.name, fill[c.dtype]) for r in rows], dtype=object if c.dtype == "s" else None)
            for c in TBL.LOCI_RUNS}


def _row(packing, P, I, seed, qp, rel_se, p=None):
    p = P if p is None else p
    return {"packing": packing, "N": 2000, "model": "hertz", "compaction_end": "handover", "P_Pa": P, "inertial_number": I, "seed": seed, "p_elastic_Pa": p,
            "q_elastic_Pa": qp * p, "q_elastic_err_Pa": rel_se * qp * p, "eps_q_elastic": 1e-3}


#: q/p at I = 1e-3 for seeds 1-3, and at 5e-4 (2 % lower for seed 1, 4 % for 2, 0 for 3)
FAST = {1: 0.100, 2: 0.110, 3: 0.120}
SLOW = {1: 0.098, 2: 0.1056, 3: 0.120}


def test_seed_statistics_relative_errors_and_the_paired_rate_change():
    rows = [_row("aniso", 8e5, 1e-3, s, v, 0.01 * s) for s, v in FAST.items()]
    rows += [_row("aniso", 8e5, 5e-4, s, v, 0.02, p=7.9e5) for s, v in SLOW.items()]
    rows += [_row("aniso", 8e5, 1e-3, 4, float("nan"), 0.0)]            # a run without an elastic limit
    t = EE.table(_runs(rows))
    assert list(t["inertial_number"]) == [1e-3, 5e-4]                     # the larger I first
    fast, slow = 0, 1
    assert t["n_seeds"][fast] == 3 and t["seeds"][fast] == "1 2 3"
    assert t["q_over_p"][fast] == pytest.approx(0.11)
    assert t["q_over_p_sd"][fast] == pytest.approx(0.01)
    assert t["q_over_p_se"][fast] == pytest.approx(0.01 / np.sqrt(3))
    assert t["rel_se_run_median"][fast] == pytest.approx(0.02) and t["rel_se_run_max"][fast] == pytest.approx(0.03)
    assert np.isnan(t["rate_change"][fast])
    d = np.array([-0.02, -0.04, 0.0])
    assert t["rate_change"][slow] == pytest.approx(d.mean())
    assert t["rate_change_se"][slow] == pytest.approx(d.std(ddof=1) / np.sqrt(3))


def test_main_writes_the_table_and_refuses_a_table_without_elastic_limits(tmp_path, capsys):
    runs = tmp_path / "loci_runs.csv"
    rows = [_row(k, P, 1e-3, s, 0.1 + 0.01 * s, 0.01) for k in ("aniso", "iso") for P in (8e5, 5e6) for s in (1, 2)]
    loci_io.write_csv_table(_runs(rows), TBL.LOCI_RUNS, str(runs))
    out = tmp_path / "elastic_error.csv"
    assert EE.main([str(runs), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "aniso     2000 hertz  handover        800    0.001  2     0.1150" in printed
    with open(out) as fh:
        got = list(csv.DictReader(fh))
    assert [r["packing"] for r in got] == ["aniso", "aniso", "iso", "iso"] and got[0]["n_seeds"] == "2"
    loci_io.write_csv_table(_runs([_row("iso", 8e5, 1e-3, 1, float("nan"), 0.0)]), TBL.LOCI_RUNS, str(runs))
    assert EE.main([str(runs)]) == 1
    assert "no run of" in capsys.readouterr().err
    assert EE.main([str(tmp_path / "missing.csv")]) == 2
