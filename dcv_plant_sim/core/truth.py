"""Ground-truth arrays of the plant in the layouts of :mod:`dcv_control.io.topics`."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import Scenario
from dcv_plant_sim.core.backends.base import TruthView

__all__ = [
    "FloatArray",
    "truth_state_vector",
    "truth_summary_vector",
    "truth_tension",
]

FloatArray = NDArray[np.float64]


def truth_summary_vector(plant: TruthView, force: float) -> FloatArray:
    """``/dcv/truth/summary``: [t, X, Y, b0, b_L, cable energy, b_L''(t_k), U].

    ``force`` is the force held over the step that ended at t_k (0 N at k = 0).
    """
    return np.array(
        [
            plant.t,
            plant.X,
            plant.Y,
            plant.b0,
            plant.b_L,
            plant.cable_energy(),
            plant.payload_acceleration,
            force,
        ],
        dtype=np.float64,
    )


def truth_state_vector(plant: TruthView) -> FloatArray:
    """``/dcv/truth/state``: [t, X, Y, b0, b_L, N, z_0..z_N, w_0..w_N]."""
    head = np.array(
        [plant.t, plant.X, plant.Y, plant.b0, plant.b_L, float(plant.z.size - 1)], dtype=np.float64
    )
    return np.concatenate([head, plant.z, plant.w])


def truth_tension(plant: TruthView, scenario: Scenario) -> tuple[FloatArray, FloatArray]:
    """``/dcv/truth/tension``: the still-water depth below the crane (m) and the tension (N)
    of the cable's nodes at t_k, crane first. A truth with a tension of its own
    (``tension_profile()``, the MoorDyn line's) gives it; otherwise the design model's
    string: uniform T0 of ``scenario`` (the plant's) on its N + 1 equally spaced nodes."""
    own = getattr(plant, "tension_profile", None)
    if own is not None:
        depth, tension = own()
        return np.asarray(depth, dtype=np.float64), np.asarray(tension, dtype=np.float64)
    n = plant.z.size
    depth = np.linspace(0.0, scenario.physical.L, n)
    return depth, np.full(n, scenario.constants.T0)
