"""The shear's fine records: when they are due, taking and writing them, the curves they keep.

:class:`FineRecords` is made when the shear phase starts (fresh or resumed). It takes a fine
record (:class:`yade_scripts.scene.fine.FineProbe`) at the control tick where one is due
(:func:`~yade_scripts.stages.triaxial.schedule.next_fine_strain`), appends it to the product
without a flush (the next full record's flush, or a checkpoint's, writes it to disk), keeps the
curves the elastic limit is measured on, and switches the contact law's dissipation accounting
off past ``energy_to``. A resumed shear rebuilds its curves from the (truncated) product.
"""
from __future__ import annotations

import time

import numpy as np

from postprocess.contract import conventions as C
from postprocess.contract import schema
from postprocess.yieldpoint import elastic
from postprocess.yieldpoint.results import PlateauNotReached
from yade_scripts.scene.fine import FINE_SERIES, FineProbe, energy_on, friction_dissipation
from yade_scripts.stages.triaxial.schedule import next_fine_strain

#: the in-memory curves: name -> the fine series it comes from
CURVES = ("eq", "q", "p", "qT", "t", "D", "V", "s", "si")


class FineRecords:
    """The fine records of one shear run (the stage ``st``'s writer, walls, spheres, config, meta)."""

    def __init__(self, st):
        self.st, self.cfg, self.O = st, st.cfg, st.O
        self.probe = FineProbe(st.O, st.walls, st.spheres, st.cfg.interior_depth)
        self.curves = {k: [] for k in CURVES}
        self.seconds, self.n = 0.0, 0
        self.energy = st.meta.get("fine_energy", True)
        self.next = None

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
        last_eq = self.curves["eq"][-1] if self.curves["eq"] else 0.0
        if self.cfg.fine_ratio:
            self.next = next_fine_strain(last_eq, self.cfg.record_strain, self.cfg.fine_ratio, self.cfg.fine_from)
        if self.energy and last_eq < self.cfg.energy_to:
            energy_on(self.O, True)
        # YADE's dissipation counter starts again near 0 in a reloaded scene (and a checkpoint saved
        # before the shear's start has no zero): the zero is set so that D goes on from the last
        # fine record (the dissipation between that record and the checkpoint is lost)
        last = self.curves["D"][-1] if self.curves["D"] else 0.0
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
        """Append one fine record's values to the curves."""
        sig, c = obs["fine_stress"], self.curves
        c["eq"].append(float(C.deviatoric_strain(obs["fine_strain"])))
        c["q"].append(float(C.deviator_q(sig)))
        c["p"].append(float(C.mean_pressure(sig)))
        c["qT"].append(float(C.deviator_q(obs["fine_stress_tangential"])))
        c["t"].append(t)
        c["D"].append(float(obs["fine_friction_dissipation"]))
        c["V"].append(float(np.prod(self.st.L0 * np.exp(obs["fine_strain"]))))
        c["s"].append(float(obs["fine_sliding_fraction"]))
        c["si"].append(float(obs.get("fine_sliding_interior", np.nan)))

    def elastic_limit(self):
        """The product's elastic limit on these curves (:func:`postprocess.yieldpoint.elastic.product_limit`):
        (YieldPoint or None, why not or None)."""
        c = {k: np.asarray(v, float) for k, v in self.curves.items()}
        try:
            return elastic.product_limit(c["eq"], c["q"], c["p"], c["t"], c["D"], c["V"], c["si"]), None
        except (PlateauNotReached, ValueError) as e:
            return None, str(e)

    def summary(self):
        """``/summary`` entries: the elastic limit (``elastic_limit_*``) and the records' count and cost."""
        yp, why = self.elastic_limit()
        s = {"shear_fine_records": len(self.curves["eq"]), "shear_fine_records_last_run": self.n,
             "shear_fine_seconds_last_run": self.seconds}
        s.update(elastic.summary_entries(yp, why))
        return s
