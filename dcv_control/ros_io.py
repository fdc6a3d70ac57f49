"""ROS plumbing shared by the nodes: QoS, parameters, message <-> numpy.

This is the only module of ``dcv_control`` besides the ``*_node`` modules that
imports rclpy; the numerical core never does.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from numpy.typing import NDArray
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import try_shutdown
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from dcv_control.config import (
    ConfigError,
    Scenario,
    default_params_path,
    known_parameter_names,
    load_params_file,
    scenario_from_params,
)
from dcv_control.topics import TopicSpec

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


def array_msg(values: FloatArray | Sequence[float], label: str) -> Float64MultiArray:
    """A flat Float64MultiArray with one labelled dimension."""
    data = np.ascontiguousarray(values, dtype=np.float64)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=int(data.size), stride=int(data.size))]
    msg.data = data.tolist()
    return msg


def array_of(msg: Float64MultiArray) -> FloatArray:
    """Float64MultiArray -> numpy array."""
    return np.asarray(msg.data, dtype=np.float64)


def params_file_from_argv(argv: Sequence[str]) -> str | None:
    """The ``--params-file FILE`` given after ``--ros-args`` (last one wins), if any."""
    found = None
    args = list(argv)
    for i, a in enumerate(args[:-1]):
        if a == "--params-file":
            found = args[i + 1]
    return found


def check_params_file(argv: Sequence[str]) -> None:
    """Fail early, with the offline checks' message, on a bad ``--params-file``.

    Raises ConfigError / ModelError naming the parameter (unknown key with the closest
    known name, wrong type, broken bound), before any node is created.
    """
    path = params_file_from_argv(argv)
    if path is not None:
        scenario_from_params(load_params_file(path), validate=False)


_DESCRIPTIONS: dict[str, str] = {
    "gains.L0": "observer gain at the crane ODE, Abar0 = A0 - L0 C0 (1/s)",
    "gains.L1": "observer gain at the payload ODE, Abar1 = A1 - L1 C1 (1/s)",
    "gains.F0": "controller gain on Z^, Ahat0 = A0 - B0 F0 (N s/m)",
    "gains.F1": "controller gain on Y^, Ahat1 = A1 - B1 F1 (-)",
    "delay.tau": "acoustic sensor delay (s)",
    "sim.dt": "nominal time step (s); the grid uses dt = L/(N c)",
}


def declare_scenario(node: Node) -> Scenario:
    """Declare every scenario parameter on ``node`` (descriptor with description) and
    build the validated :class:`Scenario` from their values.

    Values come from ``--params-file`` overrides; defaults are those of the installed
    ``params/dcv_paper.yaml``, so a node started without a params file runs the same
    scenario as the offline runner's default.
    """
    defaults = _scenario_defaults()
    values: dict[str, Any] = {}
    for name in known_parameter_names():
        default = defaults[name]
        desc = ParameterDescriptor(description=_DESCRIPTIONS.get(name, name))
        param = node.declare_parameter(name, default, desc)
        values[name] = param.value
    return scenario_from_params(values)


def _scenario_defaults() -> dict[str, Any]:
    defaults = _dataclass_defaults()
    defaults.update(load_params_file(default_params_path()))
    return defaults


def _dataclass_defaults() -> dict[str, Any]:
    s = Scenario()
    out: dict[str, Any] = {f"model.{k}": v for k, v in vars(s.physical).items()}
    out["model.payload_sign"] = s.payload_sign
    out["delay.tau"] = s.tau
    out.update({f"gains.{k}": v for k, v in s.gains.as_dict().items()})
    for section in ("disturbance", "initial", "sim"):
        out.update({f"{section}.{k}": v for k, v in vars(getattr(s, section)).items()})
    return out


def finite_or_none(value: float) -> float | None:
    """The value if finite, else None."""
    return value if math.isfinite(value) else None


def wants_help(argv: Sequence[str]) -> bool:
    """``--help`` among the arguments before ``--ros-args``."""
    args = list(argv)
    head = args[: args.index("--ros-args")] if "--ros-args" in args else args
    return "--help" in head or "-h" in head


def run_node(node_factory: Any, argv: Sequence[str] | None = None, spin: Any = None) -> int:
    """Explicit init / spin / shutdown around a node; configuration errors exit 2.

    ``spin(node)`` defaults to ``rclpy.spin``; it returns when the node's work is done.
    """
    args = list(sys.argv if argv is None else argv)
    try:
        check_params_file(args)
    except (ConfigError, ValueError) as exc:
        print(f"{args[0] if args else 'node'}: {exc}", file=sys.stderr)
        return 2
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = node_factory()
        except ValueError as exc:
            print(f"{args[0] if args else 'node'}: {exc}", file=sys.stderr)
            return 2
        (spin or rclpy.spin)(node)
    except KeyboardInterrupt:
        pass
    except rclpy.executors.ExternalShutdownException:
        pass
    finally:
        if node is not None:
            node.destroy_node()
        try_shutdown()
    return 0
