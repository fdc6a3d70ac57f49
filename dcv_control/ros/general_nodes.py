"""The three nodes for a general system (``system.file`` set; ``dcv-run --system FILE``).

Thin shells around :mod:`dcv_control.core.general.roles`: each node holds one role and
makes its calls in the order of the offline loop (``dcv-sim --system``), lockstep only:

- :class:`GeneralPlantNode` (``plant_sim``): at step k publishes ``/clock``, one
  ``/dcv/general/output_batch`` (the sample (y, y')(t_k - tau) arriving at k, none while
  k < n_delay, and the force it held over step k - 1), the truth summary row (t, the PDE
  energy, the force; NaN in the DCV's scalar columns) and every ``sim.truth_decimation``
  steps ``/dcv/general/truth_state``; steps when the force stamped t_k arrives (after
  ``sim.force_timeout`` wall s without it: the last force is held, counted as a timeout).
- :class:`GeneralObserverNode` (``observer``): per batch ``advance`` with each held force,
  then ``update`` with the sample; publishes ``/dcv/general/estimate`` at t_k.
- :class:`GeneralControllerNode` (``controller``): per estimate one force
  (``/dcv/crane/force``, stamped t_k, frame ``crane@<run_id>``); a non-finite force is
  replaced by 0 and counted.

The run's grid comes from the file, ``system.cells`` and ``sim.duration``
(:func:`~dcv_control.core.general.roles.setup_from_file`); a new force every step (the
DCV's ``controller.period`` does not apply). Messages of another run id are dropped and
counted (``strangers``). ``/diagnostics``: each node's counters once per second of
simulation time and at the last step (WARN while a fault counter grew). Each publisher
of the loop holds its messages until it has matched its consumers (the loop's and
``sim.recorders``), so none is lost to a late match. The executables pick these classes
when the params file sets ``system.file`` (:func:`selected_file`).
"""

from __future__ import annotations

import math
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from rclpy.context import Context
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from dcv_control.core.config import Scenario
from dcv_control.core.general.controller import VectorEstimate
from dcv_control.core.general.roles import (
    GeneralSetup,
    PlantRole,
    make_controller,
    make_observer,
    setup_from_file,
)
from dcv_control.io import topics, wire
from dcv_control.ros.interfaces import GeneralBatch, GeneralState, TruthSummary
from dcv_control.ros.ros_io import (
    SYSTEM_FILE_PARAMETER,
    all_matched,
    declare_run_id,
    declare_scenario,
    diagnostics_msg,
    qos_of,
    selected_file,
    stamp_seconds,
    steady_timer,
    time_msg,
    time_of,
)

__all__ = [
    "GeneralControllerNode",
    "GeneralObserverNode",
    "GeneralPlantNode",
    "selected_file",
    "state_message",
]


def _setup(scenario: Scenario) -> GeneralSetup:
    path, cells = scenario.general.file, scenario.general.cells
    if not path:
        raise ValueError(f"{SYSTEM_FILE_PARAMETER} is empty: the general nodes need a file")
    if scenario.sim.mode != "lockstep":
        raise ValueError(
            f"sim.mode = {scenario.sim.mode!r}: with {SYSTEM_FILE_PARAMETER} only lockstep runs"
        )
    return setup_from_file(Path(path), duration=scenario.sim.duration, cells=cells)


def state_message(t: float, state: VectorEstimate, run_id: str) -> Any:
    """A ``GeneralState`` of the state at t (s); the arrays are copied."""
    msg = GeneralState()
    msg.header.stamp = time_msg(t)
    msg.header.frame_id = wire.CABLE_FRAME
    msg.run_id = run_id
    msg.t = float(t)
    msg.x, msg.y = state.X.tolist(), state.Y.tolist()
    msg.z, msg.w = state.z.tolist(), state.w.tolist()
    return msg


def _estimate_of(msg: Any) -> VectorEstimate:
    return VectorEstimate(
        X=np.asarray(msg.x, dtype=np.float64),
        Y=np.asarray(msg.y, dtype=np.float64),
        z=np.asarray(msg.z, dtype=np.float64),
        w=np.asarray(msg.w, dtype=np.float64),
    )


class _HeldPublisher:
    """A publisher that holds its messages until it has matched ``needed`` subscribers
    (and every subscriber the graph shows), then sends them in order."""

    def __init__(self, node: Node, publisher: Any, needed: int) -> None:
        self.node, self.publisher, self.needed = node, publisher, needed
        self.queue: deque[Any] = deque()
        self.ready = False

    def publish(self, msg: Any) -> None:
        self.queue.append(msg)
        self.flush()

    def flush(self) -> None:
        if not self.ready:
            p = self.publisher
            self.ready = p.get_subscription_count() >= self.needed and all_matched(self.node, p)
        while self.ready and self.queue:
            self.publisher.publish(self.queue.popleft())


class _Diagnostics:
    """``/diagnostics`` of a general node: its counters once per second of simulation time
    (and when asked), WARN while a counter other than ``ok_counts`` grew since the last."""

    def __init__(self, node: Node, name: str, dt: float, ok_counts: tuple[str, ...]) -> None:
        self.node, self.name, self.ok = node, name, ok_counts
        self.every = max(1, round(1.0 / dt))
        self.dt = dt
        self.next_k = 0
        self.reported: dict[str, int] = {}
        self.pub = node.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.ros_name, qos_of(topics.DIAGNOSTICS)
        )

    def at_step(self, k: int, counts: dict[str, int], *, force: bool = False) -> None:
        """Report at step k if a second of simulation time passed (or ``force``)."""
        if k < self.next_k and not force:
            return
        self.next_k = k + self.every
        grew = [n for n, v in counts.items() if n not in self.ok and v > self.reported.get(n, 0)]
        level = DiagnosticStatus.WARN if grew else DiagnosticStatus.OK
        message = f"general system, step {k}" + (f"; new: {', '.join(grew)}" if grew else "")
        self.reported = dict(counts)
        self.pub.publish(diagnostics_msg(self.name, level, message, counts, k * self.dt))


class GeneralPlantNode(Node):
    """The vector plant in lockstep (module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("plant_sim", context=context, **node_kwargs)
        self.scenario = declare_scenario(self, ("sim.force_timeout",))
        self.run_id = declare_run_id(self)
        self.setup = _setup(self.scenario)
        self.role = PlantRole(self.setup)
        self.counts = dict.fromkeys(("timeouts", "stale_forces", "nonfinite_forces"), 0)
        self.counts["strangers"] = 0
        self.done = False
        self.started = False
        self.last_force = 0.0
        self._wall0 = 0.0
        self._wait_started = 0.0
        self.pub_clock = self.create_publisher(Clock, topics.CLOCK.ros_name, qos_of(topics.CLOCK))
        self.pub_batch = self.create_publisher(
            GeneralBatch, topics.GENERAL_BATCH.ros_name, qos_of(topics.GENERAL_BATCH)
        )
        self.pub_truth = self.create_publisher(
            TruthSummary, topics.TRUTH.ros_name, qos_of(topics.TRUTH)
        )
        self.pub_state = self.create_publisher(
            GeneralState, topics.GENERAL_TRUTH_STATE.ros_name, qos_of(topics.GENERAL_TRUTH_STATE)
        )
        self.sub_force = self.create_subscription(
            WrenchStamped, topics.FORCE.ros_name, self.on_force, qos_of(topics.FORCE), raw=True
        )
        self.timer = steady_timer(self, 0.02, self.on_timer)
        self.diag = _Diagnostics(self, "dcv/plant_sim", self.setup.dt, ("steps",))
        self.counts["steps"] = 0

    def ready_to_start(self) -> bool:
        """The batch has its subscribers, someone publishes forces, the recorders matched."""
        recorders = self.scenario.sim.recorders
        truth = all(
            all_matched(self, p) and p.get_subscription_count() >= recorders
            for p in (self.pub_clock, self.pub_truth, self.pub_state)
        )
        return (
            self.pub_batch.get_subscription_count() >= self.scenario.sim.start_subscribers
            and self.count_publishers(self.sub_force.topic_name) >= 1
            and truth
        )

    def on_timer(self) -> None:
        """Start the run; in a run, hold the last force after ``sim.force_timeout``."""
        if self.done:
            return
        if not self.started:
            if self.ready_to_start():
                self.started = True
                self._wall0 = time.monotonic()
                self.publish_step(())
            return
        if time.monotonic() - self._wait_started > float(
            self.get_parameter("sim.force_timeout").value
        ):
            self.counts["timeouts"] += 1
            self.get_logger().warning(
                f"no force for step {self.role.k}; holding the last force {self.last_force:.6g}"
            )
            self.step(self.last_force)

    def on_force(self, data: bytes) -> None:
        """The force of the current step steps the plant; others are counted and dropped."""
        stamp_ns, frame, value = wire.decode_wrench_frame(data)
        if self.run_id and wire.split_frame(frame)[1] != self.run_id:
            self.counts["strangers"] += 1
            return
        if not math.isfinite(value):
            self.counts["nonfinite_forces"] += 1
            return
        k = round(stamp_seconds(stamp_ns) / self.setup.dt)
        if not self.started or self.done or k != self.role.k:
            self.counts["stale_forces"] += 1
            return
        self.step(value)

    def step(self, U: float) -> None:
        """Hold U over the current step, then publish the next one."""
        self.role.step(U)
        self.last_force = U
        self.counts["steps"] += 1
        if self.role.k >= self.setup.steps:
            self.done = True
        self.publish_step((U,))
        self.diag.at_step(self.role.k, self.counts, force=self.done)

    def publish_step(self, forces: tuple[float, ...]) -> None:
        """/clock, the step's batch, its truth row, the truth state every decimation."""
        role, t = self.role, self.role.t
        stamp_ns = wire.seconds_to_ns(t)
        self.pub_clock.publish(wire.clock(stamp_ns))
        batch = GeneralBatch()
        batch.header.stamp = time_msg(t)
        batch.header.frame_id = wire.PAYLOAD_FRAME
        batch.run_id = self.run_id
        batch.k_sample = role.k
        sample = role.arriving()
        if sample is not None:
            batch.outputs, batch.output_rates = [sample[0]], [sample[1]]
        batch.k_force = role.k - len(forces)
        batch.forces = list(forces)
        batch.dt = self.setup.dt
        batch.wall_s = time.monotonic() - self._wall0
        self.pub_batch.publish(batch)
        nan = math.nan
        row = np.array([t, nan, nan, nan, nan, role.energy(), nan, self.last_force])
        self.pub_truth.publish(wire.truth_summary(row, stamp_ns))
        if role.k % self.scenario.sim.truth_decimation == 0:
            self.pub_state.publish(state_message(t, role.state, self.run_id))
        self._wait_started = time.monotonic()


class GeneralObserverNode(Node):
    """The vector observer: a batch in, an estimate out (module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("observer", context=context, **node_kwargs)
        self.scenario = declare_scenario(self)
        self.run_id = declare_run_id(self)
        self.setup = _setup(self.scenario)
        self.observer = make_observer(self.setup)
        self.counts = dict.fromkeys(("strangers", "out_of_order", "published"), 0)
        pub = self.create_publisher(
            GeneralState, topics.GENERAL_ESTIMATE.ros_name, qos_of(topics.GENERAL_ESTIMATE)
        )
        self.out = _HeldPublisher(self, pub, 1 + self.scenario.sim.recorders)
        self.sub = self.create_subscription(
            GeneralBatch, topics.GENERAL_BATCH.ros_name, self.on_batch, qos_of(topics.GENERAL_BATCH)
        )
        self.timer = steady_timer(self, 0.005, self.out.flush)
        self.diag = _Diagnostics(self, "dcv/observer", self.setup.dt, ("published",))

    def on_batch(self, msg: Any) -> None:
        """``advance`` with the held forces, ``update`` with the sample of step k."""
        if self.run_id and msg.run_id != self.run_id:
            self.counts["strangers"] += 1
            return
        k = round(time_of(msg.header.stamp) / self.setup.dt)
        obs = self.observer
        if int(msg.k_force) != obs.k or k != obs.k + len(msg.forces):
            self.counts["out_of_order"] += 1
            self.get_logger().error(
                f"batch of step {k} (forces from step {msg.k_force}) at observer step {obs.k}"
            )
            return
        for U in msg.forces:
            obs.advance(float(U))
        sample = (float(msg.outputs[0]), float(msg.output_rates[0])) if msg.outputs else None
        est = obs.update(sample)
        self.out.publish(state_message(k * self.setup.dt, est, self.run_id))
        self.counts["published"] += 1
        self.diag.at_step(k, self.counts, force=k >= self.setup.steps)


class GeneralControllerNode(Node):
    """The vector law: an estimate in, a force out (module docstring)."""

    def __init__(self, *, context: Context | None = None, **node_kwargs: Any) -> None:
        super().__init__("controller", context=context, **node_kwargs)
        self.scenario = declare_scenario(self)
        self.run_id = declare_run_id(self)
        self.setup = _setup(self.scenario)
        self.law = make_controller(self.setup)
        self.frame = wire.tagged_frame(wire.CRANE_FRAME, self.run_id)
        self.counts = dict.fromkeys(("strangers", "stale_estimates", "nonfinite_forces"), 0)
        self.counts["forces"] = 0
        self.last_k = -1
        pub = self.create_publisher(WrenchStamped, topics.FORCE.ros_name, qos_of(topics.FORCE))
        self.out = _HeldPublisher(self, pub, 1 + self.scenario.sim.recorders)
        self.sub = self.create_subscription(
            GeneralState,
            topics.GENERAL_ESTIMATE.ros_name,
            self.on_estimate,
            qos_of(topics.GENERAL_ESTIMATE),
        )
        self.timer = steady_timer(self, 0.005, self.out.flush)
        self.diag = _Diagnostics(self, "dcv/controller", self.setup.dt, ("forces",))

    def on_estimate(self, msg: Any) -> None:
        """One force per step, in step order (an estimate for an answered step is dropped)."""
        if self.run_id and msg.run_id != self.run_id:
            self.counts["strangers"] += 1
            return
        k = round(float(msg.t) / self.setup.dt)
        if k <= self.last_k:
            self.counts["stale_estimates"] += 1
            return
        self.last_k = k
        U = self.law.force(_estimate_of(msg))
        if not math.isfinite(U):
            self.counts["nonfinite_forces"] += 1
            self.get_logger().error(f"non-finite force {U!r} at step {k}; sending 0")
            U = 0.0
        self.out.publish(wire.wrench(wire.seconds_to_ns(float(msg.t)), U, frame_id=self.frame))
        self.counts["forces"] += 1
        self.diag.at_step(k, self.counts, force=k >= self.setup.steps)
