"""CDR bytes of the sensors' readings in the standard messages ROS users expect.

- ``position_fix`` -> ``geometry_msgs/PoseWithCovarianceStamped`` on
  ``/dcv/payload/position_fix``: ``pose.position.x`` = b_L (m), the identity orientation,
  ``covariance[0]`` = the fix's variance (m^2); the fix measures the lateral position
  only, so the other diagonal entries are -1 (not measured) and the rest 0;
- ``crane_state`` -> ``nav_msgs/Odometry`` on ``/dcv/crane/odom``: ``pose.pose.position.x``
  = b0 (m), ``twist.twist.linear.x`` = X (m/s), ``covariance[0]`` of each their variances,
  the unmeasured diagonal entries -1;
- the payload accelerometer -> ``sensor_msgs/Imu`` on ``/dcv/payload/imu``
  (:class:`PeriodSensors`): once per control period its newest sample, stamped at its
  sample time t_k - tau, ``linear_acceleration_covariance[0]`` the white-noise variance
  of one sample (:func:`accelerometer_variance`), no orientation and no angular velocity
  (their covariance[0] = -1).

The header stamp is the reading's sample time; plant_sim publishes it, and a bag logs it,
with the control period in which it arrived (:func:`sensor_messages` also gives the
arrival time). Nothing here imports ROS.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from dcv_control.core.config import Scenario
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.measurement import Measurement
from dcv_control.io.cdr import CRANE_FRAME, Packer, pack_header, seconds_to_ns
from dcv_control.io.topics import CRANE_ODOM, PAYLOAD_IMU, POSITION_FIX, TopicSpec
from dcv_control.io.wire_std import imu
from dcv_control.io.wire_typed import AccelBatch

__all__ = [
    "PeriodSensors",
    "accelerometer_variance",
    "imu_messages",
    "odometry",
    "pose_with_covariance",
    "sensor_messages",
]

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


def accelerometer_variance(scenario: Scenario, dt: float) -> float:
    """The white-noise variance of one accelerometer sample (m^2/s^4): ``noise_density^2 /
    dt`` + ``quantisation^2 / 12`` (rounding to a multiple of it) +
    ``sim.measurement_noise_std^2`` (the plant's legacy noise). The bias and its random
    walk are not white and not in it (the ``kalman`` estimator estimates them).

    Parameters
    ----------
    scenario : the plant's scenario (``accelerometer.*``, ``sim.measurement_noise_std``).
    dt : the step between samples (s), > 0.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"accelerometer_variance: dt = {dt!r} s must be positive")
    cfg = scenario.accelerometer
    white = float(cfg.noise_density) ** 2 / dt
    return white + float(cfg.quantisation) ** 2 / 12.0 + scenario.sim.measurement_noise_std**2


def imu_messages(
    batch: AccelBatch, dt: float, n_delay: int, variance: float, start_time: float = 0.0
) -> list[tuple[TopicSpec, int, bytes]]:
    """(``/dcv/payload/imu``, log time = the batch's stamp, CDR) of the batch's newest
    sample taken at or after the run's start that is not lost (NaN); none if it has no
    such sample.

    Parameters
    ----------
    batch : the period's batch; sample i arrived at step ``k_sample + i``.
    dt : the grid step (s).
    n_delay : the accelerometer's delay in steps: the sample arriving at step k was taken
        at (k - n_delay) dt.
    variance : ``linear_acceleration_covariance[0]`` (m^2/s^4).
    start_time : the run's first instant t_0 (s, ``sim.start_time``): step k is at
        t_0 + k dt.
    """
    for i in range(len(batch.samples) - 1, -1, -1):
        k_taken = batch.k_sample + i - n_delay
        a = float(batch.samples[i])
        if k_taken < 0:
            break
        if math.isfinite(a):
            stamp = seconds_to_ns(start_time + k_taken * dt)
            return [(PAYLOAD_IMU, batch.stamp_ns, imu(stamp, a, accel_variance=variance))]
    return []


class PeriodSensors:
    """The standard messages of one period's batch: the sensors' readings
    (:func:`sensor_messages`) and the accelerometer's ``/dcv/payload/imu``
    (:func:`imu_messages`), what plant_sim publishes and an offline bag records.

    Parameters
    ----------
    plant : the plant's scenario (its ``accelerometer.*``: the variance; its
        ``sim.start_time``: the stamps).
    grid : the model's grid (the batch's steps and the delay).
    """

    def __init__(self, plant: Scenario, grid: CharacteristicGrid) -> None:
        self.dt, self.n_delay = float(grid.dt), int(grid.n_delay)
        self.variance = accelerometer_variance(plant, self.dt)
        self.start_time = float(plant.sim.start_time)

    def messages(self, batch: AccelBatch) -> list[tuple[TopicSpec, int, bytes]]:
        """(topic, log time in ns, CDR) of the batch's readings, the IMU sample last."""
        out = sensor_messages(batch.measurements)
        return out + imu_messages(batch, self.dt, self.n_delay, self.variance, self.start_time)
