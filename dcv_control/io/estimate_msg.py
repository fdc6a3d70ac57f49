"""``/dcv/observer/state`` and ``/dcv/observer/physical`` <-> an estimate object (no ROS).

On the wire: ``dcv_crane_msgs/msg/ObserverEstimate`` and ``ObserverPhysical``
(:func:`estimate_message`, :func:`estimate_from_message`, :func:`physical_message`).
As a vector (the layout of old bags and of the readers, msg_docs/topics.md):
``[t, X^, Y^, b_L^, N, n_delay, z^_0..z^_N, w^_0..w^_N, v^_0..v^_nd]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.estimate import ObserverEstimateLike
from dcv_control.io import wire

__all__ = [
    "HEADER",
    "EstimateLayoutError",
    "FloatArray",
    "WireEstimate",
    "estimate_from_message",
    "estimate_from_vector",
    "estimate_message",
    "estimate_vector",
    "physical_message",
    "physical_vector",
]

FloatArray = NDArray[np.float64]
HEADER = 6


class EstimateLayoutError(ValueError):
    """An estimate message or array does not have the /dcv/observer/state layout."""


@dataclass(frozen=True)
class WireEstimate:
    """An estimate as carried by /dcv/observer/state (what the controller needs);
    ``run_id`` of the ``dcv-run`` system that sent it (``""``: none, or a vector)."""

    t: float
    X: float
    Y: float
    b_L_hat: float
    z: FloatArray
    w: FloatArray
    v: FloatArray
    run_id: str = ""
    #: Var b_L^ (m^2); NaN: the estimator states none, or a message recorded before it
    b_L_variance: float = math.nan
    #: b0^, the crane position (m); NaN: the estimator states none, or an older message
    b0_hat: float = math.nan


def estimate_message(est: ObserverEstimateLike, run_id: str = "") -> bytes:
    """``ObserverEstimate`` CDR of an estimate (attributes t, X, Y, b_L_hat, z, w, v)."""
    variance = float(getattr(est, "b_L_variance", math.nan))
    b0 = float(getattr(est, "b0_hat", math.nan))
    return wire.estimate(
        est.t, est.X, est.Y, est.b_L_hat, est.z, est.w, est.v, run_id=run_id,
        bL_variance=variance, b0=b0,
    )  # fmt: skip


def physical_message(est: ObserverEstimateLike, wave_speed: float) -> bytes:
    """``ObserverPhysical`` CDR: u_t = (z + w)/2 (m/s), u_x = (w - z)/(2 c) (-), c the
    wave speed (m/s)."""
    z = np.asarray(est.z, dtype=np.float64)
    w = np.asarray(est.w, dtype=np.float64)
    return wire.estimate_physical(
        est.t, est.X, est.Y, est.b_L_hat, 0.5 * (z + w), (w - z) / (2.0 * wave_speed), est.v
    )


def estimate_from_message(data: bytes | memoryview, *, n_cells: int, n_delay: int) -> WireEstimate:
    """``ObserverEstimate`` CDR -> :class:`WireEstimate` (arrays are views of ``data``).

    Parameters
    ----------
    data : the CDR bytes.
    n_cells, n_delay : the receiver's grid (the estimate must have been made on it).

    Raises
    ------
    EstimateLayoutError
        If the bytes do not decode or the arrays do not have N + 1, N + 1, n_delay + 1
        values.
    """
    try:
        msg = wire.decode_state(wire.ESTIMATE_TYPE, data)
    except wire.WireError as exc:
        raise EstimateLayoutError(str(exc)) from exc
    z, w, v = msg.arrays
    if z.size != n_cells + 1 or w.size != n_cells + 1 or v.size != n_delay + 1:
        raise EstimateLayoutError(
            f"/dcv/observer/state has z, w, v of {z.size}, {w.size}, {v.size} values, "
            f"expected {n_cells + 1}, {n_cells + 1}, {n_delay + 1} "
            f"(N = {n_cells}, n_delay = {n_delay})"
        )
    t, X, Y, b_L = msg.scalars
    return WireEstimate(t, X, Y, b_L, z, w, v, msg.run_id, msg.trailing[0], msg.trailing[1])


def estimate_vector(est: ObserverEstimateLike) -> FloatArray:
    """Pack an estimate (attributes t, X, Y, b_L_hat, z, w, v) into the wire layout."""
    z = np.asarray(est.z, dtype=np.float64)
    w = np.asarray(est.w, dtype=np.float64)
    v = np.asarray(est.v, dtype=np.float64)
    head = np.array(
        [est.t, est.X, est.Y, est.b_L_hat, float(z.size - 1), float(v.size - 1)], dtype=np.float64
    )
    return np.concatenate([head, z, w, v])


def physical_vector(est: ObserverEstimateLike, wave_speed: float) -> FloatArray:
    """``/dcv/observer/physical``: [t, X^, Y^, b_L^, N, n_delay, u_t^.., u_x^.., v^..].

    ``u_t = (z + w)/2`` (m/s) and ``u_x = (w - z)/(2 c)`` with ``c`` the wave speed (m/s).
    """
    z = np.asarray(est.z, dtype=np.float64)
    w = np.asarray(est.w, dtype=np.float64)
    v = np.asarray(est.v, dtype=np.float64)
    head = np.array(
        [est.t, est.X, est.Y, est.b_L_hat, float(z.size - 1), float(v.size - 1)], dtype=np.float64
    )
    return np.concatenate([head, 0.5 * (z + w), (w - z) / (2.0 * wave_speed), v])


def estimate_from_vector(data: FloatArray, *, n_cells: int, n_delay: int) -> WireEstimate:
    """Unpack the wire layout; raise :class:`EstimateLayoutError` if sizes do not match.

    Parameters
    ----------
    data : the vector (the data of an old Float64MultiArray message, or layout_vector).
    n_cells, n_delay : the receiver's grid (the array must have been made on the same grid).
    """
    arr = np.asarray(data, dtype=np.float64)
    expected = HEADER + 2 * (n_cells + 1) + n_delay + 1
    if arr.size != expected:
        raise EstimateLayoutError(
            f"/dcv/observer/state has {arr.size} entries, expected {expected} "
            f"(N = {n_cells}, n_delay = {n_delay})"
        )
    if int(arr[4]) != n_cells or int(arr[5]) != n_delay:
        raise EstimateLayoutError(
            f"/dcv/observer/state grid N = {arr[4]:g}, n_delay = {arr[5]:g} does not match "
            f"N = {n_cells}, n_delay = {n_delay}"
        )
    n1 = n_cells + 1
    return WireEstimate(
        t=float(arr[0]),
        X=float(arr[1]),
        Y=float(arr[2]),
        b_L_hat=float(arr[3]),
        z=arr[HEADER : HEADER + n1],
        w=arr[HEADER + n1 : HEADER + 2 * n1],
        v=arr[HEADER + 2 * n1 :],
    )
