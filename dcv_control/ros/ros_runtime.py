"""The life of a DCV node process: its executor, the spin loop and the stop signals,
scheduling (realtime priority, the garbage collector at start-up), the acknowledgements
at its normal end, and :func:`run_node` around it all (configuration errors exit 2).
"""

from __future__ import annotations

import gc
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, MutableMapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.duration import Duration as RclpyDuration
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import try_shutdown

from dcv_control.core.config import DCV_NODES, ConfigError
from dcv_control.ros.ros_params import check_params_file

__all__ = [
    "ACK_WAIT_S",
    "EXECUTOR_ENV",
    "PARENT_PID_ENV",
    "SPIN_SLICE_S",
    "NodeT",
    "StopSignals",
    "apply_realtime_priority",
    "ensure_log_dir",
    "freeze_startup_objects",
    "make_executor",
    "normal_scheduling",
    "parent_gone",
    "realtime_scheduling",
    "run_node",
    "spin_node",
    "wait_for_acks",
]

NodeT = TypeVar("NodeT", bound=Node)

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
    (a wait-set rebuild per callback, the larger part of a lockstep step).
    ``DCV_EXECUTOR=single`` selects SingleThreadedExecutor. Callbacks run one at a time
    on the spinning thread either way.
    """
    if os.environ.get(EXECUTOR_ENV, "events") == "single":
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental.events_executor import EventsExecutor

    return EventsExecutor(context=context)


#: Environment variable holding the pid of the ``dcv-run`` that started a node process.
PARENT_PID_ENV = "DCV_PARENT_PID"


def parent_gone() -> bool:
    """True if this process was started by ``dcv-run`` (:data:`PARENT_PID_ENV`) and that
    process is no longer its parent (it died; the fallback of the parent-death signal)."""
    parent = os.environ.get(PARENT_PID_ENV, "")
    return parent.isdigit() and os.getppid() != int(parent)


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
    nodes' modules loaded that is long enough to take a control period whenever the loop's
    survivors trigger one. Frozen, a full collection walks only what the loop allocated
    since.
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
