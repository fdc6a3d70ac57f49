"""The sensor seam: the base class of the plant's sensors besides its accelerometer.

Every plant backend carries the paper's sensor, the payload accelerometer delayed tau
(:meth:`~dcv_plant_sim.core.backends.base.PlantBackend.measurement`, one sample per
step: the observer's input). Further sensors (``sim.sensors``) turn the plant's truth into
stamped :class:`~dcv_control.core.measurement.Measurement` objects at their own rates and
latencies; the backend asks each one at every node time which of its readings arrive then.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import ClassVar

from dcv_control.core.config import Scenario
from dcv_control.core.measurement import Measurement
from dcv_control.core.parameters import ParameterSpec
from dcv_plant_sim.core.truth_view import TruthView

__all__ = ["Sensor"]


class Sensor(ABC):
    """Base class of the optional sensors (``sim.sensors``).

    Parameters
    ----------
    scenario : the plant's scenario (its parameters and ``sim.noise_seed``).
    dt : the loop's step (s): :meth:`observe` is called at every node time k dt.

    To add a sensor:

    1. Write one module in ``dcv_plant_sim/core/sensors/`` with a subclass that sets
       :attr:`name` (its ``sim.sensors`` entry) and implements :meth:`observe` (O(1) per
       step, seeded from the scenario so a run is reproducible). Its parameters belong to
       the one schema (``dcv_control/core/schema.py``).
    2. Add one line to ``SENSORS`` in ``dcv_plant_sim/core/sensors/__init__.py``
       (``"name": "module:Class"``), or call ``register_sensor`` from a module named by
       ``DCV_PLUGINS``. Every backend then produces its measurements; ``dcv-sim`` hands
       them to the estimator, plant_sim puts them in the period's accel batch, bags record
       them and ``dcv-analyze`` counts them.
    3. Test it: its statistics (rate, latency, noise) on a recorded run.
    """

    #: The ``sim.sensors`` entry that selects this sensor.
    name: ClassVar[str]
    #: Its own parameters (also listed in the schema).
    parameters: ClassVar[tuple[ParameterSpec, ...]] = ()

    def __init__(self, scenario: Scenario, dt: float) -> None:
        self.scenario = scenario
        self.dt = float(dt)

    @abstractmethod
    def observe(self, truth: TruthView, t: float) -> Sequence[Measurement]:
        """The readings that arrive at node time ``t`` (s) given the truth then (each
        with its own sample time, at or before ``t``)."""
