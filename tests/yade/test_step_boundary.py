"""The stage stops YADE's loop at a step boundary: whatever follows (a flush, a checkpoint)
sees every step whole.

``O.pause()`` only clears the loop's flag, so ``O.running`` is False while the step in
progress still runs in YADE's thread; a SIGTERM handled right after it flushed the product
while a tick was between two appends, and the rerun refused the ``.part`` ("step/time/value
lengths differ"). Here a PyRunner writes the two halves of a record with a pause between
them, as a tick appending several series does, and the main thread stops the loop at random
moments.
"""
import random
import sys
import time

import pytest

pytestmark = pytest.mark.yade

STEP_HALF_SECONDS = 0.004


@pytest.fixture()
def O(tmp_path):
    from yade_scripts.core.yadeenv import import_yade
    from scenes import loose_scene
    yade = import_yade()
    loose_scene(str(tmp_path / "loose.yade.gz"), n=50)
    O = yade.O
    O.load(str(tmp_path / "loose.yade.gz"))
    main = sys.modules["__main__"]       # a PyRunner's command runs in __main__'s namespace
    main._boundary_records = []
    main._boundary_time = time
    O.engines = [yade.ForceResetter(),
                 yade.PyRunner(iterPeriod=1, command=(
                     "_boundary_records.append(('first', O.iter)); "
                     f"_boundary_time.sleep({STEP_HALF_SECONDS}); "
                     "_boundary_records.append(('second', O.iter))")),
                 yade.NewtonIntegrator()]
    yield O
    O.pause()
    while O.running:
        time.sleep(0.01)


def _stop_at_random_moments(O, stop, times=25):
    """(records cut in half, steps run after ``stop`` returned) over ``times`` stops."""
    import __main__
    rng = random.Random(1)
    halves = moved = 0
    for _ in range(times):
        O.stopAtIter = O.iter + 10 ** 6
        O.run()
        time.sleep(rng.uniform(0.01, 0.03))
        stop(O)
        it, last = O.iter, __main__._boundary_records[-1]
        halves += last[0] != "second"
        time.sleep(4 * STEP_HALF_SECONDS)
        moved += O.iter != it
    return halves, moved


def test_halt_returns_once_the_step_in_progress_is_whole(O):
    from yade_scripts.stages.stepstop import halt
    assert _stop_at_random_moments(O, halt) == (0, 0)


def test_waiting_for_o_running_after_o_pause_does_not_wait_for_the_step(O):
    """The premise: the idiom the stages used before lets the step run on (YADE 2023.02a)."""
    def pause_and_wait(O):
        O.pause()
        while O.running:
            time.sleep(0.001)
    halves, moved = _stop_at_random_moments(O, pause_and_wait)
    assert halves > 0 and moved > 0
