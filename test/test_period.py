"""The control period without ROS: zero-order hold in the loop, the plant's force schedule
(newest wins, deadline misses, latency), the period batch and its wire format, batches
out of order and with gaps through the observer's sequencer. No wall-clock timing: the
schedule and the sequencer are driven with injected times."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import ClassVar

import numpy as np
import pytest

from dcv_control.core.config import load_scenario
from dcv_control.core.estimate import EstimateLike
from dcv_control.core.grid import period_steps
from dcv_control.core.laws import ControlLaw, LawContext
from dcv_control.core.loop import ClosedLoop
from dcv_control.core.model import ModelError
from dcv_control.core.parameters import ParameterSpec
from dcv_control.core.sequencer import ObserverSequencer
from dcv_control.io import wire
from dcv_plant_sim.core.schedule import ForceSchedule, PeriodBatch


class CountingLaw(ControlLaw):
    """U = number of calls so far (reads no estimate)."""

    name: ClassVar[str] = "counting"
    parameters: ClassVar[tuple[ParameterSpec, ...]] = ()
    needs_estimate: ClassVar[bool] = False

    def __init__(self, context: LawContext) -> None:
        super().__init__(context)
        self.calls = 0

    def _force(self, est: EstimateLike) -> float:
        self.calls += 1
        return float(self.calls)


def _context(m: int) -> LawContext:
    s = load_scenario(None)
    return LawContext(s.system, s.grid, s.gains, dict(s.controller), period_steps=m)


@pytest.mark.parametrize("m", [1, 3, 10])
def test_zero_order_hold_over_the_period(m: int) -> None:
    law = CountingLaw(_context(m))
    loop = ClosedLoop(law, None, m)
    forces = [loop.step(0.0) for _ in range(5 * m + 2)]
    assert forces == [float(k // m + 1) for k in range(5 * m + 2)]
    periods = -(-(5 * m + 2) // m)
    assert law.calls == loop.counts.forces == periods and loop.counts.steps == 5 * m + 2


def test_period_must_be_whole_steps() -> None:
    dt = 1.0e-3
    assert period_steps(0.01, dt) == 10 and period_steps(0.001, dt) == 1
    with pytest.raises(ModelError, match=r"controller\.period = 0\.0015 s .*sim\.dt = 0\.001 s"):
        period_steps(0.0015, dt)
    with pytest.raises(ModelError, match=r"controller\.period"):
        period_steps(0.0, dt)
    base = load_scenario(None)
    assert base.period_steps == 10
    assert base.control_period == pytest.approx(10 * base.grid.dt)
    with pytest.raises(ModelError, match=r"controller\.period"):
        _ = replace(base, period=0.0105).period_steps


def test_paper_filter_is_discretised_at_the_period() -> None:
    from dcv_control.core.laws import make_law

    one = make_law("paper", _context(1))
    ten = make_law("paper", _context(10))
    c1, c10 = one.controller, ten.controller  # type: ignore[attr-defined]
    assert c10.period == pytest.approx(10 * c1.period)
    assert not np.allclose(c1._Ad, c10._Ad)


def test_schedule_lockstep_holds_and_counts_no_miss() -> None:
    s = ForceSchedule(3)
    s.published(0, 1.0)
    assert s.offer(0, 5.0)
    assert [s.force_at(k, 1.25) for k in range(3)] == [5.0, 5.0, 5.0]
    assert s.latencies == [0.25]
    s.published(3, 2.0)
    assert s.offer(3, 7.0)
    assert s.force_at(3, 2.5) == 7.0
    assert s.counts["deadline_misses"] == 0


def test_schedule_deadline_miss_and_late_force() -> None:
    s = ForceSchedule(2)
    assert [s.force_at(k, 0.0) for k in range(2)] == [0.0, 0.0]  # 0 N before any force
    assert s.force_at(2, 0.0) == 0.0  # the period [0, 2) never got its force: a miss
    assert s.counts["deadline_misses"] == 1
    s.offer(0, 4.0)  # the force of period 0 arrives during period 1: late, still newest
    assert s.force_at(3, 0.0) == 4.0 and s.counts["late"] == 1
    assert s.force_at(4, 0.0) == 4.0  # period [2, 4) held a force older than its own
    assert s.counts["deadline_misses"] == 2
    s.offer(4, 6.0)
    assert s.force_at(5, 0.0) == 6.0  # takes effect within its period: no miss
    s.finish(6)
    assert s.counts["deadline_misses"] == 2


def test_schedule_is_one_slot_newest_wins() -> None:
    s = ForceSchedule(1)
    assert s.offer(5, 1.0) and s.offer(7, 2.0)  # 7 replaces 5: nothing queues
    assert not s.offer(6, 3.0) and not s.offer(7, 4.0)  # older or repeated: stale
    assert s.counts["stale_forces"] == 2 and s.waiting() == 7
    assert s.force_at(6, 0.0) == 0.0  # stamped after step 6: not yet
    assert s.force_at(7, 0.0) == 2.0 and s.waiting() is None


def test_published_times_are_bounded() -> None:
    s = ForceSchedule(1)
    for k in range(1000):
        s.published(k, float(k))
    assert len(s._published) <= 64


def test_batch_bookkeeping_and_wire_round_trip() -> None:
    b = PeriodBatch()
    b.sample(10, 0.5)
    b.sample(11, 0.25)
    b.force(9, 1.0)
    b.force(10, 2.0)
    with pytest.raises(ValueError, match="step 13 after step 11"):
        b.sample(13, 0.0)
    with pytest.raises(ValueError, match="not finite"):
        b.force(11, math.nan)
    ks, samples, kf, forces, _rows = b.flush()
    msg = wire.AccelBatch(ks, tuple(samples), kf, tuple(forces), 1e-3, 2, 0.004, 3.5)
    back = wire.decode_accel_batch(wire.accel_batch(msg))
    assert back == msg
    assert b.flush()[1] == []
    stamped = replace(msg, stamp_ns=7_000_000, run_id="3f9c")
    assert wire.decode_accel_batch(wire.accel_batch(stamped)) == stamped
    # the old layout (std_msgs/Float64MultiArray) of the same batch
    v = np.array([ks, len(samples), kf, len(forces), 1e-3, 2, 0.004, 3.5, *samples, *forces])
    old = wire.float64_array(v)
    assert wire.decode_accel_batch(old, wire.LEGACY_ARRAY_TYPE) == msg
    with pytest.raises(wire.WireError, match="expected"):
        wire.batch_from_vector(np.asarray(v[:-1]))


def _feed(seq: ObserverSequencer, batch: wire.AccelBatch) -> None:
    for i, u in enumerate(batch.forces):
        seq.force(batch.k_force + i, u)
    for i, a in enumerate(batch.samples):
        if seq.drop_reason(batch.k_sample + i) is None:
            seq.sample(batch.k_sample + i, a)
    seq.clock(batch.k_sample + len(batch.samples) - 1)


def _batches(m: int, periods: int) -> list[wire.AccelBatch]:
    out = [wire.AccelBatch(0, (0.0,), 0, (), 1e-3)]
    for j in range(periods):
        k = j * m
        samples = tuple(float(i) for i in range(k + 1, k + m + 1))
        out.append(wire.AccelBatch(k + 1, samples, k, tuple(100.0 + j for _ in range(m)), 1e-3))
    return out


def test_batches_in_order_give_the_applied_forces_step_by_step() -> None:
    seq = ObserverSequencer(12, 0.0)
    actions = []
    for b in _batches(3, 4):
        _feed(seq, b)
        actions += list(seq.actions())
    updates = [(a.k, a.value) for a in actions if a.kind == "update"]
    advances = [(a.k, a.value) for a in actions if a.kind == "advance"]
    assert updates == [(k, float(k)) for k in range(12)]
    assert advances == [(k, 100.0 + k // 3) for k in range(12)]


def test_a_lost_batch_costs_one_timeout_not_one_per_step() -> None:
    """Realtime at m = 10: the batch of period 2 is lost. The next batch (its clock past
    the gap) starts one wait of sample_timeout for all ten lost forces; before this fix
    each of them waited sample_timeout again (2.5 s without estimates per lost batch)."""
    m, timeout = 10, 0.25
    b = _batches(m, 6)
    now = [0.0]
    seq = ObserverSequencer(6 * m, timeout, now=lambda: now[0])
    for j, batch in enumerate(b):
        now[0] = 0.01 * j  # one batch per control period
        if j != 3:  # b[3] is period 2 (steps 20-29)
            _feed(seq, batch)
        list(seq.actions())
    assert seq.k == 2 * m  # at the lost period's first step
    now[0] = 0.04 + timeout - 0.001  # b[4] came at t = 0.04: not yet
    assert [a.kind for a in seq.actions()] == []
    now[0] = 0.04 + timeout + 0.001
    acts = list(seq.actions())
    assert [a.k for a in acts if a.kind == "advance"] == list(range(2 * m, 6 * m))
    assert seq.done and seq.counts["force_holds"] == m
    assert seq.counts["missing"] == m  # its samples 21..30 (sample 20 came with b[2])


def test_batches_out_of_order_and_a_lost_batch() -> None:
    b = _batches(2, 4)
    now = [0.0]
    seq = ObserverSequencer(8, 0.5, now=lambda: now[0])
    actions = []
    for batch in (b[0], b[2], b[1], b[4]):  # b[2] before b[1]; b[3] lost
        _feed(seq, batch)
        actions += list(seq.actions())
    assert seq.k == 4  # waits for the force of step 4 (lost with b[3])
    now[0] = 1.0  # the injected clock passes sample_timeout: both lost forces are held
    actions += list(seq.actions())
    advances = [a.k for a in actions if a.kind == "advance"]
    updates = {a.k: a.value for a in actions if a.kind == "update"}
    # out of order is reordered; the lost batch's samples are missing (predicted) and its
    # forces held from the last known one once the plant is seen to have moved on
    assert updates[1] == 1.0 and updates[3] == 3.0
    assert updates[5] is None and updates[6] is None and updates[7] == 7.0
    assert seq.counts["missing"] == 2
    assert advances == list(range(8))
    forces = {a.k: a.value for a in actions if a.kind == "advance"}
    assert forces[4] == forces[5] == 101.0  # held: the last known applied force
    assert forces[6] == forces[7] == 103.0  # the applied forces again (b[4])
    assert seq.counts["force_holds"] == 2 and seq.counts["stale"] == 0
