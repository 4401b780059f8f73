"""yade-batch parameter tables, read without YADE (same semantics as YADE 2023.02a).

Reproduces :class:`yade.utils.TableParamReader` and the value handling of
:func:`yade.utils.readParamsFromTable`, so that ``yade_scripts/batch.py`` (one job at a
time through ``make triaxial``) and ``yade-batch`` (through ``YADE_BATCH=table:line``)
read a table identically:

* ``#`` starts a comment to the end of the line; blank lines are ignored but counted;
* the first non-blank line holds the column headings; every other non-blank line is
  one parameter set, keyed by its **file line number** (1-based, as in an editor —
  what ``YADE_BATCH=table:LINE`` and ``yade-batch --lines`` use);
* columns are separated by blanks (no quoting, so a value holds no blank);
* ``=`` repeats the value of the previous parameter line (recursively);
* ``*`` means "the script's default" (resolved by :func:`evaluate`);
* values are Python expressions evaluated with the :mod:`math` names (``800e3``,
  ``'aniso'``, ``2*pi``);
* headings starting with ``!`` are environment variables for the job (``!OMP_NUM_THREADS``),
  not parameters;
* a ``description`` column names the job; without one, it is built from the
  headings ending in ``!`` (the ``!`` removed), or from all headings if none does,
  as ``name=value,...`` with quotes removed, and ``__line=N__`` appended to a repeat.
"""
from __future__ import annotations

import math
import re

_COMMENT = re.compile(r"\s*#.*")
_BLANK = re.compile(r"^\s*(#.*)?$")


class TableError(ValueError):
    """A table is malformed (wrong column count, ``=`` on the first line, unknown line)."""


class TableParamReader:
    """Read a yade-batch table into ``{line_number: {heading: raw string}}``.

    Drop-in equivalent of ``yade.utils.TableParamReader``: :meth:`paramDict` returns the
    same dictionary (raw string values, ``=`` resolved, ``description`` present).

    Parameters
    ----------
    file : str
        Table path.
    """

    def __init__(self, file):
        self.file = str(file)
        with open(self.file) as fh:
            raw = fh.read().split("\n")
        if raw and raw[-1] == "":  # the newline ending the last line (YADE strips it with l[:-1])
            raw = raw[:-1]
        # [''] makes the list 1-indexed: index = file line number
        ll = [""] + [_COMMENT.sub("", line.rstrip("\r")) for line in raw]
        usable = [i for i in range(len(ll)) if not _BLANK.match(ll[i])]
        if not usable:
            raise TableError(f"{self.file}: empty table (no headings line)")
        self.headings_line = usable[0]
        headings = ll[usable[0]].split()
        self.raw_headings = list(headings)
        bang = None
        if "description" not in headings:
            bang = [h[:-1] for h in headings if h[-1] == "!"] or headings
            headings = [(h[:-1] if h[-1] == "!" else h) for h in headings]
        self.headings = headings
        values = {}
        for ln in usable[1:]:
            cells = ll[ln].split()
            if len(cells) != len(headings):
                raise TableError(f"{self.file}:{ln}: {len(cells)} values for {len(headings)} "
                                 f"columns {headings}")
            values[ln] = dict(zip(headings, cells))
        lines = sorted(values)
        for k, ln in enumerate(lines):
            for h in list(values[ln]):
                if values[ln][h] == "=":
                    if k == 0:
                        raise TableError(f"{self.file}:{ln}: '=' on the first parameter line "
                                         f"refers to no previous value ({h})")
                    values[ln][h] = values[lines[k - 1]][h]
        if bang is not None:
            seen = set()
            for ln in lines:
                d = ",".join(h.replace("!", "") + "=" + str(values[ln][h])
                             for h in bang).replace("'", "").replace('"', "")
                if d in seen:
                    d += f"__line={ln}__"
                values[ln]["description"] = d
                seen.add(d)
        self.values = values

    def paramDict(self):  # noqa: N802 - YADE's name
        """``{file line number: {heading: raw value string}}`` (YADE's return value)."""
        return self.values

    @property
    def lines(self):
        """Parameter line numbers, in file order."""
        return sorted(self.values)


def env_columns(row):
    """Environment variables of a row: ``{NAME: value}`` for every ``!NAME`` column."""
    return {k[1:]: v for k, v in row.items() if k.startswith("!")}


def evaluate(row, defaults=None, unknown_ok=False):
    """Python values of a row, as ``readParamsFromTable`` assigns them.

    Parameters
    ----------
    row : dict
        One entry of :meth:`TableParamReader.paramDict`.
    defaults : dict, optional
        The script's defaults (Python values): they fill ``*`` cells and every
        parameter the table does not mention.
    unknown_ok : bool
        Accept columns that have no default (YADE raises NameError otherwise; with
        ``defaults=None`` every column is accepted).

    Returns
    -------
    dict
        ``{name: value}`` without ``description`` and ``!`` columns.

    Raises
    ------
    NameError
        A column without default (unless ``unknown_ok`` or ``defaults is None``).
    KeyError
        A ``*`` cell in a column without default.
    """
    defaults = dict(defaults or {})
    check = bool(defaults) and not unknown_ok
    out = {}
    for col, val in row.items():
        if col == "description" or col.startswith("!"):
            continue
        if check and col not in defaults:
            raise NameError(f"Parameter `{col}' has no default value assigned")
        if val == "*":
            if col not in defaults:
                raise KeyError(f"column {col!r}: '*' (default) but no default is known")
            # the default unchanged: what YADE 2023.02a ends up assigning too (its eval of
            # the default is overwritten by the default itself, and fails unless a string)
            out[col] = defaults[col]
        else:
            # the tables are the project's own files; YADE evals them with math's names too
            out[col] = eval(val, {"__builtins__": {}, **math.__dict__})  # noqa: S307
    for k, v in defaults.items():
        out.setdefault(k, v)
    return out


def read(path):
    """``{line: {name: value}}`` of a table, values evaluated (``*`` kept as the string ``'*'``)."""
    t = TableParamReader(path)
    out = {}
    for ln, row in t.paramDict().items():
        vals = {}
        for col, v in row.items():
            if col == "description" or col.startswith("!"):
                vals[col] = v
            elif v == "*":
                vals[col] = "*"
            else:
                vals[col] = eval(v, {"__builtins__": {}, **math.__dict__})  # noqa: S307
        out[ln] = vals
    return out


def parse_lines(spec, available):
    """yade-batch ``--lines`` syntax (``3,5-7``) → the requested lines that exist.

    Returns
    -------
    (list of int, list of int)
        Lines to run and requested lines that are not parameter lines of the table.
    """
    want = []
    for part in str(spec).split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part:
            a, b = (int(s) for s in part.split("-"))
            want += list(range(a, b + 1))
        else:
            want.append(int(part))
    avail = set(available)
    return [ln for ln in want if ln in avail], [ln for ln in want if ln not in avail]
