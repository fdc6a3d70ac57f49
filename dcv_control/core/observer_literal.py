"""The paper's observer read literally: its one-step error map at the sensor end.

Read literally, ``eq:observer1``-``eq:observer8`` with ``H5`` from ``eq:H5g5a`` is not a
causal initial-value problem (``docs/observer.md``); :func:`literal_sensor_end_map` is its
explicit discretisation, the evidence for the causal realisation of
:class:`dcv_control.core.observer.Observer`.

Nothing here imports ROS.
"""

from __future__ import annotations

import math

import numpy as np

from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import Gains, SandwichedSystem
from dcv_control.core.observer_estimate import FloatArray

__all__ = ["literal_sensor_end_map"]


def literal_sensor_end_map(
    system: SandwichedSystem, grid: CharacteristicGrid, gains: Gains
) -> FloatArray:
    """One-step error map of the paper's observer read literally (the (Y, v) block).

    The experiment of ``docs/observer.md``: ``eq:errorY``, ``eq:errorv1``, ``eq:errorv2``
    with ``Gamma1 = e^{tau A1} L1`` and ``h5 = e^{-tau A1 (x-2)} (A1 ytilde - ytilde')``
    (``eq:H5g5a``), ``ytilde = vtilde(2)``, ztilde(1) = 0, discretised explicitly on the
    delay grid x_l = 1 + l / n_delay (exact shift, dt = tau / n_delay) with
    ``ytilde'(t_k) ~ (vtilde_nd^k - vtilde_nd^{k-1}) / dt`` (the only explicit choice: the
    equation at x = 2 does not determine v_t(2)). State
    ``[Ytilde, vtilde_0 .. vtilde_nd, vtilde_nd^{k-1}]``; returns the (n_delay + 3)^2 matrix.
    The isolated sensor-end pair ``v_nd^{k+1} = v_{nd-1}^k + (1 - dt A1) v_nd^k - v_nd^{k-1}``
    has |lambda| = 1; coupled with the rest of the line the map is unstable (paper data:
    spectral radius 1.0322 per step).
    """
    nd = grid.n_delay
    dt = grid.dt
    tau = grid.tau
    a1 = float(system.A1[0, 0])
    c1 = float(system.C1[0, 0])
    g1 = math.exp(tau * a1) * float(gains.L1[0, 0])
    n = nd + 3
    iY, iv0, ivn, iprev = 0, 1, 1 + nd, nd + 2
    M = np.zeros((n, n))
    # Ytilde^{k+1} = Ytilde + dt (A1 Ytilde - Gamma1 v_nd)
    M[iY, iY] = 1.0 + dt * a1
    M[iY, ivn] = -dt * g1
    # v_0^{k+1} = C1 Ytilde^{k+1}
    M[iv0, :] = c1 * M[iY, :]
    # v_l^{k+1} = v_{l-1}^k - dt h5_l, h5_l = e^{-tau A1 (x_l - 2)} (A1 v_nd - (v_nd - v_prev)/dt)
    for ll in range(1, nd + 1):
        xl = 1.0 + ll / nd
        e = math.exp(-tau * a1 * (xl - 2.0))
        M[iv0 + ll, iv0 + ll - 1] += 1.0
        M[iv0 + ll, ivn] += -dt * e * a1 + e
        M[iv0 + ll, iprev] += -e
    M[iprev, ivn] = 1.0
    return M
