"""The Kalman filter of the ``kalman`` estimator: payload position, velocity and the
accelerometer's bias, with late position fixes fused at their sample time.

The model (why this one: ``docs/sensing.md``)
---------------------------------------------
The state is x = [b_L, Y, beta] (m, m/s, m/s^2) on the accelerometer's own time axis
t_j = t_k - tau (the sample arriving at t_k is Y'(t_j)). The accelerometer is the model's
input: with the sample a = Y' + beta + noise, the velocity follows the quadrature the
paper's observer integrates it with (the characteristic scheme of the payload ODE, exact
for the design model) and the position the plant's trapezoid::

    Y_j   = alpha Y_{j-1} + w0 (a_{j-1} - beta) + w1 (a_j - beta)
    b_L_j = b_L_{j-1} + dt/2 (Y_{j-1} + Y_j)
    beta_j = beta_{j-1} + random walk

that is x_j = F x_{j-1} + G (a_{j-1}, a_j) + noise, F and G constant. The process noise
is that of white acceleration of density ``accel_noise_density`` q (Q_bb = q^2 dt^3/3,
Q_bY = q^2 dt^2/2, Q_YY = q^2 dt) and a bias random walk (Q_beta = bias_walk^2 dt).

Late fixes: a buffer of past states
-----------------------------------
Every step stores (x_j, P_j) in a ring of ``history`` seconds. A fix y = b_L(s) + e taken
at s (index i = round(s / dt) <= j) is fused at i: innovation r = y - x_i[0], S = P_i[0, 0]
+ R, gain K = P_i[:, 0] / S. Between i and j the filter only predicted (the accelerometer
is an input, not a measurement), so re-propagating the corrected state is the closed form
``x_{i+n} += F^n K r``, ``P_{i+n} -= S (F^n K)(F^n K)^T`` for n = 0..j - i, applied to every
stored step at once (one vectorised O(j - i) update with the precomputed powers F^n): the
estimate at j is exactly what a filter that had the fix at s would hold. A fix taken before
the last fused one is refused (``out_of_order``: its re-propagation would need the later
fix fused again), one older than the ring is refused (``stale``), one whose normalised
innovation r^2 / S exceeds ``gate_sigma``^2 is gated out (``gated``). A fix taken after t_j
(latency shorter than tau) waits until the filter reaches it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["FixOutcome", "PayloadFilter", "payload_model"]

FloatArray = NDArray[np.float64]

#: What happened to a fix: fused, gated out, refused (stale, out_of_order), or waiting.
FixOutcome = str


def payload_model(
    alpha: float, w0: float, w1: float, dt: float, noise_density: float, bias_walk: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """F (3, 3), G (3, 2) and Q (3, 3) of the module docstring.

    Parameters
    ----------
    alpha, w0, w1 : the velocity quadrature's coefficients (-, s, s).
    dt : the step (s).
    noise_density : accelerometer white-noise density (m/s^2/sqrt(Hz)).
    bias_walk : bias random-walk density (m/s^2/sqrt(s)).
    """
    h = 0.5 * dt
    F = np.array(
        [[1.0, h * (1.0 + alpha), -h * (w0 + w1)], [0.0, alpha, -(w0 + w1)], [0.0, 0.0, 1.0]]
    )
    G = np.array([[h * w0, h * w1], [w0, w1], [0.0, 0.0]])
    q = noise_density**2
    Q = np.array(
        [
            [q * dt**3 / 3.0, q * dt**2 / 2.0, 0.0],
            [q * dt**2 / 2.0, q * dt, 0.0],
            [0.0, 0.0, bias_walk**2 * dt],
        ]
    )
    return F, G, Q


class PayloadFilter:
    """The filter with its ring of past states (module docstring).

    Parameters
    ----------
    F, G, Q : the model (:func:`payload_model`).
    window : steps kept in the ring (>= 1).
    ahead : steps from the filter's axis to the estimate's (n_delay): the variance of
        :meth:`position_variance_ahead`.
    """

    def __init__(
        self, F: FloatArray, G: FloatArray, Q: FloatArray, window: int, ahead: int
    ) -> None:
        if window < 1:
            raise ValueError(f"kalman.history: window = {window} steps must be >= 1")
        self.F, self.G, self.Q = F, G, Q
        self.W = int(window)
        powers = np.empty((self.W + 1, 3, 3))
        powers[0] = np.eye(3)
        for n in range(1, self.W + 1):
            powers[n] = F @ powers[n - 1]
        self.powers = powers
        Fa, Qa = np.eye(3), np.zeros((3, 3))
        for _ in range(int(ahead)):
            Qa = F @ Qa @ F.T + Q
            Fa = F @ Fa
        self._f_ahead, self._q_ahead = Fa[0].copy(), float(Qa[0, 0])
        self.x_hist = np.zeros((self.W, 3))
        self.P_hist = np.zeros((self.W, 3, 3))
        self.j = -1
        self.last_fused = -1

    def start(self, x0: FloatArray, P0: FloatArray) -> None:
        """The state at j = 0."""
        self.j = 0
        self.x_hist[0] = x0
        self.P_hist[0] = P0

    @property
    def x(self) -> FloatArray:
        """x_j (a view)."""
        row: FloatArray = self.x_hist[self.j % self.W]
        return row

    @property
    def P(self) -> FloatArray:
        """P_j (a view)."""
        mat: FloatArray = self.P_hist[self.j % self.W]
        return mat

    def predict(self, a_prev: float, a: float) -> None:
        """One step j -> j + 1 with the samples a_j (``a_prev``) and a_{j+1} (``a``)."""
        x, P = self.x, self.P
        nxt = (self.j + 1) % self.W
        self.x_hist[nxt] = self.F @ x + self.G[:, 0] * a_prev + self.G[:, 1] * a
        self.P_hist[nxt] = self.F @ P @ self.F.T + self.Q
        self.j += 1

    def fuse(self, index: int, y: float, R: float, gate_sigma: float) -> FixOutcome:
        """Fuse the fix ``y`` (m, variance ``R`` m^2) taken at step ``index`` of the axis.

        Returns ``"fused"``, ``"gated"``, ``"stale"``, ``"out_of_order"`` or ``"waiting"``
        (index after j: call again once the filter has reached it).
        """
        n = self.j - index
        if n < 0:
            return "waiting"
        if n >= self.W:
            return "stale"
        if index < self.last_fused:
            return "out_of_order"
        i = index % self.W
        r = y - float(self.x_hist[i, 0])
        S = float(self.P_hist[i, 0, 0]) + R
        if gate_sigma > 0.0 and r * r > gate_sigma * gate_sigma * S:
            return "gated"
        K = self.P_hist[i, :, 0] / S
        dx = self.powers[: n + 1] @ K  # F^m K, m = 0..n
        rows = (index + np.arange(n + 1)) % self.W
        self.x_hist[rows] += dx * r
        self.P_hist[rows] -= S * dx[:, :, None] * dx[:, None, :]
        self.last_fused = index
        return "fused"

    def position_variance_ahead(self) -> float:
        """Var b_L at t_j + ahead dt from P_j (m^2): the estimate's time."""
        f = self._f_ahead
        return float(f @ self.P @ f) + self._q_ahead

    @property
    def position_std(self) -> float:
        """sqrt(P_j[0, 0]) (m)."""
        return math.sqrt(max(float(self.P[0, 0]), 0.0))
