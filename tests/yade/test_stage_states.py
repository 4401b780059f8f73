"""The stages' products hold the states they describe: every state measure they report is
recomputed from the stored positions and contacts alone (postprocess.state), on a 250-sphere
Powell deposit settled, compressed (the hand-over) and sheared at 800 kPa."""
import numpy as np
import pytest

from postprocess import state
from postprocess.contract import conventions as C
from postprocess.contract import measures as ms
from postprocess.contract import schema
from postprocess.contract.h5md import Product

pytestmark = pytest.mark.yade
#: the tolerances the issue asks for (φ and Z to 1e-6, ε to 1e-6); postprocess.state's own are these
ASKED = {"phi_box": 1e-6, "phi_bulk": 1e-6, "coordination": 1e-6, "coordination_nonrattler": 1e-6,
         "fabric_eps": 1e-6}


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    """Packing → settled → compressed → triaxial products of one small scene (~1–2 min)."""
    from yade_scripts.packing import powell
    from yade_scripts.packing.product import write_product
    from yade_scripts.stages.compress import run_compress
    from yade_scripts.stages.settle import run_settle
    from yade_scripts.stages.skeleton import RunControl
    from yade_scripts.stages.triaxial import TriaxialConfig, TriaxialStage
    d = tmp_path_factory.mktemp("states")
    c, r, lo, hi = powell.generate(250, 2)
    periodic = (True, True, False)
    write_product(str(d / "pk.h5"), c, r, lo, hi, periodic,
                  dict(algorithm="powell-sequential-deposition", N=250, seed=2, D_mean=3e-4),
                  ms.packing_summary(c, r, lo, hi, periodic=periodic))
    run_settle(str(d / "pk.h5"), str(d / "settled.h5"), quiet=True)
    run_compress(str(d / "settled.h5"), str(d / "compressed.h5"), quiet=True)
    cfg = TriaxialConfig(str(d / "compressed.h5"), str(d / "triax.h5"), 800e3, inertial_number=1e-3,
                         max_strain=0.012, record_strain=5e-4).validate()
    TriaxialStage(cfg, RunControl(quiet=True)).run()      # names its elastic limit's state itself
    return {k: str(d / f"{k}.h5") for k in ("settled", "compressed", "triax")}


@pytest.mark.parametrize("product, names", [("settled", ["final"]), ("compressed", ["final"]),
                                            ("triax", ["confined", "elastic_limit", "peak", "final"])])
def test_every_reported_state_measure_is_recomputed_from_the_stored_state(chain, product, names):
    results = state.check(chain[product])
    assert [r["state"] for r in results] == names
    assert state.failures(results) == []
    for r in results:
        assert r["recomputed"]["sliding_column_agrees"]
        for m, d in r["worst"].items():
            assert d <= ASKED.get(m, state.TOLERANCE[m]), (r["state"], m, d)
    first = results[0]
    kind = {"settled": "settle", "compressed": "compress", "triax": "triaxial"}[product]
    summ = schema.STATE_SUMMARY[kind][first["state"]]
    with Product(chain[product]) as p:
        written = [m for m, k in summ.items() if k in p.summary]
    assert set(written) <= set(first["summary"]) and written      # every summary state measure compared
    if product != "settled":                                      # the records at the state's step too
        assert set(first["record"]) == set(schema.STATE_MEASURES)


def test_the_triaxial_states_are_where_the_product_says(chain):
    with Product(chain["triax"]) as p:
        steps, _, pos = p.series("position", "particles")
        assert list(steps) == sorted(set(steps))                  # one frame per state, in step order
        st = {n: p.state(n) for n in p.states()}
        _, _, sig = p.series("stress")
        rec_steps, _, strain = p.series("strain")
        # the peak is the record of the largest q/p; the elastic limit the first record past its strain
        qp = C.deviator_q(sig) / C.mean_pressure(sig)
        assert st["peak"]["step"] == rec_steps[int(np.argmax(qp))]
        assert st["peak"]["attrs"]["q_over_p"] == pytest.approx(qp.max(), rel=1e-12)
        eq = C.deviatoric_strain(strain)
        k = int(np.searchsorted(rec_steps, st["elastic_limit"]["step"]))
        assert eq[k] >= p.summary["elastic_limit_eps_q"] and st["elastic_limit"]["attrs"]["eps_q"] == eq[k]
        assert st["confined"]["step"] == rec_steps[0]
        assert st["final"]["step"] == steps[-1] > st["peak"]["step"]
        # walls are in the tables with their own ids, as id1
        for s in st.values():
            ids = s["contacts"]["id"]
            walls = ~np.isin(ids[:, 0], s["ids"])
            assert walls.any() and np.isin(ids[walls, 0], s["wall_id"]).all() and np.isin(ids[:, 1], s["ids"]).all()
            assert (s["contacts"]["overlap"] > -1e-12).all()


def test_the_cli_prints_every_state(chain, capsys):
    assert state.main([chain["triax"]]) == 0
    out = capsys.readouterr().out
    for name in ("confined", "elastic_limit", "peak", "final"):
        assert name in out
    assert "within tolerance" in out


@pytest.mark.slow
def test_an_interrupted_shear_keeps_its_states_over_the_resume(chain, tmp_path):
    """SIGTERM in the shear, past its elastic limit and before its peak (a checkpoint with the
    peak so far in its meta), rerun: the product still holds its states, the peak is its record
    of the largest q/p, and every measure agrees."""
    import os
    import re
    import signal
    import subprocess
    import sys
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env = dict(os.environ, PYTHONPATH=root, OMP_NUM_THREADS="1")
    out = str(tmp_path / "cut.h5")
    cmd = [sys.executable, "-m", "yade_scripts.stages.triaxial", "--compressed", chain["compressed"], "--P-kPa", "800",
           "--I", "1e-3", "--max-strain", "0.03", "--record-strain", "5e-4", "--out", out, "--progress-seconds", "1"]
    p = subprocess.Popen(cmd, env=env, cwd=root, stderr=subprocess.PIPE, text=True)
    # this 250-sphere shear peaks near ε_q = 0.014 and stops on its plateau soon after: ε_q 0.005
    # is past the elastic limit (4e-4) and a few progress lines (one a second) before the end
    for line in p.stderr:
        m = re.search(r"ε_q=([0-9.]+)", line)
        if m and float(m.group(1)) >= 0.005 and os.path.exists(out + ".part"):
            break
    p.send_signal(signal.SIGTERM)
    p.communicate(timeout=300)
    assert p.returncode != 0, "the shear ended before it was interrupted: nothing was resumed"
    subprocess.run(cmd + ["--progress-seconds", "60"], env=env, cwd=root, check=True, capture_output=True)
    with Product(out) as prod:
        assert prod.summary["resumed_at_steps"].size == 1
        rec_steps, _, sig = prod.series("stress")
        assert prod.state("peak")["step"] == rec_steps[int(np.argmax(C.deviator_q(sig) / C.mean_pressure(sig)))]
        limit = ["elastic_limit"] if "elastic_limit_q_over_p" in prod.summary else []
        assert prod.states() == ["confined"] + limit + ["peak", "final"]
    assert state.failures(state.check(out)) == []
