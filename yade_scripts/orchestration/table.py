"""yade-batch parameter tables, read without YADE (same semantics as YADE 2023.02a).

Reproduces :class:`yade.utils.TableParamReader` and the value handling of
:func:`yade.utils.readParamsFromTable`, so that the table runner and ``yade-batch``
(through ``YADE_BATCH=table:line``) read a table identically:

* ``#`` starts a comment to the end of the line; blank lines are ignored but counted;
* the first non-blank line holds the column headings; every other non-blank line is
  one parameter set, keyed by its **file line number** (1-based, as in an editor —
  what ``YADE_BATCH=table:LINE`` and ``yade-batch --lines`` use);
* columns are separated by blanks (no quoting, so a value holds no blank);
* ``=`` repeats the value of the previous parameter line (recursively);
* ``*`` means "the script's default" (resolved by :func:`evaluate`);
* values are read by :func:`parse_value`, a restricted literal parser, never by
  ``eval``: numbers (``2000``, ``1e-3``, ``800e3``), quoted strings (``'aniso'``,
  ``'runs/pk.h5'``; no escapes, and no blank since blanks separate cells), bare words (``aniso``,
  ``hertz``: letters, digits and ``_``, read as strings), ``True``/``False``, and
  arithmetic of numbers (``+ - * / **``, parentheses, ``pi``, ``e``: ``2*pi``).
  YADE's ``readParamsFromTable`` evaluates cells as Python; the project's scripts read
  tables with this module, also under ``yade-batch``, so a cell can run no code;
* :class:`TableParamReader` parses every cell when the table is read, so a bad cell
  anywhere is reported (file:line, column) before any job runs;
* headings starting with ``!`` are environment variables for the job (``!OMP_NUM_THREADS``),
  not parameters;
* a ``description`` column names the job; without one, it is built from the
  headings ending in ``!`` (the ``!`` removed), or from all headings if none does,
  as ``name=value,...`` with quotes removed, and ``__line=N__`` appended to a repeat.
"""
from __future__ import annotations

import ast
import math
import operator
import re

from postprocess.contract import units
from yade_scripts.core import layout
from yade_scripts.core.errors import ParameterError
from yade_scripts.scene import params as PRM

_COMMENT = re.compile(r"\s*#.*")
_BLANK = re.compile(r"^\s*(#.*)?$")


class TableError(ParameterError):
    """A table is malformed (wrong column count, ``=`` on the first line, a cell that is no
    value, unknown line): bad input, reported by the front doors as a bad parameter."""


#: names a cell may use in arithmetic (numbers only)
CONSTANTS = {"pi": math.pi, "e": math.e}
#: bare words with a value of their own
KEYWORDS = {"True": True, "False": False}
#: longest cell parsed (a table cell is a short literal; bounds the parser's work)
MAX_CELL = 1000
ALLOWED = ("a number (2000, 1e-3, 800e3), a 'quoted string', a bare word (letters, digits, _), "
           "True/False, * (the default), = (the previous line) or arithmetic of numbers "
           "(+ - * / ** ( ) pi e)")

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")
_QUOTED = re.compile(r"""(['"])([^'"\\]*)\1\Z""")
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: None}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg}


def parse_value(text):
    """The value of one table cell, without ``eval``.

    Parameters
    ----------
    text : str
        The cell as written (``*`` and ``=`` are resolved by the caller).

    Returns
    -------
    int, float, str or bool
        Numbers as Python reads them (``800e3`` → 800000.0, ``2000`` → 2000); a quoted
        string without its quotes (no escapes); a bare word as a string (``aniso``), except
        ``True``/``False`` and the constants ``pi``, ``e``; arithmetic of numbers evaluated
        on the parsed tree with ``+ - * / **`` only.

    Raises
    ------
    TableError
        For anything else (names, calls, attributes, subscripts, lists, comprehensions:
        the cell is refused, nothing of it is run), with the cell and what is allowed.
    """
    s = str(text).strip()
    if _NUMBER.match(s):
        return float(s) if any(c in s for c in ".eE") else int(s)
    m = _QUOTED.match(s)
    if m:
        return m.group(2)
    if _WORD.match(s):
        if s in KEYWORDS:
            return KEYWORDS[s]
        return CONSTANTS.get(s, s)
    if len(s) > MAX_CELL:
        raise TableError(f"cell of {len(s)} characters (more than {MAX_CELL}): allowed {ALLOWED}")
    try:
        tree = ast.parse(s, mode="eval")  # parsing runs nothing; the tree is walked below
        return _arith(tree.body, s)
    except TableError:
        raise
    except (SyntaxError, ValueError, RecursionError, MemoryError, OverflowError, ZeroDivisionError) as e:
        raise TableError(f"cell {s!r} is not a value ({type(e).__name__}); allowed {ALLOWED}") from None


def _arith(node, s):
    """Evaluate a tree of numbers, ``pi``/``e`` and ``+ - * / **``; refuse any other node."""
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return node.value
    if isinstance(node, ast.Name) and node.id in CONSTANTS:
        return CONSTANTS[node.id]
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
        return _UNARY[type(node.op)](_arith(node.operand, s))
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        a, b = _arith(node.left, s), _arith(node.right, s)
        if isinstance(node.op, ast.Pow):
            return math.pow(a, b)  # float power: no giant integers, OverflowError if too big
        return _BINOPS[type(node.op)](a, b)
    raise TableError(f"cell {s!r} is not a value ({type(node).__name__} is not allowed: the table is "
                     f"read, never run as Python); allowed {ALLOWED}")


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
        bad = []
        self.parsed = {}
        for ln in lines:
            vals = {}
            for h, raw in values[ln].items():
                if h == "description" or h.startswith("!") or raw == "*":
                    vals[h] = raw
                    continue
                try:
                    vals[h] = parse_value(raw)
                except TableError as e:
                    bad.append(f"{self.file}:{ln}: column {h}: {e}")
            self.parsed[ln] = vals
        if bad:
            raise TableError("\n".join(bad))
        if bang is not None:
            seen = set()
            for ln in lines:
                d = ",".join(h.replace("!", "") + "=" + str(values[ln][h])
                             for h in bang).replace("'", "").replace('"', "")
                if d in seen:
                    d += f"__line={ln}__"
                values[ln]["description"] = d
                self.parsed[ln]["description"] = d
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
            out[col] = parse_value(val)
    for k, v in defaults.items():
        out.setdefault(k, v)
    return out


def read(path):
    """``{line: {name: value}}`` of a table, values parsed (``*`` kept as the string ``'*'``)."""
    t = TableParamReader(path)
    return {ln: dict(row) for ln, row in t.parsed.items()}


def parse_lines(spec, available, name="LINES"):
    """yade-batch ``--lines`` syntax (``3,5-7``) → the requested lines that exist.

    Raises
    ------
    TableError
        ``spec`` is not a list of line numbers ≥ 1 and ranges ``a-b`` with ``a ≤ b``
        (``abc``, ``0``, ``5-3``), naming ``name`` (the make variable).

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
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise TableError(f"{name}={spec}: {part!r} is not a line number or a range a-b "
                             f"(syntax: 3,5-7, file line numbers)")
        a = int(m.group(1))
        b = int(m.group(2)) if m.group(2) else a
        if a < 1:
            raise TableError(f"{name}={spec}: there is no line {a}: lines are file line numbers, "
                             f"counted from 1")
        if b < a:
            raise TableError(f"{name}={spec}: {part!r} is an empty range (a-b needs a ≤ b)")
        want += list(range(a, b + 1))
    if not want:
        raise TableError(f"{name}={spec} names no line (syntax: 3,5-7)")
    avail = set(available)
    return [ln for ln in want if ln in avail], [ln for ln in want if ln not in avail]


def select_lines(spec, reader, name="LINES"):
    """The lines of ``spec`` (all parameter lines if empty); every one must be a parameter line.

    Raises
    ------
    TableError
        Naming the lines that are not parameter lines and listing those that are.
    """
    if spec is None or str(spec).strip() == "":
        return reader.lines
    use, missing = parse_lines(spec, reader.lines, name)
    if missing:
        shown = ", ".join(map(str, missing[:10])) + (" ..." if len(missing) > 10 else "")
        raise TableError(f"{name}={spec}: line(s) {shown} of {reader.file} are not parameter lines; "
                         f"its parameter lines are {line_ranges(reader.lines)} (file line numbers)")
    return use


def line_ranges(lines, sep=", "):
    """``[3, 4, 5, 9]`` → ``"3-5, 9"`` (``sep=","``: yade-batch's and ``sbatch --array``'s ``"3-5,9"``)."""
    out, lines = [], sorted(lines)
    i = 0
    while i < len(lines):
        j = i
        while j + 1 < len(lines) and lines[j + 1] == lines[j] + 1:
            j += 1
        out.append(str(lines[i]) if i == j else f"{lines[i]}-{lines[j]}")
        i = j + 1
    return sep.join(out)


# ------------------------------------------------------------------------------------------
# the columns of a campaign table and their checks (every runner: campaign.load)
# ------------------------------------------------------------------------------------------
#: the pressure columns, with their unit's factor to Pa: ``P_kPa`` like make's ``P=``;
#: ``P_Pa``; ``P`` as tables gave it before (Pa)
PRESSURE_COLUMNS = {"P_kPa": 1e3, "P_Pa": 1.0, "P": 1.0}
#: a ``P`` [Pa] from 1 up to this is refused as ambiguous: 800 or 5000 in a Pa column reads like
#: kPa (the paper's pressures are 100–5000 kPa; a smaller value stays a range error)
P_LEGACY_MIN_PA = 1e5
#: table column → parameter of :mod:`yade_scripts.scene.params`
PARAMETERS = {"I": "inertial_number", "N": "N", "seed": "seed", "model": "model", "packing": "packing"}


#: table columns that take one of a few words (the Makefile's BOUNDARY, PREP, PREPARATION, CONSOLIDATION)
CHOICES = {"boundary": layout.BOUNDARIES, "prep": layout.PREPS, "preparation": layout.PREPARATIONS,
           "consolidation": layout.CONSOLIDATIONS}


def pressure_column(headings, where):
    """The pressure column of a table (``None`` if it has none); two of them are an error."""
    cols = [h for h in headings if h in PRESSURE_COLUMNS]
    if len(cols) > 1:
        raise TableError(f"{where}: columns {cols} both give the pressure; keep one (P_kPa: kPa, like make's P=)")
    return cols[0] if cols else None


def pressure_pa(row, col, where):
    """The row's pressure [Pa] from column ``col`` (``"*"`` and non-numbers kept for the range
    check), refused where its unit is ambiguous."""
    v = row[col]
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return v    # "*", or not a number: the range check says so
    if col == "P" and 1.0 <= v < P_LEGACY_MIN_PA:
        raise TableError(f"{where}: column P = {v:g}: a column named P is in Pa, as tables gave it before, "
                         f"and {v:g} Pa = {v / 1e3:g} kPa reads like a value in kPa; name the column P_kPa "
                         f"(kPa, like make's P=) or P_Pa (Pa)")
    return v * PRESSURE_COLUMNS[col] if col == "P_kPa" else v


def normalized(row, where):
    """A parsed row with its pressure as ``P`` [Pa], whatever column gave it."""
    col = pressure_column(list(row), where)
    if col is None:
        return dict(row)
    out = {k: v for k, v in row.items() if k != col}
    out["P"] = pressure_pa(row, col, where)
    return out


def _kPa_problem(P, where):
    """``[message]`` if a ``P_kPa`` cell (``P`` [Pa] here) is outside the range, in its own unit."""
    lo, hi, _, why = PRM.RANGES["P"]
    if isinstance(P, (int, float)) and not isinstance(P, bool) and lo <= P <= hi:
        return []
    shown = f"{units.kPa(P):g}" if isinstance(P, (int, float)) else repr(P)
    return [f"{where}: column P_kPa: P_kPa={shown} [kPa] is outside the allowed range "
            f"{units.kPa(lo):g} ≤ P_kPa ≤ {units.kPa(hi):g} ({why})"]


def check_rows(reader, lines):
    """Check every row of ``lines`` before any work: columns, values and ranges.

    Raises
    ------
    TableError
        Listing every bad cell as ``file:line: column C: value, allowed range`` (the
        ranges are those of :mod:`yade_scripts.scene.params`, P shown in Pa).
    """
    known = [*PRESSURE_COLUMNS, *PARAMETERS, *CHOICES]
    bad = []
    for ln in lines:
        where = f"{reader.file}:{ln}"
        try:
            row = normalized(reader.parsed[ln], where)
        except TableError as e:
            bad.append(str(e))
            continue
        unknown = [c for c in reader.parsed[ln] if c not in known and c != "description" and not c.startswith("!")]
        if unknown:
            bad.append(f"{where}: columns {unknown} are not parameters of make triaxial (known: {', '.join(known)})")
        pcol = pressure_column(list(reader.parsed[ln]), where)
        if pcol == "P_kPa" and row["P"] != "*":
            bad += _kPa_problem(row["P"], where)
        for col, name in {"P": "P", **PARAMETERS}.items():
            if col == "P" and pcol == "P_kPa":
                continue
            if col in row and row[col] != "*":
                try:
                    PRM.validate_parameter(name, row[col], label=col)
                except PRM.ParameterError as e:
                    bad.append(f"{where}: column {col}: {e}")
        for col, allowed in CHOICES.items():
            if col in row and row[col] != "*":
                try:
                    PRM.validate_choice(col, row[col], allowed)
                except PRM.ParameterError as e:
                    bad.append(f"{where}: column {col}: {e}")
    if bad:
        raise TableError("\n".join(bad))
