"""The payload set point of the laws that place it (a step at ``setpoint.move_at``), and
the payload position they read.

Before ``setpoint.move_at`` (s after the law's first call, counted in its calls: one
control period each) the set point is ``setpoint.initial``; from then on
``controller.payload_setpoint``. With the default ``move_at`` = 0 it is
``controller.payload_setpoint`` from the first call. ``move_at`` is a scenario instant
measured from the run's start (the law's first call), never from ``sim.start_time``: a
run started at 1000 s moves at the same step. The set point is an input of the law,
not a clock of it: a law that rests at its set point for K periods and then moves gives
the forces of the law that moves at once, K periods later (``test/test_no_clock.py``).

Nothing here imports ROS.
"""

from __future__ import annotations

import math

from dcv_control.core.estimate import EstimateLike
from dcv_control.core.laws.base import LawContext, LawError
from dcv_control.core.parameters import ParameterSpec

__all__ = ["SETPOINT_PARAMETERS", "SetpointSchedule", "payload_position"]

_CTL = ("controller",)

#: The set point's parameters (declared once, by the positioning law; every law that places
#: the payload reads them).
SETPOINT_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("controller.payload_setpoint", 0.0, "m",
                  "payload position b_set the placing laws (positioning, mpc) regulate b_L^ "
                  "to (from setpoint.move_at)", bounds=(-100.0, 100.0), scope="controller",
                  tunable=_CTL),
    ParameterSpec("setpoint.initial", 0.0, "m",
                  "the set point before setpoint.move_at", bounds=(-100.0, 100.0),
                  scope="controller", tunable=_CTL),
    ParameterSpec("setpoint.move_at", 0.0, "s",
                  "the set point moves from setpoint.initial to controller.payload_setpoint "
                  "this long after the law's first call (a whole number of control periods, "
                  "rounded); 0 = from the start", bounds=(0.0, 1.0e9), scope="controller",
                  tunable=_CTL),
)  # fmt: skip


class SetpointSchedule:
    """The set point (m) at each call of a law (see the module docstring).

    Raises
    ------
    LawError
        Naming the parameter outside [-100, 100] m or the negative ``setpoint.move_at``.
    """

    def __init__(self, context: LawContext) -> None:
        self.target = context.value("controller.payload_setpoint")
        self.initial = (
            context.value("setpoint.initial") if "setpoint.initial" in context.values else 0.0
        )
        for name, v in (("controller.payload_setpoint", self.target),
                        ("setpoint.initial", self.initial)):  # fmt: skip
            if not (math.isfinite(v) and abs(v) <= 100.0):
                raise LawError(f"parameter {name} = {v!r} m must lie in [-100, 100]")
        move_at = context.value("setpoint.move_at") if "setpoint.move_at" in context.values else 0.0
        if not (math.isfinite(move_at) and move_at >= 0.0):
            raise LawError(f"parameter setpoint.move_at = {move_at!r} s must be >= 0")
        #: The call at which the set point moves.
        self.move_call = round(move_at / context.period)

    def value(self, calls: int) -> float:
        """The set point (m) at the law's call number ``calls`` (0 = its first)."""
        return self.target if calls >= self.move_call else self.initial


def payload_position(est: EstimateLike) -> float:
    """b_L (m) of an estimate: ``b_L_hat`` of the observer's
    :class:`~dcv_control.core.observer.Estimate`, or ``b_L`` of the plant (full state).

    Raises
    ------
    LawError
        If the estimate has neither attribute.
    """
    b = getattr(est, "b_L_hat", None)
    if b is None:
        b = getattr(est, "b_L", None)
        if b is None:
            raise LawError(f"a placing law reads b_L_hat or b_L; {type(est).__name__} has neither")
    return float(b)
