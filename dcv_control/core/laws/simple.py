"""``controller.law: off`` (U = 0, the open loop) and ``constant`` (U = a held force, a test
input). Neither reads the estimate, so the loop runs no observer for them."""

from __future__ import annotations

import math
from typing import ClassVar

from dcv_control.core.estimate import EstimateLike
from dcv_control.core.laws.base import ControlLaw, LawContext
from dcv_control.core.parameters import ParameterSpec

__all__ = ["ConstantLaw", "OffLaw"]


class OffLaw(ControlLaw):
    """U = 0 N: the open loop."""

    name: ClassVar[str] = "off"
    needs_estimate: ClassVar[bool] = False

    def _force(self, est: EstimateLike) -> float:
        """0 N."""
        return 0.0


class ConstantLaw(ControlLaw):
    """U = ``constant.force`` N every step (a test input, clipped by the saturation)."""

    name: ClassVar[str] = "constant"
    needs_estimate: ClassVar[bool] = False
    parameters: ClassVar[tuple[ParameterSpec, ...]] = (
        ParameterSpec(
            "constant.force",
            0.0,
            "N",
            "force of the constant test input (controller.law: constant)",
            bounds=(-math.inf, math.inf),
            scope="controller",
            tunable=("controller",),
        ),
    )

    def __init__(self, context: LawContext) -> None:
        super().__init__(context)
        self.value = context.value("constant.force")

    def _force(self, est: EstimateLike) -> float:
        """The constant force (N)."""
        return self.value
