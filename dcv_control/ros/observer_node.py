"""``observer`` node: delayed accelerometer + applied crane force -> state estimate.

Subscribes to ``/dcv/payload/accel`` (sensor_msgs/Imu), ``/dcv/crane/force``
(geometry_msgs/WrenchStamped) and ``/clock``; publishes ``/dcv/observer/state`` (layout in
msg_docs/topics.md) once per step, stamped with the estimate time t_k, and
``/diagnostics``.

Sequencing (:class:`~dcv_control.core.sequencer.ObserverSequencer`, ROS-free and unit
tested; the same order as the offline loop): the sample stamped t_k - tau is consumed at
t_k (``update``), then the force stamped t_k advances the observer to t_{k+1}
(``advance``). Messages are matched by step index k = round((t - t_0) / dt) (t_0 =
``sim.start_time``, :class:`~dcv_control.core.run_clock.RunClock`), so the order in
which DDS delivers the two topics does not matter. The node starts at the step of the
first sample it sees (step 0 in a normal run; a restarted node starts mid-run with a fresh
estimate and a measured velocity starting from 0 m/s), and stops after the last step of
``sim.duration``. No sample is stamped before t = 0: the first ``sensor_msgs/Imu`` of a
run (stamp 0, taken at t = 0) arrives at step ``n_delay``; the observer takes the
``n_delay`` steps before it as reading 0, as the plant's accelerometer does (its batch
carries those zeros explicitly).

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
  is replaced by the last one (the plant's own fallback), counted as ``force_holds``;
- an observer that cannot advance for ``STALL_REPORT_S`` wall seconds (nothing came)
  publishes a WARN status once per such interval: ``waiting_s`` at ``step``.

Live tuning (:class:`~dcv_control.ros.ros_io.LiveTuning`, shared with the controller):
``gains.L0``, ``gains.L1`` are checked with the model's assumption checks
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
from rcl_interfaces.msg import SetParametersResult
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu

from dcv_control.core.estimators import Estimator, EstimatorContext, make_estimator
from dcv_control.core.measurement import Measurement
from dcv_control.core.model import Gains, ModelError, validate_design
from dcv_control.core.observer import Estimate, ObserverError
from dcv_control.core.parameters import ParameterValue
from dcv_control.core.run_clock import RunClock
from dcv_control.core.schema import scope_names
from dcv_control.core.sequencer import ObserverSequencer
from dcv_control.io import topics, wire
from dcv_control.io.estimate_msg import estimate_message, physical_message
from dcv_control.io.wire import ImuSample
from dcv_control.ros.cable_publisher import CablePublisher
from dcv_control.ros.interfaces import AccelBatch, ObserverEstimate, ObserverPhysical
from dcv_control.ros.ros_io import (
    LiveTuning,
    RateMeter,
    all_matched,
    declare_node_parameters,
    declare_run_id,
    declare_scenario,
    diagnostics_msg,
    qos_of,
    run_node,
    selected_file,
    stamp_seconds,
    steady_timer,
    tunable_on,
    wants_help,
)

#: Gains whose change rebuilds the observer (kernels) in the background.
GAIN_NAMES = ("gains.L0", "gains.L1")
#: Options applied at once.
OPTION_NAMES = ("observer.accel_limit", "observer.sample_timeout")
#: Wall seconds without a step before the diagnostics say the observer is waiting.
STALL_REPORT_S = 1.0
#: Counters that make the diagnostics WARN when they grew since the last report.
WARN_COUNTS = topics.FAULT_COUNTERS["dcv/observer"]


class ObserverNode(Node):
    """The delay-compensated observer as a ROS node (see module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("observer", context=context, **node_kwargs)
        self.scenario = declare_scenario(self, tunable_on("observer"))
        self.options = declare_node_parameters(
            self, scope_names("observer"), tunable_on("observer")
        )
        self.grid = self.scenario.grid
        #: stamp <-> step (t_k = sim.start_time + k dt)
        self.clock = RunClock(self.scenario.sim.start_time, self.grid.dt)
        self.m = self.scenario.period_steps
        self.gains = self.scenario.gains
        self.run_id = declare_run_id(self)
        t0 = time.perf_counter()
        self.observer = self._new_observer(
            self.gains, float(self.options["observer.payload_velocity_at_start"])
        )
        self.tuning: LiveTuning[Estimator] = LiveTuning(self, self._gain_values(self.gains))
        self.tuning.solve_s = time.perf_counter() - t0
        n_steps = round(self.scenario.sim.duration / self.grid.dt)  # forces 0..n-1
        timeout = float(self.options["observer.sample_timeout"])
        self.seq = ObserverSequencer(n_steps, timeout)
        #: the other sensors' readings of the batches, by the step they arrive at
        self.measurements: dict[int, list[Measurement]] = {}
        self._consumers_ready = False
        self.counts = dict.fromkeys(
            (
                "rejected",
                "rejected_frame",
                "nonfinite_forces",
                "errors",
                "published",
                "batches",
                "strangers",
            ),
            0,
        )
        self._reported = self.all_counts()
        self._level = DiagnosticStatus.OK
        self._progress = (0, time.monotonic(), 0.0)  # (step, wall time reached, reported)
        self.rate = RateMeter()
        self.pub = self.create_publisher(
            ObserverEstimate, topics.ESTIMATE.ros_name, qos_of(topics.ESTIMATE)
        )
        self.pub_physical = self.create_publisher(
            ObserverPhysical, topics.ESTIMATE_PHYSICAL.ros_name, qos_of(topics.ESTIMATE_PHYSICAL)
        )
        self.pub_diag = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.ros_name, qos_of(topics.DIAGNOSTICS)
        )
        self.cable = CablePublisher(self, topics.ESTIMATE_CABLE, self.scenario)
        self.create_subscription(
            Imu, topics.ACCEL.ros_name, self.on_accel, qos_of(topics.ACCEL), raw=True
        )
        self.create_subscription(
            AccelBatch,
            topics.ACCEL_BATCH.ros_name,
            self.on_batch,
            qos_of(topics.ACCEL_BATCH),
            raw=True,
        )
        self.add_on_set_parameters_callback(self.on_set_parameters)
        steady_timer(self, min(0.01, max(0.001, timeout / 4.0)) if timeout > 0 else 0.01, self.tick)

    @property
    def k(self) -> int:
        """The step the observer is at."""
        return self.seq.k

    @property
    def n_steps(self) -> int:
        """Steps of the run."""
        return self.seq.n_steps

    def all_counts(self) -> dict[str, int]:
        """The node's and the sequencer's counters."""
        return self.counts | self.seq.counts | {"swaps": self.tuning.swaps}

    def _gain_values(self, gains: Gains) -> dict[str, ParameterValue]:
        g = gains.as_dict()
        return {"gains.L0": g["L0"], "gains.L1": g["L1"]}

    def _new_observer(self, gains: Gains, payload_velocity: float) -> Estimator:
        """The estimator of ``observer.estimator`` (the paper's observer reads its kernels
        from the on-disk design cache: a warm start reads O(N) numbers)."""
        self.start_velocity = payload_velocity
        context = EstimatorContext(
            self.scenario.system,
            self.grid,
            gains,
            payload_velocity,
            self.scenario.estimator_values(),
            self.clock.start_time,
        )
        return make_estimator(self.scenario.observer.estimator, context)

    def step_of(self, t: float) -> int:
        """Step index of a time on the grid (the run's clock)."""
        return self.clock.step(t)

    # -- callbacks -------------------------------------------------------------------------
    def on_batch(self, data: bytes) -> None:
        """One period of the plant (AccelBatch CDR): the applied forces, then the samples
        (each checked like an Imu sample), in step order; the last step is the plant's
        clock."""
        try:
            batch = wire.decode_accel_batch(data)
        except wire.WireError as exc:
            self.counts["errors"] += 1
            self.get_logger().error(str(exc))
            return
        if self.run_id and batch.run_id != self.run_id:
            self.counts["strangers"] += 1  # another run's plant on this domain
            self.warn_now()
            return
        self.counts["batches"] += 1
        for m in batch.measurements:  # fused at the step they arrive, with their sample time
            self.measurements.setdefault(self.step_of(m.arrival_time), []).append(m)
        for i, force in enumerate(batch.forces):
            if not math.isfinite(force):
                self.counts["nonfinite_forces"] += 1
            else:
                self.seq.force(batch.k_force + i, force)
        last = max(batch.k_sample + len(batch.samples) - 1, batch.k_force + len(batch.forces))
        self.seq.clock(last)  # before its samples: they are the plant's own, never *future*
        for i, a in enumerate(batch.samples):  # (after a lost batch they are > 50 steps
            self.queue_sample(batch.k_sample + i, self.checked_value(a))  # past the old clock)
        self.process()

    def on_accel(self, data: bytes) -> None:
        """Check a single sample (Imu CDR, e.g. from a sensor), queue it under the step at
        which it arrives (stamp + tau)."""
        msg = wire.decode_imu(data)
        k = self.step_of(stamp_seconds(msg.stamp_ns) + self.grid.tau)
        if not self.seq.started and k == self.grid.n_delay:
            for j in range(k):  # no sample is taken before t = 0: the signal reads 0 until
                self.queue_sample(j, 0.0)  # it reaches the ship at t = tau, as the plant's
        value = self.checked_sample(msg) if self.seq.drop_reason(k) is None else None
        self.queue_sample(k, value)
        self.process()

    def queue_sample(self, k: int, value: float | None) -> None:
        """Queue the (checked) sample arriving at step k; drops are counted there."""
        if self.seq.drop_reason(k) is not None:
            self.seq.sample(k, None)  # counted there
            self.warn_now()
            return
        if not self.seq.started:
            self.start_at(k)  # before the sequencer starts its timeouts at this sample
        self.seq.sample(k, value)
        self.rate.tick()
        if value is None:
            self.warn_now()

    def tick(self) -> None:
        """Timer: gain swaps, failed builds, the missing-sample timeout."""
        if self.tuning.check_failure():
            self.counts["errors"] += 1
        self.process()
        self.report_waiting()

    def report_waiting(self) -> None:
        """A WARN status every ``STALL_REPORT_S`` while a started run makes no step."""
        k, since, reported = self._progress
        now = time.monotonic()
        if self.k != k or not self.seq.started or self.seq.done:
            self._progress = (self.k, now, 0.0)
        elif now - since >= STALL_REPORT_S and now - reported >= STALL_REPORT_S:
            self._progress = (k, since, now)
            self.publish_diagnostics(self.clock.time(self.k), waiting_s=now - since)

    def on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate a live change; gains start a background rebuild (see module docstring)."""
        changes = {p.name: p.value for p in params}
        gains: dict[str, ParameterValue] = {
            n: float(changes[n]) for n in GAIN_NAMES if n in changes
        }
        result = self.tuning.request(gains, self.screen, self._rebuilt)
        if result.successful:  # the whole set or nothing
            for name in OPTION_NAMES:
                if name in changes:
                    self.options[name] = float(changes[name])
            self.seq.sample_timeout = float(self.options["observer.sample_timeout"])
        return result

    def screen(self, wanted: dict[str, ParameterValue]) -> None:
        """Model checks of new L0/L1 (ModelError with the model's message)."""
        try:
            validate_design(self.scenario.system, self._gains_of(wanted))
        except ModelError as exc:
            raise ModelError(f"gains rejected: {exc}") from exc

    def _gains_of(self, wanted: dict[str, ParameterValue]) -> Gains:
        g = self.gains.as_dict()
        return Gains.scalar(float(wanted["gains.L0"]), float(wanted["gains.L1"]), g["F0"], g["F1"])

    def _rebuilt(self, wanted: dict[str, ParameterValue]) -> Estimator:
        """Background: kernels and profiles for the gains (the state is taken at the swap)."""
        return self._new_observer(self._gains_of(wanted), self.start_velocity)

    # -- input checks ----------------------------------------------------------------------
    def checked_sample(self, msg: ImuSample) -> float | None:
        """The acceleration, or None (rejected) if non-finite, absurd or in a wrong frame."""
        if msg.frame_id != wire.PAYLOAD_FRAME:
            self.counts["rejected_frame"] += 1
            self.counts["rejected"] += 1
            return None
        return self.checked_value(msg.accel_x)

    def checked_value(self, a: float) -> float | None:
        """The acceleration, or None (rejected, counted) if non-finite or absurd."""
        if math.isfinite(a) and abs(a) <= float(self.options["observer.accel_limit"]):
            return a
        self.counts["rejected"] += 1
        return None

    def start_at(self, k: int) -> None:
        """Begin at step k (the first sample seen); after step 0 with a fresh estimate."""
        if k != 0:
            self.observer = self._new_observer(self.gains, 0.0)
            self.get_logger().warning(
                f"started mid-run at step {k}: fresh estimate, measured velocity from 0 m/s"
            )

    # -- stepping --------------------------------------------------------------------------
    def process(self) -> None:
        """Take the sequencer's actions (once the estimate has a subscriber)."""
        for action in self.seq.actions(ready=self.seq.started and self.consumers_ready()):
            if action.kind == "update":
                self.maybe_swap()
                self.update(action.value)
            else:
                self.observer.advance(float(action.value or 0.0))

    def consumers_ready(self) -> bool:
        """A force publisher (the controller) is up and every discovered subscriber of the
        estimate is matched, so that the first estimates are not lost (checked until true)."""
        if not self._consumers_ready:
            matched = self.pub.get_subscription_count()
            self._consumers_ready = (
                matched >= 1
                and self.count_publishers(self.resolve_topic_name(topics.FORCE.ros_name)) >= 1
                and matched >= self.count_subscribers(self.pub.topic_name)
                and matched >= 1 + self.scenario.sim.recorders
                and all_matched(self, self.pub_physical)
                and self.pub_physical.get_subscription_count() >= self.scenario.sim.recorders
            )
        return self._consumers_ready

    def update(self, accel: float | None) -> None:
        """Observer update at t_k; the estimate is built and published at the first step of
        each control period only (k a multiple of m: the controller's one force per
        period; :meth:`Observer.consume` at the other steps, the same state)."""
        publish = self.k % self.m == 0
        step = self.observer.update if publish else self.observer.consume
        arrived = self.measurements.pop(self.k, [])
        try:
            step(accel, arrived)
        except ObserverError as exc:  # not reachable with checked input; never crash
            self.counts["errors"] += 1
            self.get_logger().error(f"observer update at step {self.k}: {exc}")
            step(None)
        if publish:
            est = self.observer.estimate
            self.publish(replace(est, t=self.clock.time(self.k)) if self.seq.k0 else est)

    def maybe_swap(self) -> None:
        """Between two steps: swap in a finished gain design, carrying the estimate over."""
        new = self.tuning.take(self.k, self.grid.dt)
        if new is None:
            return
        new.continue_from(self.observer)
        self.observer = new
        self.gains = new.gains
        self.publish_diagnostics(self.clock.time(self.k))

    # -- output ----------------------------------------------------------------------------
    def warn_now(self) -> None:
        """Publish the diagnostics at once when a fault follows an OK report."""
        if self.seq.started and self._level == DiagnosticStatus.OK:
            self.publish_diagnostics(self.clock.time(self.k))

    def publish(self, est: Estimate) -> None:
        """Publish the estimate (and diagnostics once per simulated second)."""
        self.pub.publish(estimate_message(est, self.run_id))
        self.counts["published"] += 1
        if self.k % self.scenario.sim.truth_decimation == 0:
            self.pub_physical.publish(physical_message(est, self.scenario.constants.wave_speed))
        self.cable.estimate(self.k, est)
        steps_per_s = max(1, round(1.0 / self.grid.dt))
        if self.k % steps_per_s < self.m or self.counts["published"] == 1:
            self.publish_diagnostics(float(est.t))

    def publish_diagnostics(self, t: float, waiting_s: float = 0.0) -> None:
        """Level (WARN if a fault counter grew since the last report, a failed build or a
        wait of ``waiting_s`` > 0 without a step), counts, rates, kernels."""
        counts = self.all_counts()
        grew = [n for n in WARN_COUNTS if counts[n] > self._reported[n]]
        failed = self.tuning.status.startswith("failed")
        level = DiagnosticStatus.WARN if (grew or failed or waiting_s) else DiagnosticStatus.OK
        message = f"step {self.k}" + (f"; new since last report: {', '.join(grew)}" if grew else "")
        if waiting_s:
            message += f"; no step for {waiting_s:.1f} s (waiting for its sample or force)"
        values: dict[str, Any] = dict(counts)
        g = self.gains.as_dict()
        values.update(self.tuning.values())
        values.update(
            step=self.k,
            start_step=self.seq.k0,
            samples_per_wall_s=f"{self.rate.rate():.1f}",
            waiting_s=f"{waiting_s:.3f}",
            L0=g["L0"],
            L1=g["L1"],
        )
        values.update(self.observer.diagnostics())
        self._reported = counts
        self._level = level
        self.pub_diag.publish(diagnostics_msg("dcv/observer", level, message, values, t))


def main(argv: list[str] | None = None) -> None:
    """``ros2 run dcv_crane observer [--ros-args --params-file FILE]``."""
    args = list(sys.argv if argv is None else argv)
    if wants_help(args):
        print("usage: observer [--ros-args --params-file FILE]\nDCV delay-compensated observer.")
        return
    if selected_file(args, "observer"):
        # imported only for a general system (its imports pull in scipy.signal)
        from dcv_control.ros.general_nodes import GeneralObserverNode

        raise SystemExit(run_node(GeneralObserverNode, args))
    raise SystemExit(run_node(ObserverNode, args))


if __name__ == "__main__":
    main()
