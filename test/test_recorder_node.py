"""The recorder node keeps the full estimate of every ``sim.truth_decimation``-th step, the
step read from the estimate's own stamp: an estimate lost on the way leaves a gap in the
bag where it was, and the estimates after it stay on the offline runner's grid."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from conftest import private_ros_context

from dcv_control.core.run_clock import RunClock
from dcv_control.io import topics, wire
from dcv_control.io.bag_reader import bag_metadata, iter_messages
from dcv_control.io.recording import BagRecorder
from dcv_control.ros.recorder_node import RecorderNode

DT = 0.001
PERIOD_STEPS = 10  # one estimate per control period
DECIMATION = 100  # one recorded estimate per 100 steps


def _recorded_stamps(bag: Path) -> list[float]:
    info = bag_metadata(bag)
    return [
        wire.decode_header_stamp(raw, topics.ESTIMATE.msgtype) / wire.NS_PER_S
        for _, raw in iter_messages(bag, info, [], {topics.ESTIMATE.name})
    ]


@pytest.mark.parametrize("start_time", [0.0, 1234.5])
def test_estimates_are_kept_by_their_stamp_not_their_arrival(
    start_time: float, tmp_path: Path
) -> None:
    clock = RunClock(start_time, DT)
    bag = tmp_path / "bag"
    steps = range(0, 500, PERIOD_STEPS)
    lost = {0, 200}  # the first estimate and one on the grid never reach the recorder
    with private_ros_context(60 + os.getpid() % 20) as ctx:
        rec = RecorderNode(
            BagRecorder(bag, topics=(topics.ESTIMATE,)),
            estimate_every=DECIMATION,
            clock=clock,
            context=ctx,
        )
        try:
            for k in steps:
                if k in lost:
                    continue
                t = clock.time(k)
                z = np.full(5, float(k))
                rec.on_message(topics.ESTIMATE, wire.estimate(t, 0.0, 0.0, 0.0, z, z, z))
            assert rec.received[topics.ESTIMATE.name] == len(steps) - len(lost)
        finally:
            assert rec.recorder is not None
            rec.recorder.close()
            rec.destroy_node()
    kept = [clock.step(t) for t in _recorded_stamps(bag)]
    assert kept == [100, 300, 400]  # a gap where 0 and 200 were, the grid kept
