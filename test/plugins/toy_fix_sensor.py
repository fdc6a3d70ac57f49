"""A toy sensor for the seam tests: the payload position, exact, every 0.5 s, arriving
0.3 s late (so an estimator sees a sample time before the arrival time). One file and one
registration, as the Sensor docstring says."""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import ClassVar

from dcv_control.core.config import Scenario
from dcv_control.core.measurement import Measurement
from dcv_plant_sim.core.sensors import register_sensor
from dcv_plant_sim.core.sensors.base import Sensor
from dcv_plant_sim.core.truth_view import TruthView

INTERVAL_S = 0.5
LATENCY_S = 0.3


class ToyFixSensor(Sensor):
    name: ClassVar[str] = "toy_fix"

    def __init__(self, scenario: Scenario, dt: float) -> None:
        super().__init__(scenario, dt)
        self.next_sample = 0
        self.in_flight: deque[Measurement] = deque()

    def observe(self, truth: TruthView, t: float) -> Sequence[Measurement]:
        if t + 0.5 * self.dt >= self.next_sample * INTERVAL_S:
            self.next_sample += 1
            fix = Measurement(self.name, t, t + LATENCY_S, (truth.b_L,), (0.0,))
            self.in_flight.append(fix)
        out = []
        while self.in_flight and self.in_flight[0].arrival_time <= t + 0.5 * self.dt:
            m = self.in_flight.popleft()
            out.append(Measurement(m.sensor, m.sample_time, t, m.value, m.variance))
        return out


register_sensor("toy_fix", "toy_fix_sensor:ToyFixSensor")
