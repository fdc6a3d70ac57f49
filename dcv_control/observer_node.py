"""``observer`` node: delayed accelerometer + applied crane force -> state estimate.

Subscribes to ``/dcv/payload/accel`` (sensor_msgs/Imu) and ``/dcv/crane/force``
(geometry_msgs/WrenchStamped); publishes ``/dcv/observer/state`` (layout in
msg_docs/topics.md) once per measurement, stamped with the estimate time t_k.

Sequencing (the same as the offline loop): the sample stamped t_k - tau is consumed at
t_k (``update``), then the force stamped t_k advances the observer to t_{k+1}
(``advance``). Messages are matched by step index k = round(t / dt), so the order in
which DDS delivers the two topics does not matter. A non-finite sample is rejected and
counted, and the observer predicts without innovation (``update(None)``); so it does for
a sample that never arrives (once a later sample or the next force shows it is missing).
"""

from __future__ import annotations

import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rclpy.context import Context
from rclpy.node import Node
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray

from dcv_control import topics, wire
from dcv_control.estimate_msg import estimate_vector
from dcv_control.observer import Observer
from dcv_control.ros_io import (
    array_msg,
    declare_scenario,
    qos_of,
    run_node,
    time_msg,
    time_of,
    wants_help,
)

#: |accelerometer| above this (m/s^2) is physically absurd for the payload and rejected.
ACCEL_LIMIT = 1.0e6


class ObserverNode(Node):
    """The delay-compensated observer as a ROS node (see module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("observer", context=context, **node_kwargs)
        self.scenario = declare_scenario(self)
        self.grid = self.scenario.grid
        self.observer = Observer(self.scenario.system, self.grid, self.scenario.gains)
        self.k = 0
        self.updated = False
        self.samples: dict[int, float | None] = {}
        self.forces: dict[int, float] = {}
        self.counts = {"samples": 0, "rejected": 0, "missing": 0, "stale": 0, "published": 0}
        self.pub = self.create_publisher(
            Float64MultiArray, topics.ESTIMATE.name, qos_of(topics.ESTIMATE)
        )
        self.pub_diag = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.name, qos_of(topics.DIAGNOSTICS)
        )
        self.create_subscription(Imu, topics.ACCEL.name, self.on_accel, qos_of(topics.ACCEL))
        self.create_subscription(
            WrenchStamped, topics.FORCE.name, self.on_force, qos_of(topics.FORCE)
        )
        self.create_timer(0.01, self.process)

    def step_of(self, t: float) -> int:
        """Step index of a time on the grid."""
        return round(t / self.grid.dt)

    def on_accel(self, msg: Imu) -> None:
        """Queue the sample under the step at which it arrives (stamp + tau)."""
        k = self.step_of(time_of(msg.header.stamp) + self.grid.tau)
        a = float(msg.linear_acceleration.x)
        if k < self.k or (k == self.k and self.updated) or k in self.samples:
            self.counts["stale"] += 1
            return
        self.counts["samples"] += 1
        ok = msg.header.frame_id == wire.PAYLOAD_FRAME and math.isfinite(a)
        if not ok or abs(a) > ACCEL_LIMIT:
            self.counts["rejected"] += 1
            self.samples[k] = None
        else:
            self.samples[k] = a
        self.process()

    def on_force(self, msg: WrenchStamped) -> None:
        """Queue the applied force under its step."""
        k = self.step_of(time_of(msg.header.stamp))
        if k >= self.k and math.isfinite(msg.wrench.force.x):
            self.forces[k] = float(msg.wrench.force.x)
        self.process()

    def process(self) -> None:
        """Consume samples and forces in step order (once the estimate has a subscriber)."""
        if self.pub.get_subscription_count() == 0:
            return
        while True:
            if not self.updated:
                if self.k in self.samples:
                    self.publish(self.observer.update(self.samples.pop(self.k)))
                elif self.k in self.forces or any(j > self.k for j in self.samples):
                    self.counts["missing"] += 1
                    self.publish(self.observer.update(None))
                else:
                    return
                self.updated = True
            if self.k not in self.forces:
                return
            self.observer.advance(self.forces.pop(self.k))
            self.k += 1
            self.updated = False

    def publish(self, est: Any) -> None:
        """Publish the estimate (and diagnostics once per simulated second)."""
        self.pub.publish(
            array_msg(estimate_vector(est), wire.estimate_label(self.grid.N, self.grid.n_delay))
        )
        self.counts["published"] += 1
        if self.k % max(1, round(1.0 / self.grid.dt)) == 0:
            level = DiagnosticStatus.WARN if self.counts["rejected"] else DiagnosticStatus.OK
            status = DiagnosticStatus(
                level=level,
                name="dcv/observer",
                message=f"step {self.k}",
                hardware_id="sim",
                values=[KeyValue(key=k, value=str(v)) for k, v in self.counts.items()],
            )
            diag = DiagnosticArray(status=[status])
            diag.header.stamp = time_msg(est.t)
            self.pub_diag.publish(diag)


def main(argv: list[str] | None = None) -> None:
    """``ros2 run dcv_crane observer [--ros-args --params-file FILE]``."""
    args = list(sys.argv if argv is None else argv)
    if wants_help(args):
        print("usage: observer [--ros-args --params-file FILE]\nDCV delay-compensated observer.")
        return
    raise SystemExit(run_node(ObserverNode, args))


if __name__ == "__main__":
    main()
