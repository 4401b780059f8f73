"""postprocess.consolidation's groups: seeds of one consolidation pooled, other ramps kept apart."""
from postprocess import consolidation as K


def _row(seed, ramp_steps=0, per_decade=0, cons="ramp", P=8e5):
    r = {k: 0.1 for k in K.STATE + K.STRENGTH}
    r.update(preparation="handover", model="hertz", N=2000, seed=seed, P_Pa=P, consolidation=cons,
             ramp_steps=ramp_steps, ramp_steps_per_decade=per_decade, confine_steps=ramp_steps + 100, path="")
    return r


def test_fixed_length_ramps_of_other_lengths_are_not_pooled():
    rows = [_row(1, 5000), _row(2, 5000), _row(1, 10000), _row(1, 0, cons="step")]
    g = K.groups(rows)
    assert sorted(len(v) for v in g.values()) == [1, 1, 2]
    assert "5000 st" in K.text(rows) and "10000 st" in K.text(rows)


def test_ramps_of_one_rate_pool_their_seeds_whatever_their_length():
    # a rate in steps per decade: P = 800 kPa from 200 kPa is 0.6 decade, its steps follow the rate
    rows = [_row(s, 2408 + s, per_decade=4000) for s in (1, 2, 3)]
    assert [len(v) for v in K.groups(rows).values()] == [3]


def test_the_hand_over_of_each_packing_is_its_own_corner_state():
    """Both packings' hand-overs record compaction_end = handover: their rows must not pool."""
    assert K.state_of({"packing": "aniso", "compaction_end": "handover"}) == "aniso-loose"
    assert K.state_of({"packing": "iso", "compaction_end": "handover"}) == "iso-dense"
    assert K.state_of({"packing": "aniso", "compaction_end": "aniso-dense"}) == "aniso-dense"
    rows = [dict(_row(1), preparation=K.state_of({"packing": pk, "compaction_end": "handover"})) for pk in ("aniso", "iso")]
    assert sorted(len(v) for v in K.groups(rows).values()) == [1, 1]
