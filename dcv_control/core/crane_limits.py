"""The crane's actuator limits (the ``crane`` section of the scenario).

One dataclass read by the plant (its crane drive enforces the limits physically,
:mod:`dcv_plant_sim.core.backends.crane_drive`), by every law (``controller.saturation``
defaults to ``crane.force_max``; the ``mpc`` law designs its constraints from all four)
and by the frontier tool. 0 is "no limit" for each; the default has none, so a scenario
without a ``crane`` section runs the ideal crane of the paper.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from dcv_control.core.parameters import ConfigError

__all__ = ["CraneLimits", "CraneLimitsError"]


class CraneLimitsError(ConfigError):
    """A crane limit is negative or not a number."""


@dataclass(frozen=True)
class CraneLimits:
    """The crane drive's limits; 0 = no limit.

    Attributes
    ----------
    force_max : |U| <= force_max (N), the drive's force.
    force_rate_max : |dU/dt| <= force_rate_max (N/s), per model step dt.
    speed_max : |b0'| <= speed_max (m/s), the crane's velocity.
    stroke : |b0 - b0(start)| <= stroke (m), either side of the crane's position at the
        run's start (home).
    """

    force_max: float = 0.0
    force_rate_max: float = 0.0
    speed_max: float = 0.0
    stroke: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and value >= 0.0 and not math.isnan(value)):
                raise CraneLimitsError(
                    f"parameter crane.{f.name} = {value!r} must be >= 0 (0 = no limit)"
                )

    @property
    def any(self) -> bool:
        """Whether any limit is set."""
        return any(self.bound(f.name) is not None for f in fields(self))

    def bound(self, name: str) -> float | None:
        """The limit ``name`` (``force_max``, ...), None when it is off (0 or inf)."""
        value = float(getattr(self, name))
        return value if 0.0 < value < math.inf else None
