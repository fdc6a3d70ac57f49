"""``controller`` node: observer state -> crane force (the paper's law).

Subscribes to ``/dcv/observer/state``; publishes ``/dcv/crane/force``
(geometry_msgs/WrenchStamped, wrench.force.x in N, stamp = the estimate's time t_k)
once per estimate, and ``/diagnostics``. Optional saturation ``controller.saturation``
(N, 0 = off) and filter cut-off ``controller.filter_omega_c`` (rad/s, 0 = automatic).

Bad input never produces a bad force: an estimate with the wrong layout is dropped
(``bad_estimates``); one for a step already answered is dropped (``stale_estimates``,
so a duplicate or out-of-order estimate never gives a second force for a step); a
non-finite force is logged, counted, and replaced by the safe value 0 N (no crane force;
the plant is then open loop for that step).

Live tuning: ``gains.L0``, ``gains.L1``, ``gains.F0``, ``gains.F1`` (all four enter the
target system and the kernels), ``controller.filter_omega_c`` and
``controller.saturation``. A change is checked with the model's assumption checks and
a coarse kernel solve (rejected with their message); an accepted set builds the new
controller in a background thread while the old one keeps controlling, and swaps it in
before the force of a step (``swap_step`` in the log and ``/diagnostics``; the filter
state is carried over). If the full-size kernel solve still fails, the parameters are set
back to the running values.

The estimate is received and the force published as CDR bytes (decoded and built by
:mod:`dcv_control.io.wire`, the same bytes as rclpy's messages); the process spins on
:func:`dcv_control.ros.ros_io.spin_node`.
"""

from __future__ import annotations

import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from dcv_control.core.controller import (
    KERNEL_RESIDUAL_LIMIT,
    Controller,
    LowPassSpec,
    check_eq_w,
)
from dcv_control.core.controller_kernels import kernel_residuals, solve_controller_kernels
from dcv_control.core.model import Gains, ModelError, design_matrices, validate_design
from dcv_control.io import topics, wire
from dcv_control.io.estimate_msg import EstimateLayoutError, estimate_from_vector
from dcv_control.ros.ros_io import (
    BackgroundBuild,
    RateMeter,
    declare_node_parameters,
    declare_scenario,
    diagnostic_array,
    qos_of,
    run_node,
    wants_help,
)

#: Published instead of a non-finite force (N).
SAFE_FORCE = 0.0
GAIN_NAMES = ("gains.L0", "gains.L1", "gains.F0", "gains.F1")
FILTER_NAMES = ("controller.filter_omega_c", "controller.saturation")
#: Live-tunable parameters of this node (all others are read-only).
TUNABLE = GAIN_NAMES + FILTER_NAMES
#: Cells of the quick kernel solve that screens a live gain change (about 0.1 s).
SCREEN_CELLS = 256
WARN_COUNTS = ("nonfinite_forces", "bad_estimates", "stale_estimates", "errors")


class ControllerNode(Node):
    """The output-feedback boundary controller as a ROS node (see module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("controller", context=context, **node_kwargs)
        self.scenario = declare_scenario(self, TUNABLE)
        self.options = declare_node_parameters(self, FILTER_NAMES, TUNABLE)
        self.grid = self.scenario.grid
        self.controller = self.make_controller(self.scenario.gains, self.options)
        self.kernel_status = "ok"
        self.kernel_solve_s = float(self.controller.diagnostics.kernel_solve_time)
        self.build: BackgroundBuild[Controller] = BackgroundBuild()
        self.swap_step: int | None = None
        self.last_k: int | None = None
        self.counts = {
            "estimates": 0,
            "nonfinite_forces": 0,
            "bad_estimates": 0,
            "stale_estimates": 0,
            "errors": 0,
            "swaps": 0,
        }
        self._reported = dict(self.counts)
        self.max_abs_force = 0.0
        self.rate = RateMeter()
        self.queue: list[bytes] = []
        # the estimate subscription before the force publisher: once the plant and the
        # observer see the force publisher, the subscription is already announced
        self.create_subscription(
            Float64MultiArray,
            topics.ESTIMATE.name,
            self.on_estimate,
            qos_of(topics.ESTIMATE),
            raw=True,
        )
        self.pub = self.create_publisher(WrenchStamped, topics.FORCE.name, qos_of(topics.FORCE))
        self.pub_diag = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.name, qos_of(topics.DIAGNOSTICS)
        )
        self.requested = self.running_values()  # the latest accepted values
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.create_timer(0.01, self.tick)

    def make_controller(self, gains: Gains, options: dict[str, Any]) -> Controller:
        """The controller for ``gains`` with the filter cut-off and saturation options."""
        wc = float(options["controller.filter_omega_c"])
        sat = float(options["controller.saturation"])
        return Controller(
            self.scenario.system,
            self.grid,
            gains,
            filter=LowPassSpec(omega_c=wc) if wc > 0.0 else None,
            saturation=sat if sat > 0.0 else None,
        )

    # -- callbacks -------------------------------------------------------------------------
    def on_estimate(self, data: bytes) -> None:
        """Queue the estimate (Float64MultiArray CDR); forces go out once the force topic has
        a subscriber."""
        self.queue.append(data)
        self.flush()

    def tick(self) -> None:
        """Timer: failed background builds, queued estimates."""
        failed = self.build.take_failure()
        if failed is not None:
            self.revert(*failed)
        self.flush()

    def flush(self) -> None:
        """Control steps for the queued estimates, in arrival order."""
        while self.queue and self.pub.get_subscription_count() > 0:
            self.control_step(self.queue.pop(0))

    def on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate a live change; start the background rebuild (see module docstring)."""
        changes = {p.name: p.value for p in params if p.name in TUNABLE}
        if not changes:
            return SetParametersResult(successful=True)
        wanted = self.requested | {k: float(v) for k, v in changes.items()}
        if wanted == self.requested:
            return SetParametersResult(successful=True)
        try:
            gains = self.screen(wanted)
        except ModelError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.requested = wanted
        options = {k: wanted[k] for k in FILTER_NAMES}
        self.build.start(lambda: self.make_controller(gains, options), wanted)
        self.kernel_status = "solving"
        self.get_logger().info(f"{changes} accepted; building the controller in the background")
        return SetParametersResult(successful=True)

    # -- live tuning -----------------------------------------------------------------------
    def running_values(self) -> dict[str, float]:
        """The tunable values the running controller was built with."""
        g = self.controller.gains.as_dict()
        out = {f"gains.{k}": float(v) for k, v in g.items()}
        wc = float(self.options["controller.filter_omega_c"])
        out["controller.filter_omega_c"] = wc
        out["controller.saturation"] = float(self.options["controller.saturation"])
        return out

    def screen(self, wanted: dict[str, float]) -> Gains:
        """Model checks of a change (raises ModelError with the model's message)."""
        gains = Gains.scalar(*(wanted[n] for n in GAIN_NAMES))
        try:
            validate_design(self.scenario.system, gains)
        except ModelError as exc:
            raise ModelError(f"gains rejected: {exc}") from exc
        kern = solve_controller_kernels(self.scenario.system, gains, SCREEN_CELLS)
        worst = max(kernel_residuals(kern).values())
        if not (math.isfinite(worst) and worst <= KERNEL_RESIDUAL_LIMIT):
            raise ModelError(
                f"gains rejected: controller kernels for F1 = {wanted['gains.F1']:.6g} are not "
                f"usable (relative residual {worst:.3g} > {KERNEL_RESIDUAL_LIMIT:g} on a "
                f"{SCREEN_CELLS}-cell solve; use a moderate F1)"
            )
        wc = wanted["controller.filter_omega_c"]
        if wc > 0.0 and wc != self.running_values()["controller.filter_omega_c"]:
            mats = design_matrices(self.scenario.system, gains)
            m_max = self.controller.diagnostics.M_max
            eqw = check_eq_w(
                m_max,
                float(mats.Ahat0[0, 0]),
                float(self.scenario.system.C0[0, 0]),
                wc,
                self.controller.zeta,
            )
            if not eqw.holds:
                raise ModelError(
                    f"controller.filter_omega_c = {wc} rad/s violates eq:w (margin "
                    f"{eqw.margin:.3g} < 1 at {eqw.omega_worst:.3g} rad/s, M_max = {m_max:.4g})"
                )
        return gains

    def maybe_swap(self, k: int) -> None:
        """Before the force of step k: swap in a finished controller (filter state kept)."""
        built = self.build.take()
        if built is None:
            return
        new = built.design
        new._xf[:] = self.controller._xf  # carry the low-pass state over (output continuity)
        self.controller = new
        self.options = {n: built.label[n] for n in FILTER_NAMES}
        self.swap_step = k
        self.counts["swaps"] += 1
        self.kernel_status = "ok"
        self.kernel_solve_s = built.solve_s
        self.get_logger().info(
            f"controller {built.label} swapped in at step {k} (t = {k * self.grid.dt:.6f} s; "
            f"built in {built.solve_s:.3f} s)"
        )
        self.publish_diagnostics(k * self.grid.dt)

    def revert(self, label: dict[str, float], message: str) -> None:
        """A background build failed: keep the running controller, set the parameters back."""
        self.kernel_status = f"failed: {message}"
        self.counts["errors"] += 1
        self.get_logger().error(f"{label} rejected by the kernel solver: {message}")
        self.requested = self.running_values()
        self.set_parameters([Parameter(n, value=v) for n, v in self.running_values().items()])

    # -- stepping --------------------------------------------------------------------------
    def control_step(self, data: bytes) -> None:
        """One control step: estimate (Float64MultiArray CDR) -> force."""
        try:
            _label, values = wire.decode_float64_array(data)
            est = estimate_from_vector(values, n_cells=self.grid.N, n_delay=self.grid.n_delay)
        except (EstimateLayoutError, wire.WireError) as exc:
            self.counts["bad_estimates"] += 1
            self.get_logger().error(str(exc))
            return
        if not math.isfinite(est.t):
            self.counts["bad_estimates"] += 1
            return
        k = round(est.t / self.grid.dt)
        if self.last_k is not None and k <= self.last_k:
            self.counts["stale_estimates"] += 1
            return
        self.last_k = k
        self.maybe_swap(k)
        self.pub.publish(wire.wrench(wire.seconds_to_ns(est.t), self.safe_force(est)))
        self.counts["estimates"] += 1
        self.rate.tick()
        if self.counts["estimates"] % max(1, round(1.0 / self.grid.dt)) == 1:
            self.publish_diagnostics(est.t)

    def safe_force(self, est: Any) -> float:
        """The law's force, or SAFE_FORCE (counted, logged) if it is not finite."""
        try:
            force = float(self.controller.force(est))
        except ModelError as exc:  # not reachable with a checked layout; never crash
            self.counts["errors"] += 1
            self.get_logger().error(str(exc))
            force = math.nan
        if not math.isfinite(force) or self.controller.diagnostics.nonfinite_count:
            self.controller.diagnostics.nonfinite_count = 0
            self.counts["nonfinite_forces"] += 1
            self.get_logger().error(
                f"non-finite force at t = {est.t:.6f} s; sending {SAFE_FORCE} N"
            )
            force = SAFE_FORCE
        self.max_abs_force = max(self.max_abs_force, abs(force))
        return force

    def publish_diagnostics(self, t: float) -> None:
        """Counters, rates and the controller's design figures."""
        grew = [n for n in WARN_COUNTS if self.counts[n] > self._reported[n]]
        failed = self.kernel_status.startswith("failed")
        level = DiagnosticStatus.WARN if (grew or failed) else DiagnosticStatus.OK
        message = "ok" if not grew else f"new since last report: {', '.join(grew)}"
        d = self.controller.diagnostics
        values: dict[str, Any] = dict(self.counts)
        values.update(self.running_values())
        values.update(
            estimates_per_wall_s=f"{self.rate.rate():.1f}",
            max_abs_force=f"{self.max_abs_force:.6g}",
            M_max=d.M_max,
            omega_c=d.omega_c,
            eq_w_holds=d.eq_w.holds,
            kernel_status=self.kernel_status,
            kernel_solve_s=f"{self.kernel_solve_s:.3f}",
            swap_step=self.swap_step if self.swap_step is not None else "",
        )
        self._reported = dict(self.counts)
        self.pub_diag.publish(diagnostic_array("dcv/controller", level, message, values, t))


def main(argv: list[str] | None = None) -> None:
    """``ros2 run dcv_crane controller [--ros-args --params-file FILE]``."""
    args = list(sys.argv if argv is None else argv)
    if wants_help(args):
        print("usage: controller [--ros-args --params-file FILE]\nDCV boundary controller.")
        return
    raise SystemExit(run_node(ControllerNode, args))


if __name__ == "__main__":
    main()
