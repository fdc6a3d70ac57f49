"""``plant_sim`` node: the DCV plant in simulation time, one control period at a time.

Publishes, once per control period (``controller.period`` = m grid steps): ``/clock``,
``/dcv/payload/accel_batch`` (the accelerometer samples that arrived during the period
and the force actually held over each of its steps) and ``/dcv/truth/summary`` (one row
per step); every ``sim.truth_decimation`` steps ``/dcv/truth/state``; ``/diagnostics``.
Subscribes to the crane force (geometry_msgs/WrenchStamped, one per period, stamped at
the period's first step). Which force is held over each step, deadline misses and the
loop latency: :class:`dcv_plant_sim.core.schedule.ForceSchedule` (ROS-free, unit
tested). Modes (parameter ``sim.mode``):

- ``lockstep`` (default): the period starting at step k is stepped only after the force
  stamped t_k arrived. If it does not arrive within ``sim.force_timeout`` wall seconds, a
  warning is logged, the timeout and a deadline miss are counted, and the last applied
  force is held over the period (zero-order hold; 0 N before any force arrived).
  Deterministic: the same inputs give the same numbers as the offline runner.
- ``realtime``: paced by wall time, step k ending at wall time ``t_{k+1}`` after the
  start. The start is the first force's arrival (the loop has closed once; its first pass
  pays first-call costs that would otherwise be deadline misses
  of the first periods), or ``sim.force_timeout`` after step 0's batch if none comes; the
  pacing timer restarts there. Event-driven: a timer at the control period steps the
  plant to the step wall time has reached and publishes the period (at most two periods
  at once: the rest is counted as *overruns*); a force wakes the plant at once: the
  steps that ended before it arrived are stepped with the held force, then the step in
  progress with the new force, so it takes effect on arrival instead of waiting for a
  tick. If that force is the period's own (stamped at its first step), nothing else can
  take effect before the period ends, so the rest of the period is stepped at once as
  well (the plant is then up to one period ahead of wall time). Steps stepped ahead are
  published by the timer with their period, never early. The newest force received wins
  (one slot, nothing queues); a period whose own force never took effect is a deadline
  miss (the previous force was held).
- ``open_loop``: no controller; the plant steps as fast as possible with U = 0.

The loop latency (wall time from publishing the sample a force was computed from to
the plant stepping with that force) is in each batch (``latency_s``) and its p50/p99 over
the last ``LATENCY_WINDOW`` forces in ``/diagnostics``. The run ends after
``sim.duration``.

The hot topics are published and received as CDR bytes built and decoded by
:mod:`dcv_control.io.wire`; the node spins on :func:`dcv_control.ros.ros_io.spin_node`.
Forces that are non-finite or not newer than the last one (stale) are dropped and
counted; with a ``run_id`` parameter (set by ``dcv-run``) forces whose frame id carries
another run id (``crane@<run_id>``), or none, are dropped and counted (``strangers``).
``sim.force_timeout`` is the only live-tunable parameter.

Model mismatch: the read-only parameters ``plant.<name>`` (``plant.model.ML``, ...;
``docs/parameters.md``; default: the model's ``<name>``) are the plant's own values; the
plant then runs on its own grid behind a zero-order hold at the model's step
(:class:`dcv_plant_sim.core.mismatch.ZeroOrderHold`, as ``dcv-sim --plant-params``): steps,
stamps (t_k = t_0 + k dt of the model, t_0 = ``sim.start_time``) and batches count the
model's steps, each batch carries
the plant's samples at the model's steps and the force held over each of them, as the
observer expects; the truth topics are the plant's own (its nodes, its time).

``/diagnostics`` (1 Hz of simulation time): WARN while timeouts, dropped forces, deadline
misses or overruns grew since the last report; counts, steps per wall second, the
largest |force| applied, the control period, latency quantiles, the plant's own grid
(``plant_cells``, ``plant_dt_s``: the model's unless ``plant.*`` change it).
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from dcv_control.core.run_clock import RunClock
from dcv_control.io import topics, wire
from dcv_control.io.wire_sensors import PeriodSensors
from dcv_control.ros.cable_publisher import CablePublisher
from dcv_control.ros.interfaces import AccelBatch, TruthState, TruthSummary, TruthTension
from dcv_control.ros.ros_io import (
    RateMeter,
    all_matched,
    declare_plant,
    declare_run_id,
    declare_scenario,
    diagnostics_msg,
    qos_of,
    run_node,
    selected_file,
    spin_node,
    stamp_seconds,
    steady_timer,
    wants_help,
)
from dcv_plant_sim.core.backends import make_plant
from dcv_plant_sim.core.schedule import ForceSchedule, PeriodBatch
from dcv_plant_sim.core.truth import truth_summary_vector, truth_tension

#: Loop latencies kept for the p50/p99 of /diagnostics (the most recent ones).
LATENCY_WINDOW = 1000
#: Realtime: a step is due when wall time is within this much (s) of its end (absorbs the
#: rounding of elapsed / dt; the plant never runs further ahead than this on a tick).
DUE_SLACK_S = 1.0e-6
#: Counters that make the diagnostics WARN when they grew since the last report.
WARN_COUNTS = topics.FAULT_COUNTERS["dcv/plant_sim"]


class PlantSimNode(Node):
    """The plant simulator as a ROS node (see module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("plant_sim", context=context, **node_kwargs)
        self.scenario = declare_scenario(self, ("sim.force_timeout",))
        #: the plant's own scenario (``plant.*``; the model's without them)
        self.plant_scenario = declare_plant(self, self.scenario)
        self.run_id = declare_run_id(self)
        self.force_timeout = self.scenario.sim.force_timeout
        self.mode = self.scenario.sim.mode
        #: the plant backend (``sim.plant``) at the model's step: steps, stamps and batches
        #: count model steps
        self.plant = make_plant(self.scenario, self.plant_scenario)
        self.grid = self.scenario.grid
        #: stamp <-> step (t_k = sim.start_time + k dt, the plant's clock)
        self.clock = RunClock(self.scenario.sim.start_time, self.grid.dt)
        self.m = self.scenario.period_steps
        self.n_steps = round(self.scenario.sim.duration / self.grid.dt)
        self.schedule = ForceSchedule(self.m)
        self.batch = PeriodBatch()
        self.last_force = 0.0
        self.counts = {
            "timeouts": 0,
            "nonfinite_forces": 0,
            "strangers": 0,
            "steps": 0,
            "overruns": 0,
        }
        self._reported = self.all_counts()
        self.max_abs_force = 0.0
        self.rate = RateMeter()
        self.latencies: deque[float] = deque(maxlen=LATENCY_WINDOW)
        self._batch_latency = math.nan
        self.done = False
        self._wait_started = 0.0
        self._wall0 = 0.0
        self._unpublished = False  # realtime: a period stepped ahead of wall time
        self._paced = False  # realtime: the wall clock of the run has started
        self._ahead_truth: list[bytes] = []  # its truth states and tensions, in pairs
        self._next_diag_k = 0
        self.pub_clock = self.create_publisher(Clock, topics.CLOCK.ros_name, qos_of(topics.CLOCK))
        self.pub_batch = self.create_publisher(
            AccelBatch, topics.ACCEL_BATCH.ros_name, qos_of(topics.ACCEL_BATCH)
        )
        self.pub_truth = self.create_publisher(
            TruthSummary, topics.TRUTH.ros_name, qos_of(topics.TRUTH)
        )
        self.pub_state = self.create_publisher(
            TruthState, topics.TRUTH_STATE.ros_name, qos_of(topics.TRUTH_STATE)
        )
        self.pub_tension = self.create_publisher(
            TruthTension, topics.TRUTH_TENSION.ros_name, qos_of(topics.TRUTH_TENSION)
        )
        self.pub_diag = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.ros_name, qos_of(topics.DIAGNOSTICS)
        )
        self.cable = CablePublisher(self, topics.TRUTH_CABLE, self.scenario, self.plant_scenario)
        # the sensors' readings and the IMU in standard messages (the batch carries them too)
        self.pub_sensors = {
            spec.name: self.create_publisher(cls, spec.ros_name, qos_of(spec))
            for spec, cls in ((topics.POSITION_FIX, PoseWithCovarianceStamped),
                              (topics.CRANE_ODOM, Odometry), (topics.PAYLOAD_IMU, Imu))
        }  # fmt: skip
        self.period_sensors = PeriodSensors(self.plant.scenario, self.grid)
        self.sub_force = self.create_subscription(
            WrenchStamped, topics.FORCE.ros_name, self.on_force, qos_of(topics.FORCE), raw=True
        )
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.started = False
        # realtime: the pacing timer at the control period (the steps due by wall time, the
        # period's batch; forces step the plant on arrival); open_loop: one period per
        # tick; lockstep: only the start-up check and the force timeout (steps are driven
        # by on_force).
        period = {"realtime": realtime_tick_s(self.m * self.grid.dt), "open_loop": 0.001}
        self.timer = steady_timer(self, period.get(self.mode, 0.02), self.on_timer)

    def all_counts(self) -> dict[str, int]:
        """The node's and the force schedule's counters."""
        return self.counts | self.schedule.counts

    # -- callbacks -------------------------------------------------------------------------
    def on_force(self, data: bytes) -> None:
        """Offer a force (WrenchStamped CDR) to the schedule (newest wins); in lockstep,
        step the period when it is the awaited one."""
        stamp_ns, frame, value = wire.decode_wrench_frame(data)
        if self.run_id and wire.split_frame(frame)[1] != self.run_id:
            self.counts["strangers"] += 1  # another run's controller on this domain
            return
        k = self.clock.step(stamp_seconds(stamp_ns))
        if not math.isfinite(value):
            self.counts["nonfinite_forces"] += 1
            return
        self.schedule.offer(k, value)
        if self.mode == "lockstep":
            self.advance_while_ready()
        elif self.mode == "realtime" and self.started and not self.done:
            if not self._paced:
                self.start_pacing()
            self.apply_on_arrival()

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
            self._wall0 = time.monotonic()  # realtime: when step 0's batch went out
            self.record_sample()
            self.publish_period()
            self.publish_truth_state()
            return
        if self.mode == "realtime":
            if not self._paced:  # no force yet: start the clock after sim.force_timeout
                if time.monotonic() - self._wall0 > self.force_timeout:
                    self.start_pacing()
                return
            self.step_due()
        elif self.mode == "open_loop":
            self.step_period(0.0)
        elif time.monotonic() - self._wait_started > self.force_timeout:
            self.counts["timeouts"] += 1
            self.get_logger().warning(
                f"no force for step {self.plant.k} within {self.force_timeout} s; "
                f"holding the last force {self.last_force:.6g} N"
            )
            self.step_period(None)

    def ready_to_start(self) -> bool:
        """Closed loop: the batch has its subscribers and someone publishes forces."""
        if self.mode == "open_loop":
            needed = self.scenario.sim.start_subscribers - 1
            return self.pub_batch.get_subscription_count() >= needed and self.truth_matched()
        return (
            self.pub_batch.get_subscription_count() >= self.scenario.sim.start_subscribers
            and self.count_publishers(self.sub_force.topic_name) >= 1
            and self.truth_matched()
        )

    def truth_matched(self) -> bool:
        """Every discovered subscriber of /clock and the truth topics is matched (a
        recorder's first messages are not lost to a late match on this side)."""
        pubs = (self.pub_clock, self.pub_truth, self.pub_state, self.pub_tension, self.cable.pub)
        recorders = self.scenario.sim.recorders
        return all(all_matched(self, p) and p.get_subscription_count() >= recorders for p in pubs)

    # -- stepping --------------------------------------------------------------------------
    def start_pacing(self) -> None:
        """Realtime: step 0 starts now, and the pacing timer's ticks from now on."""
        self._paced = True
        self._wall0 = time.monotonic()
        self.timer.reset()

    def advance_while_ready(self) -> None:
        """Lockstep: step whole periods while the force of the current period is there."""
        while not self.done and self.started and self.schedule.waiting() == self.plant.k:
            self.step_period(None)

    def step_due(self) -> int:
        """Realtime: the steps whose end wall time has reached (at most two periods at once;
        the rest, whole periods, is an *overrun*, counted: simulation time then falls behind
        wall time), then a period stepped ahead once its end is reached. Returns how many
        steps were due (-1: the step in progress is already stepped)."""
        elapsed = time.monotonic() - self._wall0 + DUE_SLACK_S
        due = int(elapsed / self.grid.dt) - self.plant.k
        if due > 2 * self.m:
            skip = -(-(due - 2 * self.m) // self.m) * self.m  # whole periods: timer phase kept
            self.counts["overruns"] += skip
            self._wall0 += skip * self.grid.dt
            due -= skip
        if self._unpublished and due >= 0:  # before any later step joins its batch
            self.publish_period()
        for _ in range(max(0, due)):
            if self.done:
                break
            self.step_one(None)
        return due

    def apply_on_arrival(self) -> None:
        """Realtime, a force arrived: the steps that ended before it (held force), then the
        step in progress with the waiting force at once. If it is this period's own force
        (stamped at its first step), no other force can take effect before the period
        ends (an older or equal stamp is stale, a newer one belongs to a later period), so
        the rest of the period is stepped now too: the timer then only publishes it, at
        its end (nothing of it goes out earlier)."""
        if self.step_due() < 0 or self.done:
            return
        waiting = self.schedule.waiting()
        if waiting is None or waiting > self.plant.k:
            return
        own = waiting == self.plant.k - self.plant.k % self.m
        self.step_one(None, ahead=True)
        while own and not self.done and self.plant.k % self.m:
            self.step_one(None, ahead=True)

    def step_period(self, force: float | None) -> None:
        """Step to the end of the current period with the schedule's force (or ``force``)."""
        self.step_one(force)
        while not self.done and self.plant.k % self.m:
            self.step_one(force)

    def step_one(self, force: float | None, *, ahead: bool = False) -> None:
        """One model step with the schedule's force (``force`` overrides it; held over the
        plant's own steps up to t_{k+1}, its crane drive applying it), recorded in the batch; the
        period's batch goes out at its last step (``ahead``: the step ends after wall time,
        its batch waits for :meth:`step_due`; the run's end goes out)."""
        k = self.plant.k
        U = self.schedule.force_at(k, time.monotonic()) if force is None else force
        for lat in self.schedule.take_latencies():
            self.latencies.append(lat)
            self._batch_latency = lat
        U = self.plant.step(U)  # the force the crane applied
        self.last_force = U
        self.max_abs_force = max(self.max_abs_force, abs(U))
        self.batch.force(k, U)
        self.counts["steps"] += 1
        self.rate.tick()
        if self.plant.k >= self.n_steps:
            self.done = True
            self.schedule.finish(self.plant.k)
        self.record_sample()
        if self.done or self.plant.k % self.m == 0:
            if ahead and not self.done:
                self._unpublished = True
            else:
                self.publish_period()
        self.publish_truth_state(hold=ahead)  # after the batch: the loop's message first

    def record_sample(self) -> None:
        """The sample arriving at the current step and the truth row, into the batch."""
        if not self.done:
            self.batch.sample(self.plant.k, self.plant.measurement())
            self.batch.measure(self.plant.measurements())
        self.batch.row(truth_summary_vector(self.plant.truth, self.last_force))

    def publish_truth_state(self, *, hold: bool = False) -> None:
        """The full truth state, every ``sim.truth_decimation`` steps (``hold``: a step
        ahead of wall time, sent after its period's batch)."""
        if self.plant.k % self.scenario.sim.truth_decimation == 0:
            p = self.plant.truth
            data = wire.truth_state(p.t, p.X, p.Y, p.b0, p.b_L, p.z, p.w)
            tension = wire.truth_tension(p.t, *truth_tension(p, self.plant.scenario))
            if hold:
                self._ahead_truth += (data, tension)
            else:
                self.pub_state.publish(data)
                self.pub_tension.publish(tension)
        self.cable.truth(self.plant.k, self.plant.truth, hold=hold)

    def publish_period(self) -> None:
        """/clock, the period's batch (samples and applied forces), its truth rows."""
        k, t = self.plant.k, self.plant.t
        self._unpublished = False
        self.pub_clock.publish(wire.clock(wire.seconds_to_ns(t)))
        ks, samples, kf, forces, rows = self.batch.flush()
        now = time.monotonic()
        arrived = self.batch.take_measurements()
        batch = wire.AccelBatch(
            ks,
            tuple(samples),
            kf,
            tuple(forces),
            self.grid.dt,
            self.schedule.counts["deadline_misses"],
            self._batch_latency,
            now - self._wall0,
            wire.seconds_to_ns(t),
            self.run_id,
            arrived,
        )
        self._batch_latency = math.nan
        self.pub_batch.publish(wire.accel_batch(batch))
        for spec, _log, data in self.period_sensors.messages(batch):
            self.pub_sensors[spec.name].publish(data)
        if samples:
            self.schedule.published(ks + len(samples) - 1, now)
        self.pub_truth.publish(wire.truth_summary(np.concatenate(rows), wire.seconds_to_ns(t)))
        for state, tension in zip(self._ahead_truth[::2], self._ahead_truth[1::2], strict=True):
            self.pub_state.publish(state)
            self.pub_tension.publish(tension)
        self._ahead_truth.clear()
        self.cable.flush()
        if k >= self._next_diag_k or self.done:
            self._next_diag_k = k + max(1, round(1.0 / self.grid.dt))
            self.publish_diagnostics()
        self._wait_started = time.monotonic()

    def latency_quantiles(self) -> tuple[float, float]:
        """p50 and p99 (s) of the last ``LATENCY_WINDOW`` loop latencies (NaN if none)."""
        if not self.latencies:
            return math.nan, math.nan
        p50, p99 = np.percentile(np.fromiter(self.latencies, float), [50.0, 99.0])
        return float(p50), float(p99)

    def publish_diagnostics(self) -> None:
        """One DiagnosticStatus: WARN if timeouts, dropped forces or misses grew."""
        counts = self.all_counts()
        grew = [n for n in WARN_COUNTS if counts[n] > self._reported[n]]
        level = DiagnosticStatus.WARN if grew else DiagnosticStatus.OK
        message = f"mode {self.mode}, step {self.plant.k}/{self.n_steps}"
        if grew:
            message += f"; new since last report: {', '.join(grew)}"
        p50, p99 = self.latency_quantiles()
        values = dict(counts) | {
            "steps_per_wall_s": f"{self.rate.rate():.1f}",
            "max_abs_force": f"{self.max_abs_force:.6g}",
            "force_timeout_s": self.force_timeout,
            "control_period_s": f"{self.scenario.control_period:.9g}",
            "period_steps": self.m,
            **self.plant.diagnostics(),
            **self.plant.accelerometer.diagnostics(),
            "loop_latency_p50_s": f"{p50:.6g}",
            "loop_latency_p99_s": f"{p99:.6g}",
        }
        self._reported = counts
        status = diagnostics_msg("dcv/plant_sim", level, message, values, self.plant.t)
        self.pub_diag.publish(status)


def realtime_tick_s(period_s: float) -> float:
    """The realtime pacing timer's period: the control period rounded *up* to whole ns (the
    timer is integer ns; a tick never comes before its period's end, it drifts later by
    less than 1 ns per period), plus half a ns so that rclpy's truncation keeps it."""
    return (math.ceil(period_s * 1e9) + 0.5) * 1e-9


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
    if selected_file(args, "plant_sim"):
        # imported only for a general system (its imports pull in scipy.signal)
        from dcv_control.ros.general_nodes import GeneralPlantNode

        raise SystemExit(
            run_node(GeneralPlantNode, args, spin=lambda n: spin_node(n, lambda: n.done))
        )
    raise SystemExit(run_node(PlantSimNode, args, spin=spin_until_done))


if __name__ == "__main__":
    main()
