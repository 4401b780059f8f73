"""The q_T detector on rises that are not exponential approaches (issue 27, "Done when"): sharp
and smooth knees, the plateau on 54–72 % of the record, AR(1) noise of 1–3 % of the plateau, must
be "reached" with the plateau within 1 %. Before the misfit check (``PlateauSettings.misfit_ratio``)
12 of these 24 were refused, every sharp knee."""
import pytest

from postprocess.yieldpoint import plateau as PL
from postprocess.yieldpoint.synthetic import knee

CASES = [(kind, frac, noise, 100 + k)
         for k, (kind, noise, frac) in enumerate((kd, nz, fr) for kd in ("sharp", "smooth")
                                                 for nz in (0.01, 0.02, 0.03) for fr in (0.54, 0.60, 0.66, 0.72))]


def test_knees_are_reached_within_one_percent():
    """24 independent records, n = 200, φ = 0.5: each one reached, its value within 1 %."""
    errs, refused = [], []
    for kind, frac, noise, seed in CASES:
        s = knee(kind, frac, noise, phi=0.5, n=200, seed=seed)
        try:
            r = PL.detect_plateau(s.x, s.y, p=s.p, q=s.q)
        except PL.PlateauNotReached as e:
            refused.append((kind, frac, noise, e.reason[:80]))
            continue
        errs.append(abs(r.value - s.plateau) / s.plateau)
    assert not refused, refused
    assert max(errs) <= 0.01, max(errs)


@pytest.mark.parametrize("seed", range(3))
def test_a_sharp_knee_is_not_fitted_as_an_exponential_approach(seed):
    """The straight rise misfits the exponential approach by more than ``misfit_ratio`` × the
    plateau's noise: the fit is set aside, and the onset lies near the knee."""
    s = knee("sharp", 0.6, 0.02, phi=0.5, n=200, seed=seed)
    r = PL.detect_plateau(s.x, s.y, p=s.p, q=s.q)
    assert r.extra["approach_misfit"] > PL.PlateauSettings().misfit_ratio
    assert abs(r.strain - s.onset_strain) < 0.015
