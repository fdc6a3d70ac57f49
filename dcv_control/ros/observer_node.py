"""``observer`` node: delayed accelerometer + applied crane force -> state estimate.

Subscribes to ``/dcv/payload/accel`` (sensor_msgs/Imu), ``/dcv/crane/force``
(geometry_msgs/WrenchStamped) and ``/clock``; publishes ``/dcv/observer/state`` (layout in
msg_docs/topics.md) once per step, stamped with the estimate time t_k, and
``/diagnostics``.

Sequencing (the same as the offline loop): the sample stamped t_k - tau is consumed at
t_k (``update``), then the force stamped t_k advances the observer to t_{k+1}
(``advance``). Messages are matched by step index k = round(t / dt), so the order in
which DDS delivers the two topics does not matter. The node starts at the step of the
first sample it sees (step 0 in a normal run; a restarted node starts mid-run with a fresh
estimate and a measured velocity starting from 0 m/s), and stops after the last step of
``sim.duration``.

Bad input never reaches the numerics:

- a sample that is non-finite, above ``observer.accel_limit`` or in a frame other than
  ``payload`` is *rejected* (counted): the observer predicts without innovation;
- a sample for a step already consumed (*stale*), a second one for the same step
  (*duplicate*, the first wins) or one stamped more than ``FUTURE_STEPS`` ahead of
  ``/clock`` (*future*) is dropped and counted;
- a sample that does not arrive is *missing*: once a later sample or the step's force
  shows it, or ``observer.sample_timeout`` wall seconds after the plant's ``/clock``
  reached the step, the observer predicts without it;
- a force that does not arrive while the plant has moved on for ``observer.sample_timeout``
  is replaced by the last one (the plant's own fallback), counted as ``force_holds``.

Live tuning: ``gains.L0``, ``gains.L1`` are checked with the model's assumption checks
(rejected with the model's message); an accepted set solves the kernels in a background
thread while the old gains keep running and is swapped in before the update of a step
(``swap_step`` in the log and in ``/diagnostics``), carrying the estimate over
(:meth:`Observer.with_gains`).

Topics are received and published as CDR bytes (decoded and built by
:mod:`dcv_control.io.wire`, the same bytes as rclpy's messages); the process spins on
:func:`dcv_control.ros.ros_io.spin_node`.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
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

from dcv_control.core.model import Gains, ModelError, validate_design
from dcv_control.core.observer import Observer, ObserverError
from dcv_control.core.observer_kernels import solve_observer_kernels
from dcv_control.io import topics, wire
from dcv_control.io.estimate_msg import estimate_vector, physical_vector
from dcv_control.io.wire import ImuSample
from dcv_control.ros.ros_io import (
    BackgroundBuild,
    RateMeter,
    declare_node_parameters,
    declare_scenario,
    diagnostic_array,
    qos_of,
    run_node,
    stamp_seconds,
    wants_help,
)

#: Live-tunable parameters of this node (all others are read-only).
TUNABLE = ("gains.L0", "gains.L1", "observer.accel_limit", "observer.sample_timeout")
#: A sample stamped more than this many steps ahead of /clock is dropped as *future*.
FUTURE_STEPS = 50
#: Counters that make the diagnostics WARN when they grew since the last report.
WARN_COUNTS = ("rejected", "stale", "duplicate", "future", "missing", "force_holds", "errors")


class ObserverNode(Node):
    """The delay-compensated observer as a ROS node (see module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("observer", context=context, **node_kwargs)
        self.scenario = declare_scenario(self, TUNABLE)
        self.options = declare_node_parameters(
            self,
            (
                "observer.payload_velocity_at_start",
                "observer.accel_limit",
                "observer.sample_timeout",
            ),
            TUNABLE,
        )
        self.grid = self.scenario.grid
        self.n_steps = round(self.scenario.sim.duration / self.grid.dt)  # forces 0..n-1
        self.gains = self.scenario.gains
        self.requested = self.gains  # the latest accepted gains (built in the background)
        t0 = time.perf_counter()
        self.observer = self._new_observer(
            self.gains, self.options["observer.payload_velocity_at_start"]
        )
        self.kernel_solve_s = time.perf_counter() - t0
        self.kernel_status = "ok"
        self.started = False
        self._consumers_ready = False
        self.k0 = 0
        self.k = 0
        self.updated = False
        self.clock_k = -1
        self._clock_wall = 0.0
        self.last_force = 0.0
        self._waiting_since = time.monotonic()
        self.samples: dict[int, float | None] = {}
        self.forces: dict[int, float] = {}
        self.counts = {
            "samples": 0,
            "rejected": 0,
            "rejected_frame": 0,
            "stale": 0,
            "duplicate": 0,
            "future": 0,
            "missing": 0,
            "force_holds": 0,
            "nonfinite_forces": 0,
            "errors": 0,
            "published": 0,
            "swaps": 0,
        }
        self._reported = dict(self.counts)
        self._level = DiagnosticStatus.OK
        self.swap_step: int | None = None
        self.rate = RateMeter()
        self.build: BackgroundBuild[Observer] = BackgroundBuild()
        self.pub = self.create_publisher(
            Float64MultiArray, topics.ESTIMATE.name, qos_of(topics.ESTIMATE)
        )
        self.pub_physical = self.create_publisher(
            Float64MultiArray, topics.ESTIMATE_PHYSICAL.name, qos_of(topics.ESTIMATE_PHYSICAL)
        )
        self.pub_diag = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.name, qos_of(topics.DIAGNOSTICS)
        )
        self.create_subscription(
            Imu, topics.ACCEL.name, self.on_accel, qos_of(topics.ACCEL), raw=True
        )
        self.create_subscription(
            WrenchStamped, topics.FORCE.name, self.on_force, qos_of(topics.FORCE), raw=True
        )
        self.create_subscription(
            Clock, topics.CLOCK.name, self.on_clock, qos_of(topics.CLOCK), raw=True
        )
        self.add_on_set_parameters_callback(self.on_set_parameters)
        timeout = float(self.options["observer.sample_timeout"])
        self.create_timer(min(0.01, max(0.001, timeout / 4.0)) if timeout > 0 else 0.01, self.tick)

    def _new_observer(self, gains: Gains, payload_velocity: float) -> Observer:
        kernels = solve_observer_kernels(self.scenario.system, gains.L0, self.grid.N)
        return Observer(
            self.scenario.system,
            self.grid,
            gains,
            payload_velocity_at_start=payload_velocity,
            kernels=kernels,
        )

    def step_of(self, t: float) -> int:
        """Step index of a time on the grid."""
        return round(t / self.grid.dt)

    # -- callbacks -------------------------------------------------------------------------
    def on_clock(self, data: bytes) -> None:
        """The plant's current step (bounds *future* samples, starts the missing-sample wait)."""
        k = self.step_of(stamp_seconds(wire.decode_clock(data)))
        if k > self.clock_k:
            self.clock_k = k
            self._clock_wall = time.monotonic()

    def on_accel(self, data: bytes) -> None:
        """Classify the sample (Imu CDR), queue it under the step at which it arrives
        (stamp + tau)."""
        msg = wire.decode_imu(data)
        k = self.step_of(stamp_seconds(msg.stamp_ns) + self.grid.tau)
        drop = self.drop_reason(k)
        if drop is not None:
            self.counts[drop] += 1
            self.warn_now()
            return
        if not self.started:
            self.start_at(k)
        self.counts["samples"] += 1
        self.rate.tick()
        self.samples[k] = self.checked_sample(msg)
        if self.samples[k] is None:
            self.warn_now()
        self.process()

    def on_force(self, data: bytes) -> None:
        """Queue the applied force (WrenchStamped CDR) under its step (non-finite forces are
        counted, dropped)."""
        stamp_ns, force = wire.decode_wrench(data)
        k = self.step_of(stamp_seconds(stamp_ns))
        if not math.isfinite(force):
            self.counts["nonfinite_forces"] += 1
        elif k >= self.k:
            self.forces[k] = force
        self.process()

    def tick(self) -> None:
        """Timer: gain swaps, failed builds, the missing-sample timeout."""
        failed = self.build.take_failure()
        if failed is not None:
            self.revert_gains(*failed)
        self.process()

    def on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate a live change; gains start a background rebuild (see module docstring)."""
        changes = {p.name: p.value for p in params}
        names = [n for n in ("gains.L0", "gains.L1") if n in changes]
        result = (
            self.accept_gains(changes, names) if names else SetParametersResult(successful=True)
        )
        if result.successful:  # the whole set or nothing
            for name in ("observer.accel_limit", "observer.sample_timeout"):
                if name in changes:
                    self.options[name] = float(changes[name])
        return result

    def accept_gains(self, changes: dict[str, Any], names: list[str]) -> SetParametersResult:
        """Model checks of new L0/L1; start the background build if they pass."""
        g = self.requested.as_dict() | {n.split(".")[1]: float(changes[n]) for n in names}
        gains = Gains.scalar(**g)
        if gains.as_dict() == self.requested.as_dict():
            return SetParametersResult(successful=True)
        try:
            validate_design(self.scenario.system, gains)
        except ModelError as exc:
            return SetParametersResult(successful=False, reason=f"gains rejected: {exc}")
        self.requested = gains
        label = {"L0": g["L0"], "L1": g["L1"]}
        self.build.start(lambda: self._rebuilt(gains), label)
        self.kernel_status = "solving"
        self.get_logger().info(f"gains {label} accepted; solving kernels in the background")
        return SetParametersResult(successful=True)

    def _rebuilt(self, gains: Gains) -> Observer:
        """Background: kernels and profiles for ``gains`` (the state is taken at the swap)."""
        return self._new_observer(gains, self.observer.payload_velocity_at_start)

    # -- input checks ----------------------------------------------------------------------
    def drop_reason(self, k: int) -> str | None:
        """'stale', 'duplicate' or 'future' for a sample that must be dropped, else None."""
        if self.started and k < self.k:
            return "stale"
        if k in self.samples or (self.started and k == self.k and self.updated):
            return "duplicate"
        if self.clock_k >= 0 and k > self.clock_k + FUTURE_STEPS:
            return "future"
        return None

    def checked_sample(self, msg: ImuSample) -> float | None:
        """The acceleration, or None (rejected) if non-finite, absurd or in a wrong frame."""
        a = msg.accel_x
        if msg.frame_id != wire.PAYLOAD_FRAME:
            self.counts["rejected_frame"] += 1
        elif math.isfinite(a) and abs(a) <= self.options["observer.accel_limit"]:
            return a
        self.counts["rejected"] += 1
        return None

    def start_at(self, k: int) -> None:
        """Begin at step k (the first sample seen); after step 0 with a fresh estimate."""
        self.started = True
        self.k0 = self.k = k
        if k != 0:
            self.observer = self._new_observer(self.gains, 0.0)
            self.get_logger().warning(
                f"started mid-run at step {k}: fresh estimate, measured velocity from 0 m/s"
            )
        self._waiting_since = time.monotonic()

    # -- stepping --------------------------------------------------------------------------
    def process(self) -> None:
        """Consume samples and forces in step order (once the estimate has a subscriber)."""
        if not self.started or not self.consumers_ready():
            return
        while self.k < self.n_steps:
            if not self.updated:
                self.maybe_swap()
                if self.k in self.samples:
                    self.update(self.samples.pop(self.k))
                elif self.sample_missing():
                    self.counts["missing"] += 1
                    self.update(None)
                else:
                    return
            if self.k in self.forces:
                force = self.forces.pop(self.k)
            elif self.plant_moved_on():
                self.counts["force_holds"] += 1
                force = self.last_force
            else:
                return
            self.advance(force)

    def consumers_ready(self) -> bool:
        """A force publisher (the controller) is up and every discovered subscriber of the
        estimate is matched, so that the first estimates are not lost (checked until true)."""
        if not self._consumers_ready:
            matched = self.pub.get_subscription_count()
            self._consumers_ready = (
                matched >= 1
                and self.count_publishers(topics.FORCE.name) >= 1
                and matched >= self.count_subscribers(topics.ESTIMATE.name)
            )
        return self._consumers_ready

    def sample_missing(self) -> bool:
        """The sample of step k will not come: a later one or the force did, or timeout."""
        if self.k in self.forces or any(j > self.k for j in self.samples):
            return True
        return self.clock_k >= self.k and self._waited()

    def plant_moved_on(self) -> bool:
        """The plant is past step k (a later sample or clock) and the force is overdue."""
        later = self.clock_k > self.k or any(j > self.k for j in self.samples)
        return later and self._waited()

    def _waited(self) -> bool:
        """``observer.sample_timeout`` has passed since step k began and the clock reached it."""
        timeout = float(self.options["observer.sample_timeout"])
        since = max(self._waiting_since, self._clock_wall)
        return timeout > 0.0 and time.monotonic() - since > timeout

    def update(self, accel: float | None) -> None:
        """Observer update at t_k and publication of the estimate."""
        try:
            est = self.observer.update(accel)
        except ObserverError as exc:  # not reachable with checked input; never crash
            self.counts["errors"] += 1
            self.get_logger().error(f"observer update at step {self.k}: {exc}")
            est = self.observer.update(None)
        self.updated = True
        if self.k0:
            est = replace(est, t=self.k * self.grid.dt)
        self.publish(est)

    def advance(self, force: float) -> None:
        """Observer advance with the force of step k; on to step k+1."""
        self.observer.advance(force)
        self.last_force = force
        self.k += 1
        self.updated = False
        self._waiting_since = time.monotonic()
        for d in (self.samples, self.forces):
            for j in [j for j in d if j < self.k]:
                del d[j]

    def maybe_swap(self) -> None:
        """Between two steps: swap in a finished gain design, carrying the estimate over."""
        built = self.build.take()
        if built is None:
            return
        new = built.design
        new.continue_from(self.observer)
        self.observer = new
        self.gains = new.gains
        self.swap_step = self.k
        self.counts["swaps"] += 1
        self.kernel_solve_s = built.solve_s
        self.kernel_status = "ok"
        self.get_logger().info(
            f"gains {built.label} swapped in at step {self.k} "
            f"(t = {self.k * self.grid.dt:.6f} s; kernels solved in {built.solve_s:.3f} s)"
        )
        self.publish_diagnostics(self.k * self.grid.dt)

    def revert_gains(self, label: dict[str, float], message: str) -> None:
        """A background solve failed: keep the running gains and set the parameters back."""
        self.kernel_status = f"failed: {message}"
        self.counts["errors"] += 1
        self.get_logger().error(
            f"gains {label} rejected by the kernel solver ({message}); keeping "
            f"L0 = {self.gains.as_dict()['L0']}, L1 = {self.gains.as_dict()['L1']}"
        )
        g = self.gains.as_dict()
        self.requested = self.gains
        self.set_parameters([Parameter(f"gains.{n}", value=g[n]) for n in ("L0", "L1")])

    # -- output ----------------------------------------------------------------------------
    def warn_now(self) -> None:
        """Publish the diagnostics at once when a fault follows an OK report."""
        if self.started and self._level == DiagnosticStatus.OK:
            self.publish_diagnostics(self.k * self.grid.dt)

    def publish(self, est: Any) -> None:
        """Publish the estimate (and diagnostics once per simulated second)."""
        self.pub.publish(
            wire.float64_array(
                estimate_vector(est), wire.estimate_label(self.grid.N, self.grid.n_delay)
            )
        )
        self.counts["published"] += 1
        if self.k % self.scenario.sim.truth_decimation == 0:
            vec = physical_vector(est, self.scenario.constants.wave_speed)
            self.pub_physical.publish(wire.float64_array(vec, "estimate_physical"))
        if self.k % max(1, round(1.0 / self.grid.dt)) == 0 or self.counts["published"] == 1:
            self.publish_diagnostics(float(est.t))

    def publish_diagnostics(self, t: float) -> None:
        """Level (WARN if a fault counter grew since the last report), counts, rates, kernels."""
        grew = [n for n in WARN_COUNTS if self.counts[n] > self._reported[n]]
        grew += ["rejected_frame"] * (
            self.counts["rejected_frame"] > self._reported["rejected_frame"]
        )
        failed = self.kernel_status.startswith("failed")
        level = DiagnosticStatus.WARN if (grew or failed) else DiagnosticStatus.OK
        message = f"step {self.k}" + (f"; new since last report: {', '.join(grew)}" if grew else "")
        values: dict[str, Any] = dict(self.counts)
        g = self.gains.as_dict()
        values.update(
            step=self.k,
            start_step=self.k0,
            samples_per_wall_s=f"{self.rate.rate():.1f}",
            kernel_status=self.kernel_status,
            kernel_solve_s=f"{self.kernel_solve_s:.3f}",
            L0=g["L0"],
            L1=g["L1"],
            swap_step=self.swap_step if self.swap_step is not None else "",
        )
        self._reported = dict(self.counts)
        self._level = level
        self.pub_diag.publish(diagnostic_array("dcv/observer", level, message, values, t))


def main(argv: list[str] | None = None) -> None:
    """``ros2 run dcv_crane observer [--ros-args --params-file FILE]``."""
    args = list(sys.argv if argv is None else argv)
    if wants_help(args):
        print("usage: observer [--ros-args --params-file FILE]\nDCV delay-compensated observer.")
        return
    raise SystemExit(run_node(ObserverNode, args))


if __name__ == "__main__":
    main()
