"""One stamped measurement: what a sensor on the plant side hands to an estimator.

Every sensor of the sensor seam (:mod:`dcv_plant_sim.core.sensors`) produces
:class:`Measurement` objects, and every path carries them the same way: ``dcv-sim`` hands
them to the estimator in the step they arrive; plant_sim puts them in the period's
``/dcv/payload/accel_batch`` (its ``measurement_*`` fields, :mod:`dcv_control.io.wire`),
which bags record and ``dcv-replay`` and ``dcv-analyze`` read back. A measurement is fused
at its sample time, though it arrives later: the estimator sees both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dcv_control.core.model import ModelError

__all__ = ["Measurement", "MeasurementError"]


class MeasurementError(ModelError):
    """A measurement is malformed (non-finite, arriving before it was taken, no value)."""


@dataclass(frozen=True)
class Measurement:
    """A sensor's reading.

    Attributes
    ----------
    sensor : the registry name of the sensor that made it (``sim.sensors``).
    sample_time : when the quantity was measured (s, simulation time).
    arrival_time : when the reading reached the estimator's side (s, >= sample_time).
    value : the reading, in the sensor's units (its docstring; at least one number).
    variance : the variance of each value (same length as ``value``), or empty if the
        sensor states none.
    """

    sensor: str
    sample_time: float
    arrival_time: float
    value: tuple[float, ...]
    variance: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not self.sensor:
            raise MeasurementError("measurement: the sensor name is empty")
        if not self.value:
            raise MeasurementError(f"measurement of {self.sensor!r} has no value")
        numbers = (self.sample_time, self.arrival_time, *self.value, *self.variance)
        if not all(math.isfinite(x) for x in numbers):
            raise MeasurementError(f"measurement of {self.sensor!r} has a non-finite number")
        if self.arrival_time < self.sample_time:
            raise MeasurementError(
                f"measurement of {self.sensor!r}: arrival_time = {self.arrival_time} s is "
                f"before sample_time = {self.sample_time} s"
            )
        if self.variance and len(self.variance) != len(self.value):
            raise MeasurementError(
                f"measurement of {self.sensor!r}: {len(self.variance)} variances for "
                f"{len(self.value)} values"
            )
