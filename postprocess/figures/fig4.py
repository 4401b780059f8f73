"""Fig. 4: fabric anisotropy ε and coordination k during the preparation (compress products).

"Evolution of ε as a measure of the fabric tensor for the compression of the
anisotropic packing up to the packing fraction equal to 0.64." Left: ``fabric_eps``
against the solid fraction (box, default; ``--x solid_fraction_bulk`` for the bulk φ;
``--x strain`` for the volumetric strain) from the settled state (the product's first
record) to the compressed one; right: the coordination ``coordination`` against the
same abscissa, so that a loss of the contact network shows (ε is not drawn where k < 1, a
handful of contacts). One line per product; lines
are coloured by packing and styled by preparation, or by N when every line has the same
preparation; the legend has one entry per (packing, preparation, N) group. Table I's
gravitational ε (0.107) and the paper's end range 0.02–0.04 (Sec. III C) are marked.

Inputs, in this order: the compress products named on the command line; else, with
``--runs``, every compress product under ``runs/``; else the committed table
``docs/figures/fig4_data.csv`` (so that ``make figures`` draws the figure without any
run). The table is written from products with ``--export``::

    python -m postprocess.figures.fig4 [PRODUCTS...] [--runs] [--table CSV] [--export CSV] [--summary]
        [--x solid_fraction|solid_fraction_bulk|strain] [--packing aniso|iso|all] [--out figures/fig4]

``--summary`` prints the end values: each compressed state's ε, their mean ± SE per packing and
N, and the isotropic packing's pooled ε with the 95 % upper bound of |ε_iso|
(:func:`isotropic_bound`): of the products given, or, when the figure is drawn from the
committed table, of the committed table of compressed states ``docs/figures/fig4_states.csv``
(one row per state, :data:`STATE_COLUMNS`; more states than the figure draws) if it is there. That table is written with
``--export-states CSV`` from the products given (and, with ``--with-table``, the end of every
line of ``--table``)::

    python -m postprocess.figures.fig4 --export-states docs/figures/fig4_states.csv --with-table \
        runs/iso-N2000-s*/hertz/compressed.h5
"""
from __future__ import annotations

import csv
import io
import os
import sys

import numpy as np
from scipy import special

from postprocess.contract import conventions as C
from postprocess.contract.atomic import atomic_write_text
from postprocess.contract.h5md import Product

from postprocess.figures import style
from postprocess.figures.cli import MissingInput, parser, products_of_kind, run_main
from postprocess.table1 import PAPER

X_CHOICES = ("solid_fraction", "solid_fraction_bulk", "strain")
_X_LABEL = {"solid_fraction": "solid fraction φ (the walls' box)",
            "solid_fraction_bulk": "solid fraction φ (bulk, 2 D from the walls)",
            "strain": r"volumetric strain $\varepsilon_v = -\mathrm{tr}\,\varepsilon$"}
_PREP_LINE = {"handover": "-", "dense": "--"}
_N_LINE = ("-", "--", "-.", ":")

#: the committed table the figure is drawn from when no product is given
TABLE = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                     "docs", "figures", "fig4_data.csv")
#: the table's columns: one row per record of each product
COLUMNS = ("product", "packing", "preparation", "N", "seed", "step", "solid_fraction", "solid_fraction_bulk",
           "strain", "fabric_eps", "coordination")
#: the committed table of compressed states (one row per state) the summary is taken from
STATES = os.path.join(os.path.dirname(TABLE), "fig4_states.csv")
#: its columns: the last record of each product
STATE_COLUMNS = ("product", "packing", "preparation", "N", "seed", "step", "fabric_eps", "coordination",
                 "solid_fraction", "solid_fraction_bulk")
#: ε is drawn where the coordination is at least this (fewer than N/2 contacts: noise)
K_MIN_EPS = 1.0
#: the paper's end range of ε after the compression (Sec. III C: "values close to 0.02–0.04")
PAPER_END_RANGE = (0.02, 0.04)


def _on(s_ref, s, v):
    return v if np.array_equal(s, s_ref) else np.interp(s_ref, s, v)


def read_compress(path):
    """Series of a compress product on the ``fabric_eps`` record steps.

    Returns
    -------
    dict
        ``label``, ``packing``, ``preparation``, ``N``, ``seed``, ``step``, ``fabric_eps``, and
        when recorded ``solid_fraction``, ``solid_fraction_bulk``, ``strain`` (volumetric,
        ε_v = −tr ε), ``coordination`` (None where absent).
    """
    with Product(path) as pr:
        if pr.kind != "compress":
            raise ValueError(f"{path}: kind {pr.kind!r}, expected 'compress'")
        prm = pr.parameters
        s_eps, _, feps = pr.series("fabric_eps")
        out = {"fabric_eps": np.asarray(feps, float), "step": np.asarray(s_eps, int)}
        for name in ("solid_fraction", "solid_fraction_bulk", "coordination", "strain"):
            out[name] = None
            if pr.has(name):
                s, _, v = pr.series(name)
                v = C.volumetric_strain(v) if name == "strain" else v
                out[name] = _on(s_eps, s, v)
    prep = str(prm.get("preparation", "")) or "legacy"
    n = prm.get("N", prm.get("n_particles", "?"))
    out.update(packing=str(prm.get("packing", "?")), preparation=prep, N=str(n), seed=str(prm.get("seed", "?")),
               label=f"{prm.get('packing', '?')} {prep} N={n} s{prm.get('seed', '?')}", path=str(path))
    return out


def _name(d):
    return f"{d['packing']}-{d['preparation']}-N{d['N']}-s{d['seed']}"


def _row(name, d, i, columns):
    """One CSV row of ``columns`` (the key columns, ``step``, then series) from record ``i`` of ``d``;
    an absent series is an empty cell."""
    return [name, d["packing"], d["preparation"], d["N"], d["seed"], int(d["step"][i])] + [
        "" if d[c] is None else f"{float(d[c][i]):.6g}" for c in columns[6:]]


def export_table(series, path):
    """Write the series (:func:`read_compress` dicts) as the figure's CSV table (:data:`COLUMNS`),
    atomically; an absent series is an empty cell."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    names = set()
    for d in series:
        name = _name(d)
        while name in names:    # two products of one key (e.g. two routes): kept apart
            name += "'"
        names.add(name)
        for i in range(len(d["fabric_eps"])):
            w.writerow(_row(name, d, i, COLUMNS))
    atomic_write_text(path, buf.getvalue())
    return path


def read_table(path):
    """The series of the figure's CSV table, one dict per product (as :func:`read_compress`)."""
    if not os.path.exists(path):
        raise MissingInput(f"no table {path} and no compress product given")
    groups = {}
    with open(path, newline="") as f:
        r = csv.DictReader(f)
        missing = set(COLUMNS) - set(r.fieldnames or ())
        if missing:
            raise ValueError(f"{path}: columns {sorted(missing)} missing (expected {', '.join(COLUMNS)})")
        for row in r:
            groups.setdefault(row["product"], []).append(row)
    out = []
    for name, rows in groups.items():
        d = {k: rows[0][k] for k in ("packing", "preparation", "N", "seed")}
        d["step"] = np.array([int(x["step"]) for x in rows])
        for c in COLUMNS[6:]:
            v = [x[c] for x in rows]
            d[c] = None if any(s == "" for s in v) else np.array(v, float)
        d.update(label=f"{d['packing']} {d['preparation']} N={d['N']} s{d['seed']}", path=f"{path}#{name}")
        out.append(d)
    return out


def _key(d):
    return (d["packing"], d["preparation"], d["N"], d["seed"])


def _with_table(series, table):
    """``series`` and the lines of ``table`` of every other (packing, preparation, N, seed):
    a product replaces its key's line."""
    have = {_key(d) for d in series}
    return list(series) + [d for d in read_table(table) if _key(d) not in have]


def export_states(series, path):
    """Write the last record of each series (:func:`read_compress` or :func:`read_table`
    dicts) as the table of compressed states (:data:`STATE_COLUMNS`), atomically; one row per
    (packing, preparation, N, seed), the first series of a key kept."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(STATE_COLUMNS)
    seen = set()
    for d in series:
        if _key(d) in seen:
            continue
        seen.add(_key(d))
        w.writerow(_row(_name(d), d, -1, STATE_COLUMNS))
    atomic_write_text(path, buf.getvalue())
    return path


def read_states(path):
    """The table of compressed states, one dict per state shaped as :func:`read_table`'s
    (every series of length 1), for :func:`end_values` and :func:`summary_lines`."""
    with open(path, newline="") as f:
        r = csv.DictReader(f)
        missing = set(STATE_COLUMNS) - set(r.fieldnames or ())
        if missing:
            raise ValueError(f"{path}: columns {sorted(missing)} missing (expected {', '.join(STATE_COLUMNS)})")
        out = []
        for row in r:
            d = {k: row[k] for k in ("packing", "preparation", "N", "seed")}
            d["step"] = np.array([int(row["step"])])
            for c in STATE_COLUMNS[6:]:
                d[c] = None if row[c] == "" else np.array([float(row[c])])
            d.update(label=row["product"], path=f"{path}#{row['product']}")
            out.append(d)
    return out


def end_values(series):
    """The end of each line, grouped: ``{(packing, preparation, N): dict}`` with ``eps`` (the
    compressed states' ε, one per product), ``mean``, ``se`` (SD/√n; NaN for one product),
    ``sigma_iid`` (each state's sampling σ of ε for M = k N / 2 contacts with independent
    isotropic normals, √5 / (2 √M): Var n_z² = 1/5 − 1/9, ε = (15/4)(A_zz − 1/3)), ``phi``,
    ``phi_bulk``, ``k`` (means)."""
    groups = {}
    for d in series:
        groups.setdefault((d["packing"], d["preparation"], d["N"]), []).append(d)
    out = {}
    for key, ds in groups.items():
        eps = np.array([d["fabric_eps"][-1] for d in ds])
        k = np.array([np.nan if d["coordination"] is None else d["coordination"][-1] for d in ds])
        M = 0.5 * k * float(key[2])
        out[key] = dict(eps=eps, mean=float(eps.mean()),
                        se=float(eps.std(ddof=1) / np.sqrt(len(eps))) if len(eps) > 1 else float("nan"),
                        sigma_iid=np.sqrt(5.0) / 2.0 / np.sqrt(M), k=float(np.mean(k)),
                        phi=float(np.mean([d["solid_fraction"][-1] for d in ds])),
                        phi_bulk=float(np.mean([np.nan if d["solid_fraction_bulk"] is None
                                                else d["solid_fraction_bulk"][-1] for d in ds])))
    return out


def isotropic_bound(series, preparation="handover", level=0.95):
    """How far from 0 the isotropic packing's expected ε can be, from all its compressed states.

    The isotropic preparation has no preferred axis (no gravity, six walls driven alike), so
    its expected ε is 0 and each state's ε is sampling noise. The states (every N) are pooled
    by their inverse i.i.d. variance (:func:`end_values`, ``sigma_iid`` ∝ 1/√M). Two standard
    errors of that mean: ``se_iid`` from the i.i.d. σ (an upper estimate: the contacts of one
    sphere spread around it, so their normals are anti-correlated and the states scatter less
    than σ says), and ``se_scatter`` from the states' own scatter about the mean (χ²/dof times
    the i.i.d. variance), whose bound takes Student's t with n − 1 degrees of freedom.

    Returns
    -------
    dict
        ``n``, ``mean``, ``chi2_dof``, ``se_iid``, ``se_scatter``, ``upper_iid``,
        ``upper_scatter`` (the ``level`` upper bounds of |E ε_iso|: |mean| + z·se_iid and
        |mean| + t·se_scatter).
    """
    eps, sig = [], []
    for (pk, prep, _), v in end_values(series).items():
        if pk == "iso" and prep == preparation:
            eps += list(v["eps"])
            sig += list(v["sigma_iid"])
    if not eps:
        raise MissingInput(f"no isotropic {preparation} state")
    eps, w = np.array(eps), 1.0 / np.array(sig) ** 2
    n = len(eps)
    m = float(np.sum(w * eps) / np.sum(w))
    chi2 = float(np.sum(w * (eps - m) ** 2) / (n - 1)) if n > 1 else float("nan")
    se_iid = float(np.sqrt(1.0 / np.sum(w)))
    se_sc = se_iid * float(np.sqrt(chi2)) if n > 1 else float("nan")
    q = 0.5 + 0.5 * level
    return dict(n=n, mean=m, chi2_dof=chi2, se_iid=se_iid, se_scatter=se_sc,
                # the normal's and Student's t quantiles (scipy.stats' norm.ppf and t.ppf are these, without
                # the 1.2 s of importing scipy.stats)
                upper_iid=abs(m) + float(special.ndtri(q)) * se_iid,
                upper_scatter=abs(m) + float(special.stdtrit(n - 1, q)) * se_sc if n > 1 else float("nan"))


def summary_lines(series):
    """Text: ε at the end per group (each state, mean ± SE) and the isotropic bound."""
    lines = []
    for (pk, prep, n), v in sorted(end_values(series).items()):
        lines.append(f"{pk:5s} {prep:9s} N = {n:>5s}: ε = {v['mean']:+.4f} ± {v['se']:.4f} (n = {len(v['eps'])}: "
                     f"{', '.join(f'{e:+.4f}' for e in v['eps'])}; sampling σ per state {np.mean(v['sigma_iid']):.4f}), "
                     f"φ_box {v['phi']:.4f}, φ_bulk {v['phi_bulk']:.4f}, k {v['k']:.2f}")
    try:
        b = isotropic_bound(series)
    except MissingInput:
        return lines
    lines.append(f"isotropic, all N pooled (n = {b['n']}): ε = {b['mean']:+.4f} ± {b['se_iid']:.4f} (i.i.d. normals) "
                 f"or ± {b['se_scatter']:.4f} (the states' scatter, χ²/dof = {b['chi2_dof']:.2f}); 95 % upper bound "
                 f"of |ε_iso| {b['upper_iid']:.4f} or {b['upper_scatter']:.4f}; ten times it "
                 f"{10 * b['upper_iid']:.3f} or {10 * b['upper_scatter']:.3f}")
    return lines


def make_figure(series, x="solid_fraction"):
    """ε (left) and k (right) against φ (or ε_v); returns the figure.

    ``series``: compress product paths or :func:`read_compress` / :func:`read_table` dicts.
    Line gids: ``fabric_eps:<path>``, ``coordination:<path>`` (the latter only where the
    coordination is recorded); the marks ``table1`` (Table I's ε) and ``paper_end`` (the
    paper's end range).
    """
    if x not in X_CHOICES:
        raise ValueError(f"x={x!r}: allowed {', '.join(X_CHOICES)}")
    data = [read_compress(s) if isinstance(s, (str, os.PathLike)) else s for s in series]
    fig, (ax, axk) = style.figure(width=2 * style.COLUMN_WIDTH, aspect=0.52, ncols=2)
    # line style: by preparation, or by N when all lines share one preparation
    by_n = len({d["preparation"] for d in data}) == 1 and len({d["N"] for d in data}) > 1
    ns = sorted({d["N"] for d in data}, key=lambda v: (len(v), v))
    seen = set()
    for d in data:
        xs = d[x]
        if xs is None:
            raise MissingInput(f"{d['path']} has no {x} series")
        st = style.packing_style(d["packing"])
        ls = _N_LINE[ns.index(d["N"]) % len(_N_LINE)] if by_n else _PREP_LINE.get(d["preparation"], ":")
        group = (d["packing"], d["preparation"], d["N"])
        nseeds = sum(1 for e in data if (e["packing"], e["preparation"], e["N"]) == group)
        label = None
        if group not in seen:
            seen.add(group)
            label = f"{st['label']}, {d['preparation']}, N = {d['N']}" + (f" ({nseeds} seeds)" if nseeds > 1 else "")
        e = np.asarray(d["fabric_eps"], float)
        if d["coordination"] is not None:
            # the ε of a handful of contacts (the isotropic cube's first records, k ≈ 0) is noise
            e = np.where(np.asarray(d["coordination"]) >= K_MIN_EPS, e, np.nan)
        (ln,) = ax.plot(xs, e, color=st["color"], ls=ls, lw=0.8, label=label)
        ln.set_gid(f"fabric_eps:{d['path']}")
        if d["coordination"] is not None:
            (lk,) = axk.plot(xs, d["coordination"], color=st["color"], ls=ls, lw=0.8, label=label)
            lk.set_gid(f"coordination:{d['path']}")
    t1 = PAPER["aniso"]["eps"]
    ax.axhline(t1, color="0.4", ls=":", lw=0.8, gid="table1", label=f"Table I, gravitational: ε = {t1:g}")
    ax.axhspan(*PAPER_END_RANGE, color="0.85", lw=0, zorder=0, gid="paper_end",
               label=f"paper's end range {PAPER_END_RANGE[0]:g}–{PAPER_END_RANGE[1]:g}")
    for a in (ax, axk):
        a.set_xlabel(_X_LABEL[x])
    ax.axhline(0.0, color="0.7", lw=0.5)
    ax.set_ylabel(style.FABRIC_EPS_LABEL)
    axk.set_ylabel("coordination k = 2 × contacts / spheres")
    fig.subplots_adjust(wspace=0.3)
    # one legend for both panels, below them (the lines fill the panels)
    h, lab = ax.get_legend_handles_labels()
    style.legend_below(fig, (ax, axk), h, lab, ncol=3, fontsize=6, frameon=False)
    preps = sorted({d["preparation"] for d in data})
    note = [PREPARATIONS[p] for p in preps if p in PREPARATIONS]
    if note:
        style.add_note(fig, " ".join(note) + r" ε: the fabric anisotropy of the particle–particle contact normals "
                       r"(walls excluded), $A_{zz} = \langle n_z^2\rangle$; ε is not drawn where k < "
                       f"{K_MIN_EPS:g} (a handful of contacts).", fontsize=6)
    return fig


#: the preparations as a caption names them (docs/compress.md)
PREPARATIONS = {"handover": "handover (the default preparation): the settled heap loaded by the walls with "
                            "gravity on, gravity faded, then held isotropically at 200 kPa.",
                "dense": "dense: the hand-over, then densified with μ = 0 to φ_bulk ≥ 0.636, μ restored."}


def main(argv=None):
    ap = parser("python -m postprocess.figures.fig4", __doc__.splitlines()[0], "fig4")
    ap.add_argument("products", nargs="*", help="compress products")
    ap.add_argument("--runs", action="store_true", help="every compress product under runs/ (no product given)")
    ap.add_argument("--table", default=TABLE, help=f"the CSV table drawn when no product is given (default {TABLE})")
    ap.add_argument("--export", metavar="CSV", help="write the products' series as the figure's table, then draw")
    ap.add_argument("--x", choices=X_CHOICES, default="solid_fraction")
    ap.add_argument("--packing", default="all", help="packing shown: aniso | iso | all (default: both)")
    ap.add_argument("--summary", action="store_true",
                    help="print the end values (ε per state, mean ± SE per packing and N) and the isotropic bound")
    ap.add_argument("--states", default=STATES,
                    help=f"table of compressed states the summary is taken from, if it exists (default {STATES})")
    ap.add_argument("--export-states", metavar="CSV",
                    help="write the last record of each product given (and of each --table line with --with-table) "
                         "as the table of compressed states, then stop")
    ap.add_argument("--with-table", action="store_true",
                    help="with products: also the lines of --table whose (packing, preparation, N, seed) no product "
                         "has (to --export, --export-states and the figure)")
    ns = ap.parse_args(argv)

    if ns.states != STATES and not os.path.exists(ns.states):   # a table the user named must be there
        ap.error(f"--states {ns.states}: no such file (the committed one is {STATES})")
    if ns.export_states:
        data = [read_compress(p) for p in products_of_kind("compress", ns.products or None)] if (
            ns.products or ns.runs) else []
        if ns.with_table:
            data = _with_table(data, ns.table)
        if not data:
            ap.error("--export-states needs compress products (or --runs, or --with-table)")
        export_states(data, ns.export_states)
        print(f"fig4: wrote {ns.export_states} ({len({_key(d) for d in data})} states)")
        return 0

    def build(ns):
        if ns.products or ns.runs:
            paths = products_of_kind("compress", ns.products or None)
            if not paths:
                raise MissingInput("no compress product (run `make compress` first)")
            data = [read_compress(p) for p in paths]
            if ns.with_table:
                data = _with_table(data, ns.table)
            if ns.export:
                export_table(data, ns.export)
                print(f"fig4: wrote {ns.export}")
        else:
            if ns.export:
                raise MissingInput("--export needs compress products (or --runs)")
            data = read_table(ns.table)
        if ns.packing != "all":
            data = [d for d in data if d["packing"] == ns.packing]
        if not data:
            raise MissingInput(f"no series of packing {ns.packing!r}")
        if ns.summary:
            # the committed states table goes with the committed lines; products are their own ends
            from_table = not (ns.products or ns.runs) and ns.states and os.path.exists(ns.states)
            ends = read_states(ns.states) if from_table else data
            if ns.packing != "all":
                ends = [d for d in ends if d["packing"] == ns.packing]
            if ends is not data:
                print(f"fig4: end values from {ns.states} ({len(ends)} states)")
            print("\n".join(summary_lines(ends)))
        return make_figure(data, ns.x)
    return run_main("fig4", build, ns)


if __name__ == "__main__":
    sys.exit(main())
