"""What a stage's product was made from, and whether it still is the current input's.

Every stage product records in ``/parameters`` the identity of what it computed
(:meth:`yade_scripts.stages.skeleton.Stage.identity`): ``input_sha256`` (the SHA-256 of the
file it read), ``config_sha256`` (its configuration), ``code_version`` (the code), and
``input_file``, the path of that file relative to the product's folder (so a moved
``RUNS`` folder keeps its products current). From these:

* :func:`stale` says why a finished product is no longer its input's (the input file now
  has other content), or None: the table runner's ``Node.done()`` and the product lock
  (``runner locked``) keep a product only if it is current;
* :func:`upstream_resumed` says which of a product's inputs, and theirs, were resumed
  after an interruption (``/summary`` ``upstream_resumed``): a resumed run is another
  realisation, and whatever is built on it inherits that.

Pure Python with h5py (no YADE).
"""
from __future__ import annotations

import glob
import hashlib
import os

import numpy as np

from postprocess.contract.h5md import Product

#: the folder holding ``yade_scripts/`` and ``postprocess/``
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
#: what a differing identity entry means, for the messages
WHAT_CHANGED = {"input_sha256": "the input changed", "config_sha256": "the parameters changed",
                "code_version": "the code changed"}
#: the parameters a product hands on to the next stage's product (provenance of the sweep)
CARRIED_PARAMETERS = ("packing", "N", "seed", "packing_file", "packing_hash", "compaction_end")

_SHA_CACHE = {}


def file_sha256(path):
    """SHA-256 of a file's bytes (hex); remembered while the file's size and times stay the same."""
    st = os.stat(path)
    key = (os.path.abspath(path), st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
    if key not in _SHA_CACHE:
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        _SHA_CACHE[key] = h.hexdigest()
    return _SHA_CACHE[key]


def code_version():
    """SHA-256 (16 hex digits) of the code that shapes a stage's result: every module of
    ``yade_scripts/`` (orchestration aside) and of ``postprocess/`` (figures aside).
    Conservative: any edit there makes an interrupted stage start fresh instead of resuming."""
    h = hashlib.sha256()
    skip = (os.path.join("yade_scripts", "orchestration"), os.path.join("postprocess", "figures"))
    paths = [p for pkg in ("yade_scripts", "postprocess")
             for p in glob.glob(os.path.join(REPO, pkg, "**", "*.py"), recursive=True)]
    for path in sorted(os.path.relpath(p, REPO) for p in paths):
        if path.startswith(skip):
            continue
        h.update(path.encode())
        with open(os.path.join(REPO, path), "rb") as fh:
            h.update(fh.read())
    return h.hexdigest()[:16]


def input_file_entry(input_path, product):
    """``input_file`` of ``/parameters``: the input's path relative to the product's folder."""
    return os.path.relpath(os.path.abspath(input_path), os.path.dirname(os.path.abspath(product)))


def product_h5(path):
    """The product ``x.h5`` of a checkpoint ``x.yade.gz`` (a ``.h5`` is returned as is)."""
    return path[: -len(".yade.gz")] + ".h5" if path.endswith(".yade.gz") else path


def _parameters_and_summary(path):
    """``(/parameters, /summary)`` of a product, or None if it is no readable product."""
    try:
        with Product(path) as p:
            return p.parameters, p.summary
    except Exception:  # noqa: BLE001 - not a product of this project (a stand-in, a foreign file)
        return None


def recorded_input(product, prm):
    """The input file a product says it was made from (``input_file``, relative to the product;
    products made before it was recorded: ``input`` or ``packing_file``, absolute), or None."""
    rel = prm.get("input_file")
    if isinstance(rel, str) and rel:
        return os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(product)), rel))
    for key in ("input", "packing_file"):
        if isinstance(prm.get(key), str) and os.path.isabs(prm[key]):
            return prm[key]
    return None


def input_of(product):
    """The input file the finished ``product`` records (:func:`recorded_input`), or None."""
    got = _parameters_and_summary(product)
    return None if got is None else recorded_input(product, got[0])


def stale(product):
    """Why the finished ``product`` is not its current input's, or None if it is (or cannot tell).

    A product is stale when the file it records as its input (:func:`recorded_input`) exists
    and its SHA-256 is no longer the recorded ``input_sha256``: the input was rebuilt or
    replaced since. A product without a recorded input (a packing, a product of another
    program) or whose input is gone is taken as it is: nothing says it is out of date.
    """
    got = _parameters_and_summary(product)
    if got is None:
        return None
    prm = got[0]
    old = prm.get("input_sha256")
    src = recorded_input(product, prm)
    if not old or src is None or not os.path.exists(src):
        return None
    new = file_sha256(src)
    if new == old:
        return None
    return f"its input {src} changed since it was built (SHA-256 {str(old)[:12]}… recorded, {new[:12]}… now)"


def upstream_resumed(input_path):
    """Which of the products a stage reads from ``input_path`` were resumed, in words (``""``: none).

    The input product's own ``resumed_at_steps`` and, inherited, its ``upstream_resumed``.
    """
    h5 = product_h5(input_path)
    got = _parameters_and_summary(h5) if os.path.exists(h5) else None
    if got is None:
        return ""
    prm, s = got
    steps = [int(x) for x in np.atleast_1d(s.get("resumed_at_steps", []))]
    said = [f"{prm.get('kind', 'input')} {h5} resumed at steps {steps}"] if steps else []
    up = s.get("upstream_resumed", "")
    if isinstance(up, str) and up:
        said.append(up)
    return "; ".join(said)


def input_parameters(path, extra=()):
    """``/parameters`` of the input product (packing, N, seed, ...) if it exists, else {}."""
    h5 = product_h5(path)
    if not os.path.exists(h5):
        return {}
    with Product(h5) as p:
        prm = p.parameters
    return {k: prm[k] for k in CARRIED_PARAMETERS + tuple(extra) if k in prm}
