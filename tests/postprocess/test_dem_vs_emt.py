"""The EMT at the DEM's tested states (postprocess.dem_vs_emt): synthetic runs whose q/p is planted
as the theory's ω at a chosen ε, so the ε that matches the DEM is known."""
import numpy as np
import pytest

import emt
from postprocess import dem_vs_emt as DV
from postprocess import loci
from tests.postprocess.fixtures import triax_path, write_compress, write_triaxial

PRESSURES = (100e3, 800e3, 5000e3)
#: the ε whose ω each packing's DEM q/p is made equal to, and the ε measured at its first record
PLANTED = {"aniso": (0.15, 0.04), "iso": (0.0, 0.0)}


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    runs = tmp_path_factory.mktemp("dve") / "runs"
    for packing, (eps_true, eps0) in PLANTED.items():
        M = emt.omega(eps_true)
        for seed in (1, 2):
            for P in PRESSURES:
                qT = 0.15 * P
                write_triaxial(triax_path(runs, packing, P, seed=seed), P=P, packing=packing, seed=seed,
                               model="hertz", qT_inf=qT, qN_inf=M * P / (1 - 2 * M / 3) - qT, x_n=0.002,
                               noise=0.002, noise_seed=seed, n=250, fabric_eps0=eps0, coordination0=4.5,
                               solid_fraction0=0.615)
    write_compress(str(runs / "aniso-N500-s1" / "settled.h5"), eps0=0.12, eps_min=0.06)
    tables = loci.build(loci.find_triaxial(str(runs)))
    return DV.build(tables), tables


def test_measured_state_and_omega(table):
    t, tables = table
    assert len(t["packing"]) == len(tables["points"]["packing"]) == 6
    np.testing.assert_allclose(t["coordination0"], 4.5)
    np.testing.assert_allclose(t["solid_fraction0"], 0.615)
    for packing, (_, eps0) in PLANTED.items():
        sel = t["packing"] == packing
        np.testing.assert_allclose(t["fabric_eps0"][sel], eps0, atol=1e-12)
        np.testing.assert_allclose(t["emt_omega"][sel], emt.omega(eps0), rtol=1e-12)
    # the isotropic fabric: ω(0, μ = 0.2) in closed form (docs/emt.md §6)
    assert t["emt_omega"][t["packing"] == "iso"][0] == pytest.approx(0.220854401262807, abs=1e-12)
    # below ε* nothing slides on consolidation: the model's own locus is straight, q/p = ω
    np.testing.assert_array_equal(t["emt_bent"], 0)
    np.testing.assert_allclose(t["emt_q_over_p"], t["emt_omega"], rtol=1e-12)
    # the settled heap beside the aniso seed-1 runs (ε 0.08), none beside the others
    aniso = t["packing"] == "aniso"
    np.testing.assert_allclose(t["eps_settled"][aniso], 0.08)
    np.testing.assert_allclose(t["emt_omega_settled"][aniso], emt.omega(0.08))
    assert np.isnan(t["eps_settled"][~aniso]).all()
    np.testing.assert_allclose(t["emt_omega_paper"][aniso], emt.omega(0.107))


def test_chi_with_p1_imposed_bends_only_beyond_p1(table):
    t, _ = table
    below = t["p_Pa"] < DV.P1_IMPOSED
    np.testing.assert_allclose(t["emt_chi_imposed"][below], t["emt_omega"][below], rtol=1e-12)
    aniso_high = (t["packing"] == "aniso") & (t["p_Pa"] > 2 * DV.P1_IMPOSED)
    assert aniso_high.any() and np.all(t["emt_chi_imposed"][aniso_high] < t["emt_omega"][aniso_high])
    np.testing.assert_allclose(t["p1_imposed_Pa"], 1e6)


def test_the_matching_eps_is_the_planted_one(table):
    t, _ = table
    for packing, (eps_true, _) in PLANTED.items():
        sel = t["packing"] == packing
        for i in np.flatnonzero(sel):
            m, lo, hi = t["eps_match"][i], t["eps_match_lo"][i], t["eps_match_hi"][i]
            assert DV.omega(m) == pytest.approx(t["q_over_p"][i], rel=1e-9)
            assert lo < m < hi
            # the DEM q/p is ω(ε_true) to the plateau detector's accuracy (~1 %): ε to ±0.01
            assert m == pytest.approx(eps_true, abs=0.01), (packing, t["P_Pa"][i])


def test_eps_of_omega_range():
    th = emt.sliding_threshold(0.2, 0.2)
    assert DV.eps_of_omega(emt.omega(0.3)) == pytest.approx(0.3, abs=1e-8)
    assert np.isnan(DV.eps_of_omega(emt.omega(th.eps_plus) + 1e-3))   # beyond ε*: no elastic first yield
    assert np.isnan(DV.eps_of_omega(-0.01)) and np.isnan(DV.eps_of_omega(np.nan))


def test_csv_round_trip_is_exact(table, tmp_path):
    t, _ = table
    path = DV.write_csv(t, str(tmp_path / "dve.csv"))
    back = DV.read_csv(path)
    for name, col in t.items():
        if col.dtype == object:
            assert list(back[name]) == list(col), name
        else:
            np.testing.assert_array_equal(back[name], col, err_msg=name)


def test_runs_whose_product_is_not_here_leave_the_theory_whole(table):
    """A campaign grown in parts carries runs table rows whose products stayed on another
    machine: the EMT columns come from the points' ε, the product-read ones from the runs here."""
    t, tables = table
    runs = dict(tables["runs"])
    runs["path"] = np.array([p if seed == 1 else p + ".elsewhere" for p, seed in zip(runs["path"], runs["seed"])],
                            dtype=object)
    carried = DV.build({**tables, "runs": runs})
    for c in ("fabric_eps0", "emt_omega", "emt_q_over_p", "emt_chi_imposed", "eps_match", "coordination0",
              "solid_fraction0"):
        np.testing.assert_allclose(carried[c], t[c], rtol=1e-12, err_msg=c)
