"""``plant_sim`` node: the DCV plant in simulation time.

Publishes ``/clock``, the delayed accelerometer (sensor_msgs/Imu), ground truth and
diagnostics; subscribes to the crane force (geometry_msgs/WrenchStamped). Modes
(parameter ``sim.mode``):

- ``lockstep`` (default): step k+1 is computed only after the force stamped t_k arrived.
  If it does not arrive within ``sim.force_timeout`` wall seconds, a warning is logged,
  the timeout is counted, and the last applied force is held (zero-order hold; 0 N
  before any force arrived); the run continues and picks the forces up again as soon as
  the awaited one arrives in time. Deterministic: the same inputs give the same numbers
  as the offline runner.
- ``realtime``: a wall-clock timer at dt steps the plant with the latest force (ZOH).
- ``open_loop``: no controller; the plant steps as fast as possible with U = 0.

Each step k publishes, in this order: ``/clock`` = t_k, the accelerometer sample that
arrives at t_k (stamp t_k - tau), then ``/dcv/truth/summary`` (and every
``sim.truth_decimation`` steps ``/dcv/truth/state``); the sample goes out right after the
clock because the observer is waiting for it. The run ends after ``sim.duration``.

The hot topics are published and received as CDR bytes built and decoded by
:mod:`dcv_control.io.wire` (the same bytes rclpy would make, without the Python message
objects); the node spins on :func:`dcv_control.ros.ros_io.spin_node`.

Forces that are non-finite or for a step already taken (stale) are dropped and counted.
``sim.force_timeout`` is the only live-tunable parameter; the others are read-only.
``/diagnostics`` (1 Hz of simulation time): WARN while timeouts or dropped forces grew
since the last report; counts, steps per wall second, the largest |force| applied.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray

from dcv_control.io import topics, wire
from dcv_control.ros.ros_io import (
    RateMeter,
    declare_scenario,
    diagnostics_msg,
    qos_of,
    run_node,
    spin_node,
    stamp_seconds,
    steady_timer,
    wants_help,
)
from dcv_plant_sim.core.plant import Plant
from dcv_plant_sim.core.truth import truth_state_vector, truth_summary_vector


class PlantSimNode(Node):
    """The plant simulator as a ROS node (see module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("plant_sim", context=context, **node_kwargs)
        self.scenario = declare_scenario(self, ("sim.force_timeout",))
        self.force_timeout = self.scenario.sim.force_timeout
        self.mode = self.scenario.sim.mode
        self.plant = Plant(self.scenario)
        self.grid = self.scenario.grid
        self.n_steps = round(self.scenario.sim.duration / self.grid.dt)
        self.last_force = 0.0
        self.pending: dict[int, float] = {}
        self.counts = {"timeouts": 0, "stale_forces": 0, "nonfinite_forces": 0, "steps": 0}
        self._reported = dict(self.counts)
        self.max_abs_force = 0.0
        self.rate = RateMeter()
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
            WrenchStamped, topics.FORCE.name, self.on_force, qos_of(topics.FORCE), raw=True
        )
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.started = False
        # realtime: the pacing timer; open_loop: 100 steps per tick; lockstep: only the
        # start-up check and the force timeout (steps are driven by on_force).
        period = {"realtime": self.grid.dt, "open_loop": 0.001}.get(self.mode, 0.02)
        self.timer = steady_timer(self, period, self.on_timer)

    # -- callbacks -------------------------------------------------------------------------
    def on_force(self, data: bytes) -> None:
        """Store a force (WrenchStamped CDR) by its step index; in lockstep, advance when it
        is the awaited one."""
        stamp_ns, value = wire.decode_wrench(data)
        k = round(stamp_seconds(stamp_ns) / self.grid.dt)
        if not math.isfinite(value):
            self.counts["nonfinite_forces"] += 1
            return
        if k < self.plant.k:
            self.counts["stale_forces"] += 1
            return
        if self.mode == "realtime":  # zero-order hold of the latest force (nothing queued)
            self.last_force = value
        elif self.mode == "lockstep":
            self.pending[k] = value
            self.advance_while_ready()

    def on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """``sim.force_timeout`` may change on a running plant (range-checked by rclpy)."""
        for p in params:
            if p.name == "sim.force_timeout":
                self.force_timeout = float(p.value)
        return SetParametersResult(successful=True)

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
        elif time.monotonic() - self._wait_started > self.force_timeout:
            self.counts["timeouts"] += 1
            self.get_logger().warning(
                f"no force for step {self.plant.k} within {self.force_timeout} s; "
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
        self.max_abs_force = max(self.max_abs_force, abs(force))
        self.plant.step(force)
        self.counts["steps"] += 1
        self.rate.tick()
        if self.plant.k >= self.n_steps:
            self.done = True
        self.publish_step()

    def publish_step(self) -> None:
        """Publish clock, the delayed measurement and truth of the current step (CDR bytes)."""
        k, t = self.plant.k, self.plant.t
        self.pub_clock.publish(wire.clock(wire.seconds_to_ns(t)))
        if not self.done:
            accel = self.plant.measurement()
            self.pub_accel.publish(wire.imu(wire.seconds_to_ns(t - self.grid.tau), accel))
        self.pub_truth.publish(
            wire.float64_array(
                truth_summary_vector(self.plant, self.last_force), wire.TRUTH_SUMMARY_LABEL
            )
        )
        if k % self.scenario.sim.truth_decimation == 0:
            self.pub_state.publish(
                wire.float64_array(
                    truth_state_vector(self.plant), wire.truth_state_label(self.grid.N)
                )
            )
        if k % max(1, round(1.0 / self.grid.dt)) == 0:
            self.publish_diagnostics()
        self._wait_started = time.monotonic()

    def publish_diagnostics(self) -> None:
        """One DiagnosticStatus: WARN if timeouts or dropped forces grew since the last."""
        grew = [
            n
            for n in ("timeouts", "stale_forces", "nonfinite_forces")
            if self.counts[n] > self._reported[n]
        ]
        level = DiagnosticStatus.WARN if grew else DiagnosticStatus.OK
        message = f"mode {self.mode}, step {self.plant.k}/{self.n_steps}"
        if grew:
            message += f"; new since last report: {', '.join(grew)}"
        values = dict(self.counts) | {
            "steps_per_wall_s": f"{self.rate.rate():.1f}",
            "max_abs_force": f"{self.max_abs_force:.6g}",
            "force_timeout_s": self.force_timeout,
        }
        self._reported = dict(self.counts)
        self.pub_diag.publish(
            diagnostics_msg("dcv/plant_sim", level, message, values, self.plant.t)
        )


def spin_until_done(node: PlantSimNode) -> None:
    """Spin until the run's duration is reached (or shutdown)."""
    spin_node(node, lambda: node.done)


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
