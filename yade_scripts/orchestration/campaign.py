"""A campaign: a yade-batch table as a dependency graph of products, and the state of each.

A table line is one triaxial run. Its products form a chain (paths from
:class:`yade_scripts.core.layout.Run`)::

    packing  →  settled  →  compressed  →  triaxial (one per line)

and lines that share (packing, N, seed, model, boundary, prep) share the first two
nodes, which are built once; lines that also share the preparation (``preparation``:
handover | dense) share the compressed state too. :func:`load` derives the graph from a
table and checks all of it before any work: the table exists and parses, ``LINES`` names
parameter lines, every line's parameters (those of lines outside ``LINES`` too) are in
range (:mod:`yade_scripts.scene.params`), no two lines make the same product, and lines that
share a prepared state agree on every parameter of it (a user's packing file ignores
``N`` and ``seed``; two lines giving it different ones, or different
``!`` environment columns, disagree).

The table runner (:mod:`yade_scripts.orchestration.runner`: ``make batch``, ``make paper``,
``make study``, a SLURM task) builds the nodes; this module says what each node is and what
state it is in: done, running (its lock is held), failed (a ``.failed`` record beside it, with
reason, exit status and log), stopped (by a signal, at its checkpoint: a rerun resumes it) or
pending. A finished product is kept only while it is its input's (:meth:`Node.done`: a product
whose recorded input changed is out of date, as make finds it, and is rebuilt); a
half-written one is only ever a ``.part`` file, which nothing here trusts.

Usage::

    python -m yade_scripts.orchestration.campaign status TABLE [--lines 3,5-7]   # make status TABLE=...
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from postprocess.contract import schema
from postprocess.contract.h5md import Product
from postprocess.runs import load_triaxial
from yade_scripts.core import layout, preparations
from yade_scripts.scene import params as PRM
from yade_scripts.orchestration import table as T
from yade_scripts.orchestration.lock import lock_holder
from yade_scripts.stages import provenance

#: prepared-state columns of a table (with the Makefile variable each one sets)
STATE_COLUMNS = {"packing": "PACKING", "N": "N", "seed": "SEED", "model": "MODEL",
                 "boundary": "BOUNDARY", "prep": "PREP", "preparation": "PREPARATION"}
#: defaults of ``*`` cells and missing columns (P in Pa)
DEFAULTS = layout.DEFAULTS
KINDS = ("packing", "settled", "compressed", "triaxial")
#: the reason recorded for a cluster task's build stopped by SIGTERM (its time limit, scancel)
STOPPED = ("stopped by SIGTERM (the task's time limit, or scancel) at its last checkpoint; "
           "submit again to resume it")
#: the reason recorded for a build a table runner stopped (Ctrl-C, SIGTERM)
STOPPED_BY_RUNNER = "stopped by the runner (SIGINT or SIGTERM) at its last checkpoint; rerun to resume it"


class CampaignError(ValueError):
    """A table, its ``LINES`` or a runner's setting cannot make a campaign (nothing has run)."""


@dataclass
class Node:
    """One product of the campaign and how it is made.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`.
    product : str
        Its path (from :class:`~yade_scripts.core.layout.Run`).
    make_args : list of str
        ``make`` arguments that build it (target and variables).
    deps : list of Node
        Nodes whose products it reads.
    env : dict
        Extra environment of its build (the table's ``!NAME`` columns).
    lines : list of int
        Table lines that need it.
    """

    kind: str
    product: str
    make_args: list
    deps: list = field(default_factory=list)
    env: dict = field(default_factory=dict)
    lines: list = field(default_factory=list)

    @property
    def stem(self):
        return self.product[:-3] if self.product.endswith(".h5") else self.product

    @property
    def log(self):
        """The build log, beside the product."""
        return self.stem + ".log"

    @property
    def failed_record(self):
        """JSON record of the last failed build (removed when a build starts)."""
        return self.stem + ".failed"

    def done(self):
        """True if the product exists (products appear only when whole: ``.part`` then rename)
        and is still its input's (:meth:`stale`): a product whose input changed is not done,
        as make, which finds its prerequisite newer, rebuilds it."""
        return os.path.exists(self.product) and self.stale() is None

    def stale(self):
        """Why the existing product is out of date (its recorded input changed), or None."""
        return provenance.stale(self.product) if os.path.exists(self.product) else None

    @property
    def checkpoint(self):
        """The stage's resume checkpoint beside the product (a stopped build left it)."""
        return self.product + ".ckpt.yade.gz"


@dataclass
class Line:
    """One table line: its evaluated parameters, run, and triaxial node."""

    number: int
    description: str
    P: float
    I: float
    run: layout.Run
    env: dict
    node: Node

    @property
    def state(self):
        """The compressed node (the prepared state) this line shears."""
        return self.node.deps[0]


@dataclass
class Campaign:
    """The dependency graph of a table (see :func:`load`)."""

    table: str
    lines: dict            # {line number: Line}, in file order
    nodes: dict            # {product path: Node}, dependencies before dependants

    @property
    def states(self):
        """The compressed nodes, in the order of the first line that needs each."""
        return [n for n in self.nodes.values() if n.kind == "compressed"]

    def chain(self, node):
        """``node`` and everything it depends on, dependencies first."""
        out = []

        def visit(n):
            for d in n.deps:
                visit(d)
            if n not in out:
                out.append(n)
        visit(node)
        return out


def _evaluate(reader, ln, where):
    """Evaluated parameters of a checked row (:func:`yade_scripts.orchestration.table.check_rows`),
    defaults filled, P in Pa whichever pressure column gave it."""
    raw = reader.paramDict()[ln]
    try:
        col = T.pressure_column(list(raw), where)
        vals = T.evaluate({k: v for k, v in raw.items() if k != col}, defaults=DEFAULTS, unknown_ok=True)
        if col is not None and raw[col] != "*":
            vals["P"] = T.pressure_pa(reader.parsed[ln], col, where)
        PRM.validate_choice("boundary", vals["boundary"], layout.BOUNDARIES)
        PRM.validate_choice("prep", vals["prep"], layout.PREPS)
        PRM.validate_choice("consolidation", vals["consolidation"], layout.CONSOLIDATIONS)
        if raw.get("packing", "*") == "*":      # a corner or series member starts from its own packing
            vals["packing"] = preparations.packing_of(vals["preparation"]) or vals["packing"]
        layout.check_preparation(PRM.validate_choice("preparation", vals["preparation"], layout.PREPARATIONS),
                                 vals["prep"], vals["boundary"], vals["packing"])
    except (T.TableError, PRM.ParameterError, KeyError, NameError, ValueError) as e:
        raise CampaignError(f"{where}: {e}") from None
    vals["N"], vals["seed"] = int(vals["N"]), int(vals["seed"])
    return vals


def state_make_vars(run):
    """Make variables that select ``run``'s prepared state (non-default ones only where optional)."""
    mv = {"PACKING": run.packing, "N": str(run.N), "SEED": str(run.seed), "MODEL": run.model}
    if run.boundary != DEFAULTS["boundary"]:
        mv["BOUNDARY"] = run.boundary
    if run.prep != DEFAULTS["prep"]:
        mv["PREP"] = run.prep
    if run.preparation != DEFAULTS["preparation"]:
        mv["PREPARATION"] = run.preparation
    if run.root != layout.DEFAULT_ROOT:
        mv["RUNS"] = run.root
    return mv


def _args(target, mv, deps):
    # -o: a dependency the campaign built (or found whole) is not remade by this call,
    # so two concurrent line builds never both rebuild a shared state behind its lock
    old = [a for d in deps for a in ("-o", d.product)]
    return old + [target] + [f"{k}={v}" for k, v in mv.items()]


def load(table, lines=None, root=None, lines_var="LINES"):
    """The campaign of ``table`` (only ``lines`` of it, yade-batch syntax), fully checked.

    Parameters
    ----------
    table : str
        yade-batch table (``TABLE``): columns ``P`` [Pa], ``I``, ``packing``, ``N``,
        ``seed``, ``model``, ``boundary``, ``prep``, ``preparation``; ``*`` cells and missing
        columns take the Makefile's defaults.
    lines : str, optional
        ``LINES`` (default: every parameter line).
    root : str, optional
        Output root (default: ``RUNS`` or ``runs``).
    lines_var : str
        What the user called ``lines``, for the messages (``LINES``, ``YADE_BATCH``).

    Raises
    ------
    CampaignError
        Anything that would stop the campaign, before any work.
    """
    root = root or os.environ.get("RUNS") or layout.DEFAULT_ROOT
    reader, use = _read_table(table, lines, lines_var)
    graph = _Graph(table, reader, root)
    for ln in use:
        graph.add_line(ln)
    return graph.campaign()


def check_root(root=None):
    """The output root (``RUNS``, default ``runs``) writable, else :class:`CampaignError` naming RUNS."""
    try:
        return layout.check_root(root or os.environ.get("RUNS") or layout.DEFAULT_ROOT)
    except PRM.ParameterError as e:
        raise CampaignError(str(e)) from None


def _read_table(table, lines, lines_var):
    """The parsed ``table`` and its selected line numbers, every row checked (:func:`load`)."""
    if not os.path.isfile(str(table)):
        raise CampaignError(f"TABLE={table!r}: no such file (tables are in yade_scripts/tables/: "
                            f"{', '.join(sorted(os.listdir('yade_scripts/tables'))) if os.path.isdir('yade_scripts/tables') else '-'})")
    try:
        reader = T.TableParamReader(table)
        use = T.select_lines(lines, reader, name=lines_var)
        T.check_rows(reader, reader.lines)  # every row, not only LINES: a table is one study
    except (OSError, T.TableError) as e:
        raise CampaignError(f"TABLE={table}: {e}") from None
    return reader, use


class _Graph:
    """The campaign of a table as its lines are added: shared nodes made once, conflicts refused.

    Parameters
    ----------
    table : str
        The table's path (for the messages).
    reader : yade_scripts.orchestration.table.TableParamReader
        The parsed, checked table.
    root : str
        Output root of the products.
    """

    def __init__(self, table, reader, root):
        self.table, self.reader, self.root = table, reader, root
        self.rows = reader.paramDict()
        self.camp = Campaign(str(table), {}, {})
        self.by_product = {}    # triaxial product -> the line that makes it
        self.state_of = {}      # compressed product -> (first line, its state columns, its environment)

    def node(self, kind, product, target, mv, deps, env, ln):
        """The node of ``product``, made on first use; line ``ln`` needs it."""
        n = self.camp.nodes.get(product)
        if n is None:
            upstream = [m for d in deps for m in self.camp.chain(d)]
            n = self.camp.nodes[product] = Node(kind, product, _args(target, mv, upstream), deps, dict(env))
        n.lines.append(ln)
        return n

    def add_line(self, ln):
        """Add line ``ln``: its prepared state's chain (shared with other lines) and its triaxial node."""
        vals = _evaluate(self.reader, ln, f"TABLE={self.table}:{ln}")
        run = layout.Run.from_row(vals, root=self.root)
        env = {k: str(v) for k, v in T.env_columns(self.rows[ln]).items()}
        comp = run.compressed()
        # two names of one state (aniso-loose and handover) agree on it
        key = {c: preparations.get(vals[c]).product if c == "preparation" else vals[c] for c in STATE_COLUMNS}
        self._agree(comp, key, env, ln)
        mv = state_make_vars(run)
        deps = []
        if not run.user:
            deps = [self.node("packing", run.packing_file(), run.packing_file(), mv, [], env, ln)]
        if run.prep == layout.PREPS[0]:
            deps = [self.node("settled", run.settled(), "settle", mv, deps, env, ln)]
        st = self.node("compressed", comp, "compress", mv, deps, env, ln)
        product = run.triaxial(vals["P"], vals["I"])
        if product in self.by_product:
            raise CampaignError(f"TABLE={self.table}: lines {self.by_product[product]} and {ln} make the same "
                                f"product {product}; remove one")
        self.by_product[product] = ln
        tmv = {"P": layout.fmt_kPa(vals["P"]), "I": layout.fmt_I(vals["I"]), **mv}
        if run.consolidation != DEFAULTS["consolidation"]:
            tmv["CONSOLIDATION"] = run.consolidation
        tri = Node("triaxial", product, _args("triaxial", tmv, self.camp.chain(st)), [st], env, [ln])
        self.camp.nodes[product] = tri
        self.camp.lines[ln] = Line(ln, self.rows[ln].get("description", ""), vals["P"], vals["I"], run, env, tri)

    def _agree(self, comp, key, env, ln):
        """Refuse line ``ln`` if it shares the prepared state ``comp`` with a line that disagrees on it."""
        if comp not in self.state_of:
            self.state_of[comp] = (ln, key, env)
            return
        other, okey, oenv = self.state_of[comp]
        diff = [c for c in STATE_COLUMNS if okey[c] != key[c]
                and not (c == "packing" and os.path.realpath(okey[c]) == os.path.realpath(key[c]))]
        diff += [f"!{k}" for k in sorted(set(env) | set(oenv)) if env.get(k) != oenv.get(k)]
        if diff:
            detail = "; ".join(f"{c}: {okey.get(c, oenv.get(c[1:]))!r} vs {key.get(c, env.get(c[1:]))!r}"
                               for c in diff)
            raise CampaignError(f"TABLE={self.table}: lines {other} and {ln} share the prepared state {comp} "
                                f"but disagree on {detail}; give them the same values or separate states")

    def campaign(self):
        """The :class:`Campaign`, its nodes ordered dependencies before dependants."""
        # the insertion order already is, but say it once
        order = []
        for n in self.camp.nodes.values():
            for m in self.camp.chain(n):
                if m not in order:
                    order.append(m)
        self.camp.nodes = {n.product: n for n in order}
        return self.camp


def record_failure(node, reason, returncode, seconds=None, log=None, stopped=False):
    """Write ``node``'s ``.failed`` record (``log``: the log that says why, default its own;
    ``stopped``: the build was stopped by a signal and resumes, :func:`node_state` says "stopped")."""
    rec = {"product": node.product, "reason": reason, "returncode": returncode, "log": log or node.log,
           "host": socket.gethostname(), "time": time.strftime("%Y-%m-%dT%H:%M:%S"),
           "seconds": seconds, "stopped": bool(stopped)}
    os.makedirs(os.path.dirname(node.failed_record) or ".", exist_ok=True)
    tmp = node.failed_record + ".part"
    with open(tmp, "w") as fh:
        json.dump(rec, fh, indent=1)
    os.replace(tmp, node.failed_record)


def failure(node):
    """The ``.failed`` record of a node (dict) or None."""
    try:
        with open(node.failed_record) as fh:
            return json.load(fh)
    except (OSError, ValueError):
        return None


def yield_point(s):
    """``(reached, q/p, its standard error)`` at the q_T plateau (the paper's yield point) from a
    finished triaxial product's summary ``s``."""
    if "yield_q_over_p" not in s:
        return None, float("nan"), float("nan")
    return bool(s.get("yield_reached")), float(s["yield_q_over_p"]), float(s["yield_q_over_p_stderr"])


def elastic_limit(s):
    """``(q/p, its standard error)`` at the elastic limit (the default yield point, docs/yield.md)
    from a finished triaxial product's summary ``s``, or None if it has none."""
    r = s.get("elastic_limit_q_over_p")
    if r is None or not np.isfinite(r):
        return None
    return float(r), float(s.get("elastic_limit_q_over_p_stderr", float("nan")))


def product_summary(path):
    """The ``/summary`` of the finished product at ``path``."""
    with Product(path) as pr:
        return pr.summary


#: what ``make status`` adds to the state of a finished line made outside the tested ranges
#: (its product's ``outside_tested_range``, yade_scripts.scene.params.TESTED)
UNTESTED_NOTE = "(outside tested range)"


#: reads of a live ``.part`` before it is taken to have no record yet, and the pause between them [s]
#: (a read that meets the writer flushing fails; the next one, a moment later, does not)
LIVE_TRIES, LIVE_RETRY_SECONDS = 3, 0.05


def live_progress(part):
    """``(ε_q, q/p)`` at the last record of a ``.part`` file being written, or None.

    The file is read without HDF5 file locking (:func:`postprocess.contract.h5md.open_h5`), so the
    writer holding it open is neither blocked nor blocks; a read that meets the writer mid-flush
    fails and is tried again, :data:`LIVE_TRIES` times in all.
    """
    for attempt in range(LIVE_TRIES):
        try:
            c = load_triaxial(part, require_kind=False)
            break
        except Exception:  # noqa: BLE001 - no records yet, or a read that met the writer mid-flush
            if attempt == LIVE_TRIES - 1:
                return None
            time.sleep(LIVE_RETRY_SECONDS)
    eq, q, p = (np.atleast_1d(v) for v in (c.eps_q, c.q, c.p))  # one record reads as scalars
    if eq.size == 0:
        return None
    return float(eq[-1]), float(q[-1] / p[-1])


def node_state(node):
    """``(state, detail)`` of a node: done | running | failed | stopped | pending.

    Stopped: its build was stopped by a signal (its record says so) or left its resume
    checkpoint without a failure record (a ``make`` stopped by hand, a kill): a rerun resumes it.
    """
    if node.done():
        return "done", ""
    holder = lock_holder(node.product)
    if holder:
        return "running", holder
    rec = failure(node)
    if rec and rec.get("stopped"):
        return "stopped", f"{rec['reason']} (log {rec['log']})"
    if rec:
        return "failed", f"{rec['reason']} (log {rec['log']})"
    if os.path.exists(node.checkpoint):
        return "stopped", f"at its checkpoint {node.checkpoint}; rerun to resume it"
    why = node.stale()
    return "pending", (f"out of date: {why}" if why else "")


def line_state(line):
    """``(state, text)`` of a table line for ``make status`` and the runners' final table.

    State is one of ``done``, ``plateau not reached``, ``running``, ``failed``, ``stopped``, ``pending``.
    """
    node = line.node
    st, detail = node_state(node)
    if st == "done":
        try:
            s = product_summary(node.product)
            reached, r, se = yield_point(s)
            note = f"{UNTESTED_NOTE} " if schema.untested_reasons(s) else ""
        except Exception as e:  # noqa: BLE001
            return "failed", f"unreadable product {node.product}: {e}"
        el = elastic_limit(s)
        if reached is None and el is None:
            return "plateau not reached", f"{note}no yield point recorded"
        plateau = "" if reached is None else (f"q/p = {r:.4f} ± {se:.4f}" if reached else "not reached")
        if el is None:
            return ("done" if reached else "plateau not reached"), f"{note}{plateau}"
        # the default yield point first, the paper's plateau beside it
        return "done", f"{note}elastic q/p = {el[0]:.4f} ± {el[1]:.4f}" + (f", plateau {plateau}" if plateau else "")
    if st == "running":
        prog = live_progress(node.product + ".part") if os.path.exists(node.product + ".part") else None
        where = f" ε_q = {prog[0]:.4f}, q/p = {prog[1]:.4f}" if prog else " (confining)"
        return "running", f"{where.strip()} [{detail}]"
    if st == "failed":
        return "failed", detail
    return st, detail


def _prep_detail(line, camp):
    """What a pending line waits for: a state being built, a failed one, or the first missing."""
    chain = camp.chain(line.state)
    sts = [(n, *node_state(n)) for n in chain]
    for n, st, detail in sts:
        if st == "running":
            return "pending", f"waiting for {n.kind} {n.product} (being built by {detail})"
    for n, st, detail in sts:
        if st in ("failed", "stopped"):
            return st, f"{n.kind} {n.product} {st}: {detail}"
    for n, st, detail in sts:
        if st == "pending":
            return "pending", f"needs {n.kind} {n.product}"
    return "pending", ""


def states(camp):
    """``{line: (state, text)}`` of every line of a campaign."""
    out = {}
    for ln, line in camp.lines.items():
        st, text = line_state(line)
        if st == "pending":
            st, upstream = _prep_detail(line, camp)
            text = upstream or text
        out[ln] = (st, text)
    return out


def format_states(camp, sts):
    """The table printed by ``make status`` and at the end of a runner."""
    rows = [f"campaign {camp.table}: {len(camp.lines)} line(s)"]
    counts, untested = {}, 0
    for ln, (st, text) in sts.items():
        line = camp.lines[ln]
        if text.startswith(UNTESTED_NOTE):   # "done (outside tested range) q/p = ...": the note beside the state
            rows.append(f"  line {ln:>3}  {st} {text}")
            untested += 1
        else:
            rows.append(f"  line {ln:>3}  {st:<20} {text}")
        rows.append(f"            {line.node.product}")
        counts[st] = counts.get(st, 0) + 1
    rows.append("  " + ", ".join(f"{v} {k}" for k, v in counts.items())
                + (f" ({untested} outside the tested range)" if untested else ""))
    return "\n".join(rows)


def line_from_env(value=None):
    """``(table, line)`` from ``YADE_BATCH=table:line`` (YADE's convention for one table line)."""
    value = os.environ.get("YADE_BATCH", "") if value is None else value
    table, sep, ln = value.rpartition(":")
    if not sep or not ln.isdigit():
        raise CampaignError(f"YADE_BATCH={value!r}: expected TABLE:LINE")
    return table, int(ln)


def main(argv=None):
    """``python -m yade_scripts.orchestration.campaign status TABLE [--lines]`` (``make status``)."""
    os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")  # read live .part files
    ap = argparse.ArgumentParser(prog="python -m yade_scripts.orchestration.campaign",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("status",))
    ap.add_argument("table", help="yade-batch table (TABLE)")
    ap.add_argument("--lines", help="LINES: file lines, yade-batch syntax 3,5-7")
    a = ap.parse_args(argv)
    try:
        camp = load(a.table, a.lines)
    except CampaignError as e:
        print(f"campaign: {e}", file=sys.stderr)
        return 2
    print(format_states(camp, states(camp)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
