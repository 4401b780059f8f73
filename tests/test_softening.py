"""The triaxial shear's softening stop (yade_scripts/stages/triaxial/softening.py), without YADE.

A crystal peaks at ε_q ≈ 2e-3 and then softens steadily (q/p 0.58 → 0.51 by ε_q = 0.04, the
records scattering ~1e-3 about a line): it stops with that verdict. A random packing's q/p
fluctuates by tens of per cent around a flat mean at small N: it never does.
"""
import numpy as np

from yade_scripts.stages.triaxial import softening as S
from yade_scripts.stages.triaxial.config import TriaxialConfig


def _crystal_like(n=45, step=1e-3, noise=5e-4, seed=0):
    eq = np.concatenate([[0, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4], step * np.arange(1, n - 6)])
    qp = np.where(eq < 2e-3, 0.58 * eq / 2e-3, 0.58 - 1.8 * (eq - 2e-3))
    return eq, qp + np.random.default_rng(seed).normal(0, noise, eq.size)


def test_a_steady_fall_after_the_peak_stops_with_the_verdict():
    eq, qp = _crystal_like()
    why = S.verdict(eq, qp)
    assert why is not None and why.startswith("softening after the peak at ε_q = 0.00")
    assert "no q_T plateau" in why and "at least 5% stated" in why
    # not before the peak is Δε_q = 0.02 behind
    k = int(np.searchsorted(eq, 0.02))
    assert S.verdict(eq[:k], qp[:k]) is None


def test_fluctuations_rising_curves_and_small_falls_do_not_stop_a_run():
    rng = np.random.default_rng(1)
    eq = np.concatenate([[0, 1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4], 1e-3 * np.arange(1, 200)])
    for seed in range(200):   # a random packing at N = 300: correlated ±30 % swings about a flat 0.12
        width = 5 + seed % 6   # correlated over 5 to 10 records
        noise = np.convolve(np.random.default_rng(seed).normal(0, 1, eq.size + width - 1), np.ones(width) / width,
                            "valid")
        qp = 0.12 * (1 - np.exp(-eq / 0.004)) * (1 + 0.3 * noise / noise.std())
        hits = [n for n in range(40, eq.size + 1, 5) if S.verdict(eq[:n], qp[:n])]
        assert not hits, (seed, hits[:3])
    rising = 0.3 * (1 - np.exp(-eq / 0.01)) + rng.normal(0, 1e-3, eq.size)
    assert S.verdict(eq, rising) is None
    slight = np.where(eq < 2e-3, 0.58 * eq / 2e-3, 0.58 - 0.5 * (eq - 2e-3))   # −2 % by ε_q = 0.025
    assert S.verdict(eq[:30], slight[:30]) is None


def test_the_stated_fraction_and_strain_are_parameters_in_range():
    import pytest
    from yade_scripts.scene.params import ParameterError
    eq, qp = _crystal_like()
    assert S.verdict(eq, qp, drop=0.2) is None                    # fell 11 %, not 20 %
    assert S.verdict(eq, qp, strain=0.01) is not None
    for kw, name in (({"soften_drop": 1.5}, "soften_drop"), ({"soften_strain": 0}, "soften_strain"),
                     ({"soften_steady": -1}, "soften_steady")):
        with pytest.raises(ParameterError, match=name):
            TriaxialConfig("x.h5", "y.h5", 800e3, model="hertz", **kw)._validate_softening()


def test_a_shear_that_peaked_and_keeps_softening_stops_with_the_verdict(monkeypatch, tmp_path):
    """The triaxial stage's shear, fed the records of a crystal that the q_T plateau detector
    finds no plateau in (at the default record strain it found none, and the run went on to
    ε_q = 0.3), stops at its first check Δε_q = 0.02 past the peak with the verdict; the
    same records with the peak 2 % higher than the rest (a random packing's flat q/p) run on."""
    from postprocess.yieldpoint import plateau
    from yade_scripts.stages.triaxial import records
    from yade_scripts.stages.triaxial.phases import Shear
    from yade_scripts.stages.triaxial.stage import TriaxialStage

    def no_plateau(curves):
        raise plateau.PlateauNotReached("still rising towards its plateau, or cannot tell")
    monkeypatch.setattr(records, "detect", no_plateau)

    def shear(qp):
        st = TriaxialStage(TriaxialConfig(str(tmp_path / "none.h5"), str(tmp_path / "out.h5"), 800e3,
                                          model="hertz", max_strain=0.3))
        feed = iter(range(len(eq)))

        def record(eq_=None):
            k = next(feed)
            records.add_curve(st.curves, eq[k], np.diag([-800e3 + qp[k] * 800e3 * 2 / 3] * 2 + [-800e3 - qp[k] * 800e3 * 4 / 3]),
                              np.zeros((3, 3)), np.zeros((3, 3)))
            st.n_records += 1
        monkeypatch.setattr(st, "record", record)
        sh = Shear(st)
        for k in range(len(eq)):
            why = sh.record(eq[k])
            if why:
                return eq[k], why
        return None, None

    eq, qp = _crystal_like(n=200)
    at, why = shear(qp)
    assert why is not None and why.startswith("softening after the peak at ε_q = 0.00"), why
    assert 0.022 <= at <= 0.04 and "no q_T plateau" in why
    flat = np.where(eq < 2e-3, qp, 0.57 + 0 * eq) + np.random.default_rng(3).normal(0, 3e-3, eq.size)
    assert shear(flat) == (None, None)
