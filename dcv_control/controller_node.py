"""``controller`` node: observer state -> crane force (the paper's law).

Subscribes to ``/dcv/observer/state``; publishes ``/dcv/crane/force``
(geometry_msgs/WrenchStamped, wrench.force.x in N, stamp = the estimate's time t_k)
once per estimate. Optional saturation ``controller.saturation`` (N, 0 = off). A
non-finite force is never published: it is logged, counted, and replaced by the safe
value 0 N (no crane force; the plant is then open loop for that step).
"""

from __future__ import annotations

import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from dcv_control import topics
from dcv_control.controller import Controller
from dcv_control.estimate_msg import EstimateLayoutError, estimate_from_vector
from dcv_control.ros_io import (
    array_of,
    declare_scenario,
    force_msg,
    qos_of,
    run_node,
    time_msg,
    wants_help,
)

#: Published instead of a non-finite force (N).
SAFE_FORCE = 0.0


class ControllerNode(Node):
    """The output-feedback boundary controller as a ROS node (see module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("controller", context=context, **node_kwargs)
        self.scenario = declare_scenario(self)
        sat = self.declare_parameter(
            "controller.saturation",
            0.0,
            ParameterDescriptor(description="force saturation |U| <= value (N); 0 = off"),
        ).value
        self.grid = self.scenario.grid
        self.controller = Controller(
            self.scenario.system,
            self.grid,
            self.scenario.gains,
            saturation=float(sat) if sat and float(sat) > 0.0 else None,
        )
        self.counts = {"estimates": 0, "nonfinite_forces": 0, "bad_estimates": 0}
        self.pub = self.create_publisher(WrenchStamped, topics.FORCE.name, qos_of(topics.FORCE))
        self.pub_diag = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.name, qos_of(topics.DIAGNOSTICS)
        )
        self.queue: list[Float64MultiArray] = []
        self.create_subscription(
            Float64MultiArray, topics.ESTIMATE.name, self.on_estimate, qos_of(topics.ESTIMATE)
        )
        self.create_timer(0.01, self.flush)

    def on_estimate(self, msg: Float64MultiArray) -> None:
        """Queue the estimate; forces go out once the force topic has a subscriber."""
        self.queue.append(msg)
        self.flush()

    def flush(self) -> None:
        """Control steps for the queued estimates, in arrival order."""
        while self.queue and self.pub.get_subscription_count() > 0:
            self.control_step(self.queue.pop(0))

    def control_step(self, msg: Float64MultiArray) -> None:
        """One control step: estimate -> force."""
        try:
            est = estimate_from_vector(
                array_of(msg), n_cells=self.grid.N, n_delay=self.grid.n_delay
            )
        except EstimateLayoutError as exc:
            self.counts["bad_estimates"] += 1
            self.get_logger().error(str(exc))
            return
        force = float(self.controller.force(est))
        if not math.isfinite(force):
            self.counts["nonfinite_forces"] += 1
            self.get_logger().error(
                f"non-finite force at t = {est.t:.6f} s; sending {SAFE_FORCE} N"
            )
            force = SAFE_FORCE
        self.pub.publish(force_msg(force, est.t))
        self.counts["estimates"] += 1
        if self.counts["estimates"] % max(1, round(1.0 / self.grid.dt)) == 1:
            self.publish_diagnostics(est.t)

    def publish_diagnostics(self, t: float) -> None:
        """Counters and the controller's design figures."""
        bad = self.counts["nonfinite_forces"] + self.counts["bad_estimates"]
        values = dict(self.counts)
        diag_obj = getattr(self.controller, "diagnostics", None)
        for key in ("M_max", "omega_c", "kernel_solve_s"):
            if diag_obj is not None and hasattr(diag_obj, key):
                values[key] = getattr(diag_obj, key)
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if bad else DiagnosticStatus.OK,
            name="dcv/controller",
            message="ok" if not bad else "non-finite forces or bad estimates",
            hardware_id="sim",
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
        )
        diag = DiagnosticArray(status=[status])
        diag.header.stamp = time_msg(t)
        self.pub_diag.publish(diag)


def main(argv: list[str] | None = None) -> None:
    """``ros2 run dcv_crane controller [--ros-args --params-file FILE]``."""
    args = list(sys.argv if argv is None else argv)
    if wants_help(args):
        print("usage: controller [--ros-args --params-file FILE]\nDCV boundary controller.")
        return
    raise SystemExit(run_node(ControllerNode, args))


if __name__ == "__main__":
    main()
