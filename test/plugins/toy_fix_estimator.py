"""A toy estimator for the seam tests: the payload position is the last position fix
(``toy_fix``), everything else zero. One file and one registration, as the Estimator
docstring says."""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from dcv_control.core.estimators import register_estimator
from dcv_control.core.estimators.base import Estimator, EstimatorContext
from dcv_control.core.measurement import Measurement
from dcv_control.core.observer_estimate import Estimate


class FixHoldEstimator(Estimator):
    name: ClassVar[str] = "fix_hold"
    sensors: ClassVar[tuple[str, ...]] = ("toy_fix",)

    def __init__(self, context: EstimatorContext) -> None:
        self.gains = context.gains
        self.grid = context.grid
        self.wave_speed = float(context.system.q1 * context.system.length)
        self.k = 0
        self.fix = 0.0
        self.fixes = 0
        self._estimate = self._make()

    @classmethod
    def from_context(cls, context: EstimatorContext) -> FixHoldEstimator:
        return cls(context)

    def _make(self) -> Estimate:
        n = self.grid.N + 1
        return Estimate(
            t=self.k * self.grid.dt,
            X=0.0,
            Y=0.0,
            b_L_hat=self.fix,
            z=np.zeros(n),
            w=np.zeros(n),
            v=np.zeros(self.grid.n_delay + 1),
            wave_speed=self.wave_speed,
        )

    def update(self, accel: float | None, measurements: Sequence[Measurement] = ()) -> Estimate:
        for m in measurements:
            if m.sensor == "toy_fix":
                self.fix, self.fixes = m.value[0], self.fixes + 1
        self._estimate = self._make()
        return self._estimate

    def advance(self, U: float) -> None:
        self.k += 1

    @property
    def estimate(self) -> Estimate:
        return self._estimate


register_estimator("fix_hold", "toy_fix_estimator:FixHoldEstimator")
