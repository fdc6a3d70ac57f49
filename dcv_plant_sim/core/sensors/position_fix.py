"""``sim.sensors: position_fix`` — the acoustic fix of the payload's position.

Every ``position_fix.period`` (s) the payload's lateral displacement b_L is measured
acoustically. The geometry is the crane's: the transceiver hangs under the vessel at the
crane, the payload ``model.L`` below it, so the slant range is
``r = sqrt(L^2 + (b_L - b0)^2)`` (m). The fix:

- ``usbl`` (ultra-short baseline, from the vessel): std ``range_fraction * r``
  (0.2 % is 2 m at 1000 m); ``lbl`` (long baseline, seabed transponders): std ``sigma``;
- arrives ``r / sound_speed + processing_time`` after it was taken (the acoustic travel
  up to the vessel plus the processing), at the first node time at or after that;
- is an outlier with probability ``outlier_rate``: off by +-``outlier_size`` (m) besides
  its noise, its stated variance unchanged (the sensor does not know);
- is lost with probability ``dropout_rate``, and none is taken during the outage
  [``outage_start``, ``outage_start + outage_duration``).

Each fix is a :class:`~dcv_control.core.measurement.Measurement` with value (b_L,) in m,
sample time the instant it was taken, arrival time the node time it is delivered, variance
(std^2,). Its random stream is its own (``sim.noise_seed`` and the sensor's name).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from dcv_control.core.config import Scenario
from dcv_control.core.measurement import Measurement
from dcv_plant_sim.core.sensors.base import Sensor
from dcv_plant_sim.core.truth_view import PlantBackendError, TruthView

__all__ = ["PositionFixSensor"]


class PositionFixSensor(Sensor):
    """Payload position fixes with range-proportional (USBL) or fixed (LBL) noise,
    acoustic latency, outliers, dropouts and an outage."""

    name: ClassVar[str] = "position_fix"

    def __init__(self, scenario: Scenario, dt: float) -> None:
        super().__init__(scenario, dt)
        cfg = scenario.position_fix
        if cfg.mode not in ("usbl", "lbl"):
            raise PlantBackendError(f"position_fix.mode = {cfg.mode!r} must be 'usbl' or 'lbl'")
        if not cfg.period >= dt:
            raise PlantBackendError(
                f"position_fix.period = {cfg.period} s must be at least one step dt = {dt} s"
            )
        self.config = cfg
        self.depth = float(scenario.physical.L)
        self.rng = np.random.default_rng(
            [int(scenario.sim.noise_seed), zlib.crc32(b"position_fix")]
        )
        self.next_index = 0
        #: Fixes taken and not yet delivered: (arrival time, sample time, value, variance).
        self.in_flight: list[tuple[float, float, float, float]] = []
        #: Fixes taken, lost, outliers so far.
        self.counts = {"taken": 0, "lost": 0, "outliers": 0}

    def slant_range(self, truth: TruthView) -> float:
        """Transceiver to payload (m)."""
        return math.hypot(self.depth, truth.b_L - truth.b0)

    def std(self, slant: float) -> float:
        """The fix's standard deviation (m) at slant range ``slant`` (m)."""
        cfg = self.config
        return cfg.range_fraction * slant if cfg.mode == "usbl" else cfg.sigma

    def _in_outage(self, t: float) -> bool:
        cfg = self.config
        return cfg.outage_start <= t < cfg.outage_start + cfg.outage_duration

    def _take(self, truth: TruthView, t: float) -> None:
        """Sample the fix at ``t`` (s) and put it in flight."""
        cfg = self.config
        n, u_lost, u_out, sign = (self.rng.standard_normal(), *self.rng.random(3))
        if self._in_outage(t):
            return
        self.counts["taken"] += 1
        if float(u_lost) < cfg.dropout_rate:
            self.counts["lost"] += 1
            return
        slant = self.slant_range(truth)
        std = self.std(slant)
        value = truth.b_L + std * float(n)
        if float(u_out) < cfg.outlier_rate:
            self.counts["outliers"] += 1
            value += cfg.outlier_size if sign < 0.5 else -cfg.outlier_size
        arrival = t + slant / cfg.sound_speed + cfg.processing_time
        self.in_flight.append((arrival, t, value, std * std))

    def observe(self, truth: TruthView, t: float) -> Sequence[Measurement]:
        """The fixes that arrive by node time ``t`` (a fix is taken when ``t`` reaches the
        next multiple of the period, to half a step)."""
        if t + 0.5 * self.dt >= self.next_index * self.config.period:
            self.next_index += 1
            self._take(truth, t)
        if not self.in_flight:
            return ()
        due = [f for f in self.in_flight if f[0] <= t + 0.5 * self.dt]
        if not due:
            return ()
        self.in_flight = [f for f in self.in_flight if f[0] > t + 0.5 * self.dt]
        return tuple(
            Measurement(self.name, sample, max(t, sample), (value,), (var,))
            for _, sample, value, var in due
        )
