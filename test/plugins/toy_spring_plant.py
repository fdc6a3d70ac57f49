"""A toy plant backend for the seam tests: crane and payload joined by a linear spring.

M0 b0'' = -d0 b0' + k (b_L - b0) + U and ML b_L'' = -d_L b_L' - k (b_L - b0), with
k = T0 / L (the static lateral stiffness of the string), semi-implicit Euler at the model's
step; the cable is the straight line between them (two nodes). One file and one
registration, as the PlantBackend docstring says.
"""

from __future__ import annotations

from collections import deque
from typing import ClassVar

import numpy as np

from dcv_control.core.config import Scenario
from dcv_control.core.plant_backends import register_plant_backend
from dcv_plant_sim.core.backends.base import PlantBackend, TruthView


class _Truth:
    def __init__(self, plant: ToySpringPlant) -> None:
        self.p = plant

    t = property(lambda self: self.p.t)
    X = property(lambda self: self.p.x[1])
    Y = property(lambda self: self.p.x[3])
    b0 = property(lambda self: self.p.x[0])
    b_L = property(lambda self: self.p.x[2])
    payload_acceleration = property(lambda self: self.p.accel)

    @property
    def z(self) -> np.ndarray:
        return self.p.riemann()[0]

    @property
    def w(self) -> np.ndarray:
        return self.p.riemann()[1]

    def cable_energy(self) -> float:
        x = self.p.x
        return 0.5 * self.p.stiffness * (x[2] - x[0]) ** 2


class ToySpringPlant(PlantBackend):
    name: ClassVar[str] = "toy_spring"

    def __init__(self, model: Scenario, plant: Scenario | None = None) -> None:
        super().__init__(model, plant)
        ph = self.scenario.physical
        self.stiffness = self.scenario.constants.T0 / ph.L
        self.c = self.scenario.constants.wave_speed
        self.L = ph.L
        self.x = np.array([0.0, 2.0, 0.0, -2.0])  # b0, X, b_L, Y: the paper's velocities
        self.accel = 0.0
        n = self.scenario.grid.n_delay
        self.ring: deque[float] = deque([0.0] * n, maxlen=n + 1)
        self.ring.append(self._payload_accel())
        self._truth = _Truth(self)

    def _payload_accel(self) -> float:
        ph = self.scenario.physical
        b0, _X, bL, Y = self.x
        self.accel = (-ph.d_L * Y - self.stiffness * (bL - b0)) / ph.ML
        return self.accel

    def riemann(self) -> tuple[np.ndarray, np.ndarray]:
        b0, X, bL, Y = self.x
        u_t = np.array([X, Y])
        u_x = (bL - b0) / self.L
        return u_t - self.c * u_x, u_t + self.c * u_x

    @property
    def truth(self) -> TruthView:
        return self._truth

    def measurement(self) -> float:
        return self.ring[0]

    def _advance(self, U: float) -> None:
        ph = self.scenario.physical
        b0, X, bL, Y = self.x
        a0 = (-ph.d0 * X + self.stiffness * (bL - b0) + U) / ph.M0
        aL = self._payload_accel()
        X, Y = X + self.dt * a0, Y + self.dt * aL
        self.x = np.array([b0 + self.dt * X, X, bL + self.dt * Y, Y])
        self.ring.append(self._payload_accel())


register_plant_backend("toy_spring", "toy_spring_plant:ToySpringPlant")
