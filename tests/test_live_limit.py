"""The elastic limit followed while the shear runs (no YADE): the fine records' LiveLimit on a
synthetic record fed one record at a time, and the triaxial stage's bookkeeping of the state it
names (follow_limit while shearing, settle_limit at the end). New: neither existed before.
"""
import numpy as np
import pytest

from postprocess.yieldpoint import curves as CV
from postprocess.yieldpoint import elastic
from postprocess.yieldpoint.synthetic import elastic_limit_record
from yade_scripts.stages import states
from yade_scripts.stages.triaxial import stage as triaxial_stage
from yade_scripts.stages.triaxial.fine_records import LiveLimit

RATE = 0.1       # strain rate of the synthetic record's clock [1/s]
ARGS = CV.CURVES


def record(seed=1):
    """The fine curves of a synthetic shear to ε_q = 5e-3 (its limit at q/p ≈ 0.05, DEM-like noise)."""
    r = elastic_limit_record(seed=seed, n=320, eps_max=5e-3, noise_q=1e-3, noise_p=3e-4, noise_s=3e-3,
                             noise_w=3e-7, phi=0.3, G0_over_p=300.0, q_over_p_yield=0.05)
    n = r.eps_q.size
    return {"eps_q": r.eps_q, "q": r.q, "p": r.p, "time": r.eps_q / RATE, "dissipation": r.dissipation,
            "volume": np.full(n, r.volume), "sliding_interior": np.full(n, np.nan)}


def feed(full, live, record_every=20):
    """Feed ``full`` fine record by fine record, a full record (:meth:`LiveLimit.update`) every
    ``record_every``, the last one after the counting ended; return {fine records: ε_q found}
    and the fine record count of the first measure."""
    c = {k: [] for k in ARGS}
    found, first = {}, None
    n = full["eps_q"].size
    for i in range(n):
        for k in ARGS:
            c[k].append(full[k][i])
        if i % record_every == 0 or i == n - 1:
            got = live.update(c, i < n - 1)
            if live.measures and first is None:
                first = i + 1
            if got is not None:
                found[i + 1] = got
    return found, first


def test_the_live_limit_ends_at_the_products_final_limit_and_stops():
    full = record()
    live = LiveLimit()
    found, _ = feed(full, live)
    final = elastic.product_limit(*(full[k] for k in ARGS))
    assert found and found[max(found)] == final.strain == live.eps_q
    assert live.frozen
    n = live.measures
    assert live.update({k: list(v) for k, v in full.items()}, False) is None and live.measures == n


def test_it_measures_only_once_the_raw_indicator_has_passed():
    full = record()
    live = LiveLimit()
    found, first = feed(full, live, record_every=1)
    n = full["eps_q"].size
    gate = next(i for i in range(1, n + 1) if elastic.product_passed(*(full[k][:i] for k in ARGS)))
    assert first == gate and live.measures == n - gate + 1          # none before the gate, then at each
    # what it found at each record is the measure on the records so far
    for i, eps in list(found.items())[::25]:
        assert eps == elastic.product_limit(*(full[k][:i] for k in ARGS), n_boot=0).strain


def test_the_first_sliding_is_final_once_seen():
    full = record()
    full["sliding_interior"] = np.where(full["eps_q"] > 1e-3, 0.5, 0.0)
    live = LiveLimit()
    found, _ = feed(full, live)
    assert live.frozen and len(found) == 1
    assert list(found.values()) == [elastic.first_sliding(full["eps_q"], full["q"], full["p"], full["sliding_interior"]).strain]


def bare_stage(meta):
    """A triaxial stage with only its meta (what follow_limit and settle_limit read)."""
    st = triaxial_stage.TriaxialStage.__new__(triaxial_stage.TriaxialStage)
    st.meta = meta
    return st


def kept_at(eps_q):
    return {states.KEPT: {"elastic_limit": {"attrs": {"eps_q": eps_q}}}}


def test_follow_limit_requests_the_first_record_past_it_unless_the_kept_one_is():
    st = bare_stage({})
    st.follow_limit(1e-3)
    assert st.meta["state_targets"]["elastic_limit"] == {"eps_q": 1e-3, "step": None}
    st = bare_stage(kept_at(1.5e-3))
    st.name_state("elastic_limit", eps_q=2e-3)
    st.follow_limit(1.2e-3)                      # the kept record is past it: no later one
    assert "elastic_limit" not in st.meta["state_targets"]
    st.follow_limit(1.6e-3)                      # moved past the kept record: replace it
    assert st.meta["state_targets"]["elastic_limit"]["eps_q"] == 1.6e-3


@pytest.mark.parametrize("kept, limit, late, stays", [(2e-3, 1e-3, False, True), (1e-3, 2e-3, True, False),
                                                       (1e-3, None, False, False), (None, 1e-3, True, False)])
def test_settle_limit_keeps_a_state_only_at_or_past_the_final_limit(kept, limit, late, stays):
    st = bare_stage(kept_at(kept) if kept is not None else {})
    st.name_state("elastic_limit", eps_q=5e-3)
    yp = None if limit is None else elastic.result("dissipation:0.0001", 3, limit, 0.05, 0.01, 40e3, 800e3, 0.0,
                                                    10, {})
    assert st.settle_limit(yp) is late
    assert ("elastic_limit" in st.meta.get(states.KEPT, {})) is stays
    assert "elastic_limit" not in st.meta["state_targets"]
