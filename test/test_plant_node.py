"""plant_sim node in lockstep (in-process, private context) reproduces the offline runner."""

from __future__ import annotations

import os
import time
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from conftest import private_ros_context  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from dcv_control.apps.runner import run_scenario  # noqa: E402
from dcv_control.core.config import load_scenario  # noqa: E402
from dcv_control.io import topics  # noqa: E402
from dcv_control.ros.interfaces import AccelBatch, TruthSummary  # noqa: E402
from dcv_control.ros.ros_io import force_msg, qos_of, time_of  # noqa: E402
from dcv_plant_sim.ros.plant_sim_node import PlantSimNode, realtime_tick_s  # noqa: E402

CONSTANT_FORCE = 2.5e5


class ConstantForceController(Node):
    """Answers every /clock tick t_k with the force U = const stamped t_k (a test input)."""

    def __init__(self, context: Context) -> None:
        super().__init__("constant_force", context=context)
        self.pub = self.create_publisher(WrenchStamped, topics.FORCE.name, qos_of(topics.FORCE))
        self.create_subscription(Clock, topics.CLOCK.name, self.on_clock, qos_of(topics.CLOCK))
        self.create_subscription(
            TruthSummary, topics.TRUTH.name, self.on_truth, qos_of(topics.TRUTH)
        )
        # The plant only starts once its period batch has a subscriber.
        self.create_subscription(
            AccelBatch,
            topics.ACCEL_BATCH.name,
            lambda m: None,
            qos_of(topics.ACCEL_BATCH),
        )
        self.truth: list[list[float]] = []

    def on_clock(self, msg: Clock) -> None:
        self.pub.publish(force_msg(CONSTANT_FORCE, time_of(msg.clock)))

    def on_truth(self, msg: TruthSummary) -> None:
        fields = [name for name, _unit in topics.TRUTH_SUMMARY_LAYOUT]
        self.truth.extend([float(getattr(s, f)) for f in fields] for s in msg.steps)


@pytest.fixture
def ros_context() -> Context:
    with private_ros_context(40 + os.getpid() % 50) as ctx:
        yield ctx


def run_against_constant_force(
    context: Context, overrides: list[Parameter], until: Any = None
) -> tuple[PlantSimNode, ConstantForceController, float]:
    """Spin a plant_sim node against :class:`ConstantForceController` until the run is done
    (or ``until(plant, controller)`` holds; 120 s bound).

    Returns the two (destroyed) nodes and the wall time from the plant's start to its end.
    """
    plant_node = PlantSimNode(context=context, parameter_overrides=overrides)
    ctrl = ConstantForceController(context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(plant_node)
    executor.add_node(ctrl)
    deadline = time.monotonic() + 120.0
    started = None

    def finished() -> bool:
        return plant_node.done or (until is not None and until(plant_node, ctrl))

    try:
        while not finished() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if started is None and plant_node.started:
                started = time.monotonic()
        for _ in range(50):  # drain the last messages (a realtime plant keeps stepping)
            executor.spin_once(timeout_sec=0.01)
        wall = time.monotonic() - (started or time.monotonic())  # covers every step counted
    finally:
        executor.shutdown()
        plant_node.destroy_node()
        ctrl.destroy_node()
    return plant_node, ctrl, wall


def test_lockstep_constant_force_matches_offline(ros_context: Context) -> None:
    duration = 1.0
    overrides = [
        Parameter("sim.duration", value=duration),
        Parameter("disturbance.enabled", value=True),
    ]
    plant_node, ctrl, _wall = run_against_constant_force(ros_context, overrides)
    assert plant_node.done, "lockstep run did not finish"
    assert plant_node.counts["timeouts"] == 0
    scenario = load_scenario()
    scenario = replace(scenario, sim=replace(scenario.sim, duration=duration))
    offline = run_scenario(scenario, control="constant", constant_force=CONSTANT_FORCE)
    ros = np.array(ctrl.truth)
    n = offline.t.size
    assert ros.shape[0] == n
    np.testing.assert_allclose(ros[:, 0], offline.t, rtol=0, atol=1e-12)
    for col, ref in ((1, offline.X), (2, offline.Y), (4, offline.b_L), (5, offline.cable_energy)):
        scale = max(1.0, float(np.max(np.abs(ref))))
        assert float(np.max(np.abs(ros[:, col] - ref))) <= 1e-12 * scale
    assert np.all(ros[1:, 7] == CONSTANT_FORCE)


def test_realtime_mode_is_paced_and_holds_the_latest_force(ros_context: Context) -> None:
    """realtime: a wall timer at dt steps the plant (it cannot run ahead of the wall clock),
    each step applies the latest force received (zero-order hold, 0 N before the first),
    and no force is queued.

    Event-driven, not a fixed wall-clock run: the plant runs (duration 600 s of simulation)
    until HOLD_STEPS steps have applied the controller's force, however long the first
    force takes to arrive on a loaded machine (bounded by the helper's 120 s)."""
    hold_steps = 300
    overrides = [Parameter("sim.duration", value=600.0), Parameter("sim.mode", value="realtime")]

    def held(plant: PlantSimNode, ctrl: ConstantForceController) -> bool:
        return sum(1 for row in ctrl.truth[1:] if row[7] == CONSTANT_FORCE) >= hold_steps

    plant_node, ctrl, wall = run_against_constant_force(ros_context, overrides, until=held)
    assert held(plant_node, ctrl), "the controller's force was never applied"
    steps = plant_node.counts["steps"]
    # paced by the wall clock, never faster (a loaded machine only makes the wall longer);
    # a control period's steps are taken at its first tick
    ahead = plant_node.scenario.period_steps
    assert wall >= 0.9 * (steps - ahead) * plant_node.grid.dt
    assert plant_node.schedule.waiting() is None or plant_node.schedule.counts["forces"] >= 1
    applied = np.array(ctrl.truth)[1:, 7]  # the force held over each step
    assert set(np.unique(applied)) <= {0.0, CONSTANT_FORCE}
    first = int(np.argmax(applied == CONSTANT_FORCE))
    assert np.all(applied[first:] == CONSTANT_FORCE)  # once received, held


@pytest.mark.parametrize("m", [1, 7, 10, 100])
def test_realtime_tick_is_the_period_rounded_up_to_whole_ns(m: int) -> None:
    """The realtime pacing timer never ticks before its period's end: rclpy truncates the
    period to integer ns (``int(s * 1e9)``), and the tick rounds the period up, by < 1 ns."""
    period = m * load_scenario().grid.dt
    tick_ns = int(float(realtime_tick_s(period)) * 1e9)  # what rclpy.Timer does
    assert 0.0 <= tick_ns - period * 1e9 < 1.0
