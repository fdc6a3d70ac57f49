"""What the delay-compensated observer returns: the estimate at t_k and the delayed state.

:class:`Estimate` is the estimate of the current-time state (X^, Y^, z^, w^, v^, b_L^) and
its flat array layout (``as_array`` / ``from_array``); :class:`DelayedEstimate` is the
state of the tau-delayed observer inside :class:`dcv_control.core.observer.Observer`;
:class:`ObserverError` is what the observer raises.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.model import ModelError
from dcv_control.core.sandwich_state import SandwichState

__all__ = ["ESTIMATE_SCALARS", "DelayedEstimate", "Estimate", "FloatArray", "ObserverError"]

FloatArray = NDArray[np.float64]

#: Scalars before z in :meth:`Estimate.as_array` (t, X, Y, b_L^).
ESTIMATE_SCALARS = 4


class ObserverError(ModelError):
    """An observer argument (system/grid pair, initial estimate, sample, call order) is invalid."""


@dataclass(slots=True)
class Estimate:
    """Observer estimate of the current-time state at t_k (a snapshot: treat as read-only).

    Attributes
    ----------
    t : time t_k (s).
    X : crane velocity estimate (m/s).
    Y : payload velocity estimate (m/s).
    b_L_hat : payload displacement estimate (m).
    z, w : (N+1,) Riemann variables on the nodes x_i = i / N (m/s).
    v : (n_delay+1,) delay line v^(1 + l / n_delay) = C1 Y^(t_k - l dt), l = 0..n_delay (m/s).
    wave_speed : c = sqrt(T0 / rho) (m/s), for the physical fields.
    b_L_variance : variance of b_L_hat (m^2) from an estimator that keeps a covariance
        (``kalman``); NaN when it states none (the paper's observer).
    b0_hat : the crane position (m) from the crane's own readings (``kalman`` with the
        ``crane_state`` sensor); NaN when it states none. Neither is in :meth:`as_array`.

    Array layout of :meth:`as_array` (std_msgs/Float64MultiArray)::

        [t, X, Y, b_L_hat, z_0 .. z_N, w_0 .. w_N, v_0 .. v_nd]

    length 4 + 2 (N + 1) + n_delay + 1.
    """

    t: float
    X: float
    Y: float
    b_L_hat: float
    z: FloatArray
    w: FloatArray
    v: FloatArray
    wave_speed: float
    b_L_variance: float = math.nan
    b0_hat: float = math.nan

    @property
    def u_t(self) -> FloatArray:
        """Cable velocity u_t = (z + w) / 2 on the nodes (m/s), shape (N+1,)."""
        return np.asarray(0.5 * (self.z + self.w), dtype=np.float64)

    @property
    def u_x(self) -> FloatArray:
        """Cable slope u_x = (w - z) / (2 c) on the nodes (dimensionless), shape (N+1,)."""
        return np.asarray((self.w - self.z) / (2.0 * self.wave_speed), dtype=np.float64)

    def as_array(self) -> FloatArray:
        """Flat float64 array ``[t, X, Y, b_L_hat, z_0..z_N, w_0..w_N, v_0..v_nd]``."""
        head = np.array([self.t, self.X, self.Y, self.b_L_hat])
        return np.concatenate([head, self.z, self.w, self.v])

    @classmethod
    def from_array(cls, data: FloatArray, *, N: int, wave_speed: float) -> Estimate:
        """Inverse of :meth:`as_array`.

        Parameters
        ----------
        data : flat array of length 4 + 2 (N + 1) + n_delay + 1 (n_delay >= 0).
        N : number of cells.
        wave_speed : c (m/s), > 0.

        Raises
        ------
        ObserverError
            If the length does not fit N or wave_speed is not positive.
        """
        arr = np.asarray(data, dtype=np.float64).reshape(-1)
        if not (math.isfinite(wave_speed) and wave_speed > 0.0):
            raise ObserverError(f"wave_speed = {wave_speed!r} m/s must be positive")
        nv = arr.size - ESTIMATE_SCALARS - 2 * (N + 1)
        if N < 1 or nv < 1:
            raise ObserverError(
                f"estimate array of length {arr.size} is too short for N = {N} "
                f"(needs at least {ESTIMATE_SCALARS + 2 * (N + 1) + 1})"
            )
        o = ESTIMATE_SCALARS
        return cls(
            t=float(arr[0]),
            X=float(arr[1]),
            Y=float(arr[2]),
            b_L_hat=float(arr[3]),
            z=arr[o : o + N + 1].copy(),
            w=arr[o + N + 1 : o + 2 * (N + 1)].copy(),
            v=arr[o + 2 * (N + 1) :].copy(),
            wave_speed=float(wave_speed),
        )


@dataclass(frozen=True)
class DelayedEstimate:
    """State of the tau-delayed observer (estimate of the state at t_j = t_k - tau).

    Attributes
    ----------
    j : delayed step index (-1 before the first sample).
    t : t_j (s).
    state : copy of (X^, Y^, z^, w^) at t_j.
    epsilon : innovation eps_j (= ztilde_j(1) nominally), m/s.
    y_tilde : innovation C1 (Y_meas_j - Y^_j), m/s.
    Y_meas : payload velocity integrated from the accelerometer, at t_j (m/s).
    """

    j: int
    t: float
    state: SandwichState
    epsilon: float
    y_tilde: float
    Y_meas: float
