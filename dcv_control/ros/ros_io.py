"""ROS plumbing shared by the nodes: QoS, parameters, message <-> numpy.

This is the only module of ``dcv_control`` besides the ``*_node`` modules that
imports rclpy; the numerical core never does.
"""

from __future__ import annotations

import array
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from numpy.typing import NDArray
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import try_shutdown
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from dcv_control.core.config import (
    NODE_PARAMETERS,
    ConfigError,
    Scenario,
    check_node_parameters,
    default_params_path,
    known_parameter_names,
    load_params_file,
    scenario_from_params,
)
from dcv_control.io.topics import TopicSpec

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
    msg.data = array.array("d", data.tobytes())  # 40x faster than a list for 4k doubles
    return msg


def array_of(msg: Float64MultiArray) -> FloatArray:
    """Float64MultiArray -> numpy array."""
    return np.asarray(msg.data, dtype=np.float64)


def stamp_seconds(stamp_ns: int) -> float:
    """Integer ns of a decoded stamp -> seconds, exactly as :func:`time_of` computes them."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return float(sec) + 1e-9 * float(nanosec)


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
        params = load_params_file(path)
        scenario_from_params(params, validate=False)
        check_node_parameters(params)
        check_ros_types(params)


def check_ros_types(params: dict[str, Any]) -> None:
    """ROS parameters are typed: an integer given for a double parameter is an error."""
    defaults = _scenario_defaults() | NODE_PARAMETERS
    for key, value in params.items():
        default = defaults.get(key)
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            raise ConfigError(
                f"parameter {key} = {value!r} must be a double: write {value}.0 "
                "(ROS 2 parameters are typed)"
            )


_INF = math.inf
_POS = (0.0, _INF)  # > 0 is checked by the model; the static range is [0, inf]
_SEED = (0, 2**31 - 1)

#: name -> (description with units, static range or None). Dynamic bounds (Hurwitz
#: conditions, grid consistency) are checked by the model, not by the descriptor.
PARAMETER_SPECS: dict[str, tuple[str, tuple[float, float] | tuple[int, int] | None]] = {
    "model.L": ("cable length (m)", _POS),
    "model.R_D": ("cable diameter (m)", _POS),
    "model.E": ("cable Young's modulus (N/m^2), unused by the linear model", _POS),
    "model.rho": ("cable linear density (kg/m)", _POS),
    "model.M0": ("crane mass (kg)", _POS),
    "model.ML": ("payload mass (kg)", _POS),
    "model.g": ("gravity (m/s^2)", _POS),
    "model.d_c": ("cable damping (N s/m^2)", _POS),
    "model.h_c": ("payload height (m)", _POS),
    "model.D_c": ("payload diameter (m)", _POS),
    "model.d_L": ("payload damping (N s/m)", _POS),
    "model.d0": ("crane damping (N s/m)", _POS),
    "model.rho_s": ("seawater density (kg/m^3)", _POS),
    "model.payload_sign": ("payload boundary sign: 'paper' (+T0 u_x(L)) or 'passive' (-)", None),
    "delay.tau": ("acoustic sensor delay (s); a whole number of grid steps", _POS),
    "gains.L0": ("observer gain at the crane ODE, Abar0 = A0 - L0 C0 (1/s)", None),
    "gains.L1": ("observer gain at the payload ODE, Abar1 = A1 - L1 C1 (1/s)", None),
    "gains.F0": ("controller gain on Z^, Ahat0 = A0 - B0 F0 (N s/m)", None),
    "gains.F1": ("controller gain on Y^, Ahat1 = A1 - B1 F1 (-)", None),
    "disturbance.enabled": ("ocean-current disturbance on/off (-)", None),
    "disturbance.scale": ("'per_mass' (f/rho, eq:5.3) or 'literal' (f added as printed)", None),
    "disturbance.P_min": ("lower bound of the surface current speed (m/s)", None),
    "disturbance.P_max": ("upper bound of the surface current speed (m/s)", None),
    "disturbance.P0": ("initial surface current speed (m/s)", None),
    "disturbance.mu": ("Gauss-Markov rate (1/s)", _POS),
    "disturbance.noise_std": ("Gauss-Markov white-noise intensity (m/s^1.5)", _POS),
    "disturbance.C_d": ("drag coefficient (-)", _POS),
    "disturbance.A_D": ("amplitude of the oscillating drag (-)", _POS),
    "disturbance.S_t": ("Strouhal number (-)", _POS),
    "disturbance.phase": ("phase angle of the oscillating drag (rad)", None),
    "disturbance.full_depth": ("depth down to which the current is P(t) (m)", _POS),
    "disturbance.bottom_fraction": ("P(L, t) = bottom_fraction P(t) (-)", (0.0, 1.0)),
    "disturbance.seed": ("disturbance random seed (-)", _SEED),
    "initial.z_amplitude": ("z(x, 0) = z_amplitude sin(pi x / L) (m/s)", None),
    "initial.w_amplitude": ("w(x, 0) = w_amplitude cos(pi x / L) (m/s)", None),
    "initial.b0": ("initial crane displacement (m)", None),
    "initial.bL": ("initial payload displacement (m)", None),
    "sim.dt": ("nominal time step (s); the grid uses dt = L/(N c), N = round(L/(c dt))", _POS),
    "sim.duration": ("run length (s of simulation time)", _POS),
    "sim.mode": ("'lockstep', 'realtime' or 'open_loop'", None),
    "sim.force_timeout": (
        "lockstep wait for the force of a step before holding the last force (wall s)",
        (1.0e-3, 3600.0),
    ),
    "sim.truth_decimation": ("full-state ground truth every this many steps (-)", (1, 10**9)),
    "sim.start_subscribers": ("step 0 waits for this many accelerometer subscribers", (0, 1000)),
    "sim.measurement_noise_std": ("accelerometer noise standard deviation (m/s^2)", _POS),
    "sim.noise_seed": ("accelerometer noise random seed (-)", _SEED),
    "controller.saturation": ("force saturation |U| <= value (N); 0 = off", _POS),
    "controller.filter_omega_c": (
        "cut-off of the low-pass Omega (rad/s); 0 = automatic (30 rad/s if eq:w holds)",
        _POS,
    ),
    "observer.payload_velocity_at_start": (
        "Y(0), start of the velocity integrated from the accelerometer (m/s); a restarted "
        "observer (first sample after step 0) starts from 0 m/s",
        None,
    ),
    "observer.accel_limit": (
        "|accelerometer| above this is physically absurd and rejected (m/s^2)",
        (1.0e-6, _INF),
    ),
    "observer.sample_timeout": (
        "wait for the sample of a step after /clock reached it before predicting without "
        "it (wall s); 0 = wait for a later sample or the step's force",
        (0.0, 3600.0),
    ),
}


def parameter_descriptor(name: str, *, read_only: bool) -> ParameterDescriptor:
    """The descriptor of a DCV parameter: description with units, static range, read_only."""
    text, bounds = PARAMETER_SPECS.get(name, (name, None))
    desc = ParameterDescriptor(description=text, read_only=read_only)
    if bounds is not None:
        lo, hi = bounds
        if isinstance(lo, int) and isinstance(hi, int):
            desc.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
        else:
            desc.floating_point_range = [
                FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
            ]
    return desc


def declare_scenario(node: Node, tunable: Sequence[str] = ()) -> Scenario:
    """Declare every scenario parameter on ``node`` and build the validated :class:`Scenario`.

    Each parameter gets a :func:`parameter_descriptor`; those not in ``tunable`` are
    read-only (a change on a running node makes no sense for it: model, grid, delay).
    Values come from ``--params-file`` overrides; defaults are those of the installed
    ``params/dcv_paper.yaml``, so a node started without a params file runs the same
    scenario as the offline runner's default.
    """
    defaults = _scenario_defaults()
    values: dict[str, Any] = {}
    for name in known_parameter_names():
        desc = parameter_descriptor(name, read_only=name not in tunable)
        values[name] = node.declare_parameter(name, defaults[name], desc).value
    return scenario_from_params(values)


def declare_node_parameters(
    node: Node, names: Sequence[str], tunable: Sequence[str] = ()
) -> dict[str, Any]:
    """Declare node-specific parameters (defaults: :data:`NODE_PARAMETERS`); their values."""
    out: dict[str, Any] = {}
    for name in names:
        desc = parameter_descriptor(name, read_only=name not in tunable)
        out[name] = node.declare_parameter(name, NODE_PARAMETERS[name], desc).value
    return check_node_parameters(out)


T = TypeVar("T")


@dataclass
class Built(Generic[T]):
    """A design built in the background: the object, what it was built for, its solve time."""

    design: T
    label: dict[str, float]
    solve_s: float


class BackgroundBuild(Generic[T]):
    """Build a replacement design (kernels, weights) in a thread; the node takes it between
    two steps. A newer request supersedes an older one still running."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._generation = 0
        self._ready: Built[T] | None = None
        self._failed: tuple[dict[str, float], str] | None = None
        self.status = "idle"
        self.running = False

    def start(self, build: Callable[[], T], label: dict[str, float]) -> None:
        """Run ``build()`` in a daemon thread."""
        with self._lock:
            self._generation += 1
            generation = self._generation
            self._ready = None
            self.status = "solving"
            self.running = True

        def work() -> None:
            t0 = time.perf_counter()
            try:
                design = build()
            except Exception as exc:  # the solver's own error, reported by the node
                with self._lock:
                    if generation == self._generation:
                        self._failed = (label, str(exc))
                        self.status = f"failed: {exc}"
                        self.running = False
                return
            with self._lock:
                if generation == self._generation:
                    self._ready = Built(design, label, time.perf_counter() - t0)
                    self.status = "ready"
                    self.running = False

        threading.Thread(target=work, name="dcv-design", daemon=True).start()

    def take(self) -> Built[T] | None:
        """The finished design, once (None while none is ready)."""
        with self._lock:
            ready, self._ready = self._ready, None
            return ready

    def take_failure(self) -> tuple[dict[str, float], str] | None:
        """(label, message) of a failed build, once."""
        with self._lock:
            failed, self._failed = self._failed, None
            return failed


def diagnostic_array(
    name: str, level: int, message: str, values: dict[str, Any], stamp: float
) -> DiagnosticArray:
    """One DiagnosticStatus (hardware_id 'sim') with the values as strings, stamped ``stamp``."""
    status = DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id="sim",
        values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
    )
    diag = DiagnosticArray(status=[status])
    diag.header.stamp = time_msg(stamp)
    return diag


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


#: Environment variable choosing the executor of a node process: ``events`` (default) or
#: ``single`` (rclpy's SingleThreadedExecutor, for comparison and debugging).
EXECUTOR_ENV = "DCV_EXECUTOR"
#: Longest a spin slice blocks (s): how soon shutdown or the end of the work is noticed.
SPIN_SLICE_S = 0.1


def make_executor(context: Context) -> Executor:
    """The executor of a node process.

    rclpy's EventsExecutor (``rclpy.experimental``) by default: ready entities are
    queued by the middleware's event callbacks and dispatched from C++, where
    SingleThreadedExecutor rebuilds and scans its wait set in Python for every callback
    (about 0.2-0.3 ms of interpreter time each, the larger part of a lockstep step).
    ``DCV_EXECUTOR=single`` selects SingleThreadedExecutor. Callbacks run one at a time
    on the spinning thread either way.
    """
    if os.environ.get(EXECUTOR_ENV, "events") == "single":
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental.events_executor import EventsExecutor

    return EventsExecutor(context=context)


def spin_node(node: Node, done: Callable[[], bool] | None = None) -> None:
    """Spin ``node`` on :func:`make_executor` until shutdown (SIGINT/SIGTERM) or ``done()``.

    Spins in slices of at most :data:`SPIN_SLICE_S` so that a shutdown from the signal
    handler or the end of the work is seen even when no callback is due.
    """
    executor = make_executor(node.context)
    executor.add_node(node)
    try:
        while node.context.ok() and not (done is not None and done()):
            executor.spin_once(timeout_sec=SPIN_SLICE_S)
    finally:
        executor.shutdown()


def run_node(node_factory: Any, argv: Sequence[str] | None = None, spin: Any = None) -> int:
    """Explicit init / spin / shutdown around a node; configuration errors exit 2.

    ``spin(node)`` defaults to :func:`spin_node`; it returns when the node's work is done.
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
        except (ValueError, ParameterException) as exc:
            print(f"{args[0] if args else 'node'}: {exc}", file=sys.stderr)
            return 2
        (spin or spin_node)(node)
    except KeyboardInterrupt:
        pass
    except rclpy.executors.ExternalShutdownException:
        pass
    finally:
        if node is not None:
            node.destroy_node()
        try_shutdown()
    return 0
