"""The observer's sequencing and fault policy, without DDS: samples, forces and clock in
any order; update/advance actions out in step order. Time is a fake clock."""

from __future__ import annotations

import pytest

from dcv_control.core.sequencer import Action, ObserverSequencer


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def _seq(n: int = 10, timeout: float = 0.25) -> tuple[ObserverSequencer, FakeClock]:
    clock = FakeClock()
    return ObserverSequencer(n, timeout, now=clock), clock


def test_in_order_steps_alternate_update_and_advance() -> None:
    seq, _ = _seq()
    seq.sample(0, 1.0)
    assert list(seq.actions()) == [Action("update", 0, 1.0)]
    seq.force(0, 5.0)
    seq.sample(1, 2.0)
    assert list(seq.actions()) == [Action("advance", 0, 5.0), Action("update", 1, 2.0)]
    assert seq.k == 1


def test_force_before_sample_order_does_not_matter() -> None:
    seq, _ = _seq()
    seq.sample(0, 1.0)
    seq.force(1, 6.0)  # early force of step 1
    seq.force(0, 5.0)
    seq.sample(1, 2.0)
    assert [a.kind for a in seq.actions()] == ["update", "advance", "update", "advance"]
    assert seq.k == 2


def test_nothing_before_ready_or_start() -> None:
    seq, _ = _seq()
    seq.force(0, 1.0)
    assert list(seq.actions()) == []  # no sample yet: not started
    seq.sample(0, 1.0)
    assert list(seq.actions(ready=False)) == []
    assert len(list(seq.actions(ready=True))) == 2


def test_stale_duplicate_and_future_samples_are_dropped() -> None:
    seq, _ = _seq(n=200)
    seq.clock(0)
    seq.sample(0, 1.0)
    assert seq.sample(0, 9.0) == "duplicate"  # the first wins
    list(seq.actions())
    seq.force(0, 0.0)
    list(seq.actions())
    assert seq.sample(0, 1.0) == "stale"
    assert seq.sample(60, 1.0) == "future"  # > 50 steps ahead of the clock
    assert seq.counts["duplicate"] == seq.counts["stale"] == seq.counts["future"] == 1
    assert seq.counts["samples"] == 1


def test_gap_shown_by_a_later_sample_is_a_missing_sample() -> None:
    seq, _ = _seq()
    seq.sample(0, 1.0)
    seq.force(0, 0.0)
    seq.sample(2, 3.0)  # the sample of step 1 never came
    seq.force(1, 0.0)
    acts = list(seq.actions())
    assert Action("update", 1, None) in acts
    assert seq.counts["missing"] == 1
    assert acts[-1] == Action("update", 2, 3.0)


def test_missing_sample_after_the_timeout_on_the_fake_clock() -> None:
    seq, clock = _seq(timeout=0.25)
    seq.sample(0, 1.0)
    seq.force(0, 0.0)
    list(seq.actions())
    seq.clock(1)
    assert list(seq.actions()) == []  # waiting for the sample of step 1
    clock.t = 0.2
    assert list(seq.actions()) == []
    clock.t = 0.3
    assert list(seq.actions()) == [Action("update", 1, None)]


def test_overdue_force_is_held_after_the_plant_moved_on() -> None:
    seq, clock = _seq(timeout=0.25)
    seq.sample(0, 1.0)
    seq.force(0, 7.0)
    seq.sample(1, 1.0)
    list(seq.actions())
    seq.clock(2)  # the plant is past step 1 without its force
    clock.t = 0.3
    acts = list(seq.actions())
    assert Action("advance", 1, 7.0) in acts  # the last force held
    assert seq.counts["force_holds"] == 1


def test_a_running_plant_does_not_hold_the_wait_open() -> None:
    """Realtime: the plant keeps reporting its clock (every 10 ms) while the force of
    step 1 never comes (its batch was lost). The wait runs from when the clock passed
    step 1, not from the latest report, so the observer holds the force 0.25 s later
    instead of waiting for ever."""
    seq, clock = _seq(n=1000, timeout=0.25)
    seq.sample(0, 1.0)
    seq.force(0, 7.0)
    seq.sample(1, 1.0)
    list(seq.actions())
    held_at = None
    for i in range(2, 200):  # the plant runs on: one clock report per 10 ms
        clock.t = 0.01 * i
        seq.clock(i)
        if Action("advance", 1, 7.0) in list(seq.actions()):
            held_at = clock.t
            break
    assert held_at is not None, "the observer waited for ever"
    assert 0.26 <= held_at <= 0.28  # 0.25 s after the clock reached step 2 (t = 0.02)
    assert seq.counts["force_holds"] == 1


def test_zero_timeout_waits_for_evidence_only() -> None:
    seq, clock = _seq(timeout=0.0)
    seq.sample(0, 1.0)
    seq.force(0, 0.0)
    list(seq.actions())
    seq.clock(5)
    clock.t = 1e6
    assert list(seq.actions()) == []


def test_mid_run_start_and_the_end_of_the_run() -> None:
    seq, _ = _seq(n=3)
    seq.sample(1, 1.0)  # a restarted observer: first sample at step 1
    assert seq.k0 == 1
    seq.force(1, 0.0)
    seq.sample(2, 1.0)
    seq.force(2, 0.0)
    list(seq.actions())
    assert seq.done
    seq.sample(3, 1.0)
    assert list(seq.actions()) == []


def test_bad_timeout_is_refused() -> None:
    with pytest.raises(ValueError, match="sample_timeout"):
        ObserverSequencer(10, -1.0)
