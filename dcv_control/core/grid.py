"""The characteristic grid shared by plant, observer and controller.

With q1 = q2 (the DCV), choosing the cell width equal to the distance a wave
travels in one step, dx = c dt, makes transport of z and w an exact shift by one
cell per step. The cable is cut into N = round(L / (c dt_nominal)) cells and the
step becomes dt = (L / c) / N, so the travel time is exactly N steps. The delay
is a whole number of steps, n_delay = round(tau / dt); the effective delay
n_delay dt differs from the requested tau by at most dt / 2 (paper scenario:
N = 2028, dt = 1.000109 ms, n_delay = 100, tau_eff = 0.1000109 s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dcv_control.core.model import ModelError

__all__ = [
    "DELAY_RELATIVE_TOLERANCE",
    "CharacteristicGrid",
    "characteristic_grid",
]

#: Largest allowed relative difference between the requested and the effective delay.
DELAY_RELATIVE_TOLERANCE = 1.0e-3


@dataclass(frozen=True)
class CharacteristicGrid:
    """Grid of N cells on x in [0, 1] (N + 1 nodes), step dt (s), delay of n_delay steps.

    Attributes
    ----------
    N : number of cells along the cable.
    dt : time step (s); one cell of transport per step.
    dx : normalised cell width 1 / N.
    n_delay : sensor delay in whole steps.
    tau : effective delay n_delay dt (s).
    tau_requested : the delay asked for (s).
    """

    N: int
    dt: float
    dx: float
    n_delay: int
    tau: float
    tau_requested: float


def characteristic_grid(travel_time: float, dt_nominal: float, tau: float) -> CharacteristicGrid:
    """Build the grid from the one-way travel time L / c (s), the nominal step and the delay.

    Raises
    ------
    ModelError
        If dt_nominal is not positive, gives fewer than 4 cells, or the delay cannot
        be represented in whole steps to within ``DELAY_RELATIVE_TOLERANCE``.
    """
    if not (math.isfinite(dt_nominal) and dt_nominal > 0.0):
        raise ModelError(f"sim.dt = {dt_nominal!r} s must be a positive finite step")
    if not (math.isfinite(travel_time) and travel_time > 0.0):
        raise ModelError(f"travel time L/c = {travel_time!r} s must be positive")
    n_cells = max(1, round(travel_time / dt_nominal))
    if n_cells < 4:
        raise ModelError(
            f"sim.dt = {dt_nominal} s gives N = {n_cells} cells; it must be below "
            f"L/c / 4 = {travel_time / 4:.6g} s"
        )
    dt = travel_time / n_cells
    n_delay = round(tau / dt)
    tau_eff = n_delay * dt
    if tau > 0.0 and (n_delay == 0 or abs(tau_eff - tau) > DELAY_RELATIVE_TOLERANCE * tau):
        raise ModelError(
            f"delay.tau = {tau} s is not a whole number of steps dt = {dt:.9g} s to within "
            f"{DELAY_RELATIVE_TOLERANCE:g} relative (nearest: {n_delay} steps = {tau_eff:.9g} s)"
        )
    return CharacteristicGrid(
        N=n_cells, dt=dt, dx=1.0 / n_cells, n_delay=n_delay, tau=tau_eff, tau_requested=tau
    )


def period_steps(period: float, dt: float, name: str = "controller.period") -> int:
    """The control period as a whole number m >= 1 of (nominal) steps dt (``sim.dt``: the
    grid's step is within 1/(2N) of it, so the period run is m grid steps).

    Raises
    ------
    ModelError
        If ``period`` (s) is not within :data:`DELAY_RELATIVE_TOLERANCE` (relative) of a
        positive multiple of ``dt``; the message names the parameter and the step.
    """
    if not (math.isfinite(period) and period > 0.0):
        raise ModelError(
            f"{name} = {period!r} s must be a positive multiple of sim.dt = {dt:.9g} s"
        )
    m = round(period / dt)
    if m < 1 or abs(m * dt - period) > DELAY_RELATIVE_TOLERANCE * period:
        raise ModelError(
            f"{name} = {period} s is not a whole number of plant steps sim.dt = {dt:.9g} s to "
            f"within {DELAY_RELATIVE_TOLERANCE:g} relative (nearest: {max(m, 1)} steps = "
            f"{max(m, 1) * dt:.9g} s)"
        )
    return int(m)
