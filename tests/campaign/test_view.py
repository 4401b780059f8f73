"""Views of a campaign's lines (``yade_scripts/orchestration/view.py``), without YADE: a view
holds the products of its lines and of all they read, as links, and nothing else; a line not
finished or out of date is left out and named; a folder that is not a view is never replaced.
And the paper campaign's blocks (the Makefile's ``PAPER_LINES_<BLOCK>``) are the runs of the
committed tables in ``docs/figures/<BLOCK>``."""
import csv
import os
import re

import pytest

from yade_scripts.core import layout, preparations
from yade_scripts.orchestration import campaign as C
from yade_scripts.orchestration import runner as R
from yade_scripts.orchestration import view as V

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
TINY = os.path.join(HERE, "tiny.table")
PAPER = os.path.join(ROOT, "yade_scripts", "tables", "paper.table")


def _campaign(fake_make):
    os.environ["FAKE_SECONDS"] = "0.05"
    sts, _ = R.run(C.load(TINY), jobs=2, make=fake_make, log=lambda m: None)
    assert all(s == "done" for s, *_ in sts.values()), sts


def _files(top):
    return sorted(os.path.relpath(os.path.join(d, f), top) for d, _, fs in os.walk(top) for f in fs)


def test_a_view_holds_its_lines_runs_and_what_they_read(fake_make, in_tmp):
    _campaign(fake_make)
    aniso = layout.Run("aniso", 200, 1, "hertz", root="runs")
    assert V.build(TINY, "3", "runs", "view", log=lambda m: None) == ([3], [])
    want = [aniso.packing_file(), aniso.settled(), aniso.compressed(), aniso.triaxial(800e3, 5e-3)]
    assert _files("view") == sorted([V.MARK] + [os.path.relpath(p, "runs") for p in want])
    for p in want:      # links, not copies
        assert os.path.samefile(p, os.path.join("view", os.path.relpath(p, "runs")))
    assert "lines 3 of" in open(os.path.join("view", V.MARK)).read()
    # made again for other lines, the view holds those only
    assert V.build(TINY, "5", "runs", "view", log=lambda m: None) == ([5], [])
    assert not any(f.startswith("aniso") for f in _files("view")) and "iso-N200-s1/hertz" in " ".join(_files("view"))
    assert not os.path.exists("view.part")


def test_a_line_not_finished_or_out_of_date_is_left_out_and_named(fake_make, in_tmp):
    _campaign(fake_make)
    iso = layout.Run("iso", 200, 1, "hertz", root="runs")
    os.remove(iso.triaxial(800e3, 5e-3))
    said = []
    assert V.build(TINY, None, "runs", "view", log=said.append) == ([3, 4], [5])
    assert "left out (not finished or out of date): 5" in said[0]
    aniso = layout.Run("aniso", 200, 1, "hertz", root="runs")
    with open(aniso.compressed()[:-3] + ".yade.gz", "a") as fh:     # the state lines 3-4 sheared changed
        fh.write("rebuilt")
    assert V.build(TINY, None, "runs", "view", log=lambda m: None) == ([], [3, 4, 5])
    assert _files("view") == [V.MARK]


def test_what_a_view_refuses_before_any_link(fake_make, in_tmp):
    _campaign(fake_make)
    quiet = dict(log=lambda m: None)
    with pytest.raises(C.CampaignError, match=r"RUNS=.*nowhere: no such folder of runs"):
        V.build(TINY, None, "nowhere", "view", **quiet)
    with pytest.raises(C.CampaignError, match=r"must lie outside RUNS"):
        V.build(TINY, None, "runs", "runs/view", **quiet)
    with pytest.raises(C.CampaignError, match=r"must lie outside RUNS"):
        V.build(TINY, None, "runs", ".", **quiet)
    os.mkdir("mine")
    open("mine/notes.txt", "w").write("mine")
    with pytest.raises(C.CampaignError, match=r"mine: exists and is not a view"):
        V.build(TINY, None, "runs", "mine", **quiet)
    assert _files("mine") == ["notes.txt"]
    with pytest.raises(C.CampaignError, match=r"LINES=9: line\(s\) 9 of .*tiny.table are not parameter lines"):
        V.build(TINY, "9", "runs", "view", **quiet)
    assert not os.path.exists("view") and not os.path.exists("view.part")
    assert V.main([TINY, "--lines", "9", "--runs", "runs", "--out", "view"]) == 2


def _blocks():
    text = open(os.path.join(ROOT, "Makefile")).read()
    names = re.search(r"^PAPER_BLOCKS\s*:=\s*(.+)$", text, re.M).group(1).split()
    return {b: re.search(rf"^PAPER_LINES_{re.escape(b)}\s*:=\s*(\S+)$", text, re.M).group(1) for b in names}


def _key(packing, P, model, N, preparation, seed):
    return (packing, round(float(P)), model, int(N), preparation, int(seed))


@pytest.mark.parametrize("block", ["paper", "law", "series", "size"])
def test_a_block_of_paper_table_is_the_runs_of_its_committed_tables(block):
    """``make paper-tables BLOCK=<b>`` reads the lines PAPER_LINES_<b>: they must be the runs
    ``docs/figures/<b>/loci_runs.csv`` holds, no more and no fewer."""
    camp = C.load(PAPER, _blocks()[block], root="runs")
    lines = [_key(L.run.packing, L.P, L.run.model, L.run.N, preparations.get(L.run.preparation).product,
                  L.run.seed) for L in camp.lines.values()]
    with open(os.path.join(ROOT, "docs", "figures", block, "loci_runs.csv")) as fh:
        committed = [_key(r["packing"], r["P_Pa"], r["model"], r["N"], r["compaction_end"], r["seed"])
                     for r in csv.DictReader(fh)]
    assert len(set(lines)) == len(lines) and sorted(lines) == sorted(committed)
    assert {"paper": 112, "law": 154, "series": 48, "size": 24}[block] == len(lines)
