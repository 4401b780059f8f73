"""Named preparations, CONSOLIDATION and the linear law's stiffness: the rules, without YADE.

The preparations' mechanics on small scenes are in tests/yade/test_preparations_yade.py; their
N = 2000 targets are the rows of docs/figures/states.csv (docs/preparations.md).
"""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from yade_scripts.core import layout, preparations
from yade_scripts.core.errors import ParameterError
from yade_scripts.orchestration import states
from yade_scripts.scene import models
from yade_scripts.stages.compress import loose, strain
from yade_scripts.stages.compress.config import CompressConfig
from yade_scripts.stages.triaxial.config import TriaxialConfig

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_the_corners_and_the_series_are_named_preparations():
    names = preparations.NAMES
    assert names[0] == "handover" and "dense" in names
    for c in ("aniso-loose", "aniso-dense", "iso-loose", "iso-dense"):
        assert c in names and preparations.get(c).packing == c.split("-")[0]
    assert len(preparations.SERIES) >= 4
    ratios = [preparations.get(n).lateral_ratio for n in preparations.SERIES]
    assert preparations.ANISO_DENSE_RATIO in ratios
    for n in preparations.SERIES:
        assert preparations.get(n).route == "strain" and preparations.get(n).packing == "aniso"
        assert preparations.get(n).product in names       # a product name is itself a preparation name


def test_two_names_of_one_state_share_its_products():
    """aniso-loose and iso-dense are the hand-over of their packings; the series member at the
    dense corner's ratio is the dense corner."""
    for name, pk in (("aniso-loose", "aniso"), ("iso-dense", "iso")):
        a, b = layout.Run(pk, 2000, 1, preparation=name), layout.Run(pk, 2000, 1)
        assert a.compressed() == b.compressed() and a.triaxial(800e3, 1e-3) == b.triaxial(800e3, 1e-3)
    member = preparations._series(preparations.ANISO_DENSE_RATIO).name
    assert (layout.Run("aniso", 2000, 1, preparation=member).compressed()
            == layout.Run("aniso", 2000, 1, preparation="aniso-dense").compressed())
    products = {layout.Run(preparations.packing_of(n) or "aniso", 2000, 1, preparation=n).compressed()
                for n in preparations.NAMES}
    assert len(products) == len({(preparations.packing_of(n) or "aniso", preparations.get(n).product)
                                 for n in preparations.NAMES})


@pytest.mark.parametrize("name, packing", [("iso-loose", "aniso"), ("aniso-dense", "iso"), ("series-r0", "iso")])
def test_a_preparation_is_refused_with_another_packing(name, packing):
    with pytest.raises(ParameterError, match=rf"PREPARATION={name} starts from PACKING=.*allowed with "
                                             rf"PACKING={packing}: handover, dense"):
        layout.Run(packing, 2000, 1, preparation=name)


def test_bad_preparation_and_consolidation_name_the_allowed_values():
    with pytest.raises(ParameterError, match=r"PREPARATION='loose' is unknown; allowed: handover, dense, aniso-loose"):
        layout.Run("aniso", 2000, 1, preparation="loose")
    with pytest.raises(ParameterError, match=r"CONSOLIDATION='slow' is unknown; allowed: ramp, step"):
        layout.Run("aniso", 2000, 1, consolidation="slow")


def test_the_step_consolidation_has_its_own_products():
    ramp, step = layout.Run("aniso", 2000, 1), layout.Run("aniso", 2000, 1, consolidation="step")
    assert ramp.compressed() == step.compressed()
    assert ramp.triaxial(800e3, 1e-3).endswith("triax_P800_I1e-3.h5")
    assert step.triaxial(800e3, 1e-3).endswith("triax_P800_I1e-3_step.h5")
    dense = layout.Run("aniso", 2000, 1, preparation="aniso-dense", consolidation="step", rotations="blocked")
    assert dense.triaxial(5e6, 1e-3).endswith("triax_P5000_I1e-3_aniso-dense_step_rotations-blocked.h5")


def _make(*args, root):
    return subprocess.run(["make", "--no-print-directory", *args, f"RUNS={root}", "N=200"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("variables, why", [
    (("PREPARATION=loose",), "PREPARATION=loose is unknown; allowed: handover dense aniso-loose aniso-dense"),
    (("CONSOLIDATION=slow",), "CONSOLIDATION=slow is unknown; allowed: ramp step"),
    (("MODEL=dashpot",), "MODEL='dashpot' is unknown; allowed: hertz, linear"),
    (("PREPARATION=iso-loose", "PACKING=aniso"), "PREPARATION=iso-loose starts from PACKING=iso (got PACKING=aniso)"),
])
@pytest.mark.parametrize("target", ["compress", "triaxial"])
def test_make_refuses_bad_values_before_any_work(tmp_path, variables, why, target):
    r = _make(target, *variables, root=tmp_path)
    assert r.returncode != 0 and why in r.stderr, r.stderr
    assert not os.listdir(tmp_path)


def test_a_corner_sets_the_packing_of_make():
    r = _make("-n", "triaxial", "PREPARATION=iso-loose", root="/tmp/none")
    assert r.returncode == 0, r.stderr
    run = layout.Run("iso", 200, 1, root="/tmp/none", preparation="iso-loose")
    assert f"--preparation iso-loose --out {run.compressed()}" in r.stdout
    assert "--no-gravity" in r.stdout and "--consolidation ramp" in r.stdout
    r = _make("-n", "triaxial", "PREPARATION=aniso-loose", "CONSOLIDATION=step", root="/tmp/none")
    hand = layout.Run("aniso", 200, 1, root="/tmp/none", consolidation="step")
    assert f"--out {hand.compressed()}" in r.stdout and hand.triaxial(800e3, 1e-3) in r.stdout
    assert "--consolidation step" in r.stdout and "stages.compress --settled" in r.stdout
    assert "--preparation" not in r.stdout.split("stages.compress --settled")[1].splitlines()[0]


def test_compress_config_resolves_the_route_and_its_knobs():
    c = CompressConfig("s.h5", "c.h5", preparation="series-r0")
    assert c.route == "strain" and c.strain_ratio == 0.0 and c.product_name == "series-r0"
    assert c.phases() == ("load", "fade", "hold", "strain", "isotropize", "rehold")
    d = CompressConfig("s.h5", "c.h5", preparation="aniso-dense")
    assert d.strain_ratio == preparations.ANISO_DENSE_RATIO
    h = CompressConfig("s.h5", "c.h5", preparation="iso-dense")
    assert h.route == "handover" and h.product_name == "handover"
    lo = CompressConfig("s.h5", "c.h5", preparation="iso-loose")
    assert lo.route == "loose" and lo.p_cap == lo.p_handover and lo.mu_compaction == 0.2
    old = CompressConfig("s.h5", "c.h5", preparation="compaction")
    assert old.mu_compaction == 0.0 and old.p_cap == 50e3
    with pytest.raises(ParameterError, match=r"strain_ratio=-0.5: allowed \|1 \+ 2 strain_ratio\| ≥ 0.1"):
        CompressConfig("s.h5", "c.h5", preparation="aniso-dense", strain_ratio=-0.5).validate()
    with pytest.raises(ParameterError, match="preparation='fast' is unknown; allowed: handover"):
        CompressConfig("s.h5", "c.h5", preparation="fast").validate()


def test_the_isotropization_friction_is_the_materials_unless_set_and_in_its_range():
    assert CompressConfig("s.h5", "c.h5", preparation="aniso-dense").validate().iso_mu is None
    assert CompressConfig("s.h5", "c.h5", preparation="aniso-dense", iso_mu=0.5).validate().iso_mu == 0.5
    with pytest.raises(ParameterError, match=r"iso_mu=1.5 .*allowed range 0 ≤ iso_mu ≤ 1"):
        CompressConfig("s.h5", "c.h5", preparation="aniso-dense", iso_mu=1.5).validate()


def test_the_strain_routes_throttle_is_the_models_unless_set():
    """The linear law's densification is capped at 150 kPa with a 0.02 floor, so that it ends below
    the 200 kPa hand-over and the isotropization loads instead of unloading (docs/contact-law.md);
    Hertz keeps 300 kPa and 0.1; an explicit value wins, on the command line too."""
    from yade_scripts.stages.compress import cli
    lin = CompressConfig("s.h5", "c.h5", model="linear", preparation="aniso-dense").validate()
    assert (lin.strain_p_cap, lin.strain_throttle_min) == (150e3, 0.02)
    hz = CompressConfig("s.h5", "c.h5", model="hertz", preparation="aniso-dense").validate()
    assert (hz.strain_p_cap, hz.strain_throttle_min) == (300e3, 0.1)
    own = CompressConfig("s.h5", "c.h5", model="linear", preparation="series-r0", strain_p_cap=250e3,
                         strain_throttle_min=0.1).validate()
    assert (own.strain_p_cap, own.strain_throttle_min) == (250e3, 0.1)
    ap = cli.argparse.ArgumentParser()
    cli.add_arguments(ap)
    args = ["--settled", "s.h5", "--out", "c.h5", "--preparation", "aniso-dense", "--model"]
    assert cli.config(ap.parse_args(args + ["linear"])).strain_p_cap == 150e3
    assert cli.config(ap.parse_args(args + ["hertz", "--strain-p-cap-kPa", "150"])).strain_p_cap == 150e3
    with pytest.raises(ParameterError, match="strain_throttle_min=0.001"):
        cli.config(ap.parse_args(args + ["linear", "--strain-throttle-min", "0.001"]))


def test_compress_command_line_refuses_a_bad_preparation_without_yade(tmp_path):
    code = ("import sys; from yade_scripts.stages.compress.cli import main\n"
            "rc = main(['--settled', 'x.h5', '--out', sys.argv[1], '--preparation', 'fast'])\n"
            "print(rc, 'yade' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path / "c.h5")], cwd=ROOT, capture_output=True,
                       text=True, timeout=120, env={**os.environ, "PYTHONPATH": ROOT})
    assert r.stdout.split()[-2:] == ["2", "False"], r.stdout + r.stderr
    assert "allowed: handover, dense" in r.stderr and not os.listdir(tmp_path)


@pytest.mark.parametrize("r", [-2.0, -1.0, -0.4, -0.1, 0.0, 1.0, 3.0])
def test_the_strain_ratio_keeps_the_volumetric_rate(r):
    ez, ex = strain.axis_rates(1.0, r)
    assert ez + 2 * ex == pytest.approx(1.0) and ex == pytest.approx(r * ez)
    assert (ez < 0) == (r < -0.5)        # below −1/2 the vertical walls move out


def test_isotropic_goals_never_reverse_the_deviator():
    start, P = (150e3, 250e3), 200e3
    lat, z = strain.isotropic_goals(start, P, 0.0, np.array([150e3, 150e3, 250e3]))
    assert (lat, z) == pytest.approx(start)
    # the lateral goal may not pass the vertical stress on the way
    lat, z = strain.isotropic_goals(start, P, 0.5, np.array([150e3, 150e3, 170e3]))
    assert z == pytest.approx(math.sqrt(250e3 * 200e3)) and lat == pytest.approx(min(math.sqrt(150e3 * 200e3), 170e3))
    assert strain.isotropic_goals(start, P, 1.0, np.zeros(3)) == pytest.approx((P, P))
    lat, z = strain.isotropic_goals((250e3, 150e3), P, 0.5, np.array([160e3, 160e3, 150e3]))
    assert z <= 160e3


def test_dilation_factor():
    assert loose.dilation_factor(0.64, 0.55) == pytest.approx((0.64 / 0.55) ** (1 / 3))
    assert loose.dilation_factor(0.50, 0.55) == 1.0


def test_linear_stiffness_matches_hertz_at_the_stated_pressure():
    """k_n of the linear law (E_lin d/2 for two equal spheres) is Hertz's tangent k_n of the mean
    contact force at 800 kPa: the closed form E_lin = 2 p (3π/(2 Z φ))^(1/3) (E*/p)^(2/3)."""
    g, p, zphi = models.GLASS, models.LINEAR_MATCH_PRESSURE, models.LINEAR_MATCH_ZPHI
    e_star = g.young / (2 * (1 - g.nu ** 2))
    closed = 2 * p * (3 * math.pi / (2 * zphi)) ** (1 / 3) * (e_star / p) ** (2 / 3)
    assert models.linear_young() == pytest.approx(closed, rel=1e-12)
    assert models.linear_young() == pytest.approx(1.694e9, rel=1e-3)
    for d in (1e-4, 3e-4, 1e-2):     # every size: κ = k_n/(p d) is size-free
        f = models.mean_contact_force(p, d)
        delta = (3 * f / (4 * e_star * math.sqrt(d / 4))) ** (2 / 3)      # Hertz: F = (4/3) E* √R* δ^1.5
        k_hertz = 2 * e_star * math.sqrt(d / 4 * delta)
        assert models.hertz_normal_stiffness(f, d) == pytest.approx(k_hertz, rel=1e-12)
        assert models.linear_young() * d / 2 == pytest.approx(k_hertz, rel=1e-12)
    assert models.get("linear").young_parameter() == models.linear_young()
    assert models.get("hertz").young_parameter() == g.young


def test_triaxial_ramp_length_from_its_rate():
    c = TriaxialConfig("c.h5", "t.h5", 5e6, model="hertz", ramp_steps_per_decade=10_000)
    assert c.consolidation == "ramp" and c.ramp_steps(200e3) == round(10_000 * math.log10(25))
    assert c.ramp_steps(5e6) == 0
    assert TriaxialConfig("c.h5", "t.h5", 100e3, model="hertz").ramp_steps(200e3) == round(
        TriaxialConfig.ramp_steps_per_decade * math.log10(2))
    s = TriaxialConfig("c.h5", "t.h5", 5e6, model="hertz", consolidation="step")
    assert s.ramp_steps(200e3) == 0
    assert TriaxialConfig("c.h5", "t.h5", 5e6, model="hertz", confine_ramp_steps=0).consolidation == "step"
    assert TriaxialConfig("c.h5", "t.h5", 5e6, model="hertz", confine_ramp_steps=777).ramp_steps(1e3) == 777
    assert TriaxialConfig("p.h5", "t.h5", 5e6, model="hertz", preparation="none").consolidation == "step"


def test_a_bad_consolidation_is_refused_naming_the_allowed_values():
    with pytest.raises(ParameterError, match=r"CONSOLIDATION='slow' is unknown; allowed: ramp, step"):
        TriaxialConfig("c.h5", "t.h5", 8e5, model="hertz", consolidation="slow")._validate_confinement()
    with pytest.raises(ParameterError, match="CONSOLIDATION=step"):
        TriaxialConfig("c.h5", "t.h5", 8e5, model="hertz", consolidation="step",
                       confine_ramp_steps=100)._validate_confinement()
    with pytest.raises(ParameterError, match="ramp_steps_per_decade"):
        TriaxialConfig("c.h5", "t.h5", 8e5, model="hertz", ramp_steps_per_decade=5)._validate_confinement()


def test_states_table_round_trip(tmp_path):
    row = {"preparation": "aniso-dense", "packing": "aniso", "model": "hertz", "N": 2000, "seed": 1,
           "phi_box": 0.59, "phi_bulk": 0.636, "Z": 5.1, "Z_nonrattler": 5.2, "fabric_eps": 0.03,
           "sliding_fraction": 0.004, "p_Pa": 2e5, "settle_steps": 14501, "compress_steps": 52000,
           "compress_wall_s": 300.0, "product": "runs/x/compressed-aniso-dense.h5",
           "command": states.command("aniso-dense", 2000, 1, "hertz")}
    path = str(tmp_path / "states.csv")
    states.write([row, {**row, "seed": 2, "fabric_eps": 0.04}], path)
    got = states.read(path)
    assert [r["seed"] for r in got] == [1, 2] and got[0]["phi_bulk"] == pytest.approx(0.636)
    assert open(path).readline().strip().split(",") == list(states.COLUMNS)
    assert got[0]["command"] == "make compress PREPARATION=aniso-dense N=2000 SEED=1 MODEL=hertz"
    assert states.command("handover", 2000, 3, "linear", "iso") == \
        "make compress PREPARATION=handover PACKING=iso N=2000 SEED=3 MODEL=linear"
    txt = states.text(got)
    assert "aniso-dense" in txt and "0.0350 ± 0.0050 (SE)" in txt


def test_states_keep_carries_the_committed_rows_not_at_hand(tmp_path):
    """``--keep``: a committed row whose state is not under RUNS stays, one at hand replaces its
    own (matched on preparation, packing, model, N and seed), and without it the table holds
    the runs at hand only."""
    base = {"preparation": "aniso-dense", "packing": "aniso", "model": "linear", "N": 2000, "seed": 1,
            "phi_box": 0.59, "phi_bulk": 0.635, "Z": 4.4, "Z_nonrattler": 4.7, "fabric_eps": -0.021,
            "sliding_fraction": 0.007, "p_Pa": 2e5, "settle_steps": 21001, "compress_steps": 126942,
            "compress_wall_s": 1146.0, "product": "old.h5", "command": "c"}
    hand = {**base, "fabric_eps": 0.049, "product": "new.h5"}
    kept = [base, {**base, "seed": 2}, {**base, "model": "hertz"}, {**base, "preparation": "handover", "packing": "iso"}]
    got = states.carried([hand], kept)
    assert len(got) == 4 and [r["product"] for r in got if r["seed"] == 1 and r["model"] == "linear"
                              and r["preparation"] == "aniso-dense"] == ["new.h5"]
    path = str(tmp_path / "states.csv")
    states.write(kept, path)
    assert states.main(["--preparations", "aniso-dense", "--runs", str(tmp_path / "none"), "--out", path, "--keep"]) == 0
    assert len(states.read(path)) == 4
    assert states.main(["--preparations", "aniso-dense", "--runs", str(tmp_path / "none"), "--out", path]) == 0
    assert states.read(path) == []


def test_states_refuses_an_unknown_preparation(tmp_path, capsys):
    assert states.main(["--preparations", "fast", "--runs", str(tmp_path), "--out", str(tmp_path / "s.csv")]) == 2
    assert "STATES_PREPARATIONS='fast' is unknown; allowed: handover" in capsys.readouterr().err
