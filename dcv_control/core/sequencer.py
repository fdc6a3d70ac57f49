"""The observer's sequencing and fault policy, free of ROS.

The observer node receives accelerometer samples, applied forces and the plant's clock
from DDS in any order. :class:`ObserverSequencer` puts them in step order and says what to
do next: *update* the observer with the sample of step k (or None: predict without it),
then *advance* it with the force of step k. It is the same order the offline loop runs
(:mod:`dcv_control.core.loop`); the node only turns actions into observer calls and
messages.

Fault policy (counted in :attr:`ObserverSequencer.counts`):

- a sample for a step already consumed is *stale*, a second one for the same step a
  *duplicate* (the first wins), one more than ``future_steps`` ahead of the clock *future*:
  all three are dropped;
- a sample that does not come is *missing* once a later sample or the step's force shows
  it, or ``sample_timeout`` seconds (of the injected ``now`` clock) after the plant's clock
  reached the step: the observer then predicts without it;
- a force that does not come while the plant has moved on for ``sample_timeout`` (from
  when its clock first passed the step) is replaced by the last one (the plant's own
  fallback): a *force hold*; the forces of a lost batch are held together.

Time enters only through the ``now`` callable (wall time in the node), so tests drive it.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Literal

__all__ = ["FUTURE_STEPS", "Action", "ObserverSequencer"]

#: A sample stamped more than this many steps ahead of the clock is dropped as *future*.
FUTURE_STEPS = 50


@dataclass(frozen=True)
class Action:
    """What to do next: ``update`` with ``value`` = the sample (None: missing) or
    ``advance`` with ``value`` = the force (N), at step ``k``."""

    kind: Literal["update", "advance"]
    k: int
    value: float | None


class ObserverSequencer:
    """Samples, forces and clock in; update/advance actions out, in step order.

    Parameters
    ----------
    n_steps : steps of the run (forces 0..n_steps-1).
    sample_timeout : wait (s of ``now``) before predicting without a sample or holding the
        last force; 0 = wait for a later sample or the step's force.
    now : the clock of the timeouts (``time.monotonic`` in the node).
    future_steps : see :data:`FUTURE_STEPS`.
    """

    def __init__(
        self,
        n_steps: int,
        sample_timeout: float,
        now: Callable[[], float] = time.monotonic,
        future_steps: int = FUTURE_STEPS,
    ) -> None:
        if sample_timeout < 0.0:
            raise ValueError(f"sample_timeout = {sample_timeout!r} s must be >= 0")
        self.n_steps = n_steps
        self.sample_timeout = sample_timeout
        self.now = now
        self.future_steps = future_steps
        self.started = False
        self.k0 = 0
        self.k = 0
        self.updated = False
        self.clock_k = -1
        self.last_force = 0.0
        #: (clock step, wall time it was first reported), increasing; entries below the
        #: current step are dropped
        self._clock_log: deque[tuple[int, float]] = deque()
        self._waiting_since = now()
        self.samples: dict[int, float | None] = {}
        self.forces: dict[int, float] = {}
        self.counts = dict.fromkeys(
            ("samples", "stale", "duplicate", "future", "missing", "force_holds"), 0
        )

    @property
    def done(self) -> bool:
        """Every step of the run has been advanced."""
        return self.k >= self.n_steps

    def clock(self, k: int) -> None:
        """The plant reached step k (bounds *future* samples, starts the missing wait)."""
        if k > self.clock_k:
            self.clock_k = k
            self._clock_log.append((k, self.now()))

    def drop_reason(self, k: int) -> str | None:
        """'stale', 'duplicate' or 'future' for a sample of step k to drop, else None."""
        if self.started and k < self.k:
            return "stale"
        if k in self.samples or (self.started and k == self.k and self.updated):
            return "duplicate"
        if self.clock_k >= 0 and k > self.clock_k + self.future_steps:
            return "future"
        return None

    def sample(self, k: int, value: float | None) -> str | None:
        """Queue the sample arriving at step k (None: rejected by the node's checks).

        Returns the drop reason (counted) or None if it was queued. The first sample
        starts the sequence at its step (:attr:`k0`).
        """
        drop = self.drop_reason(k)
        if drop is not None:
            self.counts[drop] += 1
            return drop
        if not self.started:
            self.started = True
            self.k0 = self.k = k
            self._waiting_since = self.now()
        self.counts["samples"] += 1
        self.samples[k] = value
        return None

    def force(self, k: int, value: float) -> None:
        """Queue the finite force applied over step k (forces for past steps are ignored)."""
        if k >= self.k:
            self.forces[k] = value

    def actions(self, ready: bool = True) -> Iterator[Action]:
        """The actions that can be taken now, in order (nothing before the start or while
        not ``ready``). Each yielded action is taken as done when the next is asked for."""
        if not self.started or not ready:
            return
        while self.k < self.n_steps:
            if not self.updated:
                have, value = self._next_sample()
                if not have:
                    return
                self.updated = True
                yield Action("update", self.k, value)
            force = self._next_force()
            if force is None:
                return
            yield Action("advance", self.k, force)
            self._advanced(force)

    def _next_sample(self) -> tuple[bool, float | None]:
        """(True, sample or None if missing) when step k can be updated, else (False, None)."""
        if self.k in self.samples:
            return True, self.samples.pop(self.k)
        if self._sample_missing():
            self.counts["missing"] += 1
            return True, None
        return False, None

    def _next_force(self) -> float | None:
        if self.k in self.forces:
            return self.forces.pop(self.k)
        if self._plant_moved_on():
            self.counts["force_holds"] += 1
            return self.last_force
        return None

    def _advanced(self, force: float) -> None:
        self.last_force = force
        self.k += 1
        self.updated = False
        self._waiting_since = self.now()
        for d in (self.samples, self.forces):
            for j in [j for j in d if j < self.k]:
                del d[j]

    def _sample_missing(self) -> bool:
        """The sample of step k will not come: a later one or the force did, or timeout."""
        if self.k in self.forces or any(j > self.k for j in self.samples):
            return True
        return self.clock_k >= self.k and self._waited(self.k)

    def _plant_moved_on(self) -> bool:
        """The plant is past step k (its clock, or a later sample) and the force is overdue.

        With the clock, the wait runs from when the clock first passed the step, not from
        when the observer reached it: the force came in the batch that carried that clock,
        so a lost batch's forces are all held one ``sample_timeout`` after the next batch
        (before this, each of its m forces waited ``sample_timeout`` again: 2.5 s of no
        estimates per lost batch at m = 10, a realtime "stall")."""
        if self.clock_k > self.k:
            return self._clock_passed_for(self.k + 1)
        if any(j > self.k for j in self.samples):
            return self._waited(None)
        return False

    def _clock_passed_for(self, clock_step: int) -> bool:
        """``sample_timeout`` has passed since the plant's clock first reached
        ``clock_step``."""
        first = self._first_clock_at(clock_step)
        since = first if first is not None else self.now()
        return self.sample_timeout > 0.0 and self.now() - since > self.sample_timeout

    def _first_clock_at(self, clock_step: int) -> float | None:
        """Wall time of the first clock report at or after ``clock_step`` (None: none)."""
        while len(self._clock_log) > 1 and self._clock_log[1][0] <= clock_step:
            self._clock_log.popleft()  # keep the last report at or below clock_step
        return next((t for j, t in self._clock_log if j >= clock_step), None)

    def _waited(self, clock_step: int | None) -> bool:
        """``sample_timeout`` has passed since the observer reached step k and since the
        plant's clock first reached ``clock_step``: measured from when the plant passed the
        step, not from its latest clock, so a plant that keeps running (realtime) cannot
        hold the wait open for ever."""
        since = self._waiting_since
        if clock_step is not None:
            first = self._first_clock_at(clock_step)
            since = max(since, first if first is not None else self.now())
        return self.sample_timeout > 0.0 and self.now() - since > self.sample_timeout
