"""The x y z r text converter (yade_scripts/packing/import_xyzr.py): a round trip of the fcc crystal,
units, the box, and the lines it refuses."""
import numpy as np
import pytest

from yade_scripts.packing import crystal
from yade_scripts.packing import import_xyzr as X
from yade_scripts.packing import check as PC


def write_txt(path, c, r, scale=1.0, header="# x y z r\n"):
    with open(path, "w") as fh:
        fh.write(header)
        for (x, y, z), rr in zip(c * scale, r * scale):
            fh.write(f"{x!r} {y!r} {z!r} {rr!r}\n")
    return str(path)


def test_crystal_round_trip_in_mm(tmp_path):
    c, r, lo, hi = crystal.generate("fcc", 3)
    txt = write_txt(tmp_path / "fcc.txt", c, r, scale=1e3)
    out = str(tmp_path / "fcc.h5")
    assert X.main([txt, "--unit", "mm", "--out", out]) == 0
    got = PC.read(out)
    np.testing.assert_allclose(got["centres"], c, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(got["radius"], r, rtol=1e-12)
    # default box: tangent to the outer spheres = the crystal's own walls
    np.testing.assert_allclose(got["edges"], np.column_stack([lo, hi]), rtol=1e-12, atol=1e-18)
    assert got["parameters"]["source_unit"] == "mm" and len(got["parameters"]["source_sha256"]) == 64
    assert PC.check(out)["N"] == 172


def test_box_and_periodic_axes(tmp_path):
    c, r, lo, hi = crystal.generate("fcc", 3)
    txt = write_txt(tmp_path / "fcc.txt", c, r)
    out = X.convert(txt, str(tmp_path / "p.h5"), box=[lo[0], hi[0], lo[1], hi[1], lo[2], hi[2] + 1e-4],
                    periodic=["x", "y"])
    got = PC.read(out)
    assert got["edges"][2, 1] == pytest.approx(hi[2] + 1e-4)
    assert got["periodic"].tolist() == [True, True, False]
    with pytest.raises(PC.PackingError, match="periodic along x, y"):
        PC.check(out)


def test_commas_comments_and_blank_lines(tmp_path):
    p = tmp_path / "a.txt"
    p.write_text("# header\n\n0, 0, 0, 1  # first\n2 0 0 1\n")
    c, r = X.read_xyzr(str(p))
    assert c.tolist() == [[0, 0, 0], [2, 0, 0]] and r.tolist() == [1, 1]


@pytest.mark.parametrize("text, match", [("0 0 0\n", "a.txt:1: 3 numbers; expected four"),
                                         ("0 0 0 1\n0 0 x 1\n", "a.txt:2: .* not four numbers"),
                                         ("0 0 0 -1\n", "a.txt:1: .*r > 0"),
                                         ("0 0 nan 1\n", "a.txt:1: .*finite"),
                                         ("# nothing\n", "no sphere")])
def test_bad_lines_name_file_and_line(tmp_path, text, match):
    p = tmp_path / "a.txt"
    p.write_text(text)
    with pytest.raises(ValueError, match=match):
        X.read_xyzr(str(p))


def test_a_refused_packing_writes_nothing_and_names_every_failed_check(tmp_path, capsys):
    """The product was written before the check (a refused packing left beside the good ones), and
    the refusal named the first failed check only; now every failed check, each sphere by its
    index and its line, and no file, no .part."""
    c, r, lo, hi = crystal.generate("fcc", 3)
    c, r = c.copy(), r.copy()
    c[1] = c[0] + [r[0] * 1.5, 0, 0]                        # at 0.75 D from sphere 0: overlaps
    c[7, 2] = hi[2] + 0.2 * r[7]                            # sphere 7 through the top wall, its centre outside
    txt = write_txt(tmp_path / "bad.txt", c, r, header="# x y z r\n\n")   # sphere i on line i + 3
    out = tmp_path / "bad.h5"
    assert X.main([txt, "--out", str(out), "--box", " ".join(map(str, np.column_stack([lo, hi]).ravel()))]) == 2
    err = capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.glob("bad.h5*")), list(tmp_path.iterdir())
    assert "nothing written" in err and "2 failed checks (every one, by kind)" in err, err
    assert "sphere 0 (line 3) and sphere 1 (line 4) overlap by 0.25 D" in err
    assert "1 sphere centres outside the box" in err and "sphere 7 (line 10) at" in err
    # a slab 3 D thin with an overlapping pair: the box check and the overlap check, in one refusal
    import itertools
    d = 2 * r[0]
    slab = np.array(list(itertools.product(range(10), range(10), range(3))), float) * d + d / 2
    slab[1] = slab[0] + [0, 0, 0.5 * d]
    with pytest.raises(PC.PackingError) as e:
        X.convert(write_txt(tmp_path / "slab.txt", slab, np.full(len(slab), r[0])), str(out))
    msg = str(e.value)
    assert "2 failed checks" in msg and "the z edge of the box is 3.00 mean diameters" in msg, msg
    assert "sphere 0 (line 2) and sphere 1 (line 3) overlap by 0.5 D" in msg
    assert not out.exists()


def test_every_bad_line_is_named(tmp_path, capsys):
    p = tmp_path / "a.txt"
    p.write_text("0 0 0 1\n0 0 x 1\n1 2 3\n0 0 0 -1\n")
    with pytest.raises(ValueError) as e:
        X.read_xyzr(str(p))
    msg = str(e.value)
    assert msg.startswith("3 bad line(s), every one")
    assert "a.txt:2:" in msg and "a.txt:3: 3 numbers" in msg and "a.txt:4:" in msg
    assert X.main([str(p), "--out", str(tmp_path / "a.h5")]) == 2
    assert "a.txt:4:" in capsys.readouterr().err and not (tmp_path / "a.h5").exists()


def test_bad_unit_and_box_are_refused(tmp_path):
    txt = write_txt(tmp_path / "fcc.txt", *crystal.generate("fcc", 3)[:2])
    with pytest.raises(SystemExit):
        X.main([txt, "--out", str(tmp_path / "x.h5"), "--unit", "inch"])
    with pytest.raises(SystemExit):
        X.main([txt, "--out", str(tmp_path / "x.h5"), "--box", "0 1 0 1"])
