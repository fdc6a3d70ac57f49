"""The steady ocean current of ``current.*``: its speed over time (the ramp), its profile
over depth and its heading, shared by every plant backend.

MoorDyn takes it as external water kinematics (``backends/moordyn_plant.py``); the linear
plant as the Morison drag linearised about it (:mod:`dcv_plant_sim.core.current_load`).
Axes: x the lateral axis of b0, b_L; y the horizontal axis across the control plane;
z up. ``current.direction`` is the heading from x (0: in the control plane, towards +b).

Nothing here imports ROS.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import Scenario
from dcv_control.core.model import ModelError

__all__ = [
    "CurrentError",
    "current_profile",
    "current_speed",
    "current_velocity",
    "has_current",
]

FloatArray = NDArray[np.float64]


class CurrentError(ModelError):
    """A ``current.*`` parameter the current model does not know."""


def has_current(scenario: Scenario) -> bool:
    """Whether the scenario's current is ever nonzero (a speed, or a ramp to one)."""
    cu = scenario.current
    return cu.speed > 0.0 or (cu.ramp_time > 0.0 and cu.ramp_to > 0.0)


def current_speed(scenario: Scenario, t: float) -> tuple[float, float]:
    """Surface speed (m/s) and its rate (m/s^2) at time ``t`` (s), with the ramp."""
    cu = scenario.current
    if cu.ramp_time <= 0.0 or t <= cu.ramp_start:
        return cu.speed, 0.0
    if t >= cu.ramp_start + cu.ramp_time:
        return cu.ramp_to, 0.0
    rate = (cu.ramp_to - cu.speed) / cu.ramp_time
    return cu.speed + rate * (t - cu.ramp_start), rate


def current_profile(scenario: Scenario, depth: FloatArray) -> FloatArray:
    """Speed at ``depth`` (m below the surface) over the surface speed (-)."""
    cu = scenario.current
    d = np.clip(depth, 0.0, None)
    if cu.profile == "uniform":
        return np.ones_like(d)
    if cu.profile == "linear":
        L = scenario.physical.L
        return np.asarray(1.0 - (1.0 - cu.bottom_fraction) * np.clip(d / L, 0.0, 1.0))
    if cu.profile == "power":
        return np.asarray(np.clip(1.0 - d / cu.water_depth, 0.0, 1.0) ** cu.exponent)
    raise CurrentError(f"current.profile = {cu.profile!r} must be uniform, linear or power")


def current_velocity(
    scenario: Scenario, depth: FloatArray, t: float
) -> tuple[FloatArray, FloatArray]:
    """Water velocity (m/s) and acceleration (m/s^2) at ``depth`` (m, shape (n,)) and time
    ``t``: arrays (n, 3) in MoorDyn's axes (x = the lateral axis of b0, b_L; z up)."""
    speed, rate = current_speed(scenario, t)
    heading = math.radians(scenario.current.direction)
    unit = np.array([math.cos(heading), math.sin(heading), 0.0])
    shape = current_profile(scenario, np.asarray(depth, dtype=float))[:, None]
    return shape * (speed * unit), shape * (rate * unit)
