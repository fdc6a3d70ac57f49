"""Closed-form kernels of a general system for c1 = c2 = 0 (references for the solvers).

With no in-domain coupling the kernel PDEs are pure transport and the ODE boundary data
are matrix exponentials (``scipy.linalg.expm``); with Q = q1 = q2:

Controller (``eq:Kerc1``-``eq:Kerc2a``)::

    J3 = K2 = 0
    gamma(x)  = -F1 e^{A1 (1 - x) / Q}                 (-Q gamma' = gamma A1, gamma(1) = -F1)
    lambda(x) = (C1 - q F1) e^{-A1' (1 - x) / Q},  A1' = A1 - B1 C1 / q
                                                     (Q lambda' = lambda A1 + Q J2(x,1) C1)
    K3(x, y)  = gamma(x + 1 - y) B1 / Q                 (constant along (1, 1))
    J2(x, y)  = -lambda(x + 1 - y) B1 / (q Q)

Observer (``eq:t2c1``-``eq:K1c2``)::

    psi = 0,  K1(y) = e^{A0 y / q1} L0 / q1,  phi(x, y) = -C0 K1(y - x)

Nothing here imports ROS.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from dcv_control.core.general.system import FloatArray, GeneralSystem
from dcv_control.core.model import Gains, KernelError

__all__ = ["uncoupled_controller_kernels", "uncoupled_observer_kernels"]


def _require_uncoupled(system: GeneralSystem) -> None:
    if system.c1 != 0.0 or system.c2 != 0.0 or system.q1 != system.q2:
        raise KernelError(
            f"the closed form needs c1 = c2 = 0 and q1 = q2 (got c1 = {system.c1}, "
            f"c2 = {system.c2}, q1 = {system.q1}, q2 = {system.q2})"
        )


def _expm_rows(start: FloatArray, a: FloatArray, s: FloatArray) -> FloatArray:
    """start e^{a s_i} for every s_i: (s.size, k)."""
    return np.stack([start @ scipy.linalg.expm(a * si) for si in s])


def uncoupled_controller_kernels(
    system: GeneralSystem, gains: Gains, x: FloatArray
) -> dict[str, FloatArray]:
    """gamma, lam (x.size, m) and K3, J3, K2, J2 (x.size, x.size) on the uniform nodes x
    (0 below the diagonal), for c1 = c2 = 0.

    Raises
    ------
    KernelError
        If c1, c2 are not zero or q1 != q2.
    """
    _require_uncoupled(system)
    s = system
    Q = s.q1
    F1 = np.asarray(gains.F1, dtype=np.float64).reshape(-1)
    gamma = _expm_rows(-F1, s.A1 / Q, 1.0 - x)
    a1p = s.A1 - s.B1 @ s.C1 / s.q  # J2(x,1) C1 = -lambda B1 C1 / (q Q)
    lam = _expm_rows(s.C1[0] - s.q * F1, -a1p / Q, 1.0 - x)
    # K3, J2 are constant along (1, 1): K3(x_i, y_j) = gamma(x_{N - (j - i)}) B1 / Q (uniform x)
    N = x.size - 1
    i, j = np.meshgrid(np.arange(N + 1), np.arange(N + 1), indexing="ij")
    upper = j >= i
    back = np.where(upper, N - (j - i), 0)
    K3 = np.where(upper, (gamma @ s.B1[:, 0])[back] / Q, 0.0)
    J2 = np.where(upper, -(lam @ s.B1[:, 0])[back] / (s.q * Q), 0.0)
    zero = np.zeros_like(K3)
    return {"gamma": gamma, "lam": lam, "K3": K3, "J3": zero, "K2": zero, "J2": J2}


def uncoupled_observer_kernels(
    system: GeneralSystem, L0: FloatArray, x: FloatArray
) -> dict[str, FloatArray]:
    """K1 (x.size, n), psi and phi (x.size, x.size; NaN below the diagonal) for c1 = c2 = 0.

    Raises
    ------
    KernelError
        If c1, c2 are not zero or q1 != q2.
    """
    _require_uncoupled(system)
    s = system
    L0v = np.asarray(L0, dtype=np.float64).reshape(-1)
    K1 = np.stack([scipy.linalg.expm(s.A0 * y / s.q1) @ L0v / s.q1 for y in x])
    X, Yg = np.meshgrid(x, x, indexing="ij")
    d = np.rint((Yg - X) * (x.size - 1)).astype(int)  # the node distance y - x
    phi = np.where(d >= 0, -(K1 @ s.C0[0])[np.maximum(d, 0)], np.nan)
    psi = np.where(d >= 0, 0.0, np.nan)
    return {"K1": K1, "psi": psi, "phi": phi}
