"""``sim.sensors: crane_state`` — the crane's own position and velocity.

The crane is on the vessel: its drive knows where it is and how fast it moves. Readings at
``crane_state.rate`` (Hz), taken and received at the same node time, each value with
Gaussian noise of ``crane_state.position_std`` (m) and ``crane_state.velocity_std`` (m/s);
value = (b0, b0') in m and m/s, variance = the two noise variances.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from dcv_control.core.config import Scenario
from dcv_control.core.measurement import Measurement
from dcv_plant_sim.core.sensors.base import Sensor
from dcv_plant_sim.core.truth_view import PlantBackendError, TruthView

__all__ = ["CraneStateSensor"]


class CraneStateSensor(Sensor):
    """Crane position and velocity with white noise at a fixed rate."""

    name: ClassVar[str] = "crane_state"

    def __init__(self, scenario: Scenario, dt: float) -> None:
        super().__init__(scenario, dt)
        cfg = scenario.crane_state
        if not cfg.rate * dt <= 1.0:
            raise PlantBackendError(
                f"crane_state.rate = {cfg.rate} Hz must not exceed one reading per step "
                f"(1/dt = {1.0 / dt:.6g} Hz)"
            )
        self.interval = 1.0 / cfg.rate
        self.std = (cfg.position_std, cfg.velocity_std)
        self.variance = (cfg.position_std**2, cfg.velocity_std**2)
        # a stream of its own: independent of the accelerometer noise of the same seed
        self.rng = np.random.default_rng([scenario.sim.noise_seed, zlib.crc32(b"crane_state")])
        self.next_index = 0

    def observe(self, truth: TruthView, t: float) -> Sequence[Measurement]:
        """One reading when ``t`` reaches the next multiple of 1 / rate (to half a step)."""
        if t + 0.5 * self.dt < self.next_index * self.interval:
            return ()
        self.next_index += 1
        noise = self.rng.standard_normal(2)
        value = (truth.b0 + self.std[0] * noise[0], truth.X + self.std[1] * noise[1])
        return (Measurement(self.name, t, t, (float(value[0]), float(value[1])), self.variance),)
