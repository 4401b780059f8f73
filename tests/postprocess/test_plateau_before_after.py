"""tools/plateau_before_after.py: the q/p(p) trend line, the products it reads, the former detector."""
import importlib.util
import os

import numpy as np
import pytest

from postprocess import synthetic as S

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
spec = importlib.util.spec_from_file_location("plateau_before_after", os.path.join(ROOT, "tools", "plateau_before_after.py"))
T = importlib.util.module_from_spec(spec)
spec.loader.exec_module(T)


def test_trend_is_the_weighted_least_squares_slope_in_ln_p():
    # points on q/p = 0.2 + 0.01 ln p with equal errors s: slope 0.01, SE s / sqrt(Σ (ln p − mean)²)
    P = np.array([100e3, 200e3, 400e3, 800e3, 1600e3])
    s = 0.004
    b, se = T.trend([(p, 0.2 + 0.01 * np.log(p), s) for p in P])
    assert b == pytest.approx(0.01, rel=1e-9)
    lp = np.log(P)
    assert se == pytest.approx(s / np.sqrt(np.sum((lp - lp.mean()) ** 2)), rel=1e-9)
    # a point with a 100 x larger error hardly moves the line
    b2, _ = T.trend([(p, 0.2 + 0.01 * np.log(p), s) for p in P] + [(3000e3, 0.5, 100 * s)])
    assert b2 == pytest.approx(0.01, abs=1e-4)
    assert T.trend([(1e5, 0.2, s), (2e5, 0.21, s)]) is None  # two points: no trend with an error


def test_expand_braces_and_never_a_running_product(tmp_path):
    for name in ("a/x_P100.h5", "b/x_P100.h5", "b/x_P200.h5.part", "c/x_P100.h5"):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text("")
    got = T.expand(str(tmp_path / "{a,b}" / "x_P*.h5"))
    assert got == [str(tmp_path / "a" / "x_P100.h5"), str(tmp_path / "b" / "x_P100.h5")]


def test_former_detector_is_loaded_from_git_and_differs():
    # the "before" detector is the committed file of another commit, imported on its own
    try:
        before = T.load_detector("a77b7cd^")
    except Exception as e:  # a shallow clone may not have that commit
        pytest.skip(f"commit not available: {e}")
    s = S.make("rise", seed=1)
    r_old = before.detect_plateau(s.x, s.y, p=s.p, q=s.q)
    r_new = T.after.detect_plateau(s.x, s.y, p=s.p, q=s.q)
    assert r_old.index % 5 == 0  # the former onset sits on MSER-5's grid of five records
    assert not hasattr(r_old, "q_over_p_stderr") and r_new.q_over_p_stderr > 0
    assert T.yield_point(before, type("C", (), {"eps_q": s.x, "q_T": s.y, "p": s.p, "q": s.q}))[3] == \
        pytest.approx(r_old.q / r_old.p)
