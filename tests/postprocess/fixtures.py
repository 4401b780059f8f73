"""Synthetic products with known curves, written with :class:`postprocess.contract.writer.RunWriter`.

``write_triaxial`` builds a triaxial product whose curves are known in closed form:

* strain: ε_zz = −ε_q, ε_xx = ε_yy = +ε_q/2 (so ``deviatoric_strain`` returns ε_q);
* tangential part: q_T(ε_q) = q_T∞ (1 − e^{−ε_q/x_c}) [+ overshoot bump], stored as the
  traceless σ_T = diag(2q_T/3, 2q_T/3, −4q_T/3) (its paper's q is q_T);
* normal part: q_N(ε_q) = q_N∞ (1 − e^{−ε_q/x_n}); σ_N = σ − σ_T;
* wall stress: σ_xx = σ_yy = −P (constant lateral confinement, tension-positive),
  σ_zz = −P − 2q with q = q_N + q_T, so p = P + 2q/3;
* sliding_fraction: s∞ (1 − e^{−ε_q/x_s}).

``write_compress`` builds a compress product with ``fabric_eps`` against
``solid_fraction``. Both return a dict of the true curves and values.
"""
from __future__ import annotations

import os

import numpy as np

from postprocess.contract.writer import RunWriter
from postprocess.yieldpoint.synthetic import ar1, curve, settling_index
from postprocess.contract.units import kPa


def _diag3(a, b, c):
    out = np.zeros((len(a), 3, 3))
    out[:, 0, 0], out[:, 1, 1], out[:, 2, 2] = a, b, c
    return out


def _write_all(w, steps, times, values):
    """Append whole series: the first record through RunWriter.append (which creates the
    schema-checked datasets), the rest in one resize — record-by-record appends cost
    ~1 s per fixture and the whole test folder must stay under a minute."""
    for name, v in values.items():
        w.append(name, steps[0], times[0], v[0])
        g = w.f[f"/observables/{name}"]
        n = len(steps)
        for key, data in (("step", steps), ("time", times), ("value", np.asarray(v, float))):
            g[key].resize(n, axis=0)
            g[key][1:] = data[1:]


def triax_path(root, packing="aniso", P=800e3, N=500, seed=1):
    """``root/<packing>-N<N>-s<seed>/triax_P<kPa>.h5`` (the layout ``make loci`` globs)."""
    return os.path.join(str(root), f"{packing}-N{N}-s{seed}", f"triax_P{kPa(P):g}.h5")


def write_triaxial(path, P=800e3, packing="aniso", N=500, seed=1, model="linear",
                   inertial_number=1e-3, n=600, eps_max=0.1, qT_inf=None, qN_inf=None,
                   x_c=0.005, x_n=0.01, overshoot=0.0, noise=0.0, phi=0.9, s_inf=0.3,
                   x_s=0.01, noise_seed=0, extra_parameters=None, fabric_eps0=None, coordination0=5.0,
                   solid_fraction0=0.64, fine=None, summary=None):
    """Write a synthetic triaxial product; return the true curves.

    Parameters
    ----------
    path : str
        Product path.
    P : float
        Confining pressure [Pa].
    qT_inf, qN_inf : float, optional
        Plateau values of q_T and q_N [Pa]; default 0.15 P and 0.25 P.
    overshoot : float
        Overshoot of q_T as a fraction of q_T∞ (see :func:`postprocess.yieldpoint.synthetic.curve`).
    noise : float
        AR(1) noise on q_T (and on σ_zz) as a fraction of q_T∞.
    fabric_eps0, coordination0, solid_fraction0 : float
        Values of fabric_eps (default 0.05 aniso, 0.002 otherwise), coordination and
        solid_fraction at the first record (they drift linearly afterwards).
    fine : ElasticRecord, optional
        Fine records to write beside (:func:`postprocess.yieldpoint.synthetic.elastic_limit_record`:
        its ε_q, q, p and dissipation at constant volume, the time ε_q / (1 /s), and a
        ``box_size`` whose box holds its volume).
    summary : dict, optional
        More ``/summary`` entries.
    """
    if fabric_eps0 is None:
        fabric_eps0 = 0.05 if packing == "aniso" else 0.002
    qT_inf = 0.15 * P if qT_inf is None else qT_inf
    qN_inf = 0.25 * P if qN_inf is None else qN_inf
    eps = np.linspace(0.0, eps_max, n)
    kind = "overshoot" if overshoot else "rise"
    qT_true = curve(kind, eps, qT_inf, x_c, overshoot)
    qN_true = qN_inf * (1.0 - np.exp(-eps / x_n))
    rng = np.random.default_rng(noise_seed)
    qT = qT_true + (ar1(n, phi, noise * qT_inf, rng) if noise else 0.0)
    qN = qN_true
    q = qN + qT
    sl = s_inf * (1.0 - np.exp(-eps / x_s))
    prm = {"P": float(P), "packing": packing, "N": int(N), "seed": int(seed), "model": model,
           "inertial_number": float(inertial_number)}
    prm.update(extra_parameters or {})
    w = RunWriter(path, "triaxial", prm, creator="tests/postprocess/fixtures.py")
    z = np.zeros(n)
    strain = np.stack([0.5 * eps, 0.5 * eps, -eps], axis=1)
    sig = _diag3(np.full(n, -P), np.full(n, -P), -P - 2.0 * q)
    sig_T = _diag3(2 * qT / 3, 2 * qT / 3, -4 * qT / 3)
    _write_all(w, np.arange(n) * 100, np.arange(n) * 1e-4, {
        "strain": strain, "stress": sig, "stress_contact": sig, "stress_normal": sig - sig_T,
        "stress_tangential": sig_T, "sliding_fraction": sl, "coordination": coordination0 - eps + z,
        "fabric_eps": fabric_eps0 + 0.1 * eps, "solid_fraction": solid_fraction0 - 0.05 * eps,
        "mean_pressure": P + 2.0 * q / 3.0,
    })
    if fine is not None:
        _write_fine(w, fine)
    w.summary(P_Pa=float(P), **(summary or {}))
    w.finish()
    i_on = settling_index(qT_true, qT_inf, 0.02)
    return {"path": str(path), "eps_q": eps, "q_T": qT, "q_T_true": qT_true, "q_N": qN, "q": q,
            "p": P + 2.0 * q / 3.0, "sliding_fraction": sl, "onset_index": i_on,
            "onset_strain": None if i_on is None else float(eps[i_on]), "qT_inf": qT_inf,
            "parameters": prm}


def _write_fine(w, rec):
    """The fine series of an ElasticRecord ``rec`` (σ_lat = −p + 2q/3, σ_zz = −p − 4q/3)."""
    x, q, p = rec.eps_q, rec.q, rec.p
    steps = np.arange(x.size) * 10
    _write_all(w, steps, x.copy(), {
        "fine_strain": np.stack([0.5 * x, 0.5 * x, -x], axis=1),
        "fine_stress": _diag3(-p + 2 * q / 3, -p + 2 * q / 3, -p - 4 * q / 3),
        "fine_friction_dissipation": rec.dissipation})
    _write_all(w, steps[:1], x[:1], {"box_size": np.full((1, 3), rec.volume ** (1 / 3))})


def write_compress(path, packing="aniso", n=200, phi0=0.58, phi1=0.64, eps0=0.107, eps_min=0.03):
    """Write a synthetic compress product: fabric_eps falls from eps0 to a minimum and rises.

    Returns the true ``solid_fraction``, ``fabric_eps`` and ``strain`` arrays.
    """
    phi = np.linspace(phi0, phi1, n)
    t = (phi - phi0) / (phi1 - phi0)
    feps = eps_min + (eps0 - eps_min) * (1 - t) ** 2 + 0.02 * t ** 3
    ez = np.log(phi0 / phi) / 3.0  # isotropic shrink: ln(L/L0) = ln(φ0/φ)/3 per axis
    w = RunWriter(path, "compress", {"packing": packing, "N": 500, "seed": 1},
                  creator="tests/postprocess/fixtures.py")
    _write_all(w, np.arange(n), np.arange(n) * 1e-3, {
        "solid_fraction": phi, "fabric_eps": feps, "strain": np.repeat(ez[:, None], 3, axis=1)})
    w.finish()
    return {"path": str(path), "solid_fraction": phi, "fabric_eps": feps, "strain": ez}
