"""Write a file whole or not at all: a temporary name in the same directory, then rename.

Every product of the laboratory that is not an HDF5 run file (those use ``.part``,
see :mod:`postprocess.h5md`) goes through :func:`atomic_write`, so ``make`` and
readers never see half a figure or half a table, and an interrupted write leaves
the previous version in place.
"""
from __future__ import annotations

import os
import tempfile


def atomic_write(path, writer, suffix=""):
    """Call ``writer(tmp_path)`` then move ``tmp_path`` to ``path``.

    Parameters
    ----------
    path : str or os.PathLike
        Final path; its directory is created if missing.
    writer : callable
        Writes the complete file at the path it is given.
    suffix : str
        Suffix of the temporary name (some writers choose the format from it).

    Returns
    -------
    str
        ``path``.
    """
    path = os.fspath(path)
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-" + os.path.basename(path), suffix=suffix, dir=d)
    os.close(fd)
    try:
        writer(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; products are ordinary files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path
