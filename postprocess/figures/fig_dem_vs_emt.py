"""DEM yield loci and the EMT loci on the same axes (a figure the paper does not have).

The EMT (:func:`emt.locus`, Eqs. 19 and 25) is evaluated for each packing with the packing's own
measured fabric anisotropy ε, coordination number k and solid fraction φ, taken at the
start of its triaxial tests (first record of ``fabric_eps``, ``coordination``,
``solid_fraction``, averaged over the packing's runs) and the paper's material
(G = 17 GPa, ν = 0.2, μ = 0.2, D = 0.3 mm, :class:`emt.Specimen` defaults). The paper's
Sec. III D compares Figs. 3 and 8 only qualitatively; this puts them on one plot.

    python -m postprocess.figures.fig_dem_vs_emt [--loci results/loci.h5] [--runs runs] [--out ...]
"""
from __future__ import annotations

import sys

import numpy as np

from . import style
from ._common import LOCI_FILE, MissingInput, parser, run_main
from .fig8 import MARKERS, groups, load


def measured_structure(curves):
    """``{packing: {"eps", "k", "phi", "n"}}`` from the first record of each run's series.

    Missing series give NaN (the EMT default is then used, and the legend says so).
    """
    acc = {}
    for c in curves:
        d = acc.setdefault(str(c.parameters.get("packing")), {"eps": [], "k": [], "phi": []})
        for key, name in (("eps", "fabric_eps"), ("k", "coordination"), ("phi", "solid_fraction")):
            s = c.series.get(name)
            d[key].append(float(s[0]) if s is not None and len(s) else np.nan)
    out = {}
    for pk, d in acc.items():
        out[pk] = {k: (float(np.nanmean(v)) if np.isfinite(v).any() else np.nan) for k, v in d.items()}
        out[pk]["n"] = len(d["eps"])
    return out


def _emt_locus_function():
    """The EMT's bent-locus function q(p) (``emt.locus``; ``emt.yield_locus`` in early versions)."""
    import emt

    for name in ("locus", "yield_locus"):
        f = getattr(emt, name, None)
        if callable(f):
            return f
    raise ImportError("emt has no locus function (looked for emt.locus, emt.yield_locus)")


def emt_locus(p_pa, eps, k=np.nan, phi=np.nan, model=None):
    """EMT q(p) [Pa] for the measured structure (defaults for NaN entries).

    Returns
    -------
    (q [Pa] ndarray, used dict, bent bool ndarray)
    """
    import emt

    locus = _emt_locus_function()
    kw = {"eps": float(eps)}
    if np.isfinite(k):
        kw["k"] = float(k)
    if np.isfinite(phi):
        kw["phi"] = float(phi)
    sp = emt.Specimen.make(**kw)
    res = locus(np.asarray(p_pa, float), sp)
    return np.asarray(res.q, float), {"eps": sp.fabric.eps, "k": sp.fabric.k, "phi": sp.phi}, \
        np.asarray(res.bent, bool)


def make_figure(tables, structure, n_curve=60):
    """DEM points (loci ``points`` table) and EMT curves per packing.

    Parameters
    ----------
    tables : dict
        Loci tables (:func:`postprocess.loci.read_hdf5`).
    structure : dict
        ``{packing: {"eps", "k", "phi"}}`` (:func:`measured_structure`).

    Line gids (kPa): ``dem:<packing>`` (markers), ``emt:<packing>`` (curve).
    """
    pts = tables["points"]
    gr = groups(pts)
    if not gr:
        raise MissingInput("the loci table has no point")
    fig, ax = style.figure()
    pmax = float(np.nanmax(pts["p_Pa"])) * 1.08
    done = set()
    for key, idx in gr.items():
        packing = key[0]
        st = style.packing_style(packing)
        cont = ax.errorbar(style.kpa(pts["p_Pa"][idx]), style.kpa(pts["q_Pa"][idx]),
                           yerr=style.kpa(pts["q_err_Pa"][idx]), ls="none",
                           marker=MARKERS.get(packing, "o"), mfc="none", color=st["color"],
                           capsize=1.5, elinewidth=0.6, label=f"DEM {st['label']}")
        cont.lines[0].set_gid(f"dem:{packing}")
        if packing in done:
            continue
        done.add(packing)
        s = structure.get(packing)
        if s is None or not np.isfinite(s.get("eps", np.nan)):
            print(f"fig_dem_vs_emt: no measured ε for packing {packing}: EMT curve skipped", file=sys.stderr)
            continue
        pp = np.linspace(pmax / n_curve, pmax, n_curve)
        try:
            q, used, _ = emt_locus(pp, s["eps"], s.get("k", np.nan), s.get("phi", np.nan))
        except Exception as e:  # an EMT domain error must not sink the DEM part of the figure
            print(f"fig_dem_vs_emt: EMT failed for {packing} (ε={s['eps']:.3g}): {e}", file=sys.stderr)
            continue
        (ln,) = ax.plot(style.kpa(pp), style.kpa(q), color=st["color"], lw=0.9,
                        label=f"EMT ε={used['eps']:.3f}, k={used['k']:.2f}, φ={used['phi']:.3f}")
        ln.set_gid(f"emt:{packing}")
    ax.set_xlim(0, style.kpa(pmax))
    ax.set_ylim(bottom=0)
    ax.set_xlabel(style.P_LABEL)
    ax.set_ylabel(style.Q_LABEL)
    ax.legend(loc="upper left", fontsize=6)
    return fig


def main(argv=None):
    ap = parser("python -m postprocess.figures.fig_dem_vs_emt", __doc__.splitlines()[0], "fig_dem_vs_emt")
    ap.add_argument("--loci", default=LOCI_FILE, help=f"loci table (default {LOCI_FILE})")
    ap.add_argument("--runs", default="runs", help="where the triaxial products are (for ε, k, φ)")
    ns = ap.parse_args(argv)

    def build(ns):
        from postprocess.runs import find_triaxial, load_triaxial
        tables = load(ns.loci)
        paths = find_triaxial(ns.runs)
        if not paths:
            raise MissingInput(f"no triaxial product under {ns.runs} to measure ε, k, φ")
        return make_figure(tables, measured_structure([load_triaxial(p) for p in paths]))
    return run_main("fig_dem_vs_emt", build, ns)


if __name__ == "__main__":
    sys.exit(main())
