"""The characteristic-grid step of a general sandwiched system (X in R^n, Y in R^m).

The scheme of :mod:`dcv_control.core.discretisation` (the DCV plant's) with vector ODEs:
transport of z, w by one node per step (q1 dt = q2 dt = 1/N), the in-domain coupling by
the trapezoid rule along the characteristics (a 2x2 system per node, determinant
1 + a1 + a2 with a_i = c_i dt / 2), the ODEs by the exact exponential of an input that is
linear over the step::

    X' = e^{A0 dt} X + W0 g(t_k) + W1 g(t_{k+1}),   g = E0 w(0) + B0 U,
    W1 = dt phi2(A0 dt),  W0 = dt (phi1(A0 dt) - phi2(A0 dt))

(``phi1``, ``phi2`` from one ``scipy.linalg.expm`` of a 3n x 3n block matrix), and the
boundary nodes closed with the boundary conditions: at x = 0 the unknowns (w_0', X') reduce
to one scalar equation for w_0' (X' is affine in it), likewise (z_N', Y') at x = 1. Second
order; O((n + m) N) per step in numpy. The state is a
:class:`dcv_control.core.general.controller.VectorEstimate`. Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from dcv_control.core.general.controller import VectorEstimate
from dcv_control.core.general.system import FloatArray, GeneralSystem
from dcv_control.core.model import ModelError

__all__ = ["VectorPlant", "exponential_weights", "state_norm"]


def exponential_weights(a: FloatArray, dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(e^{a dt}, W0, W1) of the linear-input exponential step (module docstring)."""
    k = a.shape[0]
    block = np.zeros((3 * k, 3 * k))
    block[:k, :k] = a * dt
    block[:k, k : 2 * k] = np.eye(k) * dt
    block[k : 2 * k, 2 * k :] = np.eye(k)
    ex = scipy.linalg.expm(block)
    e, p1, p2 = ex[:k, :k], ex[:k, k : 2 * k], ex[:k, 2 * k :]  # p1 = dt phi1, p2 = dt phi2
    return e, p1 - p2, p2


def state_norm(state: VectorEstimate, N: int) -> float:
    """sqrt(int z^2 + int w^2 + |X|^2 + |Y|^2) (trapezoid on the N-cell grid)."""
    wq = np.full(N + 1, 1.0 / N)
    wq[0] = wq[-1] = 0.5 / N
    energy = float(wq @ (state.z**2 + state.w**2))
    return math.sqrt(energy + float(state.X @ state.X) + float(state.Y @ state.Y))


@dataclass
class VectorPlant:
    """The discretised general system on N cells (dt = 1 / (N q1)), advanced by :meth:`step`.

    Raises
    ------
    ModelError
        If q1 != q2 or N < 2.
    """

    system: GeneralSystem
    N: int
    state: VectorEstimate

    def __post_init__(self) -> None:
        s = self.system
        if abs(s.q1 - s.q2) > 1e-12 * s.q1:
            raise ModelError(f"q1 = {s.q1} must equal q2 = {s.q2} on the characteristic grid")
        if self.N < 2:
            raise ModelError(f"N = {self.N} must be >= 2")
        self.dt = 1.0 / (self.N * s.q1)
        self._e0, self._w00, self._w10 = exponential_weights(s.A0, self.dt)
        self._e1, self._w01, self._w11 = exponential_weights(s.A1, self.dt)
        self._a1, self._a2 = 0.5 * s.c1 * self.dt, 0.5 * s.c2 * self.dt
        self.t = 0.0

    def step(self, U: float) -> None:
        """Advance one step t -> t + dt with the force U held."""
        s, st = self.system, self.state
        z, w, a1, a2 = st.z, st.w, self._a1, self._a2
        det = 1.0 + a1 + a2
        rz = z[:-1] - a1 * (z[:-1] + w[:-1])  # known parts along the characteristics
        rw = w[1:] - a2 * (z[1:] + w[1:])
        zn = np.empty_like(z)
        wn = np.empty_like(w)
        zn[1:-1] = ((1.0 + a2) * rz[:-1] - a1 * rw[1:]) / det
        wn[1:-1] = ((1.0 + a1) * rw[1:] - a2 * rz[:-1]) / det
        # x = 0: X' = r0 + W1 E0 w0', z0' = p w0' + C0 X', w0' (1 + a2) + a2 z0' = rw[0]
        b0u = s.B0[:, 0] * U
        r0 = self._e0 @ st.X + self._w00 @ (s.E0[:, 0] * w[0] + b0u) + self._w10 @ b0u
        k0 = self._w10 @ s.E0[:, 0]
        c0 = s.C0[0]
        w0 = (rw[0] - a2 * float(c0 @ r0)) / (1.0 + a2 + a2 * (s.p + float(c0 @ k0)))
        X = r0 + k0 * w0
        wn[0], zn[0] = w0, s.p * w0 + float(c0 @ X)
        # x = 1: Y' = r1 + W1 B1 zN', wN' = q zN' + C1 Y', (1 + a1) zN' + a1 wN' = rz[-1]
        r1 = self._e1 @ st.Y + self._w01 @ (s.B1[:, 0] * z[-1])
        k1 = self._w11 @ s.B1[:, 0]
        c1 = s.C1[0]
        zN = (rz[-1] - a1 * float(c1 @ r1)) / (1.0 + a1 + a1 * (s.q + float(c1 @ k1)))
        Y = r1 + k1 * zN
        zn[-1], wn[-1] = zN, s.q * zN + float(c1 @ Y)
        self.state = VectorEstimate(X=X, Y=Y, z=zn, w=wn)
        self.t += self.dt
