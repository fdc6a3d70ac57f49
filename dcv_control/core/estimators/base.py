"""The estimator seam: the base class every state estimator derives from.

An estimator rebuilds the design model's state (X, Y, z, w, b_L) at node time t_k from the
delayed payload accelerometer (one sample per step, the paper's sensor) and any other
:class:`~dcv_control.core.measurement.Measurement` that arrives at t_k, and is told the
force the crane applied over each step. A law reads only the
:class:`~dcv_control.core.observer_estimate.Estimate` it returns.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import ClassVar

from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.measurement import Measurement
from dcv_control.core.model import PAPER_PAYLOAD_VELOCITY_AT_START, Gains, SandwichedSystem
from dcv_control.core.observer_estimate import Estimate
from dcv_control.core.parameters import ParameterSpec, ParameterValue

__all__ = ["Estimator", "EstimatorContext"]


@dataclass(frozen=True)
class EstimatorContext:
    """What an estimator is designed from, built once and handed down.

    Parameters
    ----------
    system : the design model's coefficients.
    grid : the characteristic grid of the estimate (N cells, step dt).
    gains : the observer gains L0, L1 (and the law's F0, F1).
    payload_velocity_at_start : Y(0) (m/s), where an integrated payload velocity starts.
    values : the estimator's own parameters by dotted name (``<name>.<param>``).
    start_time : the run's first instant (s, ``sim.start_time``): the estimate's ``t`` at
        step k is start_time + k dt and measurements carry times on that clock.
    """

    system: SandwichedSystem
    grid: CharacteristicGrid
    gains: Gains
    payload_velocity_at_start: float = PAPER_PAYLOAD_VELOCITY_AT_START
    values: Mapping[str, ParameterValue] = field(default_factory=dict)
    start_time: float = 0.0


class Estimator(ABC):
    """Base class of the state estimators (``observer.estimator``).

    To add an estimator:

    1. Write one module in ``dcv_control/core/estimators/`` with a subclass that sets
       :attr:`name`, :attr:`parameters` (its own specs, ``<name>.<param>``) and
       :attr:`sensors` (the sensor names whose measurements it fuses), and implements
       :meth:`from_context` (the design: once), :meth:`update`, :meth:`advance` and
       :attr:`estimate`, each O(N) per step.
    2. Add one line to ``ESTIMATORS`` in ``dcv_control/core/estimators/__init__.py``
       (``"name": "module:Class"``), or call ``register_estimator`` from a module named by
       ``DCV_PLUGINS``. ``dcv-sim``, the observer node and ``dcv-replay`` build it from
       ``observer.estimator`` through :func:`~dcv_control.core.estimators.make_estimator`.
    3. Test it: its error against the truth on a run it was not tuned on, and a run through
       ``dcv-sim`` and the nodes (``test/test_seams.py`` shows the pattern).
    """

    #: The ``observer.estimator`` value that selects this estimator.
    name: ClassVar[str]
    #: The estimator's own parameters.
    parameters: ClassVar[tuple[ParameterSpec, ...]] = ()
    #: Sensors (``sim.sensors`` names) whose measurements :meth:`update` fuses.
    sensors: ClassVar[tuple[str, ...]] = ()

    @classmethod
    @abstractmethod
    def from_context(cls, context: EstimatorContext) -> Estimator:
        """Design the estimator for ``context``."""

    @abstractmethod
    def update(self, accel: float | None, measurements: Sequence[Measurement] = ()) -> Estimate:
        """Take the accelerometer sample arriving at t_k (None: missing) and the other
        measurements arriving then; return the estimate at t_k."""

    def consume(self, accel: float | None, measurements: Sequence[Measurement] = ()) -> None:
        """:meth:`update` for a step whose estimate nobody reads (the same state)."""
        self.update(accel, measurements)

    @abstractmethod
    def advance(self, U: float) -> None:
        """The force (N) the crane applied over [t_k, t_{k+1}): move to t_{k+1}."""

    @property
    @abstractmethod
    def estimate(self) -> Estimate:
        """The estimate at the current node time."""

    #: The gains the estimator was designed with (set by :meth:`from_context`).
    gains: Gains

    def diagnostics(self) -> dict[str, str]:
        """Figures of the estimator for ``/diagnostics`` (key -> value as text), e.g. a
        bias estimate or measurement counts; recorded in every bag and read by
        ``dcv-analyze``. Default: none."""
        return {}

    def continue_from(self, other: Estimator) -> None:
        """Take over ``other``'s running estimate (a live gain change: this one was designed
        with the new gains). Default: not supported, a ValueError naming the estimator."""
        raise ValueError(
            f"observer.estimator = {self.name!r} cannot take over a running estimate: "
            "gains.L0 and gains.L1 are not live-tunable with it"
        )
