"""Ending YADE's loop at a step boundary, so that what follows sees every step whole.

``O.pause()`` only clears the loop's flag: ``O.running`` is False at once, while the step in
progress (its engines, the stage's tick and the records it appends) runs on in YADE's thread,
so a flush or a checkpoint right after it races that step (a SIGTERM once left a ``.part``
whose series had one more ``step`` than ``time``). YADE tests ``iter == stopAtIter`` after
each step and then ends its loop, setting ``stopAtIter`` to −1; only then is ``O.running``
False. So the stages never call ``O.pause()``: a tick calls :func:`stop_after_this_step`, the
main thread :func:`halt`.
"""
from __future__ import annotations

import time


def stop_after_this_step(O):
    """From a tick (inside a step, in YADE's thread): YADE's loop ends once this step is whole.

    Inside a step ``O.iter`` is still the step's first value.
    """
    O.stopAtIter = O.iter + 1


def halt(O, poll=1e-3):
    """From the main thread: end YADE's loop at a step boundary; return once it has ended.

    The step in progress, if any, finishes whole (engines, tick, records) before this returns,
    which ``O.pause()`` followed by waiting for ``O.running`` does not ensure. The main thread
    cannot know whether a step is in progress, so ``O.stopAtIter`` is kept at the step after
    the current one until the loop ends: set again when the loop passed it (a step ended
    between reading ``O.iter`` and setting it) or a tick moved it.

    Parameters
    ----------
    O : yade.Omega
    poll : float
        Seconds between two looks [s].
    """
    while O.running:
        if O.stopAtIter != O.iter + 1:
            O.stopAtIter = O.iter + 1
        time.sleep(poll)
