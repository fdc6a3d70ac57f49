"""``controller`` node: observer state -> crane force (the law of ``controller.law``).

A managed (lifecycle) node (``rclpy.lifecycle``; ``lifecycle_msgs`` services
``controller/change_state``, ``controller/get_state``):

- *unconfigured*: parameters declared and checked (an unknown ``controller.law`` exits
  2), no law, no force publisher;
- ``configure``: the expensive design (kernels, weights, gains of the law, from the
  parameters as they are then), the estimate subscription and the force publisher; a
  failed design returns FAILURE and the node stays unconfigured (the reason is logged);
- *inactive*: estimates are counted (``inactive_estimates``) and dropped, no force;
- ``activate``: one force per estimate, as below;
- ``deactivate``: sends the safe force ``SAFE_FORCE`` = 0 N for the period after its
  last force (stamp ``t_0 + (k_last + m) dt``; ``t_0`` = ``sim.start_time`` if it sent
  none), then no more. The
  plant holds that 0 N (lockstep: after ``sim.force_timeout`` it counts timeouts and
  keeps holding);
- ``cleanup``: drops the law and the endpoints (back to unconfigured); ``shutdown``.

``controller.autostart`` (default true) configures and activates at start-up, so
``ros2 run``, ``dcv-run`` and the launch file need no lifecycle manager; with false the
node waits for the transitions. A failed design at autostart exits 2 with its message.

Subscribes to ``/dcv/observer/state`` (one estimate per control period); publishes
``/dcv/crane/force`` (geometry_msgs/WrenchStamped, wrench.force.x in N, stamp = the
estimate's time t_k, the first step of the period) once per estimate, and
``/diagnostics``. Only the newest unanswered estimate is kept (a newer one replaces it:
``superseded_estimates``), so nothing queues behind a slow step. The law is chosen at
start-up by the read-only parameter ``controller.law`` (``paper``, the default, or any
registered law; an unknown
name is refused at start-up naming the known ones). Optional saturation
``controller.saturation`` (N, 0 = off); the paper law's filter cut-off
``controller.filter_omega_c`` (rad/s, 0 = automatic).

Bad input never produces a bad force: an estimate with the wrong layout is dropped
(``bad_estimates``); one for a step already answered is dropped (``stale_estimates``,
so a duplicate or out-of-order estimate never gives a second force for a step); a
non-finite force is logged, counted, and replaced by the safe value 0 N (no crane force;
the plant is then open loop for that step).

Live tuning (:class:`~dcv_control.ros.ros_io.LiveTuning`): the law's tunable parameters
(paper law: ``gains.L0``, ``gains.L1``, ``gains.F0``, ``gains.F1``, all four enter the
target system and the kernels, and ``controller.filter_omega_c``) and
``controller.saturation``. A change is checked with the law's screen (paper law: the
model's assumption checks and a coarse kernel solve; rejected with their message); an
accepted set builds the new law in a background thread while the old one keeps
controlling, and swaps it in before the force of a step (``swap_step`` in the log and
``/diagnostics``; the law's state, e.g. the filter, is carried over). If the full-size
build still fails, the parameters are set back to the running values.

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
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter

from dcv_control.core.estimate import ObserverEstimateLike
from dcv_control.core.laws import ControlLaw, LawContext, law_class, make_law
from dcv_control.core.model import Gains
from dcv_control.core.parameters import ParameterValue
from dcv_control.core.run_clock import RunClock
from dcv_control.core.schema import scope_names
from dcv_control.io import topics, wire
from dcv_control.io.estimate_msg import EstimateLayoutError, estimate_from_message
from dcv_control.ros.interfaces import ObserverEstimate
from dcv_control.ros.ros_io import (
    LiveTuning,
    RateMeter,
    declare_node_parameters,
    declare_run_id,
    declare_scenario,
    diagnostics_msg,
    qos_of,
    run_node,
    selected_file,
    steady_timer,
    tunable_on,
    wants_help,
)

#: Published instead of a non-finite force, and once on deactivate (N).
SAFE_FORCE = 0.0
COUNT_NAMES = (
    "estimates",
    "nonfinite_forces",
    "bad_estimates",
    "stale_estimates",
    "superseded_estimates",
    "inactive_estimates",
    "safe_forces",
    "errors",
    "strangers",
)
GAIN_NAMES = ("gains.L0", "gains.L1", "gains.F0", "gains.F1")
WARN_COUNTS = topics.FAULT_COUNTERS["dcv/controller"]


class ControllerNode(LifecycleNode):
    """The crane force law (``controller.law``) as a managed ROS node (module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("controller", context=context, **node_kwargs)
        self.scenario = declare_scenario(self, tunable_on("controller"))
        self.values = declare_node_parameters(
            self, scope_names("controller"), tunable_on("controller")
        )
        self.run_id = declare_run_id(self)
        self.frame = wire.tagged_frame(wire.CRANE_FRAME, self.run_id)
        self.grid = self.scenario.grid
        #: stamp <-> step (t_k = sim.start_time + k dt)
        self.clock = RunClock(self.scenario.sim.start_time, self.grid.dt)
        self.law_name = str(self.values["controller.law"])
        #: Parameters of this law a running node accepts changes of.
        self.tunable = (*law_class(self.law_name).tunable_names(), "controller.saturation")
        self._law: ControlLaw | None = None
        self._tuning: LiveTuning[ControlLaw] | None = None
        self._pub: Any = None  # the force's LifecyclePublisher, from configure to cleanup
        self._sub: Any = None
        self.active = False
        self.state_label = "unconfigured"
        self.configure_error: ValueError | None = None
        self.last_k: int | None = None
        self.counts = dict.fromkeys(COUNT_NAMES, 0)
        self._reported = dict(self.counts)
        self.max_abs_force = 0.0
        self.rate = RateMeter()
        #: The newest estimate not answered yet (one slot: a newer one replaces it, counted
        #: ``superseded_estimates``; nothing queues).
        self.pending: bytes | None = None
        self._consumers_ready = False
        self.pub_diag = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.ros_name, qos_of(topics.DIAGNOSTICS)
        )
        self.add_on_set_parameters_callback(self.on_set_parameters)
        steady_timer(self, 0.01, self.tick)
        if bool(self.values["controller.autostart"]):
            self.start_up()

    # -- lifecycle -------------------------------------------------------------------------
    @property
    def law(self) -> ControlLaw:
        """The running law (configured nodes only)."""
        if self._law is None:
            raise RuntimeError("the controller is not configured: no law")
        return self._law

    @property
    def tuning(self) -> LiveTuning[ControlLaw]:
        """Live tuning of the running law (configured nodes only)."""
        if self._tuning is None:
            raise RuntimeError("the controller is not configured: no live tuning")
        return self._tuning

    @property
    def pub(self) -> Any:
        """The force publisher (configured nodes only)."""
        if self._pub is None:
            raise RuntimeError("the controller is not configured: no force publisher")
        return self._pub

    def start_up(self) -> None:
        """``controller.autostart``: configure, then activate; a failed design raises."""
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise self.configure_error or ValueError("controller: configure failed")
        self.trigger_activate()

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """The design (from the parameters as they are now) and the endpoints."""
        wanted: dict[str, ParameterValue] = {
            n: float(self.get_parameter(n).value) for n in self.tunable
        }
        try:
            law = self.make_law(wanted)
        except ValueError as exc:  # LawError, ModelError, KernelError
            self.configure_error = exc
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self.values |= {n: v for n, v in wanted.items() if n in self.values}
        self._law, self._tuning = law, LiveTuning(self, wanted)
        self.tuning.solve_s = float(law.diagnostics().get("kernel_solve_s", 0.0))
        self.last_k, self.pending, self._consumers_ready = None, None, False
        # the estimate subscription before the force publisher: once the plant and the
        # observer see the force publisher, the subscription is already announced
        self._sub = self.create_subscription(
            ObserverEstimate,
            topics.ESTIMATE.ros_name,
            self.on_estimate,
            qos_of(topics.ESTIMATE),
            raw=True,
        )
        self._pub = self.create_lifecycle_publisher(
            WrenchStamped, topics.FORCE.ros_name, qos_of(topics.FORCE)
        )
        self.state_label = "inactive"
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Forces from now on."""
        self.active, self.state_label = True, "active"
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """The safe force for the period after the last one, then no more forces."""
        m = self.scenario.period_steps
        t = self.clock.time(0 if self.last_k is None else self.last_k + m)
        self.pub.publish(wire.wrench(wire.seconds_to_ns(t), SAFE_FORCE, frame_id=self.frame))
        self.counts["safe_forces"] += 1
        self.get_logger().info(f"deactivated: sent the safe force {SAFE_FORCE} N for t = {t:g} s")
        self.active, self.state_label, self.pending = False, "inactive", None
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drop the law and the endpoints (back to unconfigured)."""
        self._release()
        self.state_label = "unconfigured"
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Drop everything (finalized)."""
        self._release()
        self.active, self.state_label = False, "finalized"
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        if self._pub is not None:
            self.destroy_lifecycle_publisher(self._pub)
        if self._sub is not None:
            self.destroy_subscription(self._sub)
        self._pub = self._sub = self._law = self._tuning = None

    def running_values(
        self, gains: Gains, values: dict[str, ParameterValue]
    ) -> dict[str, ParameterValue]:
        """The tunable values of a design: the paper's gains and the law's parameters."""
        out: dict[str, ParameterValue] = dict(
            zip(GAIN_NAMES, gains.as_dict().values(), strict=True)
        )
        out |= {n: values[n] for n in self.tunable if n in values}
        return {n: out[n] for n in self.tunable}

    def law_context(self, wanted: dict[str, ParameterValue]) -> LawContext:
        """The law's design inputs for the tunable values ``wanted``."""
        gains = self.scenario.gains
        if all(n in wanted for n in GAIN_NAMES):
            gains = Gains.scalar(*(float(wanted[n]) for n in GAIN_NAMES))
        values = dict(self.values) | {n: v for n, v in wanted.items() if n in self.values}
        return LawContext(
            self.scenario.system,
            self.grid,
            gains,
            values,
            period_steps=self.scenario.period_steps,
            crane=self.scenario.crane,
        )

    def make_law(self, wanted: dict[str, ParameterValue]) -> ControlLaw:
        """The law of this node designed for ``wanted`` (the expensive part)."""
        return make_law(self.law_name, self.law_context(wanted))

    def screen(self, wanted: dict[str, ParameterValue]) -> None:
        """Cheap checks of a live change (raise with the model's or the law's message)."""
        law_class(self.law_name).screen(self.law_context(wanted))
        self.law.screen_live(wanted)

    # -- callbacks -------------------------------------------------------------------------
    def on_estimate(self, data: bytes) -> None:
        """Keep the newest estimate (ObserverEstimate CDR); forces go out once the force
        topic has a subscriber (active nodes; an inactive one counts and drops it)."""
        if not self.active:
            self.counts["inactive_estimates"] += 1
            return
        if self.pending is not None:
            self.counts["superseded_estimates"] += 1
        self.pending = data
        self.flush()

    def tick(self) -> None:
        """Timer: failed background builds, queued estimates."""
        if self._tuning is not None and self._tuning.check_failure():
            self.counts["errors"] += 1
        self.flush()

    def flush(self) -> None:
        """The control step for the newest estimate, once the force has its subscribers."""
        if self.pending is not None and self.consumers_ready():
            data, self.pending = self.pending, None
            self.control_step(data)

    def consumers_ready(self) -> bool:
        """The force has a subscriber and every discovered subscriber of it is matched, so
        that no force of a short run is lost to a late match (checked until true)."""
        if not self._consumers_ready:
            matched = self.pub.get_subscription_count()
            self._consumers_ready = (
                matched >= 1 + self.scenario.sim.recorders  # the plant and the recorders
                and matched >= self.count_subscribers(self.pub.topic_name)  # resolved name
            )
        return self._consumers_ready

    def on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate a live change; start the background rebuild (see module docstring).
        Unconfigured: accepted as the descriptors allow; ``configure`` designs with it."""
        changes = {p.name: p.value for p in params if p.name in self.tunable}
        changes = {n: float(v) for n, v in changes.items()}
        if self._tuning is None:
            return SetParametersResult(successful=True)
        return self._tuning.request(changes, self.screen, self.make_law)

    def maybe_swap(self, k: int) -> None:
        """Before the force of step k: swap in a finished law (its state carried over)."""
        new = self.tuning.take(k, self.grid.dt)
        if new is None:
            return
        new.carry_state_from(self.law)
        self._law = new
        self.values |= {n: v for n, v in self.tuning.running.items() if n in self.values}
        self.publish_diagnostics(self.clock.time(k))

    # -- stepping --------------------------------------------------------------------------
    def control_step(self, data: bytes) -> None:
        """One control step: estimate (ObserverEstimate CDR) -> force."""
        try:
            est = estimate_from_message(data, n_cells=self.grid.N, n_delay=self.grid.n_delay)
        except EstimateLayoutError as exc:
            self.counts["bad_estimates"] += 1
            self.get_logger().error(str(exc))
            return
        if self.run_id and est.run_id != self.run_id:
            self.counts["strangers"] += 1  # another run's observer on this domain
            return
        if not math.isfinite(est.t):
            self.counts["bad_estimates"] += 1
            return
        k = self.clock.step(est.t)
        if self.last_k is not None and k <= self.last_k:
            self.counts["stale_estimates"] += 1
            return
        self.last_k = k
        self.maybe_swap(k)
        force = self.safe_force(est)
        self.pub.publish(wire.wrench(wire.seconds_to_ns(est.t), force, frame_id=self.frame))
        self.counts["estimates"] += 1
        self.rate.tick()
        if self.counts["estimates"] % max(1, round(1.0 / self.grid.dt)) == 1:
            self.publish_diagnostics(est.t)

    def safe_force(self, est: ObserverEstimateLike) -> float:
        """The law's force, or SAFE_FORCE (counted, logged) if it is not finite."""
        before = int(self.law.diagnostics()["nonfinite_forces"])
        try:
            force = float(self.law.force(est))
        except ValueError as exc:  # not reachable with a checked layout; never crash
            self.counts["errors"] += 1
            self.get_logger().error(str(exc))
            force = math.nan
        if not math.isfinite(force) or int(self.law.diagnostics()["nonfinite_forces"]) > before:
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
        failed = self.tuning.status.startswith("failed")
        level = DiagnosticStatus.WARN if (grew or failed) else DiagnosticStatus.OK
        message = self.state_label + (
            "" if not grew else f"; new since last report: {', '.join(grew)}"
        )
        values: dict[str, Any] = dict(self.counts)
        if self._law is not None and self._tuning is not None:
            values.update(self._tuning.running)
            law = {k: v for k, v in self._law.diagnostics().items() if k != "kernel_solve_s"}
            values.update(law)
            values.update(self._tuning.values())
        values.update(
            estimates_per_wall_s=f"{self.rate.rate():.1f}",
            max_abs_force=f"{self.max_abs_force:.6g}",
        )
        self._reported = dict(self.counts)
        self.pub_diag.publish(diagnostics_msg("dcv/controller", level, message, values, t))


def main(argv: list[str] | None = None) -> None:
    """``ros2 run dcv_crane controller [--ros-args --params-file FILE]``."""
    args = list(sys.argv if argv is None else argv)
    if wants_help(args):
        print("usage: controller [--ros-args --params-file FILE]\nDCV boundary controller.")
        return
    if selected_file(args, "controller"):
        # imported only for a general system (its imports pull in scipy.signal)
        from dcv_control.ros.general_nodes import GeneralControllerNode

        raise SystemExit(run_node(GeneralControllerNode, args))
    raise SystemExit(run_node(ControllerNode, args))


if __name__ == "__main__":
    main()
