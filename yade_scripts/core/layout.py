"""Where every product lives: the one definition of the run-folder layout.

A run is identified by what went into it, and its folder says so::

    <root>/packings/<packing>-N<N>-s<seed>.h5                 named packings (generated)
    <root>/<packing>-N<N>-s<seed>[-<boundary>]/               a run folder
    <root>/user-<stem>-<sha12>[-<boundary>]/                  a user's packing, keyed by content
        <model>[-<prep>]/settled.h5                           settle
        <model>[-<prep>]/compressed[-<end>].h5                compress (end: the model's default
                                                              compaction end is unnamed)
        <model>[-<prep>]/compressed-<name>.h5                 a named preparation (PREPARATION=<name>:
                                                              dense, aniso-dense, iso-loose, series-r<r>)
        <model>[-<prep>]/triax_P<kPa>_I<I>.h5 (.json, .png)   triaxial of the hand-over state, ramped to P
        <model>[-<prep>]/triax_P<kPa>_I<I>_<name>.h5          triaxial of a named preparation's state
        <model>[-<prep>]/triax_P<kPa>_I<I>[_<name>][_step][_rotations-blocked].h5   the same confined
                                                              by a step to P (CONSOLIDATION=step), with
                                                              the rotations blocked

The settled heap is shared by every preparation of its packing (they all start from the same
heap); every product after it carries the preparation's product name
(:mod:`yade_scripts.core.preparations`) unless it is the hand-over's: ``aniso-loose`` and
``iso-dense`` are the hand-over of their packing and share its products.

Parameter values are written in one canonical form (:func:`fmt_kPa`, :func:`fmt_I`), so
``P=800`` and ``P=800.0``, ``I=0.001`` and ``I=1e-3`` name the same product. A user's
packing gets a folder named by the SHA-256 of its content, so two different files called
``pk.h5`` never share results, and a file edited in place gets a new folder.

The Makefile asks this module for its paths (``python -m yade_scripts.core.layout make-vars``);
the batch runners and the study use :class:`Run` directly. Nothing else builds a path.
"""
from __future__ import annotations

import argparse
import hashlib
import os
import sys
import tempfile
from dataclasses import dataclass

from postprocess.contract import units
from yade_scripts.core import preparations
from yade_scripts.core.errors import ParameterError

#: boundary conditions of the DEM cell (``BOUNDARY=``); the first is the default
BOUNDARIES = ("walls", "periodic")
#: preparations of the tested state (``PREP=``); the first is the default (settle, then compress)
PREPS = ("settle+compress", "none")
#: named preparations of the compressed state (``PREPARATION=``, table column ``preparation``); the
#: first is the default, the load hand-over (:mod:`yade_scripts.core.preparations`)
PREPARATIONS = preparations.NAMES
#: the isotropic loading from the prepared state to P (``CONSOLIDATION=``, table column
#: ``consolidation``); the first is the default: a geometric ramp, or a step of the wall goals
CONSOLIDATIONS = ("ramp", "step")
#: the spheres' rotations (``ROTATIONS=``); blocked is a verification aid (docs/own-packing.md), in its own folder
ROTATIONS = ("free", "blocked")
#: named packings and their generator modules
NAMED_PACKINGS = ("aniso", "iso")
#: the output root unless ``RUNS`` says otherwise
DEFAULT_ROOT = "runs"
#: a run's parameters when a table cell says ``*`` or a make variable is not given (SI: P in
#: Pa); the Makefile's ``VAR ?= value`` lines say the same (``tests/test_layout.py`` checks)
DEFAULTS = {"P": 800e3, "I": 1e-3, "packing": "aniso", "N": 2000, "seed": 1, "model": "hertz",
            "boundary": BOUNDARIES[0], "prep": PREPS[0], "preparation": PREPARATIONS[0],
            "consolidation": CONSOLIDATIONS[0]}


def fmt_kPa(P):
    """Canonical text of a pressure given in Pa, in kPa: 800e3 → ``"800"``, 812.5e3 → ``"812.5"``."""
    return f"{units.kPa(float(P)):.12g}"


def fmt_I(I):
    """Canonical text of an inertial number: mantissa and exponent, 1e-3 → ``"1e-3"``, 2.5e-4 → ``"2.5e-4"``."""
    m, e = f"{float(I):.10e}".split("e")
    return f"{m.rstrip('0').rstrip('.')}e{int(e)}"


def content_hash(path, n=12):
    """First ``n`` hex digits of the SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:n]


@dataclass(frozen=True)
class Run:
    """The identity of one run folder and the paths of its products.

    Parameters
    ----------
    packing : str
        ``"aniso"``, ``"iso"`` or the path of a packing product (``.h5``).
    N, seed : int
        Size and seed of a named packing (ignored for a user's packing's folder name).
    model : str
        Contact model (``MODEL=``; :mod:`yade_scripts.scene.models` checks it).
    boundary : str
        One of :data:`BOUNDARIES`.
    prep : str
        One of :data:`PREPS`.
    root : str
        Output root (``RUNS=``).
    rotations : str
        One of :data:`ROTATIONS`.
    preparation : str
        One of :data:`PREPARATIONS` (all but ``handover`` need ``prep = settle+compress`` and
        walls; a corner or series member its own packing).
    consolidation : str
        One of :data:`CONSOLIDATIONS`: how the triaxial test loads the prepared state to P.

    Raises
    ------
    ValueError
        A preparation that is not one of :data:`PREPARATIONS`, or one that does not fit the
        packing, ``prep`` or ``boundary`` (naming ``PREPARATION``); a consolidation that is not
        one of :data:`CONSOLIDATIONS` (naming ``CONSOLIDATION``).
    """

    packing: str = "aniso"
    N: int = 2000
    seed: int = 1
    model: str = "hertz"
    boundary: str = BOUNDARIES[0]
    prep: str = PREPS[0]
    root: str = DEFAULT_ROOT
    rotations: str = ROTATIONS[0]
    preparation: str = PREPARATIONS[0]
    consolidation: str = CONSOLIDATIONS[0]

    def __post_init__(self):
        check_preparation(self.preparation, self.prep, self.boundary, self.packing)
        check_consolidation(self.consolidation)

    @property
    def user(self):
        """True for a user's packing file."""
        return self.packing not in NAMED_PACKINGS

    def packing_file(self):
        if self.user:
            return self.packing
        return os.path.join(self.root, "packings", f"{self.packing}-N{int(self.N)}-s{int(self.seed)}.h5")

    def dir(self):
        if self.user:
            stem = os.path.splitext(os.path.basename(self.packing))[0].replace(" ", "_")
            name = f"user-{stem}-{content_hash(self.packing)}"
        else:
            name = f"{self.packing}-N{int(self.N)}-s{int(self.seed)}"
        if self.boundary != BOUNDARIES[0]:
            name += f"-{self.boundary}"
        return os.path.join(self.root, name)

    def model_dir(self):
        sub = self.model if self.prep == PREPS[0] else f"{self.model}-{self.prep.replace('+', '-')}"
        return os.path.join(self.dir(), sub)

    def settled(self):
        return os.path.join(self.model_dir(), "settled.h5")

    def compressed(self, end=None):
        """The compressed product of the run's preparation; ``end`` (``"walls"`` or ``"servo"``)
        instead names the strain-rate compaction ended that way, ``compressed-<end>.h5`` (the
        study's knob; never the preparation's own product)."""
        if end is not None:
            return os.path.join(self.model_dir(), f"compressed-{end}.h5")
        product = preparations.get(self.preparation).product
        if product != PREPARATIONS[0]:
            return os.path.join(self.model_dir(), f"compressed-{product}.h5")
        return os.path.join(self.model_dir(), "compressed.h5")

    def triaxial(self, P, I):
        """The triaxial product at mean pressure ``P`` [Pa] and inertial number ``I`` (the
        prepared state is shared: the consolidation and the rotations matter from the
        confinement on); a preparation or consolidation other than the default is named in the
        file name, so two of them never share a product."""
        product = preparations.get(self.preparation).product
        tail = "" if product == PREPARATIONS[0] else f"_{product}"
        if self.prep == PREPS[0] and self.consolidation != CONSOLIDATIONS[0]:
            tail += f"_{self.consolidation}"
        tail += "" if self.rotations == ROTATIONS[0] else f"_rotations-{self.rotations}"
        return os.path.join(self.model_dir(), f"triax_P{fmt_kPa(P)}_I{fmt_I(I)}{tail}.h5")

    @classmethod
    def from_row(cls, row, root=DEFAULT_ROOT):
        """The run of an evaluated table row (columns packing, N, seed, model[, boundary, prep,
        preparation, consolidation])."""
        keys = ("packing", "N", "seed", "model", "boundary", "prep", "preparation", "consolidation")
        kw = {k: row[k] for k in keys if k in row and row[k] is not None}
        for k in ("N", "seed"):
            if k in kw:
                kw[k] = int(kw[k])
        return cls(root=root, **kw)


def check_preparation(preparation, prep=PREPS[0], boundary=BOUNDARIES[0], packing=None):
    """``preparation`` if it is one of :data:`PREPARATIONS` and fits ``prep``, ``boundary`` and ``packing``.

    Every preparation but the hand-over prepares a settled heap between walls: a packing tested
    as it is (``PREP=none``) has no preparation, and the periodic cell compacts its sample its
    own way. A corner or a series member starts from its own named packing
    (:func:`yade_scripts.core.preparations.check_packing`); ``packing`` None skips that check.

    Raises
    ------
    yade_scripts.core.errors.ParameterError
        (a ValueError) naming ``PREPARATION`` and its allowed values.
    """
    if preparation not in PREPARATIONS:
        raise ParameterError(f"PREPARATION={preparation!r} is unknown; allowed: {', '.join(PREPARATIONS)}")
    if preparation != PREPARATIONS[0] and (prep != PREPS[0] or boundary != BOUNDARIES[0]):
        raise ParameterError(f"PREPARATION={preparation} needs PREP={PREPS[0]} and BOUNDARY={BOUNDARIES[0]} "
                             f"(got PREP={prep}, BOUNDARY={boundary}); allowed with them: "
                             f"PREPARATION={PREPARATIONS[0]}")
    if packing is not None:
        preparations.check_packing(preparation, packing)
    return preparation


def check_root(root):
    """``root`` (``RUNS=``) if run products can be written under it (made if missing).

    Raises
    ------
    yade_scripts.core.errors.ParameterError
        Naming ``RUNS``: empty, not a folder, or not writable (a read-only file system, no
        permission), before any work.
    """
    if not str(root).strip():
        raise ParameterError(f"RUNS is empty: it is the output root of every run product; allowed: a folder you "
                             f"can write (default {DEFAULT_ROOT})")
    try:
        os.makedirs(root, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=root, prefix=".write-test-"):
            pass
    except OSError as e:
        raise ParameterError(f"RUNS={root}: cannot write there ({e.strerror or e}); RUNS is the output root of every "
                             f"run product; allowed: a folder you can write (default {DEFAULT_ROOT})") from None
    return root


def check_consolidation(consolidation):
    """``consolidation`` if it is one of :data:`CONSOLIDATIONS`. A packing tested as it is
    (``PREP=none``) has no prepared pressure to ramp from: it is confined by a step whatever
    ``consolidation`` says, and its product names none (its folder ``<model>-none`` is its own).

    Raises
    ------
    yade_scripts.core.errors.ParameterError
        Naming ``CONSOLIDATION`` and its allowed values.
    """
    if consolidation not in CONSOLIDATIONS:
        raise ParameterError(f"CONSOLIDATION={consolidation!r} is unknown; allowed: {', '.join(CONSOLIDATIONS)}")
    return consolidation


def make_vars(run, P, I):
    """The Makefile's path variables for ``run`` at ``P`` [Pa], ``I`` (name → path)."""
    triax = run.triaxial(P, I)
    return {"PACKING_FILE": run.packing_file(), "RUN": run.dir(), "MODEL_DIR": run.model_dir(),
            "SETTLED": run.settled(), "COMPRESSED": run.compressed(), "TRIAX": triax[:-3],
            "CANON_N": str(int(run.N)), "CANON_SEED": str(int(run.seed))}


def _integer(text):
    """``"300"``, ``"+300"``, ``"3e2"`` → 300 (canonical); a non-integer is a ValueError."""
    v = float(text)
    if v != int(v):
        raise ValueError(f"{text!r} is not an integer")
    return int(v)


def main(argv=None):
    """``python -m yade_scripts.core.layout make-vars|path ...``: the paths, for make and for users.

    ``make-vars`` prints ``NAME=path`` words for the Makefile's ``$(eval)`` (paths hold no
    blank: a user's packing folder replaces them); any other verb prints one product path. Values are not validated here (``make check-params`` does
    that first); a bad value only gives an error message and exit status 2.
    """
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.core.layout", description=main.__doc__.split("\n")[0])
    ap.add_argument("what", choices=("make-vars", "packing", "run", "settled", "compressed", "triaxial"))
    ap.add_argument("--packing", default="aniso")
    ap.add_argument("--N", default="2000")
    ap.add_argument("--seed", default="1")
    ap.add_argument("--model", default="hertz")
    ap.add_argument("--boundary", default=BOUNDARIES[0])
    ap.add_argument("--prep", default=PREPS[0])
    ap.add_argument("--rotations", default=ROTATIONS[0])
    ap.add_argument("--preparation", default=PREPARATIONS[0])
    ap.add_argument("--consolidation", default=CONSOLIDATIONS[0])
    ap.add_argument("--P-kPa", default="800")
    ap.add_argument("--I", default="1e-3")
    ap.add_argument("--root", default=os.environ.get("RUNS") or DEFAULT_ROOT)
    a = ap.parse_args(argv)
    try:
        run = Run(a.packing, _integer(a.N), _integer(a.seed), a.model, a.boundary, a.prep, a.root, a.rotations,
                  a.preparation, a.consolidation)
        P, I = units.from_kPa(float(a.P_kPa)), float(a.I)
        if a.what == "make-vars":
            print(" ".join(f"{k}={v}" for k, v in make_vars(run, P, I).items()))
            return 0
        path = {"packing": run.packing_file, "run": run.dir, "settled": run.settled,
                "compressed": run.compressed, "triaxial": lambda: run.triaxial(P, I)}[a.what]()
        print(path)
    except (ValueError, OSError) as e:
        print(f"layout: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
