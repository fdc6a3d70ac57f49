"""The one closed-loop step, shared by ``dcv-sim``, ``dcv-replay``, the nodes' cores and the
reproduction study.

Per grid step k (the order every path runs, offline and over DDS in lockstep), with the
control period ``controller.period`` = m grid steps::

    a_k  = plant.measurement()        # accelerometer sample arriving at t_k (from t_k - tau)
    est  = observer.update(a_k)       # estimate at t_k (delay compensated), every step
    if k % m == 0:                    # one force per control period
        U = law.force(est)            # held (zero-order hold) over [t_k, t_k + m dt)
    observer.advance(U)               # the observer's input is the force actually applied
    plant.step(U)

:class:`ClosedLoop` is the middle lines; the plant (or the recorded samples of a bag)
supplies ``a_k`` and takes ``U``. With m = 1 (``controller.period`` = one step) this is the
paper's loop, a new force every step. Nothing here imports ROS or the plant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from dcv_control.core.estimate import EstimateLike, FloatArray
from dcv_control.core.estimators import (
    DEFAULT_ESTIMATOR,
    Estimator,
    EstimatorContext,
    make_estimator,
)
from dcv_control.core.laws import SAFE_FORCE, ControlLaw, LawContext, make_law
from dcv_control.core.measurement import Measurement
from dcv_control.core.model import PAPER_PAYLOAD_VELOCITY_AT_START
from dcv_control.core.observer_estimate import Estimate
from dcv_control.core.parameters import ParameterValue

__all__ = ["NO_ESTIMATE", "ClosedLoop", "LoopCounts"]


@dataclass
class LoopCounts:
    """Events of the loop: steps, forces computed (one per period), and forces replaced by
    ``SAFE_FORCE``."""

    steps: int = 0
    forces: int = 0
    nonfinite_forces: int = 0


@dataclass(frozen=True)
class _NoEstimate:
    """What a law that reads no estimate is given: zero state, no cable nodes."""

    X: float = 0.0
    Y: float = 0.0
    z: FloatArray = field(default_factory=lambda: np.zeros(0))
    w: FloatArray = field(default_factory=lambda: np.zeros(0))


#: The estimate passed to laws with ``needs_estimate`` False.
NO_ESTIMATE = _NoEstimate()


class ClosedLoop:
    """Estimator + law: one accelerometer sample (and the other measurements of the step)
    in, one crane force out.

    Parameters
    ----------
    law : the force law (:func:`dcv_control.core.laws.make_law`).
    observer : the estimator feeding the law (``observer.estimator``,
        :func:`dcv_control.core.estimators.make_estimator`); None for a law that reads no
        estimate (``law.needs_estimate`` False: the open loop, a constant input).
    period_steps : the control period m in grid steps (>= 1): the law is asked for a force
        at steps 0, m, 2m, ... and that force is held in between; the observer takes every
        sample.
    """

    def __init__(self, law: ControlLaw, observer: Estimator | None, period_steps: int = 1) -> None:
        if law.needs_estimate and observer is None:
            raise ValueError(f"law {law.name!r} reads an estimate: an observer is required")
        if int(period_steps) != period_steps or period_steps < 1:
            raise ValueError(f"controller.period = {period_steps!r} steps must be >= 1")
        self.law = law
        self.observer = observer
        self.period_steps = int(period_steps)
        #: The force of the current period (N), held until the next period starts.
        self.held = 0.0
        self.counts = LoopCounts()
        #: The estimate of the last step (None without an observer).
        self.estimate: Estimate | None = None

    @classmethod
    def for_law(
        cls,
        name: str,
        context: LawContext,
        *,
        payload_velocity_at_start: float = PAPER_PAYLOAD_VELOCITY_AT_START,
        estimator: str = DEFAULT_ESTIMATOR,
        estimator_values: Mapping[str, ParameterValue] | None = None,
        start_time: float = 0.0,
    ) -> ClosedLoop:
        """Design the law ``name`` and, if it reads an estimate, the estimator ``estimator``
        (an integrated payload velocity starts at ``payload_velocity_at_start``, m/s; its
        estimates are stamped from ``start_time``, s: ``sim.start_time``)."""
        law = make_law(name, context)
        observer = None
        if law.needs_estimate:
            est_context = EstimatorContext(
                context.system,
                context.grid,
                context.gains,
                payload_velocity_at_start=payload_velocity_at_start,
                values=dict(estimator_values or {}),
                start_time=start_time,
            )
            observer = make_estimator(estimator, est_context)
        return cls(law, observer, context.period_steps)

    @property
    def period_start(self) -> bool:
        """The next :meth:`command` starts a control period (a new force is computed)."""
        return self.counts.steps % self.period_steps == 0

    def command(self, accel: float | None, measurements: Sequence[Measurement] = ()) -> float:
        """The force (N, always finite) over step k for the sample ``accel`` arriving at t_k
        (None: missing) and the other ``measurements`` arriving then: a new ``law.force``
        at the start of a period, else the held one.

        Follow it by :meth:`apply` with the force that was actually applied over the step.
        """
        est: EstimateLike = NO_ESTIMATE
        if self.observer is not None:
            est = self.estimate = self.observer.update(accel, measurements)
        if self.period_start:
            U = float(self.law.force(est))
            if not math.isfinite(U):
                self.counts.nonfinite_forces += 1
                U = SAFE_FORCE
            self.held = U
            self.counts.forces += 1
        self.counts.steps += 1
        return self.held

    def apply(self, U: float) -> None:
        """The force (N) actually held over [t_k, t_{k+1}): the observer's input."""
        if self.observer is not None:
            self.observer.advance(U)

    def step(self, accel: float | None, measurements: Sequence[Measurement] = ()) -> float:
        """:meth:`command` then :meth:`apply` of the same force; returns U_k (N)."""
        U = self.command(accel, measurements)
        self.apply(U)
        return U
