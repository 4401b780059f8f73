"""The new routes' mechanics on 300-sphere scenes, the consolidation ramp, the linear law's k_n in YADE.

A 300-sphere box keeps no fabric (docs/packings.md: its hand-over ends at ε = −0.04), so these
tests check what the routes do — their phases, stop reasons, friction, pressure, density and the
products' names — and not their ε; the N = 2000 states are the rows of docs/figures/states.csv
(docs/preparations.md).
"""
import math
import re
import os

import numpy as np
import pytest

from postprocess.contract.h5md import Product
from yade_scripts.core import layout

pytestmark = pytest.mark.yade


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A RUNS folder with the aniso and iso packings of N = 300, seed 1, settled."""
    from yade_scripts.packing import jodrey_tory, powell
    from yade_scripts.stages import settle
    root = tmp_path_factory.mktemp("runs")
    for pk, gen in (("aniso", powell), ("iso", jodrey_tory)):
        run = layout.Run(pk, 300, 1, root=str(root))
        os.makedirs(os.path.dirname(run.settled()), exist_ok=True)
        os.makedirs(os.path.dirname(run.packing_file()), exist_ok=True)
        assert gen.main(["--n", "300", "--seed", "1", "--out", run.packing_file()]) == 0
        settle.run_settle(run.packing_file(), run.settled(), gravity=pk == "aniso", quiet=True)
    return str(root)


@pytest.fixture(scope="module")
def aniso_dense(runs):
    from yade_scripts.stages.compress import run_compress
    run = layout.Run("aniso", 300, 1, root=runs, preparation="aniso-dense")
    run_compress(run.settled(), run.compressed(), preparation="aniso-dense", quiet=True)
    return run.compressed()


def test_strain_route_densifies_then_isotropises_with_the_friction_restored(aniso_dense):
    from yade_scripts.core import preparations
    with Product(aniso_dense) as p:
        s, prm = p.summary, p.parameters
        _, _, phib = p.series("solid_fraction_bulk")
        _, _, sig = p.series("stress")
    assert prm["preparation"] == s["preparation"] == "aniso-dense" and prm["route"] == "strain"
    assert prm["strain_ratio"] == preparations.ANISO_DENSE_RATIO and prm["strain_mu"] == 0.0
    assert "densified: φ_bulk" in s["strain_stop"] and "goals ramped" in s["isotropize_stop"]
    assert "held at p = 200" in s["rehold_stop"] and s["relaxed"]
    assert s["phi_bulk_final"] >= prm["phi_bulk_target"] - 0.005     # the rehold may loosen it a little
    assert np.max(phib) >= prm["phi_bulk_target"]
    assert abs(s["p_final"] - 200e3) < 0.01 * 200e3
    np.testing.assert_allclose(-np.diagonal(sig[-1]), 200e3, rtol=0.05)    # isotropic at the end
    assert prm["mu"] == pytest.approx(0.2)


def test_the_states_table_reads_the_product_under_both_its_names(aniso_dense, runs, tmp_path):
    from yade_scripts.orchestration import states
    rows = states.collect(runs)
    got = {r["preparation"]: r for r in rows if r["product"] == aniso_dense}
    assert set(got) == {"aniso-dense", "series-r-0.4"}
    r = got["aniso-dense"]
    assert r["N"] == 300 and r["seed"] == 1 and r["model"] == "hertz" and r["packing"] == "aniso"
    assert r["settle_steps"] > 0 and r["compress_steps"] > 0 and 0 <= r["sliding_fraction"] <= 1
    assert r["command"] == "make compress PREPARATION=aniso-dense N=300 SEED=1 MODEL=hertz"
    states.write(rows, str(tmp_path / "s.csv"))
    assert states.read(str(tmp_path / "s.csv"))[0]["preparation"] in ("aniso-dense", "series-r-0.4")


def test_loose_route_dilates_compacts_with_friction_and_holds(runs):
    from yade_scripts.stages.compress import run_compress
    run = layout.Run("iso", 300, 1, root=runs, preparation="iso-loose")
    run_compress(run.settled(), run.compressed(), preparation="iso-loose", quiet=True)
    with Product(run.compressed()) as p:
        s, prm = p.summary, p.parameters
        _, _, z = p.series("coordination")
        _, _, phi = p.series("solid_fraction")
    assert s["preparation"] == "iso-loose" and prm["route"] == "loose"
    assert prm["dilation"] == pytest.approx((prm["phi_bulk_input"] / prm["loose_phi_bulk"]) ** (1 / 3))
    assert prm["dilation"] > 1.0 and z[0] == 0.0          # the dilated gas: no contact
    # the box fraction of the dilated gas is below its bulk fraction (the wall layer is dilute), and the
    # compaction raises it
    assert phi[0] < prm["loose_phi_bulk"] and phi[0] < phi[-1]
    assert prm["mu_compaction"] == 0.2 and prm["p_cap"] == 200e3
    # the gas is stirred first by default (20 000 steps at 2 m/s rms), then still
    assert re.match(r"stirred for 200\d\d steps at 2 m/s rms", s["stir_stop"]), s["stir_stop"]
    assert "jammed" in s["compact_stop"] or "creep limit" in s["compact_stop"]
    held = re.search(r"held at p = ([0-9.]+) kPa", s["hold_stop"])
    assert held and float(held[1]) == pytest.approx(200.0, rel=5e-3) and s["coordination_final"] > 3.5


def test_ramp_is_the_default_consolidation_and_its_length_follows_its_rate(compressed, lab):
    from yade_scripts.stages.triaxial import run_triaxial
    P, spd = 800e3, 1000
    with Product(compressed) as c:
        p0 = float(c.series("mean_pressure")[2][-1])
    out = str(lab / "triax_ramp_default.h5")
    run_triaxial(compressed, out, P, max_strain=1e-3, record_strain=5e-5, quiet=True, ramp_steps_per_decade=spd,
                 confine_record_every=50)
    with Product(out) as p:
        prm, s = p.parameters, p.summary
        step, _, pc = p.series("confine_mean_pressure")
    n = round(spd * math.log10(P / p0))
    assert prm["consolidation"] == "ramp" and prm["confine_ramp_steps"] == n
    assert prm["confine_p_start"] == pytest.approx(p0)
    assert s["confine_steps"] >= n and abs(pc[-1] - P) < 0.01 * P
    on = (step - step[0] > 0.2 * n) & (step - step[0] < n)
    assert np.all(np.diff(pc[on]) > 0)                  # a steady loading, no jump to P
    step_out = str(lab / "triax_step_default.h5")
    run_triaxial(compressed, step_out, P, max_strain=1e-3, record_strain=5e-5, quiet=True, consolidation="step")
    with Product(step_out) as p:
        assert p.parameters["consolidation"] == "step" and p.parameters["confine_ramp_steps"] == 0
        assert p.summary["confine_steps"] < s["confine_steps"]


def test_linear_law_contact_stiffness_in_yade_is_hertzs_at_the_match():
    """Two spheres: the linear law's k_n (FrictPhys) is E_lin r, Hertz's (MindlinPhys) at the mean
    contact force of 800 kPa is the same number."""
    from yade_scripts.core.yadeenv import import_yade
    from yade_scripts.scene import models
    yade = import_yade()
    O = yade.Omega()
    d = 3e-4
    f = models.mean_contact_force(models.LINEAR_MATCH_PRESSURE, d)
    e_star = models.GLASS.young / (2 * (1 - models.GLASS.nu ** 2))
    delta = (3 * f / (4 * e_star * math.sqrt(d / 4))) ** (2 / 3)
    kn = {}
    for model in ("linear", "hertz"):
        O.reset()
        glass, _ = models.add_materials(O, model)
        a = O.bodies.append(yade.utils.sphere((0, 0, 0), d / 2, material=glass, fixed=True))
        b = O.bodies.append(yade.utils.sphere((d - delta, 0, 0), d / 2, material=glass, fixed=True))
        coll, loop = models.get(model).functors()
        O.engines = [yade.ForceResetter(), coll, loop, yade.NewtonIntegrator(gravity=(0, 0, 0))]
        O.dt = 1e-9
        O.step()
        kn[model] = O.interactions[a, b].phys.kn
    assert kn["linear"] == pytest.approx(models.linear_young() * d / 2, rel=1e-9)
    assert kn["hertz"] == pytest.approx(kn["linear"], rel=1e-3)
