"""Does a rebuilt runs table repeat the committed one (postprocess/reproduce.py): run by run,
by key, every column but the path; a run that moved or was not rebuilt fails the check."""
import shutil

import numpy as np
import pytest

from postprocess import loci, loci_io, reproduce
from postprocess.contract import tables as TBL
from tests.postprocess.fixtures import triax_path, write_triaxial


def _committed(tmp_path):
    """A runs table of six synthetic runs (two pressures x three seeds), built from products."""
    for P in (100e3, 400e3):
        for s in (1, 2, 3):
            write_triaxial(triax_path(tmp_path / "runs", "iso", P, seed=s), P=P, packing="iso", seed=s,
                           qT_inf=0.15 * P, qN_inf=0.2 * P, x_n=0.002, noise=0.02, noise_seed=s, n=300)
    return loci_io.rows(loci.build(loci.find_triaxial(str(tmp_path / "runs")))["runs"])


def _write(rows, path):
    loci_io.write_csv_table(loci.table_columns(rows, TBL.LOCI_RUNS), TBL.LOCI_RUNS, str(path))
    return str(path)


def test_the_same_runs_elsewhere_repeat(tmp_path, capsys):
    rows = _committed(tmp_path)
    a = _write(rows, tmp_path / "a.csv")
    b = _write([dict(r, path="/elsewhere/" + r["path"]) for r in reversed(rows)], tmp_path / "b.csv")
    assert any(np.isnan(v) for r in rows for v in r.values() if isinstance(v, float))   # NaN equals NaN
    assert reproduce.main([a, b]) == 0
    assert "6 of 6 committed runs repeat" in capsys.readouterr().out


def test_a_moved_lost_or_new_run_is_named(tmp_path, capsys):
    rows = _committed(tmp_path)
    moved = dict(rows[1], q_Pa=rows[1]["q_Pa"] * (1 + 1e-6))
    extra = dict(rows[0], seed=9)
    res = reproduce.compare(rows, [rows[0], moved] + rows[3:] + [extra])
    key = loci.run_key
    assert res["moved"] == {key(rows[1]): {"q_Pa": (rows[1]["q_Pa"], moved["q_Pa"])}}
    assert res["lost"] == [key(rows[2])] and res["new"] == [key(extra)]
    assert len(res["same"]) == 4
    assert reproduce.compare(rows, [rows[0], moved] + rows[2:], rtol=1e-5)["moved"] == {}   # within rtol
    rounded = dict(rows[1], q_Pa=rows[1]["q_Pa"] * (1 + 1e-15))     # another machine's rounding
    assert reproduce.compare(rows, [rows[0], rounded] + rows[2:])["moved"] == {}
    assert key(rows[1]) in reproduce.compare(rows, [rows[0], rounded] + rows[2:], rtol=0.0)["moved"]
    a, b = _write(rows, tmp_path / "a.csv"), _write([rows[0], moved] + rows[3:] + [extra], tmp_path / "b.csv")
    assert reproduce.main([a, b]) == 1
    out = capsys.readouterr().out
    assert "4 of 6 committed runs repeat" in out
    r = rows[1]
    assert (f"moved: iso {r['compaction_end']} {r['model']} N={r['N']} P={r['P_Pa'] / 1e3:g} kPa seed {r['seed']}: "
            f"1 column(s): q_Pa") in out
    assert "not rebuilt: " in out and "1 run(s) only rebuilt: " in out and "seed 9" in out


def test_an_unreadable_table_or_a_bad_tolerance_is_refused(tmp_path, capsys):
    rows = _committed(tmp_path)
    a = _write(rows, tmp_path / "a.csv")
    assert reproduce.main([a, str(tmp_path / "missing.csv")]) == 2
    assert "missing.csv" in capsys.readouterr().err
    shutil.copy(a, tmp_path / "c.csv")
    with pytest.raises(SystemExit) as e:
        reproduce.main([a, str(tmp_path / "c.csv"), "--rtol", "-1"])
    assert e.value.code == 2
    assert "--rtol -1.0: must be >= 0" in capsys.readouterr().err
