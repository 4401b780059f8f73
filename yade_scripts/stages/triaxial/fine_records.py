"""The shear's fine records: when they are due, taking and writing them, the curves they keep.

:class:`FineRecords` is made when the shear phase starts (fresh or resumed). It takes a fine
record (:class:`yade_scripts.scene.fine.FineProbe`) at the control tick where one is due
(:func:`~yade_scripts.stages.triaxial.schedule.next_fine_strain`), appends it to the product
without a flush (the next full record's flush, or a checkpoint's, writes it to disk), keeps the
curves the elastic limit is measured on, and switches the contact law's dissipation accounting
off past ``energy_to``. A resumed shear rebuilds its curves from the (truncated) product.

:class:`LiveLimit` measures the elastic limit on these curves while the shear runs, so that the
stage stores the state there (``elastic_limit``, :meth:`TriaxialStage.follow_limit
<yade_scripts.stages.triaxial.stage.TriaxialStage.follow_limit>`) rather than learn it at the end.
"""
from __future__ import annotations

import time

import numpy as np

from postprocess.contract import schema
from postprocess.yieldpoint import curves as CV
from postprocess.yieldpoint import elastic
from postprocess.yieldpoint.results import PlateauNotReached
from yade_scripts.scene.fine import FINE_SERIES, FineProbe, energy_on, friction_dissipation
from yade_scripts.stages.triaxial import creep
from yade_scripts.stages.triaxial.schedule import next_fine_strain

#: the fine series kept in memory, from which the elastic limit's curves are converted
#: (:func:`postprocess.yieldpoint.curves.fine_curves`, as for a product read afterwards)
KEPT = ("fine_strain", "fine_stress", "fine_friction_dissipation", "fine_sliding_interior", "time")


class LiveLimit:
    """The elastic limit measured on the fine records while the shear runs.

    :meth:`update` runs at each full record, before the stage keeps its states. A state can only
    be a full record: the state is the first record whose measure finds the limit (at or past it,
    since the measure reads the fine records up to it), and measures between records would not
    make it an earlier one. It asks the cheap
    :func:`~postprocess.yieldpoint.elastic.product_passed` until the raw indicator has passed its
    level, then measures the limit (:func:`~postprocess.yieldpoint.elastic.product_limit` without
    its bootstrap, which changes the error and not the strain). The record a shear stops at has
    then measured the fine records its ``/summary`` reads. Once those can no longer change (the
    dissipation accounting off, or an interior contact's first sliding seen) it measures once
    more and stops.
    """

    def __init__(self):
        self.passed = self.frozen = False
        self.eps_q = None               # the last measure's ε_q [1] (None: not found)
        self.seconds, self.measures = 0.0, 0

    def update(self, curves, counting, creep_rate=0.0):
        """At a full record.

        Parameters
        ----------
        curves : dict
            The fine records' curves (:data:`postprocess.yieldpoint.curves.CURVES`: arrays).
        counting : bool
            The dissipation is still counted (False: the records the measure reads are final).
        creep_rate : float
            The confined state's creep [1/s] (:func:`yade_scripts.stages.triaxial.creep.rate`).

        Returns
        -------
        float or None
            The limit's ε_q [1] if this call measured it and found it, else None.
        """
        if self.frozen:
            return None
        t0 = time.perf_counter()
        c = [np.asarray(curves[k], float) for k in CV.CURVES]
        if not self.passed:
            self.passed = elastic.product_passed(*c, creep_rate=creep_rate)
        found = None
        if self.passed or not counting:
            found = self.measure(c, creep_rate)
            # the first sliding is the first interior record that slides: later records leave it
            self.frozen = not counting or (self.passed and bool(np.any(np.isfinite(c[-1]))))
        self.seconds += time.perf_counter() - t0
        return found

    def measure(self, c, creep_rate=0.0):
        """The limit's ε_q on the curves ``c`` (arrays in :data:`~postprocess.yieldpoint.curves.CURVES`
        order), or None if not found yet."""
        self.measures += 1
        try:
            yp = elastic.product_limit(*c, n_boot=0, creep_rate=creep_rate)
        except (PlateauNotReached, ValueError):
            yp = None
        self.eps_q = None if yp is None else yp.strain
        return self.eps_q


class FineRecords:
    """The fine records of one shear run (the stage ``st``'s writer, walls, spheres, config, meta)."""

    def __init__(self, st):
        self.st, self.cfg, self.O = st, st.cfg, st.O
        self.probe = FineProbe(st.O, st.walls, st.spheres, st.cfg.interior_depth)
        self.kept = {k: [] for k in KEPT}
        self.seconds, self.n = 0.0, 0
        self.energy = st.meta.get("fine_energy", True)
        self.next = None
        self.live = LiveLimit()
        self._limit = None              # (records, the elastic_limit() answer on them)

    def start(self, faces):
        """The shear's start: the accounting on, the dissipation's zero, the record at ε_q = 0."""
        m = self.st.meta
        self.energy = bool(self.cfg.energy_to > 0) and energy_on(self.O, True)
        m["fine_energy"] = self.energy
        m["fine_d0"] = friction_dissipation(self.O)
        if self.cfg.fine_ratio:
            self.take(faces, 0.0)

    def resume(self):
        """A resumed shear: the curves back from the product, the next record's strain, the
        dissipation's zero."""
        w, m = self.st.writer, self.st.meta
        got = {k: w.series(k) for k in FINE_SERIES}
        if got["fine_strain"] is not None and len(got["fine_strain"][1]):
            steps = got["fine_strain"][0]
            times = w.f[schema.series_path("observables", "fine_strain")]["time"][()]
            for k in range(len(steps)):
                self.add({n: got[n][1][k] for n in FINE_SERIES if got[n] is not None}, float(times[k]))
        c = self.curves()
        last_eq = float(c["eps_q"][-1]) if len(c["eps_q"]) else 0.0
        if self.cfg.fine_ratio:
            self.next = next_fine_strain(last_eq, self.cfg.record_strain, self.cfg.fine_ratio, self.cfg.fine_from)
        if self.energy and last_eq < self.cfg.energy_to:
            energy_on(self.O, True)
        # YADE's dissipation counter starts again near 0 in a reloaded scene (and a checkpoint saved
        # before the shear's start has no zero): the zero is set so that D goes on from the last
        # fine record (the dissipation between that record and the checkpoint is lost)
        last = float(c["dissipation"][-1]) if len(c["dissipation"]) else 0.0
        m["fine_d0"] = friction_dissipation(self.O) - (last if np.isfinite(last) else 0.0)

    def maybe(self, faces, eq):
        """Take a fine record at this tick if one is due (timed in :attr:`seconds`)."""
        if self.next is not None and eq >= self.next:
            t0 = time.perf_counter()
            self.take(faces, eq)
            self.seconds += time.perf_counter() - t0
        if self.energy and eq > self.cfg.energy_to:
            energy_on(self.O, False)           # its cost per step is gone; the records say NaN from here
            self.energy = self.st.meta["fine_energy"] = False

    def at_record(self):
        """At a full record, before the stage keeps its states: the elastic limit on every fine
        record so far (:class:`LiveLimit`), handed to the stage if found."""
        eps_q = self.live.update(self.curves(), self.energy, creep.rate(self.st.meta))
        if eps_q is not None:
            self.st.follow_limit(eps_q)

    def take(self, faces, eq):
        """Record the state now (no flush) and schedule the next."""
        O, m = self.O, self.st.meta
        D = friction_dissipation(O) - m["fine_d0"] if self.energy else float("nan")
        obs = self.probe.record(faces, self.st.L0, D)
        step, t = int(O.iter), float(O.time)
        for k, v in obs.items():
            self.st.writer.append(k, step, t, v)
        self.add(obs, t)
        self.n += 1
        self.next = next_fine_strain(eq, self.cfg.record_strain, self.cfg.fine_ratio, self.cfg.fine_from)

    def add(self, obs, t):
        """Keep one fine record's series (:data:`KEPT`) at time ``t`` [s]."""
        for k in KEPT[:-2]:
            self.kept[k].append(obs[k])
        self.kept["fine_sliding_interior"].append(float(obs.get("fine_sliding_interior", np.nan)))
        self.kept["time"].append(t)

    def curves(self):
        """The elastic limit's curves of the records so far (:func:`postprocess.yieldpoint.curves.fine_curves`)."""
        k = self.kept
        return CV.fine_curves(k["fine_strain"], k["fine_stress"], k["fine_friction_dissipation"], self.st.L0,
                              k["time"], k["fine_sliding_interior"])

    def elastic_limit(self):
        """The product's elastic limit on these curves (:func:`postprocess.yieldpoint.elastic.product_limit`):
        (YieldPoint or None, why not or None). Kept until a record is added: the end of the shear
        asks twice (its state, its ``/summary``), and the bootstrap is the cost."""
        n = len(self.kept["time"])
        if self._limit is None or self._limit[0] != n:
            c = self.curves()
            try:
                got = elastic.product_limit(**c, creep_rate=creep.rate(self.st.meta)), None
            except (PlateauNotReached, ValueError) as e:
                got = None, str(e)
            self._limit = (n, got)
        return self._limit[1]

    def summary(self):
        """``/summary`` entries: the elastic limit (``elastic_limit_*``) and the records' count and cost."""
        yp, why = self.elastic_limit()
        s = {"shear_fine_records": len(self.kept["time"]), "shear_fine_records_last_run": self.n,
             "shear_fine_seconds_last_run": self.seconds, "shear_limit_seconds_last_run": self.live.seconds,
             "shear_limit_measures_last_run": self.live.measures}
        s.update(elastic.summary_entries(yp, why))
        return s
