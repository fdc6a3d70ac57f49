"""ROS plumbing shared by the nodes: QoS, parameters (the scenario's, the plant's own
``plant.*``), message <-> numpy.

This is the only module of ``dcv_control`` besides the ``*_node`` modules that
imports rclpy; the numerical core never does.
"""

from __future__ import annotations

import gc
import itertools
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, MutableMapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from numpy.typing import NDArray
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.context import Context
from rclpy.duration import Duration as RclpyDuration
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.timer import Timer
from rclpy.utilities import try_shutdown
from sensor_msgs.msg import Imu

from dcv_control.core.config import (
    DCV_NODES,
    ConfigError,
    Scenario,
    check_node_parameters,
    known_parameter_names,
    load_params_file,
    scenario_from_params,
)
from dcv_control.core.parameters import ParameterValue
from dcv_control.core.schema import PLANT_PREFIX, PLANT_SCHEMA, SCHEMA, plant_parameter_names
from dcv_control.io import wire
from dcv_control.io.topics import TopicSpec
from dcv_plant_sim.core.mismatch import plant_scenario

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


def params_files_from_argv(argv: Sequence[str]) -> list[str]:
    """Every ``--params-file FILE`` given after ``--ros-args``, in order (later files win,
    as rcl layers them)."""
    args = list(argv)
    return [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--params-file"]


SYSTEM_FILE_PARAMETER = "system.file"


def selected_file(argv: Sequence[str], node: str | None = None) -> str:
    """``system.file`` of the ``--params-file`` files in ``argv`` (later files win) or of a
    ``-p system.file:=FILE`` ('' if none sets it, or a file does not load: the node's own
    check then reports it): which node class an executable starts. Here, not in
    ``general_nodes``: the DCV nodes' executables call it before they import the
    general nodes, whose imports include ``scipy.signal`` (~0.9 s)."""
    value = ""
    for path in params_files_from_argv(argv):
        try:
            value = str(load_params_file(path, node).get(SYSTEM_FILE_PARAMETER, value))
        except ValueError:
            return ""
    for flag, arg in itertools.pairwise(argv):  # -p system.file:=FILE wins
        if flag in ("-p", "--param") and arg.startswith(SYSTEM_FILE_PARAMETER + ":="):
            value = arg.split(":=", 1)[1].strip("'\"")
    return value


def check_params_file(argv: Sequence[str], node: str | None = None) -> None:
    """Fail early, with the offline checks' message, on a bad ``--params-file``.

    Every file is checked on its own (the message names it) and the layered result as the
    node will see it (the sections of ``node`` and ``/**``). Raises ConfigError /
    ModelError naming the parameter (unknown key with the closest known name, wrong type,
    broken bound), before any node is created.
    """
    layered: dict[str, Any] = {}
    for path in params_files_from_argv(argv):
        params = load_params_file(path, node)
        check_node_parameters(params)
        layered.update(params)
    if layered:
        scenario_from_params(layered, validate=False)
        plant_scenario(layered)  # the plant's own values (plant.*), if any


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


def tunable_on(node_name: str) -> tuple[str, ...]:
    """The parameters the schema marks live-tunable on ``node_name``."""
    return tuple(n for n, spec in SCHEMA.items() if node_name in spec.tunable)


def parameter_descriptor(name: str, *, read_only: bool) -> ParameterDescriptor:
    """The descriptor of a DCV parameter from the schema: description with units, static
    range (or the allowed strings), read_only."""
    spec = SCHEMA[name] if name in SCHEMA else PLANT_SCHEMA[name]
    text = spec.description + (f" ({spec.unit})" if spec.unit != "-" else "")
    if spec.choices is not None:
        text += f"; one of {', '.join(spec.choices)}"
    desc = ParameterDescriptor(description=text, read_only=read_only)
    if spec.bounds is not None:
        lo, hi = spec.bounds
        if spec.kind == "integer":
            hi_int = 2**63 - 1 if math.isinf(hi) else int(hi)
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=hi_int, step=1)]
        else:
            desc.floating_point_range = [
                FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
            ]
    return desc


def declare_scenario(node: Node, tunable: Sequence[str] = ()) -> Scenario:
    """Declare every scenario parameter on ``node`` and build the validated :class:`Scenario`.

    Each parameter gets a :func:`parameter_descriptor`; those not in ``tunable`` are
    read-only (a change on a running node makes no sense for it: model, grid, delay).
    Values come from ``--params-file`` overrides; defaults are the schema's (the values of
    ``params/dcv_paper.yaml``), so a node started without a params file runs the same
    scenario as the offline runner's default.
    """
    values: dict[str, Any] = {}
    for name in known_parameter_names():
        desc = parameter_descriptor(name, read_only=name not in tunable)
        values[name] = node.declare_parameter(name, SCHEMA[name].default, desc).value
    return scenario_from_params(values)


def declare_plant(node: Node, scenario: Scenario) -> Scenario:
    """Declare the plant's own parameters ``plant.<name>`` (read-only; default: the model's
    ``<name>``, declared by :func:`declare_scenario` before) and build the plant's scenario.

    Returns ``scenario`` itself when no value differs from the model's; else the plant's
    scenario on its own grid (:func:`dcv_plant_sim.core.mismatch.plant_scenario`).
    Raises ConfigError / ModelError naming the ``plant.*`` parameter.
    """
    model = {n: node.get_parameter(n).value for n in known_parameter_names()}
    values: dict[str, Any] = {}
    for name in plant_parameter_names():
        key = PLANT_PREFIX + name
        desc = parameter_descriptor(key, read_only=True)
        values[key] = node.declare_parameter(key, model[name], desc).value
    if all(values[PLANT_PREFIX + n] == model[n] for n in plant_parameter_names()):
        return scenario
    own = plant_scenario(model | values)
    assert own is not None  # values has plant.* entries
    return own


def declare_node_parameters(
    node: Node, names: Sequence[str], tunable: Sequence[str] = ()
) -> dict[str, Any]:
    """Declare node-specific parameters (defaults: the schema's); their checked values.

    Raises ConfigError naming a parameter of the wrong type, out of range, or (for
    ``controller.law``) not a registered law, listing the known ones.
    """
    out: dict[str, Any] = {}
    for name in names:
        desc = parameter_descriptor(name, read_only=name not in tunable)
        out[name] = node.declare_parameter(name, SCHEMA[name].default, desc).value
    checked = check_node_parameters(out)
    return {name: checked[name] for name in names}


T = TypeVar("T")
NodeT = TypeVar("NodeT", bound=Node)


@dataclass
class Built(Generic[T]):
    """A design built in the background: the object, what it was built for, its solve time."""

    design: T
    label: dict[str, Any]
    solve_s: float


class BackgroundBuild(Generic[T]):
    """Build a replacement design (kernels, weights) in a thread; the node takes it between
    two steps. A newer request supersedes an older one still running."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._generation = 0
        self._ready: Built[T] | None = None
        self._failed: tuple[dict[str, Any], str] | None = None
        self.status = "idle"
        self.running = False

    def start(self, build: Callable[[], T], label: dict[str, Any]) -> None:
        """Run ``build()`` in a daemon thread."""
        with self._lock:
            self._generation += 1
            generation = self._generation
            self._ready = None
            self.status = "solving"
            self.running = True

        def work() -> None:
            normal_scheduling()  # a solve of seconds must not compete with the loop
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

    def take_failure(self) -> tuple[dict[str, Any], str] | None:
        """(label, message) of a failed build, once."""
        with self._lock:
            failed, self._failed = self._failed, None
            return failed


class LiveTuning(Generic[T]):
    """Live tuning of a node's design, shared by the observer and the controller.

    A change of the tunable parameters is screened (cheap model checks; rejected with
    their message), then the new design is built in the background while the running one
    keeps working, swapped in between two steps (:meth:`take`), or, if the full build
    fails, the parameters are set back to the running values (:meth:`check_failure`).

    Parameters
    ----------
    node : the node whose parameters these are (for logging and the revert).
    running : the tunable values the running design was built with.
    """

    def __init__(self, node: Node, running: dict[str, ParameterValue]) -> None:
        self.node = node
        self.running = dict(running)
        self.requested = dict(running)
        self.build: BackgroundBuild[T] = BackgroundBuild()
        self.status = "ok"
        self.solve_s = 0.0
        self.swap_step: int | None = None
        self.swaps = 0
        self.errors = 0

    def request(
        self,
        changes: dict[str, ParameterValue],
        screen: Callable[[dict[str, ParameterValue]], None],
        make: Callable[[dict[str, ParameterValue]], T],
    ) -> SetParametersResult:
        """Accept or reject ``changes``; start the build of the accepted set."""
        wanted = self.requested | changes
        if not changes or wanted == self.requested:
            return SetParametersResult(successful=True)
        try:
            screen(wanted)
        except ValueError as exc:  # ModelError, LawError, ConfigError
            return SetParametersResult(successful=False, reason=str(exc))
        self.requested = wanted
        self.build.start(lambda: make(wanted), wanted)
        self.status = "solving"
        self.node.get_logger().info(f"{changes} accepted; building the design in the background")
        return SetParametersResult(successful=True)

    def take(self, k: int, dt: float) -> T | None:
        """Before step k: the finished design, once (None while none is ready)."""
        built = self.build.take()
        if built is None:
            return None
        self.running = dict(built.label)
        self.swap_step = k
        self.swaps += 1
        self.status = "ok"
        self.solve_s = built.solve_s
        self.node.get_logger().info(
            f"{built.label} swapped in at step {k} (t = {k * dt:.6f} s; built in "
            f"{built.solve_s:.3f} s)"
        )
        return built.design

    def check_failure(self) -> bool:
        """A background build failed: keep the running design, set the parameters back.
        Returns True if that happened."""
        failed = self.build.take_failure()
        if failed is None:
            return False
        label, message = failed
        self.status = f"failed: {message}"
        self.errors += 1
        self.node.get_logger().error(f"{label} rejected by the design: {message}")
        self.requested = dict(self.running)
        self.node.set_parameters([Parameter(n, value=v) for n, v in self.running.items()])
        return True

    def values(self) -> dict[str, Any]:
        """Figures for ``/diagnostics``."""
        return {
            "kernel_status": self.status,
            "kernel_solve_s": f"{self.solve_s:.3f}",
            "swap_step": self.swap_step if self.swap_step is not None else "",
            "swaps": self.swaps,
        }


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


#: Environment variable holding the pid of the ``dcv-run`` that started a node process.
PARENT_PID_ENV = "DCV_PARENT_PID"
#: String parameter of every node: the run it belongs to (set by ``dcv-run``; "" = any).
RUN_ID_PARAMETER = "run_id"


def parent_gone() -> bool:
    """True if this process was started by ``dcv-run`` (:data:`PARENT_PID_ENV`) and that
    process is no longer its parent (it died; the fallback of the parent-death signal)."""
    parent = os.environ.get(PARENT_PID_ENV, "")
    return parent.isdigit() and os.getppid() != int(parent)


def declare_run_id(node: Node) -> str:
    """Declare the read-only string parameter ``run_id`` and return its value."""
    desc = ParameterDescriptor(
        description="run id set by dcv-run; messages of other runs are dropped ('' = accept all)",
        read_only=True,
    )
    return str(node.declare_parameter(RUN_ID_PARAMETER, "", desc).value)


def ensure_log_dir(env: MutableMapping[str, str]) -> str:
    """Point ``ROS_LOG_DIR`` at a writable directory if rcl's default is not writable.

    rcl logs to ``ROS_LOG_DIR``, else ``ROS_HOME/log``, else ``~/.ros/log``, and fails to
    initialise if it cannot create that directory (e.g. ``HOME`` not writable). Then
    ``<tmp>/dcv_crane-ros-log-<uid>`` is used. Returns a note for stderr ("" if unchanged).
    """
    if env.get("ROS_LOG_DIR"):
        return ""
    home = env.get("ROS_HOME") or os.path.join(env.get("HOME") or os.path.expanduser("~"), ".ros")
    log = Path(home) / "log"
    try:
        log.mkdir(parents=True, exist_ok=True)
        if os.access(log, os.W_OK | os.X_OK):
            return ""
    except OSError:
        pass
    import tempfile

    fallback = Path(tempfile.gettempdir()) / f"dcv_crane-ros-log-{os.getuid()}"
    fallback.mkdir(mode=0o700, exist_ok=True)
    env["ROS_LOG_DIR"] = str(fallback)
    return f"{log} is not writable; ROS logs go to ROS_LOG_DIR={fallback}"


def spin_node(node: Node, done: Callable[[], bool] | None = None) -> None:
    """Spin ``node`` on :func:`make_executor` until shutdown (SIGINT/SIGTERM) or ``done()``.

    Spins in slices of at most :data:`SPIN_SLICE_S` so that a shutdown from the signal
    handler or the end of the work is seen even when no callback is due; a node started
    by ``dcv-run`` also stops when that parent has died (:func:`parent_gone`).
    """
    executor = make_executor(node.context)
    executor.add_node(node)
    StopSignals.spinning = True
    try:
        while node.context.ok() and not (done is not None and done()):
            if StopSignals.signum is not None:
                break
            executor.spin_once(timeout_sec=SPIN_SLICE_S)
            if parent_gone():
                node.get_logger().warning("dcv-run (the parent process) is gone; stopping")
                break
    finally:
        StopSignals.spinning = False
        executor.shutdown()


class _Stop(BaseException):
    """Raised by the stop handler outside the spin loop (start-up): unwinds to run_node."""


class StopSignals:
    """SIGINT/SIGTERM/SIGHUP of a node process, handled between two spin slices.

    rclpy's own handler shuts the context down at once, so a callback running at that
    moment fails to publish (``[FATAL] Exception in 'subscriptions' callback`` and a
    traceback). Instead the signal is noted; :func:`spin_node` sees it after the slice
    and returns, and the node is destroyed in order. Before the node spins (kernel
    solves at start-up) the signal unwinds at once.
    """

    signum: int | None = None
    spinning = False

    @classmethod
    def install(cls) -> None:
        """Install the handlers (main thread only)."""
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
                signal.signal(sig, cls._note)

    @classmethod
    def _note(cls, signum: int, _frame: Any) -> None:
        if cls.signum is None:
            cls.signum = signum
        if not cls.spinning:
            raise _Stop


def realtime_scheduling(priority: int) -> str | None:
    """Run every thread of this process (the executor's and the middleware's receive
    threads) under ``SCHED_FIFO`` at ``priority`` (1-99).

    A woken FIFO thread preempts every normal one at once, so the loop's deliveries no
    longer wait behind other processes (the recorder, a build, another user's job).
    Threads started later inherit it; :func:`normal_scheduling` takes a background
    thread back out. The kernel still keeps 5 % of each second for normal threads
    (``sched_rt_runtime_us``). Returns None, or why it could not (e.g. no permission: the
    threads keep normal scheduling).
    """
    if not 1 <= priority <= 99:
        raise ValueError(f"sim.realtime_priority = {priority} must be in [1, 99]")
    try:
        tasks = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError as exc:
        return f"sim.realtime_priority {priority} not applied: {exc}"
    param = os.sched_param(priority)
    try:
        for tid in tasks:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
    except OSError as exc:  # PermissionError without CAP_SYS_NICE
        return f"sim.realtime_priority {priority} not applied (normal scheduling): {exc}"
    return None


def normal_scheduling() -> None:
    """The calling thread back to normal (``SCHED_OTHER``) scheduling; no-op if it is."""
    if os.sched_getscheduler(0) != os.SCHED_OTHER:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def apply_realtime_priority(node: Node) -> None:
    """:func:`realtime_scheduling` for a node of a realtime run with
    ``sim.realtime_priority`` > 0 (a warning in its log if it cannot)."""
    scenario = getattr(node, "scenario", None)
    sim = getattr(scenario, "sim", None)
    if sim is None or sim.mode != "realtime" or sim.realtime_priority <= 0:
        return
    note = realtime_scheduling(int(sim.realtime_priority))
    if note:
        node.get_logger().warning(note)
    else:
        node.get_logger().info(f"SCHED_FIFO priority {sim.realtime_priority}")


#: Longest wait (s) at a node's normal end for its subscribers to acknowledge everything.
ACK_WAIT_S = 5.0


def wait_for_acks(node: Node, timeout_s: float = ACK_WAIT_S) -> list[str]:
    """At a node's normal end, wait until every reliable subscriber (a lagging recorder)
    has acknowledged all it was sent, at most ``timeout_s`` in all: a process that exits
    at once can take its unacknowledged messages along (seen once: a realtime run's
    recorder lacked the plant's last 3 ms, the likely cause). Returns the topics still
    unacknowledged (logged)."""
    end = time.monotonic() + timeout_s
    late = []
    for pub in list(node.publishers):
        if pub.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
            continue
        left = max(0.0, end - time.monotonic())
        if not pub.wait_for_all_acked(RclpyDuration(seconds=left)):
            late.append(pub.topic_name)
    if late:
        node.get_logger().warning(
            f"not acknowledged within {timeout_s:g} s by every subscriber: {', '.join(late)}"
        )
    return late


def freeze_startup_objects() -> None:
    """Exempt what start-up left alive (modules, kernels, the node) from the cyclic
    garbage collector (``gc.collect()`` then ``gc.freeze()``).

    A full (generation 2) collection walks every tracked object: with rclpy and the
    nodes' modules loaded that is ~36,000 objects and 18-26 ms here (measured under load),
    all of it inside one control period whenever the loop's survivors trigger one. Frozen,
    a full collection walks only what the loop allocated since (~0.003 ms measured).
    """
    gc.collect()
    gc.freeze()


def run_node(
    node_factory: Callable[[], NodeT],
    argv: Sequence[str] | None = None,
    spin: Callable[[NodeT], None] | None = None,
) -> int:
    """Explicit init / spin / shutdown around a node; configuration errors exit 2.

    ``spin(node)`` defaults to :func:`spin_node`; it returns when the node's work is done
    or on SIGINT, SIGTERM or SIGHUP (:class:`StopSignals`; exit code 0).
    """
    args = list(sys.argv if argv is None else argv)
    exe = Path(args[0]).name if args else ""
    name = args[0] if args else "node"
    try:
        check_params_file(args, exe if exe in DCV_NODES else None)
    except (ConfigError, ValueError) as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return 2
    note = ensure_log_dir(os.environ)
    if note:
        print(f"{name}: {note}", file=sys.stderr)
    node = None
    try:
        StopSignals.install()
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        try:
            node = node_factory()
        except (ValueError, ParameterException) as exc:
            print(f"{name}: {exc}", file=sys.stderr)
            return 2
        freeze_startup_objects()
        apply_realtime_priority(node)
        (spin or spin_node)(node)
        if StopSignals.signum is None and node.context.ok():
            wait_for_acks(node)  # the work is done: deliver its last messages
    except (KeyboardInterrupt, _Stop, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        StopSignals.spinning = False
        if node is not None:
            node.destroy_node()
        try_shutdown()
    return 0
