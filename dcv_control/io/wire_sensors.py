"""CDR bytes of the sensors' readings in the standard messages ROS users expect.

- ``position_fix`` -> ``geometry_msgs/PoseWithCovarianceStamped`` on
  ``/dcv/payload/position_fix``: ``pose.position.x`` = b_L (m), the identity orientation,
  ``covariance[0]`` = the fix's variance (m^2); the fix measures the lateral position
  only, so the other diagonal entries are -1 (not measured) and the rest 0;
- ``crane_state`` -> ``nav_msgs/Odometry`` on ``/dcv/crane/odom``: ``pose.pose.position.x``
  = b0 (m), ``twist.twist.linear.x`` = X (m/s), ``covariance[0]`` of each their variances,
  the unmeasured diagonal entries -1.

The header stamp is the reading's sample time; plant_sim publishes it, and a bag logs it,
with the control period in which it arrived (:func:`sensor_messages` also gives the
arrival time). Nothing here imports ROS.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from dcv_control.core.measurement import Measurement
from dcv_control.io.cdr import CRANE_FRAME, Packer, pack_header, seconds_to_ns
from dcv_control.io.topics import CRANE_ODOM, POSITION_FIX, TopicSpec

__all__ = ["odometry", "pose_with_covariance", "sensor_messages"]

#: The world frame the fixes and the crane's position are given in.
WORLD_FRAME = "world"


def _covariance(variance: float) -> list[float]:
    """6x6 row-major: [0] = ``variance``, the other diagonal entries -1 (not measured)."""
    cov = [0.0] * 36
    for i in range(6):
        cov[7 * i] = -1.0
    cov[0] = variance if math.isfinite(variance) else -1.0
    return cov


def pose_with_covariance(stamp_ns: int, x: float, variance: float) -> bytes:
    """``geometry_msgs/PoseWithCovarianceStamped``: position (x, 0, 0) in m, identity
    orientation, covariance[0] = ``variance`` (m^2), frame ``world``."""
    p = Packer()
    pack_header(p, stamp_ns, WORLD_FRAME)
    p.f64s([float(x), 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, *_covariance(variance)])
    return bytes(p.buf)


def odometry(stamp_ns: int, x: float, v: float, var_x: float, var_v: float) -> bytes:
    """``nav_msgs/Odometry`` of the crane: position x (m) and velocity v (m/s) along the
    lateral axis, their variances (m^2, m^2/s^2); frame ``world``, child frame ``crane``."""
    p = Packer()
    pack_header(p, stamp_ns, WORLD_FRAME)
    p.string(CRANE_FRAME)
    p.f64s([float(x), 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, *_covariance(var_x)])
    p.f64s([float(v), 0.0, 0.0, 0.0, 0.0, 0.0, *_covariance(var_v)])
    return bytes(p.buf)


def _variance(m: Measurement, i: int) -> float:
    return m.variance[i] if m.variance else math.nan


def sensor_messages(measurements: Iterable[Measurement]) -> list[tuple[TopicSpec, int, bytes]]:
    """(topic, log time = arrival time in ns, CDR) of the readings that have a standard
    message (``position_fix``, ``crane_state``); others are in the accel batch only."""
    out: list[tuple[TopicSpec, int, bytes]] = []
    for m in measurements:
        stamp, arrival = seconds_to_ns(m.sample_time), seconds_to_ns(m.arrival_time)
        if m.sensor == "position_fix":
            out.append(
                (POSITION_FIX, arrival, pose_with_covariance(stamp, m.value[0], _variance(m, 0)))
            )
        elif m.sensor == "crane_state" and len(m.value) >= 2:
            data = odometry(stamp, m.value[0], m.value[1], _variance(m, 0), _variance(m, 1))
            out.append((CRANE_ODOM, arrival, data))
    return out
