"""The elastic limit's curves from a shear's fine records: the one conversion of the records
(tension-positive strain and stress tensors, the friction dissipation) into the paper's q,
compression-positive p, ε_q and the box volume, for the running shear
(yade_scripts/stages/triaxial/fine_records.py) and for a product read afterwards
(:func:`postprocess.runs.fine_records`) alike; signs change in
:mod:`postprocess.contract.conventions` only.
"""
from __future__ import annotations

import numpy as np

from postprocess.contract import conventions as C

#: the curves the elastic limit reads, in :func:`postprocess.yieldpoint.elastic.product_limit`'s argument order
CURVES = ("eps_q", "q", "p", "time", "dissipation", "volume", "sliding_interior")


def fine_curves(strain, stress, dissipation, box0, time, sliding_interior=None):
    """The elastic limit's curves (:data:`CURVES`) from a shear's fine records: the one
    conversion, for the running shear (yade_scripts/stages/triaxial/fine_records.py) and for a
    product read afterwards (:func:`postprocess.runs.fine_records`) alike.

    Parameters
    ----------
    strain : array_like, shape (n, 3)
        ``fine_strain``: ln(L_i/L0_i) of the box since the shear started [1], tension-positive.
    stress : array_like, shape (n, 3, 3)
        ``fine_stress`` [Pa], tension-positive.
    dissipation : array_like, shape (n,)
        ``fine_friction_dissipation`` [J] since the shear started (NaN once not counted).
    box0 : array_like, shape (3,)
        The box's edges at the shear's start [m].
    time : array_like, shape (n,)
        The records' times [s].
    sliding_interior : array_like, shape (n,), optional
        ``fine_sliding_interior`` [1] (a crystal's); NaN where not recorded (default).

    Returns
    -------
    dict
        ``eps_q`` [1], the paper's ``q`` and compression-positive ``p`` [Pa] (conventions),
        ``time`` [s], ``dissipation`` [J], ``volume`` [m³] (``box0`` strained by ``strain``),
        ``sliding_interior`` [1].
    """
    strain = np.asarray(strain, float).reshape(-1, 3)
    stress = np.asarray(stress, float).reshape(-1, 3, 3)
    n = strain.shape[0]
    si = np.full(n, np.nan) if sliding_interior is None else np.asarray(sliding_interior, float).reshape(n)
    return {"eps_q": C.deviatoric_strain(strain), "q": C.deviator_q(stress), "p": C.mean_pressure(stress),
            "time": np.asarray(time, float).reshape(n), "dissipation": np.asarray(dissipation, float).reshape(n),
            "volume": np.prod(np.asarray(box0, float) * np.exp(strain), axis=-1), "sliding_interior": si}
