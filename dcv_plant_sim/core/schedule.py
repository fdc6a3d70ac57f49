"""The plant's side of the control period, free of ROS: which force is held over each
step, deadline misses, the loop latency, and the batch of one period.

A force is commanded per control period j (stamp t_k, k = j m). The plant holds
(zero-order hold) the newest force it has received from the first step after its arrival
until a newer one arrives; before any force, 0 N. :class:`ForceSchedule` keeps one slot
(the newest force wins; an older or repeated stamp is *stale*, counted and dropped), so
nothing can queue.

Deadline: the force of period j must take effect during period j (before step (j+1) m).
At the end of each period whose own force never took effect, one *deadline miss* is
counted; the plant has then held the previous force (documented: the last force that
took effect, 0 N before the first). A force that takes effect after its period ended is
also counted as ``late``.

Latency: the wall time from the plant publishing the sample that the force was computed
from (the last sample of the previous period, arriving at step k) to the force taking
effect (the plant stepping with it), measured on the plant side.

:class:`PeriodBatch` collects what one period reports: the samples that arrived, the
forces held over its steps and the truth rows, flushed once per period.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.measurement import Measurement

FloatArray = NDArray[np.float64]

__all__ = ["ForceSchedule", "PeriodBatch"]

#: Wall times of published samples kept to measure latencies (a bounded map).
PUBLISHED_KEPT = 64


class ForceSchedule:
    """Which force the plant holds at each step (see the module docstring).

    Parameters
    ----------
    period_steps : the control period m in grid steps (>= 1).
    """

    def __init__(self, period_steps: int) -> None:
        if period_steps < 1:
            raise ValueError(f"controller.period = {period_steps} steps must be >= 1")
        self.m = int(period_steps)
        #: The force held now (N) and the step of its stamp (-1: none yet, 0 N).
        self.held = 0.0
        self.held_k = -1
        self._slot: tuple[int, float] | None = None
        self._published: dict[int, float] = {}
        self._published_order: deque[int] = deque()
        self.counts = dict.fromkeys(("forces", "stale_forces", "deadline_misses", "late"), 0)
        #: Latencies (s) of the forces that took effect since :meth:`take_latencies`.
        self.latencies: list[float] = []

    def offer(self, k: int, value: float) -> bool:
        """A finite force stamped at step k arrived; False (counted stale) if it is not
        newer than the held or waiting one."""
        newest = max(self.held_k, self._slot[0] if self._slot is not None else -1)
        if k <= newest:
            self.counts["stale_forces"] += 1
            return False
        self.counts["forces"] += 1
        self._slot = (int(k), float(value))
        return True

    def waiting(self) -> int | None:
        """The stamp step of the force that arrived and has not taken effect, if any."""
        return None if self._slot is None else self._slot[0]

    def published(self, k: int, wall: float) -> None:
        """The sample arriving at step k went out at wall time ``wall`` (s)."""
        self._published[k] = wall
        self._published_order.append(k)
        while len(self._published_order) > PUBLISHED_KEPT:
            self._published.pop(self._published_order.popleft(), None)

    def force_at(self, k: int, wall: float) -> float:
        """The force held over step k (stepped at wall time ``wall``): the waiting force
        takes effect if its stamp is not after k; counts misses at period ends."""
        if k > 0 and k % self.m == 0:
            self._period_ended(k - self.m)
        if self._slot is not None and self._slot[0] <= k:
            kf, value = self._slot
            self._slot = None
            self.held, self.held_k = value, kf
            if k >= kf + self.m:
                self.counts["late"] += 1
            sent = self._published.get(kf)
            if sent is not None:
                self.latencies.append(wall - sent)
        return self.held

    def finish(self, k: int) -> None:
        """The run ended at step k: check the last (possibly partial) period."""
        if k > 0:
            self._period_ended(((k - 1) // self.m) * self.m)

    def _period_ended(self, start: int) -> None:
        if self.held_k < start:
            self.counts["deadline_misses"] += 1

    def take_latencies(self) -> list[float]:
        """The latencies measured since the last call (and forget them)."""
        out, self.latencies = self.latencies, []
        return out


class PeriodBatch:
    """The samples, applied forces and truth rows of the steps since the last flush."""

    def __init__(self) -> None:
        self.k_sample = 0
        self.samples: list[float] = []
        self.k_force = 0
        self.forces: list[float] = []
        self.rows: list[FloatArray] = []
        self.measurements: list[Measurement] = []

    def sample(self, k: int, value: float) -> None:
        """The sample arriving at step k (consecutive after the previous one)."""
        if not self.samples:
            self.k_sample = k
        elif k != self.k_sample + len(self.samples):
            last = self.k_sample + len(self.samples) - 1
            raise ValueError(f"sample of step {k} after step {last}")
        self.samples.append(float(value))

    def force(self, k: int, value: float) -> None:
        """The force held over step k (consecutive after the previous one)."""
        if not math.isfinite(value):
            raise ValueError(f"applied force {value!r} at step {k} is not finite")
        if not self.forces:
            self.k_force = k
        elif k != self.k_force + len(self.forces):
            last = self.k_force + len(self.forces) - 1
            raise ValueError(f"force of step {k} after step {last}")
        self.forces.append(float(value))

    def measure(self, measurements: Sequence[Measurement]) -> None:
        """Other sensors' readings that arrived at the current step."""
        self.measurements.extend(measurements)

    def take_measurements(self) -> tuple[Measurement, ...]:
        """The readings since the last call (and forget them)."""
        out, self.measurements = tuple(self.measurements), []
        return out

    def row(self, values: FloatArray) -> None:
        """One truth summary row."""
        self.rows.append(values)

    def flush(self) -> tuple[int, list[float], int, list[float], list[FloatArray]]:
        """(k_sample, samples, k_force, forces, rows) and start a new batch."""
        out = (self.k_sample, self.samples, self.k_force, self.forces, self.rows)
        self.samples, self.forces, self.rows = [], [], []
        return out
