"""``plant_sim`` node: the DCV plant in simulation time.

Publishes ``/clock``, the delayed accelerometer (sensor_msgs/Imu), ground truth and
diagnostics; subscribes to the crane force (geometry_msgs/WrenchStamped). Modes
(parameter ``sim.mode``):

- ``lockstep`` (default): step k+1 is computed only after the force stamped t_k arrived.
  If it does not arrive within ``sim.force_timeout`` wall seconds, a warning is logged,
  the timeout is counted, and the last received force is held (zero-order hold; 0 N
  before any force arrived). Deterministic: the same inputs give the same numbers as
  the offline runner.
- ``realtime``: a wall-clock timer at dt steps the plant with the latest force (ZOH).
- ``open_loop``: no controller; the plant steps as fast as possible with U = 0.

Each step k publishes, in this order: ``/clock`` = t_k, ``/dcv/truth/summary`` (and every
``sim.truth_decimation`` steps ``/dcv/truth/state``), then the accelerometer sample that
arrives at t_k (stamp t_k - tau). The run ends after ``sim.duration``.
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rclpy.context import Context
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray

from dcv_control import topics, wire
from dcv_control.ros_io import (
    array_msg,
    declare_scenario,
    imu_msg,
    qos_of,
    run_node,
    time_msg,
    time_of,
    wants_help,
)
from dcv_plant_sim.plant import Plant
from dcv_plant_sim.truth import truth_state_vector, truth_summary_vector


class PlantSimNode(Node):
    """The plant simulator as a ROS node (see module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("plant_sim", context=context, **node_kwargs)
        self.scenario = declare_scenario(self)
        self.mode = self.scenario.sim.mode
        self.plant = Plant(self.scenario)
        self.grid = self.scenario.grid
        self.n_steps = round(self.scenario.sim.duration / self.grid.dt)
        self.last_force = 0.0
        self.pending: dict[int, float] = {}
        self.counts = {"timeouts": 0, "stale_forces": 0, "nonfinite_forces": 0, "steps": 0}
        self.done = False
        self._wait_started = 0.0
        self.pub_clock = self.create_publisher(Clock, topics.CLOCK.name, qos_of(topics.CLOCK))
        self.pub_accel = self.create_publisher(Imu, topics.ACCEL.name, qos_of(topics.ACCEL))
        self.pub_truth = self.create_publisher(
            Float64MultiArray, topics.TRUTH.name, qos_of(topics.TRUTH)
        )
        self.pub_state = self.create_publisher(
            Float64MultiArray, topics.TRUTH_STATE.name, qos_of(topics.TRUTH_STATE)
        )
        self.pub_diag = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.name, qos_of(topics.DIAGNOSTICS)
        )
        self.create_subscription(
            WrenchStamped, topics.FORCE.name, self.on_force, qos_of(topics.FORCE)
        )
        self.started = False
        period = self.grid.dt if self.mode == "realtime" else 0.001
        self.timer = self.create_timer(period, self.on_timer)

    # -- callbacks -------------------------------------------------------------------------
    def on_force(self, msg: WrenchStamped) -> None:
        """Store a force by its step index; in lockstep, advance when it is the awaited one."""
        k = round(time_of(msg.header.stamp) / self.grid.dt)
        value = float(msg.wrench.force.x)
        if not np.isfinite(value):
            self.counts["nonfinite_forces"] += 1
            return
        if k < self.plant.k:
            self.counts["stale_forces"] += 1
            return
        self.pending[k] = value
        if self.mode == "realtime":
            self.last_force = value
        elif self.mode == "lockstep":
            self.advance_while_ready()

    def on_timer(self) -> None:
        """Start the run, pace realtime/open-loop steps, and watch the lockstep timeout."""
        if self.done:
            return
        if not self.started:
            if not self.ready_to_start():
                return
            self.started = True
            self.publish_step()
            return
        if self.mode == "realtime":
            self.step_with(self.last_force)
        elif self.mode == "open_loop":
            for _ in range(100):
                if self.done:
                    break
                self.step_with(0.0)
        elif time.monotonic() - self._wait_started > self.scenario.sim.force_timeout:
            self.counts["timeouts"] += 1
            self.get_logger().warning(
                f"no force for step {self.plant.k} within {self.scenario.sim.force_timeout} s; "
                f"holding the last force {self.last_force:.6g} N"
            )
            self.step_with(self.last_force)

    def ready_to_start(self) -> bool:
        """Closed loop: the accelerometer has its subscribers and someone publishes forces."""
        if self.mode == "open_loop":
            needed = self.scenario.sim.start_subscribers - 1
            return self.pub_accel.get_subscription_count() >= needed
        return (
            self.pub_accel.get_subscription_count() >= self.scenario.sim.start_subscribers
            and self.count_publishers(topics.FORCE.name) >= 1
        )

    # -- stepping --------------------------------------------------------------------------
    def advance_while_ready(self) -> None:
        """Lockstep: step as long as the force of the current step is available."""
        while not self.done and self.started and self.plant.k in self.pending:
            self.step_with(self.pending.pop(self.plant.k))

    def step_with(self, force: float) -> None:
        """Apply ``force`` over [t_k, t_k + dt), then publish step k+1's outputs."""
        self.last_force = force
        self.plant.step(force)
        self.counts["steps"] += 1
        if self.plant.k >= self.n_steps:
            self.done = True
        self.publish_step()

    def publish_step(self) -> None:
        """Publish clock, truth and the delayed measurement of the current step."""
        k, t = self.plant.k, self.plant.t
        self.pub_clock.publish(Clock(clock=time_msg(t)))
        self.pub_truth.publish(
            array_msg(truth_summary_vector(self.plant, self.last_force), wire.TRUTH_SUMMARY_LABEL)
        )
        if k % self.scenario.sim.truth_decimation == 0:
            self.pub_state.publish(
                array_msg(truth_state_vector(self.plant), wire.truth_state_label(self.grid.N))
            )
        if k % max(1, round(1.0 / self.grid.dt)) == 0:
            self.publish_diagnostics()
        if not self.done:
            accel = self.plant.measurement()
            self.pub_accel.publish(imu_msg(accel, t - self.grid.tau))
        self._wait_started = time.monotonic()

    def publish_diagnostics(self) -> None:
        """One DiagnosticStatus with the counters."""
        level = DiagnosticStatus.WARN if self.counts["timeouts"] else DiagnosticStatus.OK
        status = DiagnosticStatus(
            level=level,
            name="dcv/plant_sim",
            message=f"mode {self.mode}, step {self.plant.k}/{self.n_steps}",
            hardware_id="sim",
            values=[KeyValue(key=k, value=str(v)) for k, v in self.counts.items()],
        )
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = time_msg(self.plant.t)
        self.pub_diag.publish(msg)


def spin_until_done(node: PlantSimNode) -> None:
    """Spin until the run's duration is reached (or shutdown)."""
    while node.context.ok() and not node.done:
        rclpy.spin_once(node, timeout_sec=0.1)


def main(argv: list[str] | None = None) -> None:
    """``ros2 run dcv_crane plant_sim [--ros-args --params-file FILE]``."""
    args = list(sys.argv if argv is None else argv)
    if wants_help(args):
        print(
            "usage: plant_sim [--ros-args --params-file FILE]\n"
            "DCV plant simulator node (modes: lockstep, realtime, open_loop; see msg_docs)."
        )
        return
    raise SystemExit(run_node(PlantSimNode, args, spin=spin_until_done))


if __name__ == "__main__":
    main()
