"""SIGINT and SIGTERM for a stage's whole life: a clean stop, exit status 130, a state to resume.

A signal cannot stop YADE's C++ at any point, and a Python exception raised at any point
could leave a half-written record or checkpoint behind. So while a stage runs
(:func:`whole_life`, entered by :func:`yade_scripts.stages.skeleton.exit_status` and
:meth:`yade_scripts.stages.skeleton.Stage.run`) the first SIGINT or SIGTERM

* inside a phase's loop (:func:`in_loop`: the main thread only waits for YADE's thread)
  raises :class:`Interrupted` at once: the :class:`~yade_scripts.stages.skeleton.Runner`
  pauses the loop at a step boundary, checkpoints and says so;
* anywhere else (the YADE import, loading the scene, the records between two phases, the
  summary) is kept (:func:`pending`) and acted on at the next safe point: the start of a
  phase's loop or the boundary between two phases (checkpoint, message, :class:`Interrupted`),
  or just before the summary (message, :class:`Interrupted`; the last checkpoint resumes it).
  A signal arriving once the summary is written lets the stage finish its product (seconds).

A second signal while one is pending raises :class:`Interrupted` at once (the user insists);
the stage then stops where it is, and a rerun resumes from its last checkpoint, or starts
over if it wrote none. Either way the command exits with status 130.
"""
from __future__ import annotations

import os
import signal
import threading
from contextlib import contextmanager

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_STATE = {"pending": None, "loop": False, "depth": 0}


class Interrupted(KeyboardInterrupt):
    """SIGINT/SIGTERM: the stage stopped (checkpointed, if it could); rerun to resume.

    Attributes
    ----------
    reported : bool
        The stage already said where it stopped (else :func:`~yade_scripts.stages.skeleton.exit_status` does).
    """

    reported = False


def _on_signal(signum, _frame):
    name = signal.Signals(signum).name
    if _STATE["loop"] or _STATE["pending"] is not None:
        raise Interrupted(name)
    _STATE["pending"] = name


@contextmanager
def whole_life():
    """Install the stage's SIGINT/SIGTERM handler for the ``with`` block (nested blocks share
    the outermost's; from a thread other than the main one nothing is installed)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    outer = _STATE["depth"] == 0
    old = {}
    if outer:
        _STATE["pending"] = None
        old = {s: signal.signal(s, _on_signal) for s in SIGNALS}
    _STATE["depth"] += 1
    try:
        yield
    finally:
        _STATE["depth"] -= 1
        if outer:
            for s, h in old.items():
                signal.signal(s, h)
            _STATE["pending"] = None


def pending():
    """The name of the signal waiting for the next safe point (``"SIGTERM"``), or None."""
    return _STATE["pending"]


@contextmanager
def in_loop():
    """A phase's loop: a signal raises :class:`Interrupted` at once, and one already pending on entry."""
    if _STATE["pending"] is not None:
        raise Interrupted(_STATE["pending"])
    _STATE["loop"] = True
    try:
        yield
    finally:
        _STATE["loop"] = False


def reported(exc):
    """``exc`` (an :class:`Interrupted`) marked as said."""
    exc.reported = True
    return exc


@contextmanager
def noted(sigs):
    """For the ``with`` block: ``sigs`` noted in the yielded list instead of acted on (a process
    that waits for a child which handles them itself). A handler, unlike an ignored signal, is
    back to the default in a child from its exec on."""
    got = []
    old = {s: signal.signal(s, lambda signum, _frame: got.append(signum)) for s in sigs}
    try:
        yield got
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def forward(got, pid):
    """Send ``pid`` the first signal noted in ``got`` so far (one sent to the process group
    between the child's fork and its exec reached no handler of the child's)."""
    if got:
        try:
            os.kill(pid, got[0])
        except ProcessLookupError:
            pass
