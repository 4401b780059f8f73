"""Command line of the EMT: ``python -m emt {omega,threshold,consolidate,locus,assembly}``.

Pressures are given and printed in kPa, the shear modulus in GPa; everything
inside is SI. ``--json`` prints machine-readable output whose dimensional keys
carry their unit (``p_kPa``, ``q_kPa``). q is the paper's (σ₁₁ − σ₃₃)/2.
Argument errors name the parameter and its allowed range and exit with status 2.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from .assembly import AffineAssembly
from .consolidation import consolidate, critical_ratios, sliding_threshold
from .parameters import DEFAULT_G, DEFAULT_K, DEFAULT_MU, DEFAULT_NU, DEFAULT_PHI, EMTError, Material, Specimen
from .yield_locus import locus, omega, triaxial_critical_angle

KPA = 1e3
GPA = 1e9


def _common(sp, eps_many=False):
    sp.add_argument("--eps", type=float, nargs="+" if eps_many else None, default=[0.0] if eps_many else 0.0,
                    help="fabric anisotropy eps, -0.5 <= eps <= 1 (default 0)")
    sp.add_argument("--mu", type=float, default=DEFAULT_MU, help=f"friction coefficient, mu >= 0 (default {DEFAULT_MU})")
    sp.add_argument("--nu", type=float, default=DEFAULT_NU, help=f"Poisson ratio, -1 < nu < 0.5 (default {DEFAULT_NU})")
    sp.add_argument("--G", type=float, default=DEFAULT_G / GPA, help=f"shear modulus [GPa] > 0 (default {DEFAULT_G / GPA:g})")
    sp.add_argument("--k", type=float, default=DEFAULT_K, help=f"coordination number > 0 (default {DEFAULT_K:g})")
    sp.add_argument("--phi", type=float, default=DEFAULT_PHI, help=f"solid fraction, 0 < phi < 1 (default {DEFAULT_PHI:g})")
    sp.add_argument("--json", action="store_true", help="print JSON instead of a table")


def _p1_arg(text):
    t = text.strip().lower()
    if t in ("none", "auto"):
        return None
    if t in ("inf", "never"):
        return math.inf
    try:
        v = float(t)
    except ValueError:
        raise argparse.ArgumentTypeError(f"p1 must be a pressure in kPa (>= 0), 'inf' or 'none', got {text!r}") from None
    if not v >= 0.0:
        raise argparse.ArgumentTypeError(f"p1 = {text} is outside the allowed range 0 <= p1 [kPa] (or 'inf', 'none')")
    return v * KPA


def _pressures(values, name="p"):
    a = np.asarray(values, dtype=float)
    bad = ~(a > 0) | ~np.isfinite(a)
    if bad.any():
        raise EMTError(f"{name} = {a[bad][0]:g} kPa is outside the allowed range {name} > 0 [kPa]")
    return a * KPA


def build_parser():
    ap = argparse.ArgumentParser(prog="python -m emt", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)

    s = sub.add_parser("omega", help="q/p at first yield from an elastic state, Eq. (19)/(A4)")
    _common(s, eps_many=True)

    s = sub.add_parser("threshold", help="eps* of Eq. (6): consolidation slides from p -> 0 beyond it")
    _common(s)

    s = sub.add_parser("consolidate", help="gamma(p), Delta(p) at q = 0, Eqs. (7), (9), (10); Figs. 1-2")
    _common(s)
    s.add_argument("--p", type=float, nargs="+", required=True, help="pressures [kPa] > 0")
    s.add_argument("--p1", type=_p1_arg, default=None,
                   help="first-sliding pressure [kPa]; 'none' (default): model's own (inf below eps*, 0 above)")
    s.add_argument("--freeze", choices=("displacement", "force"), default="displacement",
                   help="what stays constant after first sliding (docs/emt.md); default displacement")

    s = sub.add_parser("locus", help="yield locus q(p) in triaxial compression at constant p, Eqs. (19), (25); Fig. 3")
    _common(s)
    s.add_argument("--p", type=float, nargs="+", required=True, help="pressures [kPa] > 0")
    s.add_argument("--p1", type=_p1_arg, default=None, help="first-sliding pressure [kPa] (as for consolidate)")
    s.add_argument("--freeze", choices=("displacement", "force"), default="displacement",
                   help="reading of Eq. (10) for the consolidated state beyond p1 (docs/emt.md); default displacement")

    s = sub.add_parser("assembly", help="contact-by-contact affine solver: consolidation then triaxial at constant p")
    _common(s)
    s.add_argument("--p", type=float, required=True, help="pressure [kPa] > 0")
    s.add_argument("--gamma-t-max", type=float, default=None,
                   help="final shear-strain increment (< 0); default 2x the elastic first-yield increment")
    s.add_argument("--law", choices=("secant", "incremental"), default="secant", help="tangential law")
    s.add_argument("--n-theta", type=int, default=64, help="orientation nodes in cos(theta) (>= 2)")
    s.add_argument("--n-phi", type=int, default=0, help="0: axisymmetric; >= 3: full (theta, phi) grid")
    s.add_argument("--steps", type=int, default=200, help="triaxial load steps (>= 1)")
    s.add_argument("--consolidation-steps", type=int, default=40,
                   help="consolidation steps at q = 0, pressures geometric from p-start to p (>= 1; default 40)")
    s.add_argument("--p-start", type=float, default=None,
                   help="first consolidation pressure [kPa], 0 < p-start <= p (default p/1000)")
    s.add_argument("--every", type=int, default=20, help="print every N-th triaxial step in the table")
    s.add_argument("--on-opening", choices=("raise", "flag"), default="raise", help="contact loss handling")
    return ap


def _specimen(a, eps=None):
    return Specimen.make(eps=a.eps if eps is None else eps, mu=a.mu, nu=a.nu, G=a.G * GPA, k=a.k, phi=a.phi)


def _table(headers, rows, out):
    cells = [[h for h in headers]] + [[_fmt(v) for v in r] for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(headers))]
    for j, r in enumerate(cells):
        out.write("  ".join(c.rjust(w) for c, w in zip(r, widths)) + "\n")
        if j == 0:
            out.write("  ".join("-" * w for w in widths) + "\n")


def _fmt(v):
    if isinstance(v, str):
        return v
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if v is None:
        return "-"
    v = float(v)
    if math.isinf(v) or math.isnan(v):
        return str(v)
    return f"{v:.6g}"


def _num(v):
    v = float(v)
    return None if math.isnan(v) else (("inf" if v > 0 else "-inf") if math.isinf(v) else v)


def _params(a, eps):
    return {"eps": eps, "mu": a.mu, "nu": a.nu, "G_GPa": a.G, "k": a.k, "phi": a.phi}


def cmd_omega(a, out):
    rows = []
    for e in a.eps:
        _specimen(a, e)  # validates
        m = Material(mu=a.mu, nu=a.nu)
        rows.append({"eps": e, "mu": a.mu, "nu": a.nu, "omega": omega(e, a.mu, a.nu),
                     "theta_c_deg": math.degrees(triaxial_critical_angle(a.mu, a.nu)), "mu_hat": m.mu_hat, "rho": m.rho})
    if a.json:
        json.dump(rows if len(rows) > 1 else rows[0], out, indent=2)
        out.write("\n")
    else:
        out.write("q/p at first yield from an elastic state, omega (Eq. 19/A4); q = (s11 - s33)/2\n")
        _table(["eps", "mu", "nu", "omega", "theta_c [deg]"], [[r["eps"], r["mu"], r["nu"], r["omega"], r["theta_c_deg"]] for r in rows], out)


def cmd_threshold(a, out):
    sp = _specimen(a)
    th = sliding_threshold(a.mu, a.nu)
    rp, rm = critical_ratios(sp.material)
    d = {"mu": a.mu, "nu": a.nu, "eps_star": th.eps_plus, "eps_star_minus": th.eps_minus,
         "ratio_star": rp, "ratio_star_minus": rm, "kappa_eq6": sp.material.kappa, "rho": sp.material.rho}
    if a.json:
        json.dump(d, out, indent=2)
        out.write("\n")
    else:
        out.write(f"consolidation at q = 0 slides from p -> 0 when eps >= eps* = {_fmt(th.eps_plus)} "
                  f"or eps <= {_fmt(th.eps_minus)} (mu = {a.mu:g}, nu = {a.nu:g});\n"
                  f"there gamma/Delta = {rp:.6g} (Eq. 6); independent of p, G, k, phi.\n")


def cmd_consolidate(a, out):
    sp = _specimen(a)
    r = consolidate(_pressures(a.p), sp, p1=a.p1, freeze=a.freeze)
    rows = [{"p_kPa": p / KPA, "gamma": g, "Delta": D, "gamma_over_Delta": g / D, "sliding": bool(s),
             "q_N_kPa": qn / KPA, "q_T_kPa": qt / KPA}
            for p, g, D, s, qn, qt in zip(r.p, r.gamma, r.Delta, r.sliding, r.q_N, r.q_T)]
    meta = {"p1_kPa": _num(r.p1 / KPA), "gamma1": _num(r.gamma1), "Delta1": _num(r.Delta1),
            "r_elastic": r.r_elastic, "sliding_consistent": r.sliding_consistent, "freeze": r.freeze}
    if a.json:
        json.dump({"parameters": _params(a, a.eps), **meta, "states": rows}, out, indent=2)
        out.write("\n")
    else:
        out.write(f"consolidation at q = 0, eps = {a.eps:g}, mu = {a.mu:g}, nu = {a.nu:g}, G = {a.G:g} GPa, "
                  f"k = {a.k:g}, phi = {a.phi:g}; p1 = {_fmt(r.p1 / KPA)} kPa"
                  f"{'' if r.sliding_consistent else ' (imposed: Eq. 6 not met at p1)'}\n")
        _table(["p [kPa]", "gamma", "Delta", "gamma/Delta", "slid", "q_N [kPa]"],
               [[d["p_kPa"], d["gamma"], d["Delta"], d["gamma_over_Delta"], d["sliding"], d["q_N_kPa"]] for d in rows], out)


def cmd_locus(a, out):
    sp = _specimen(a)
    L = locus(_pressures(a.p), sp, p1=a.p1, freeze=a.freeze)
    rows = [{"p_kPa": p / KPA, "q_kPa": q / KPA, "q_over_p": r, "bent": bool(b)}
            for p, q, r, b in zip(L.p, L.q, L.ratio, L.bent)]
    if a.json:
        json.dump({"parameters": _params(a, a.eps), "omega": L.omega, "p1_kPa": _num(L.consolidation.p1 / KPA),
                   "freeze": L.consolidation.freeze, "points": rows}, out, indent=2)
        out.write("\n")
    else:
        out.write(f"first-yield locus, q = (s11 - s33)/2; omega = {L.omega:.6g}; p1 = {_fmt(L.consolidation.p1 / KPA)} kPa; "
                  f"frozen after p1: tangential {L.consolidation.freeze}\n")
        _table(["p [kPa]", "q [kPa]", "q/p", "branch"],
               [[d["p_kPa"], d["q_kPa"], d["q_over_p"], "chi (B1)" if d["bent"] else "omega (A4)"] for d in rows], out)


def cmd_assembly(a, out):
    sp = _specimen(a)
    if a.steps < 1:
        raise EMTError(f"steps = {a.steps} is outside the allowed range steps >= 1")
    if a.every < 1:
        raise EMTError(f"every = {a.every} is outside the allowed range every >= 1")
    if a.consolidation_steps < 1:
        raise EMTError(f"consolidation-steps = {a.consolidation_steps} is outside the allowed range "
                       "consolidation-steps >= 1")
    p = float(_pressures([a.p])[0])
    p_start = p * 1e-3 if a.p_start is None else a.p_start * KPA
    if not 0.0 < p_start <= p:
        raise EMTError(f"p-start = {p_start / KPA:g} kPa is outside the allowed range 0 < p-start <= p = {a.p:g} [kPa]")
    res = AffineAssembly(sp, n_theta=a.n_theta, n_phi=a.n_phi, law=a.law, on_opening=a.on_opening).compute(
        p, gamma_t_max=a.gamma_t_max, n_consolidation=a.consolidation_steps, n_triaxial=a.steps,
        p_start_ratio=p_start / p)
    fy = res.first_yield()
    e = res.consolidation_end
    idx = [e] + [i for i in range(e + 1, res.p.size) if (i - e) % a.every == 0 or i == res.p.size - 1]
    rows = [{"stage": "consolidation" if res.stage[i] == 0 else "triaxial", "gamma_t": res.gamma_t[i],
             "p_kPa": res.p[i] / KPA, "q_kPa": res.q[i] / KPA, "q_N_kPa": res.q_N[i] / KPA, "q_T_kPa": res.q_T[i] / KPA,
             "q_over_p": res.q[i] / res.p[i], "sliding_fraction": res.sliding_fraction[i],
             "opened_fraction": res.opened_fraction[i]} for i in idx]
    first = None if fy is None else {"p_kPa": fy.p / KPA, "q_kPa": fy.q / KPA, "q_over_p": fy.ratio,
                                     "gamma_t": fy.gamma_t, "theta_deg": math.degrees(fy.theta)}
    cons = {"gamma": res.gamma[e], "Delta": res.Delta[e], "sliding_fraction": res.sliding_fraction[e]}
    if a.json:
        json.dump({"parameters": {**_params(a, a.eps), "law": a.law, "n_theta": a.n_theta, "n_phi": a.n_phi,
                                  "steps": a.steps, "consolidation_steps": a.consolidation_steps,
                                  "p_start_kPa": p_start / KPA},
                   "consolidated": cons, "first_yield": first, "rows": rows}, out, indent=2)
        out.write("\n")
    else:
        out.write(f"affine assembly ({a.law} law), eps = {a.eps:g}, p = {a.p:g} kPa: consolidated gamma = "
                  f"{cons['gamma']:.6g}, Delta = {cons['Delta']:.6g}, sliding fraction {cons['sliding_fraction']:.3g}\n")
        if first:
            out.write(f"first sliding in triaxial: q/p = {first['q_over_p']:.6g} at gamma_t = {first['gamma_t']:.4g}, "
                      f"theta = {first['theta_deg']:.2f} deg\n")
        _table(["stage", "gamma_t", "q [kPa]", "q_N [kPa]", "q_T [kPa]", "q/p", "sliding"],
               [[d["stage"], d["gamma_t"], d["q_kPa"], d["q_N_kPa"], d["q_T_kPa"], d["q_over_p"], d["sliding_fraction"]]
                for d in rows], out)


COMMANDS = {"omega": cmd_omega, "threshold": cmd_threshold, "consolidate": cmd_consolidate, "locus": cmd_locus,
            "assembly": cmd_assembly}


def main(argv=None, out=None):
    """Entry point; returns the exit status (0 ok, 2 bad arguments or input outside the model)."""
    out = sys.stdout if out is None else out
    ap = build_parser()
    a = ap.parse_args(argv)
    try:
        COMMANDS[a.cmd](a, out)
    except EMTError as exc:  # includes ContactOpeningError
        sys.stderr.write(f"python -m emt {a.cmd}: error: {exc}\n")
        return 2
    return 0
