"""ROS plumbing shared by the nodes: QoS of the documented topics, stamps, messages <->
numbers, timers on the steady clock, diagnostics; and, importable from here, the
parameters (:mod:`dcv_control.ros.ros_params`), live tuning
(:mod:`dcv_control.ros.live_tuning`) and the node process's life: executor, spin, signals,
scheduling, acknowledgements (:mod:`dcv_control.ros.ros_runtime`).

Only the modules of ``dcv_control/ros/`` import rclpy; the numerical core never does.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from numpy.typing import NDArray
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.timer import Timer
from sensor_msgs.msg import Imu

from dcv_control.io import wire
from dcv_control.io.topics import TopicSpec
from dcv_control.ros.live_tuning import BackgroundBuild, Built, LiveTuning
from dcv_control.ros.ros_params import (
    RUN_ID_PARAMETER,
    SYSTEM_FILE_PARAMETER,
    check_params_file,
    declare_node_parameters,
    declare_plant,
    declare_run_id,
    declare_scenario,
    parameter_descriptor,
    params_files_from_argv,
    selected_file,
    tunable_on,
    wants_help,
)
from dcv_control.ros.ros_runtime import (
    ACK_WAIT_S,
    EXECUTOR_ENV,
    PARENT_PID_ENV,
    SPIN_SLICE_S,
    NodeT,
    StopSignals,
    apply_realtime_priority,
    ensure_log_dir,
    freeze_startup_objects,
    make_executor,
    normal_scheduling,
    parent_gone,
    realtime_scheduling,
    run_node,
    spin_node,
    wait_for_acks,
)

__all__ = [
    "ACK_WAIT_S",
    "EXECUTOR_ENV",
    "PARENT_PID_ENV",
    "RUN_ID_PARAMETER",
    "SPIN_SLICE_S",
    "SYSTEM_FILE_PARAMETER",
    "BackgroundBuild",
    "Built",
    "FloatArray",
    "LiveTuning",
    "NodeT",
    "RateMeter",
    "StopSignals",
    "all_matched",
    "apply_realtime_priority",
    "check_params_file",
    "declare_node_parameters",
    "declare_plant",
    "declare_run_id",
    "declare_scenario",
    "diagnostics_msg",
    "ensure_log_dir",
    "finite_or_none",
    "force_msg",
    "freeze_startup_objects",
    "imu_msg",
    "make_executor",
    "normal_scheduling",
    "parameter_descriptor",
    "params_files_from_argv",
    "parent_gone",
    "qos_of",
    "realtime_scheduling",
    "run_node",
    "selected_file",
    "spin_node",
    "stamp_seconds",
    "steady_timer",
    "time_msg",
    "time_of",
    "tunable_on",
    "wait_for_acks",
    "wants_help",
]

FloatArray = NDArray[np.float64]


def qos_of(spec: TopicSpec) -> QoSProfile:
    """The QoS profile documented for a topic."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=(
            ReliabilityPolicy.RELIABLE
            if spec.reliability == "reliable"
            else ReliabilityPolicy.BEST_EFFORT
        ),
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL
            if spec.durability == "transient_local"
            else DurabilityPolicy.VOLATILE
        ),
    )


def time_msg(t: float) -> Time:
    """Seconds -> builtin_interfaces/Time (nanosecond rounding)."""
    ns = round(t * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def time_of(stamp: Time) -> float:
    """builtin_interfaces/Time -> seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def imu_msg(accel: float, stamp: float, frame_id: str = "payload") -> Imu:
    """Delayed accelerometer sample as sensor_msgs/Imu (linear_acceleration.x, m/s^2)."""
    msg = Imu()
    msg.header.stamp = time_msg(stamp)
    msg.header.frame_id = frame_id
    msg.linear_acceleration.x = float(accel)
    msg.orientation_covariance[0] = -1.0
    msg.angular_velocity_covariance[0] = -1.0
    return msg


def force_msg(force: float, stamp: float, frame_id: str = "crane") -> WrenchStamped:
    """Crane force as geometry_msgs/WrenchStamped (wrench.force.x, N)."""
    msg = WrenchStamped()
    msg.header.stamp = time_msg(stamp)
    msg.header.frame_id = frame_id
    msg.wrench.force.x = float(force)
    return msg


def stamp_seconds(stamp_ns: int) -> float:
    """Integer ns of a decoded stamp -> seconds, exactly as :func:`time_of` computes them."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return float(sec) + 1e-9 * float(nanosec)


def all_matched(node: Node, publisher: Any) -> bool:
    """Every subscriber of the publisher's (resolved, remapped) topic that the graph shows
    is matched by the publisher itself. A subscriber's own match event can come before the
    publisher's on a loaded machine; a volatile message published in between is lost to it."""
    return bool(publisher.get_subscription_count() >= node.count_subscribers(publisher.topic_name))


def steady_timer(node: Node, period_s: float, callback: Callable[[], None]) -> Timer:
    """A timer on the steady (wall) clock, whatever ``use_sim_time`` says.

    The nodes' timers are watchdogs and pacing (the plant's first ``/clock``, missing-sample
    timeouts, failed builds): on the ROS clock with ``use_sim_time: true`` they would wait
    for a ``/clock`` that only the plant, paced by them, publishes. Messages are stamped
    with simulation time either way.
    """
    return node.create_timer(period_s, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


def diagnostics_msg(
    name: str, level: int | bytes, message: str, values: dict[str, Any], stamp: float
) -> bytes:
    """One DiagnosticStatus (hardware_id 'sim') with the values as strings, stamped
    ``stamp`` (s): the DiagnosticArray's CDR bytes (:func:`wire.diagnostic_array`), which
    a DiagnosticArray publisher sends as they are."""
    code = level[0] if isinstance(level, bytes) else int(level)  # rclpy's constants: bytes
    status = wire.DiagnosticStatus(
        name, code, message, "sim", {k: str(v) for k, v in values.items()}
    )
    return wire.diagnostic_array(wire.seconds_to_ns(stamp), [status])


class RateMeter:
    """Counts events between two reports; ``rate()`` is events per wall second since the last."""

    def __init__(self) -> None:
        self._n = 0
        self._t0 = time.monotonic()

    def tick(self) -> None:
        """One event."""
        self._n += 1

    def rate(self) -> float:
        """Events per wall second since the previous call (and restart the count)."""
        now = time.monotonic()
        r = self._n / max(now - self._t0, 1e-9)
        self._n, self._t0 = 0, now
        return r


def finite_or_none(value: float) -> float | None:
    """The value if finite, else None."""
    return value if math.isfinite(value) else None
