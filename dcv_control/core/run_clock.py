"""The run's clock: node time t_k = start_time + k dt and back (``sim.start_time``).

A run starts at ``sim.start_time`` (s, default 0): the plant's time, every stamp, the
estimate's ``t`` and every node's clock (``/clock``) start there instead of at 0. The
physics and every scenario instant (the initial data, the disturbance, the sensors'
schedules, ``setpoint.move_at``) are measured from the run's start, so a run started at
1000 s is the run started at 0 with its clock relabelled. Messages are matched by their
step index k, never by the time itself. Nothing here imports ROS.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RunClock"]


@dataclass(frozen=True)
class RunClock:
    """Step index <-> node time of a run.

    Parameters
    ----------
    start_time : t_0, the run's first instant (s): ``sim.start_time``.
    dt : the model's grid step (s).
    """

    start_time: float
    dt: float

    def time(self, k: int) -> float:
        """t_k = start_time + k dt (s); exactly k dt for start_time = 0."""
        return self.start_time + k * self.dt

    def step(self, t: float) -> int:
        """The step index k nearest the node time ``t`` (s)."""
        return round((t - self.start_time) / self.dt)

    def since_start(self, t: float) -> float:
        """``t`` (s) measured from the run's start (s)."""
        return t - self.start_time
