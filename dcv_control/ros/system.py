"""``dcv-run``: plant, observer and controller as a ROS system, recorded to an MCAP bag.

Two ways to host the nodes:

- ``--mode processes`` (default): three processes started exactly as ``ros2 run`` would
  start them (``<prefix>/lib/dcv_crane/<exe>`` with ``prefix`` from
  ``ament_index_python.get_package_prefix('dcv_crane')``, ``--ros-args --params-file``),
  plus the recorder node in this process.
- ``--mode composed``: the three nodes and the recorder in one process, one executor.

The recorder (and in composed mode the nodes) spin on
:func:`dcv_control.ros.ros_io.make_executor`, like the node processes.

Lockstep by default (``sim.mode`` in the params file). Model mismatch: ``--plant-params
FILE`` (repeatable, later files win, as ``dcv-sim --plant-params``) gives plant_sim alone
the plant's own values, as ``plant.*`` parameters in a ``/**/plant_sim`` section of the
merged params file; the observer and the controller keep the model's. They are checked
before anything starts (errors name the parameter) and recorded in the bag (``plant.*``
custom_data). The recorder subscribes to every
topic of :mod:`dcv_control.io.topics` (reliable, keep-all) and writes the raw CDR bytes with
the latest ``/clock`` time as the bag timestamp; ``/dcv/observer/state`` (33 kB, one per
control period) is recorded every ``sim.truth_decimation`` steps, like the offline runner. At the
end the summary (``dcv-analyze``) is printed and, with ``--plots``, figures are written.

Supervision (``docs/faults.md``): a node that exits before the end fails the run, naming
it and its signal or exit code (exit 1; the bag is closed, ``complete: false``);
SIGINT/SIGTERM/SIGHUP stop and reap the nodes (exit 128 + n); the nodes die with this
process (parent-death signal, and a poll of ``os.getppid()``); ``--wall-timeout``. Each
run has a run id (ROS parameter ``run_id``); another system found on the ROS domain at
start-up is refused.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import json
import math
import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterEvent
from rclpy.context import Context
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from dcv_control.core.config import (
    ConfigError,
    ParamsPaths,
    Scenario,
    load_params_file,
    load_params_files,
    scenario_from_params,
)
from dcv_control.core.general.roles import GeneralSetup, setup_from_file
from dcv_control.core.model import ModelError
from dcv_control.core.schema import PLANT_PREFIX
from dcv_control.io import topics, wire
from dcv_control.io.recording import BagRecorder, RecordingError, check_output_path
from dcv_control.io.scenario_record import scenario_custom_data
from dcv_control.ros import interfaces
from dcv_control.ros.ros_io import (
    PARENT_PID_ENV,
    RUN_ID_PARAMETER,
    ensure_log_dir,
    freeze_startup_objects,
    make_executor,
    steady_timer,
)
from dcv_plant_sim.apps.runner import completeness_data
from dcv_plant_sim.core.bounds import check_run_resources
from dcv_plant_sim.core.mismatch import plant_overrides_from_files, plant_scenario

MESSAGE_CLASSES: dict[str, Any] = {
    "rosgraph_msgs/msg/Clock": Clock,
    "sensor_msgs/msg/Imu": Imu,
    "geometry_msgs/msg/WrenchStamped": WrenchStamped,
    "diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray,
    "rcl_interfaces/msg/ParameterEvent": ParameterEvent,
    **interfaces.MESSAGE_CLASSES,
}
EXECUTABLES = ("plant_sim", "observer", "controller")
#: Signals that stop a run: the children are stopped and reaped, the bag is closed.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: prctl option: the signal a process gets when its parent dies (linux/prctl.h).
PR_SET_PDEATHSIG = 1
#: Name prefix of the node by which a running dcv-run is found on its domain.
MARKER_PREFIX = "dcv_run_"
#: Topics on which a publisher means that another system is running (in the namespace).
ISOLATION_TOPICS = (topics.CLOCK, topics.ACCEL, topics.FORCE)
#: Discovery time before the check for another system on the domain (wall s).
DISCOVERY_WAIT_S = 3.0
#: Exit code of dcv-run when a node died or the run did not finish.
EXIT_RUN_FAILED = 1


class SystemRunError(ValueError):
    """The system could not be started or did not finish."""

    bag_note: str = ""


class ChildExitError(SystemRunError):
    """A node exited (or was killed) before the end of the run."""


class RunInterruptedError(SystemRunError):
    """dcv-run got SIGINT, SIGTERM or SIGHUP; the nodes were stopped."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(f"stopped by {signal.Signals(signum).name}; the nodes were stopped")


#: Topics whose publishers the recorder must have matched before it subscribes to the
#: accelerometer batch (closed loop); the plant starts only once the batch has its
#: subscribers (``sim.start_subscribers``), so no message of these is lost to a late match.
RECORDER_GATE_CLOSED_LOOP = (
    topics.CLOCK,
    topics.TRUTH,
    topics.TRUTH_STATE,
    topics.FORCE,
    topics.ESTIMATE,
    topics.ESTIMATE_PHYSICAL,
)
RECORDER_GATE_OPEN_LOOP = (topics.CLOCK, topics.TRUTH, topics.TRUTH_STATE)
#: The gate of a general system (``--system``): its batch is subscribed last.
RECORDER_GATE_GENERAL = (
    topics.CLOCK,
    topics.TRUTH,
    topics.GENERAL_TRUTH_STATE,
    topics.FORCE,
    topics.GENERAL_ESTIMATE,
)


class RecorderNode(Node):
    """Subscribes to every DCV topic and writes raw CDR to a :class:`BagRecorder`.

    The accelerometer batch is subscribed last, once every publisher of the gate topics
    (:data:`RECORDER_GATE_CLOSED_LOOP`, or the open-loop set) is matched: the plant waits
    for the batch's subscribers before its first step, so the recorder has matched the
    controller's force and the observer's estimates by then (a late match of a volatile
    topic would lose its first messages).

    In a ``namespace`` it subscribes to the system's names there
    (:func:`~dcv_control.io.topics.system_topic_name`) and keeps only the parameter events
    of nodes in that namespace: a system in another namespace on the domain is not recorded.
    """

    def __init__(
        self,
        recorder: BagRecorder | None,
        *,
        estimate_every: int,
        context: Context | None = None,
        closed_loop: bool = True,
        namespace: str = "/",
        general: bool = False,
    ) -> None:
        super().__init__("dcv_recorder", context=context, namespace=namespace)
        #: the DCV's topics, or a general system's (``dcv-run --system``)
        self.topic_set = topics.GENERAL_SYSTEM_TOPICS if general else topics.ALL_TOPICS
        self.batch = topics.GENERAL_BATCH if general else topics.ACCEL_BATCH
        self.estimate = topics.GENERAL_ESTIMATE if general else topics.ESTIMATE
        self.system_namespace = topics.normalise_namespace(namespace)
        self.strangers = 0  # parameter events of nodes outside the namespace (not recorded)
        #: None until the bag is created (messages before that are counted, not written)
        self.recorder = recorder
        self.now_ns = 0
        self.estimate_every = max(1, estimate_every)
        self.received: dict[str, int] = {t.name: 0 for t in self.topic_set}
        self.matched: dict[str, int] = {t.name: 0 for t in self.topic_set}
        self.gate: tuple[topics.TopicSpec, ...] = (
            RECORDER_GATE_CLOSED_LOOP if closed_loop else RECORDER_GATE_OPEN_LOOP
        )
        if general:
            self.gate = RECORDER_GATE_GENERAL
        for spec in self.topic_set:
            if spec.name != self.batch.name:
                self._subscribe(spec)
        self._gate_timer = steady_timer(self, 0.005, self._open_gate)

    def _subscribe(self, spec: topics.TopicSpec) -> None:
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_ALL,
            reliability=(
                ReliabilityPolicy.RELIABLE
                if spec.reliability == "reliable"
                else ReliabilityPolicy.BEST_EFFORT
            ),
        )

        def on_matched(status: Any) -> None:
            self.matched[spec.name] = int(status.current_count)

        events = SubscriptionEventCallbacks(matched=on_matched)
        self.create_subscription(
            MESSAGE_CLASSES[spec.msgtype],
            topics.system_topic_name(spec, self.system_namespace),
            self._writer_for(spec),
            qos,
            raw=True,
            event_callbacks=events,
        )

    def _open_gate(self) -> None:
        """Subscribe to the batch once every gate topic has a matched publisher."""
        if all(self.matched[t.name] >= 1 for t in self.gate):
            self._gate_timer.cancel()
            self.destroy_timer(self._gate_timer)
            self._subscribe(self.batch)

    def _writer_for(self, spec: topics.TopicSpec) -> Any:
        def write(data: bytes) -> None:
            self.on_message(spec, data)

        return write

    def on_message(self, spec: topics.TopicSpec, data: bytes) -> None:
        """Write one message (decimating the full estimate)."""
        index = self.received[spec.name]
        self.received[spec.name] = index + 1
        if spec.name == topics.CLOCK.name:
            self.now_ns = wire.decode_clock(data)
        if spec.name == self.estimate.name and index % self.estimate_every:
            return
        if spec.name == topics.PARAMETER_EVENTS.name and not self._own_event(data):
            self.strangers += 1
            return
        if self.recorder is not None and not self.recorder.closed:
            self.recorder.write(spec, self.now_ns, data)

    def _own_event(self, data: bytes) -> bool:
        """A parameter event of a node in this system's namespace."""
        try:
            node = wire.decode_parameter_event_node(data)
        except wire.WireError:
            return False
        return (node.rsplit("/", 1)[0] or "/") == self.system_namespace


def resolve_executable(exe: str) -> Path:
    """``<get_package_prefix('dcv_crane')>/lib/dcv_crane/<exe>``, as ``ros2 run`` resolves it.

    Falls back to the colcon install of this source tree (``install/dcv_crane``).
    """
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix("dcv_crane"))
    except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH unset
        prefix = Path(__file__).resolve().parents[2] / "install" / "dcv_crane"
    path = prefix / "lib" / "dcv_crane" / exe
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise SystemRunError(f"executable {exe!r} not found at {path}: run tools/setup.sh")
    return path


def _ros_env() -> dict[str, str]:
    env = dict(os.environ)
    install = Path(__file__).resolve().parents[2] / "install" / "dcv_crane"
    if install.is_dir():
        paths = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
        if str(install) not in paths:
            env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(install), *paths])
    interfaces.workspace_environment(env, interfaces.PREFIX)  # the nodes' dcv_crane_msgs
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    note = ensure_log_dir(env)
    if note:
        print(f"dcv-run: {note}", file=sys.stderr)
    env[PARENT_PID_ENV] = str(os.getpid())
    return env


def _nested(flat: dict[str, Any]) -> dict[str, Any]:
    tree: dict[str, Any] = {}
    for key, value in flat.items():
        node = tree
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return tree


def write_run_params(params: ParamsPaths, overrides: dict[str, Any], out_dir: Path) -> Path:
    """Merge params file(s) with dotted overrides into one file (nested keys): the section
    ``/**`` for all nodes; the plant's own values (``plant.*``) in a section
    ``/**/plant_sim`` for the plant alone (in any namespace)."""
    flat = load_params_files(params)
    flat.update(overrides)
    plant = {k: v for k, v in flat.items() if k.startswith(PLANT_PREFIX)}
    common = {k: v for k, v in flat.items() if not k.startswith(PLANT_PREFIX)}
    doc: dict[str, Any] = {"/**": {"ros__parameters": _nested(common)}}
    if plant:
        doc["/**/plant_sim"] = {"ros__parameters": _nested(plant)}
    path = out_dir / "run_params.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def general_custom_data(setup: GeneralSetup) -> dict[str, str]:
    """What a general system's bag records beside the parameters: the file's system name,
    n, m and the run's grid."""
    s = setup.file.system
    return {
        "dcv.system": s.name,
        "dcv.system_n": str(s.n),
        "dcv.system_m": str(s.m),
        "dcv.system_cells": str(setup.N),
        "dcv.system_dt_s": repr(setup.dt),
        "dcv.system_n_delay": str(setup.n_delay),
    }


def default_wall_timeout(duration_s: float) -> float:
    """Default ``--wall-timeout``: 120 s of start-up plus 30 wall s per simulated s.

    Lockstep runs here take about 3.5 wall s per simulated s (``docs/performance.md``);
    30 leaves room for a loaded machine.
    """
    return 120.0 + 30.0 * duration_s


def _set_parent_death_signal() -> None:
    """``preexec_fn`` of a child: SIGTERM when the parent dies (Linux prctl), and exit at
    once if the parent is already gone."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the nodes' poll
            pass
    if os.getppid() == 1:  # pragma: no cover - the parent died before prctl
        os._exit(1)


def describe_exit(name: str, returncode: int) -> str:
    """``'observer was killed by SIGKILL'`` / ``'... exited with code 3'``."""
    if returncode < 0:
        try:
            sig = signal.Signals(-returncode).name
        except ValueError:
            sig = f"signal {-returncode}"
        return f"{name} was killed by {sig}"
    if returncode == 0:
        return f"{name} exited (code 0) before the end of the run"
    return f"{name} exited with code {returncode}"


class _StopFlag:
    """SIGINT/SIGTERM/SIGHUP handlers that only note the signal (the run loop acts on it)."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in STOP_SIGNALS:
            self._previous[sig] = signal.signal(sig, self._note)

    def _note(self, signum: int, _frame: FrameType | None) -> None:
        if self.signum is None:
            self.signum = signum

    def check(self) -> None:
        if self.signum is not None:
            raise RunInterruptedError(self.signum)

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        self._previous.clear()


def _other_systems(node: Node, marker: str) -> list[str]:
    """Publishers on the plant's and controller's topics in our namespace; dcv-run nodes
    there older than ours."""
    ns = node.get_namespace()
    names = [topics.system_topic_name(t, ns) for t in ISOLATION_TOPICS]
    found = [f"{n} publisher(s) on {t}" for t in names if (n := node.count_publishers(t)) > 0]
    found += [
        f"dcv-run node {name}"
        for name, node_ns in node.get_node_names_and_namespaces()
        if name.startswith(MARKER_PREFIX) and name < marker and node_ns == ns
    ]
    return found


def check_domain_is_free(node: Node, executor: Any, marker: str, wait_s: float) -> None:
    """Refuse to start when another DCV system is on this ROS domain.

    Spins up to ``wait_s`` for discovery while looking for publishers on the plant's and
    the controller's topics and for another ``dcv-run`` (its node
    ``dcv_run_<start ns>_<run id>``) that started earlier than this one (``marker``; the
    start times have equal widths, so names sort by start). Two runs started together:
    the later one is refused.
    """
    end = time.monotonic() + wait_s
    found: list[str] = []
    while time.monotonic() < end and not found:
        executor.spin_once(timeout_sec=0.05)
        found = _other_systems(node, marker)
    if found:
        domain = os.environ.get("ROS_DOMAIN_ID", "0 (unset)")
        raise SystemRunError(
            f"another DCV system is running on ROS_DOMAIN_ID={domain} in namespace "
            f"{node.get_namespace()} ({'; '.join(found)}); two systems on one domain and "
            "namespace exchange each other's messages. Give this run its own namespace "
            "(--namespace NAME) or a free ROS_DOMAIN_ID (0-101)"
        )


@dataclass
class RunOutcome:
    """What :func:`run_system` recorded: counts per topic and whether the run is complete."""

    counts: dict[str, int]
    complete: bool
    t_end_s: float
    duration_s: float
    run_id: str
    failure: str = ""


#: Nice increment of dcv-run's own threads (the recorder) while a realtime run's nodes
#: run in their own processes: a node that wakes takes a core from the recorder at once,
#: and the recorder (keep-all, reliable) catches up between periods
#: (``docs/performance.md``, "Realtime mode on this machine").
RECORDER_NICE_REALTIME = 10


def _own_threads() -> list[int]:
    """Thread ids of this process (Linux keeps the nice value per thread); [0] elsewhere."""
    try:
        return [int(tid) for tid in os.listdir("/proc/self/task")]
    except OSError:
        return [0]


@contextlib.contextmanager
def lowered_priority(increment: int) -> Iterator[None]:
    """Raise the nice value of every thread of this process by ``increment`` (capped at
    19) for the block; restore it after where the OS allows (lowering a nice value back
    may need privilege: then it stays raised). ``increment <= 0``: no change."""
    before: dict[int, int] = {}
    if increment > 0:
        for tid in _own_threads():
            try:
                nice = os.getpriority(os.PRIO_PROCESS, tid)
                os.setpriority(os.PRIO_PROCESS, tid, min(19, nice + increment))
                before[tid] = nice
            except OSError:  # the thread ended meanwhile
                continue
    try:
        yield
    finally:
        for tid, nice in before.items():
            with contextlib.suppress(OSError):
                os.setpriority(os.PRIO_PROCESS, tid, nice)


class _Run:
    """One ``dcv-run``: the recorder, the children, the supervision loop."""

    def __init__(
        self,
        scenario: Scenario,
        mode: str,
        wall_timeout_s: float,
        namespace: str = "/",
        general: GeneralSetup | None = None,
        plant: Scenario | None = None,
    ) -> None:
        self.scenario = scenario
        #: the general system's grid (``--system``), None for the DCV
        self.general = general
        self.plant = plant  # the plant's own scenario (plant.*), None: the model's
        self.mode = mode
        self.namespace = topics.normalise_namespace(namespace)
        self.wall_timeout_s = wall_timeout_s
        self.run_id = secrets.token_hex(8)
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.plant_node: Any = None
        self.dt = scenario.grid.dt if general is None else general.dt
        self.end_s = round(scenario.sim.duration / self.dt) * self.dt

    def start_processes(self, run_params: Path, env: dict[str, str]) -> None:
        """The three node processes, each in its own process group (a terminal's Ctrl-C
        reaches only dcv-run, which stops them in order), dying with their parent."""
        for exe in ("observer", "controller", "plant_sim"):
            cmd = [str(resolve_executable(exe)), "--ros-args", "--params-file", str(run_params)]
            cmd += ["-p", f"{RUN_ID_PARAMETER}:='{self.run_id}'"]  # quoted: a string
            cmd += topics.system_remaps(self.namespace)
            self.procs[exe] = subprocess.Popen(
                cmd, env=env, preexec_fn=_set_parent_death_signal, process_group=0
            )

    def start_composed(self, run_params: Path, executor: Any, context: Context) -> list[Node]:
        """The three nodes in this process (one executor)."""
        from rclpy.parameter import Parameter

        from dcv_control.ros.controller_node import ControllerNode
        from dcv_control.ros.general_nodes import (
            GeneralControllerNode,
            GeneralObserverNode,
            GeneralPlantNode,
        )
        from dcv_control.ros.observer_node import ObserverNode
        from dcv_plant_sim.ros.plant_sim_node import PlantSimNode

        nodes: list[Node] = []
        remaps = topics.system_remaps(self.namespace)
        cli = {"cli_args": ["--ros-args", *remaps]} if remaps else {}
        classes: tuple[Any, ...] = (ObserverNode, ControllerNode, PlantSimNode)
        if self.general is not None:
            classes = (GeneralObserverNode, GeneralControllerNode, GeneralPlantNode)
        for name, cls in zip(("observer", "controller", "plant_sim"), classes, strict=True):
            flat = load_params_file(run_params, name)  # the plant's own values: plant_sim's
            plist = [Parameter(k, value=v) for k, v in flat.items()]
            plist.append(Parameter(RUN_ID_PARAMETER, value=self.run_id))
            node: Node = cls(context=context, parameter_overrides=plist, **cli)
            nodes.append(node)
            executor.add_node(node)
        self.plant_node = nodes[-1]
        return nodes

    def supervise(
        self, executor: Any, rec: RecorderNode, stop: _StopFlag, work: Path | None = None
    ) -> None:
        """Spin until the plant has finished; a child's exit before that is an error.

        ``work`` (the merged params file's directory) is removed once the plant steps: every
        node has read it by then, and a SIGKILL of dcv-run cannot leave it behind.
        """
        deadline = time.monotonic() + self.wall_timeout_s
        while True:
            stop.check()
            if work is not None and rec.now_ns > 0:
                shutil.rmtree(work, ignore_errors=True)
                work = None
            executor.spin_once(timeout_sec=0.05)
            if self.plant_node is not None and self.plant_node.done:
                break
            if self._child_finished(stop):
                break
            if time.monotonic() > deadline:
                raise SystemRunError(
                    f"the run did not finish within --wall-timeout {self.wall_timeout_s:g} s "
                    f"(reached t = {rec.now_ns / wire.NS_PER_S:g} of {self.end_s:g} s)"
                )
        self._drain(executor, rec)

    def _child_finished(self, stop: _StopFlag) -> bool:
        for name, proc in self.procs.items():
            rc = proc.poll()
            if rc is None:
                continue
            if name == "plant_sim" and rc == 0:
                return True
            time.sleep(0.1)  # a stop signal for us too (e.g. a group kill) wins
            stop.check()
            raise ChildExitError(describe_exit(name, rc))
        return False

    def _drain(self, executor: Any, rec: RecorderNode) -> None:
        """Spin until the last step's messages are in: while messages keep arriving (a
        loaded recorder may lag the plant by seconds), until 2 s pass without one, at most
        30 s."""
        end_ns = wire.seconds_to_ns(self.end_s)
        start = time.monotonic()
        last = start + 0.3
        seen, quiet_since = sum(rec.received.values()), start
        while time.monotonic() < start + 30.0:
            executor.spin_once(timeout_sec=0.02)
            now, count = time.monotonic(), sum(rec.received.values())
            if count != seen:
                seen, quiet_since = count, now
            if rec.now_ns >= end_ns - 1000 and now > last:
                break
            if now - quiet_since > 2.0:
                break

    def stop_children(self) -> None:
        """SIGTERM to each child still running, then wait; SIGKILL after 10 s.

        SIGTERM, whatever stopped dcv-run: a node stops cleanly on it once it spins
        (:class:`~dcv_control.ros.ros_io.StopSignals`), and dies silently while still
        importing, where SIGINT would print a ``KeyboardInterrupt`` traceback.
        """
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        for proc in self.procs.values():
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def run_system(
    params: ParamsPaths,
    out: Path,
    *,
    mode: str = "processes",
    overrides: dict[str, Any] | None = None,
    wall_timeout_s: float | None = None,
    discovery_wait_s: float = DISCOVERY_WAIT_S,
    namespace: str = "/",
    plant_params: ParamsPaths = None,
) -> RunOutcome:
    """Run the three nodes until the plant finishes; record to ``out``.

    ``namespace`` (e.g. ``ship1``) puts the nodes and their topics under ``/ship1``, with
    ``/clock`` and ``/diagnostics`` remapped into it (:func:`topics.system_remaps`), so that
    systems in two namespaces share one ROS domain without exchanging a message.

    ``plant_params`` (model mismatch, ``--plant-params``): parameter files layered over
    ``params`` for the plant alone, later files winning, as ``dcv-sim --plant-params``
    (:func:`~dcv_plant_sim.core.mismatch.plant_overrides_from_files`): plant_sim gets
    their values as ``plant.*`` parameters and runs on its own grid; the observer and
    the controller keep the model's. The bag's custom_data records them (``plant.*``).

    Raises
    ------
    ConfigError, ModelError, RecordingError
        Bad parameters or output path (before anything is started).
    SystemRunError
        Another system on the domain; a node died (:class:`ChildExitError`, the bag is
        closed and marked incomplete); the wall timeout; a stop signal
        (:class:`RunInterruptedError`).
    """
    if mode not in ("processes", "composed"):
        raise SystemRunError(f"mode = {mode!r} must be 'processes' or 'composed'")
    check_output_path(out)
    try:
        namespace = topics.normalise_namespace(namespace)
    except topics.NamespaceError as exc:
        raise SystemRunError(f"--namespace: {exc}") from None
    merged = load_params_files(params)
    merged.update(overrides or {})
    scenario = scenario_from_params(merged)  # validate before starting anything
    check_run_resources(scenario)
    general = None
    if scenario.general.file:  # the file's system instead of the DCV (--system)
        if scenario.sim.mode != "lockstep":
            raise SystemRunError(
                f"sim.mode = {scenario.sim.mode!r}: a general system (--system, system.file) "
                "runs in lockstep only"
            )
        general = setup_from_file(
            Path(scenario.general.file),
            duration=scenario.sim.duration,
            cells=scenario.general.cells,
        )
    if plant_params:
        plant_files = load_params_files(plant_params, plain=True)
        merged |= plant_overrides_from_files(merged, plant_files)
    plant = plant_scenario(merged)  # the plant's own values, checked naming plant.*
    if plant is not None and general is not None:
        raise SystemRunError(
            "--plant-params / plant.* parameters: a general system (--system, system.file) "
            "has no plant of its own"
        )
    if plant is not None:
        check_run_resources(plant, scenario.sim.duration)
    timeout = (
        default_wall_timeout(scenario.sim.duration) if wall_timeout_s is None else wall_timeout_s
    )
    if not (math.isfinite(timeout) and timeout > 0.0):
        raise SystemRunError(f"--wall-timeout = {timeout!r} s must be positive")
    run = _Run(scenario, mode, timeout, namespace, general, plant)
    stop = _StopFlag()
    stop.install()
    plant_values = {k: v for k, v in merged.items() if k.startswith(PLANT_PREFIX)}
    try:
        with tempfile.TemporaryDirectory(prefix="dcv-run-", ignore_cleanup_errors=True) as work:
            return _run_recorded(
                run,
                params,
                (overrides or {}) | plant_values,
                merged,
                Path(work),
                out,
                stop,
                discovery_wait_s,
            )
    finally:
        stop.restore()


def _run_recorded(
    run: _Run,
    params: ParamsPaths,
    overrides: dict[str, Any],
    merged: dict[str, Any],
    work: Path,
    out: Path,
    stop: _StopFlag,
    discovery_wait_s: float,
) -> RunOutcome:
    # the batch's subscribers before step 0: the observer and the recorder
    run_params = write_run_params(
        params, {"sim.start_subscribers": 2, "sim.recorders": 1, **overrides}, work
    )
    env = _ros_env()
    os.environ.update({k: v for k, v in env.items() if k.startswith(("ROS_", "AMENT"))})
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = make_executor(context)  # EventsExecutor unless DCV_EXECUTOR=single
    marker = f"{MARKER_PREFIX}{time.time_ns():020d}_{run.run_id}"
    # the recorder's subscriptions exist from the start (announced with the participant);
    # it writes nothing until the bag exists, after the check for another system
    # one estimate per control period: every truth_decimation steps, as offline
    # (a general system: one estimate per step)
    period_steps = 1 if run.general is not None else run.scenario.period_steps
    every = max(1, run.scenario.sim.truth_decimation // period_steps)
    closed_loop = run.scenario.sim.mode != "open_loop"
    rec = RecorderNode(
        None,
        estimate_every=every,
        context=context,
        closed_loop=closed_loop,
        namespace=run.namespace,
        general=run.general is not None,
    )
    nodes: list[Node] = [Node(marker, context=context, namespace=run.namespace), rec]
    recorder = None
    try:
        for node in nodes:
            executor.add_node(node)
        check_domain_is_free(nodes[0], executor, marker, discovery_wait_s)
        stop.check()
        custom = scenario_custom_data(
            run.scenario, source="dcv-run", node_params=merged, plant=run.plant
        )
        custom |= completeness_data(False, 0.0, run.end_s) | {"dcv.run_id": run.run_id}
        custom["dcv.namespace"] = run.namespace
        if run.general is not None:
            custom |= general_custom_data(run.general)
        recorder = BagRecorder(
            out,
            custom_data=custom,
            handle_signals=False,
            namespace=run.namespace,
            topics=rec.topic_set,
        )
        rec.received = dict.fromkeys(rec.received, 0)
        rec.recorder = recorder
        if run.mode == "composed":
            nodes += run.start_composed(run_params, executor, context)
        else:
            run.start_processes(run_params, env)
        realtime = run.mode == "processes" and run.scenario.sim.mode == "realtime"
        freeze_startup_objects()
        with lowered_priority(RECORDER_NICE_REALTIME if realtime else 0):
            run.supervise(executor, rec, stop, work)
        t_end = rec.now_ns / wire.NS_PER_S
        if t_end + 0.5 * run.dt < run.end_s:
            raise ChildExitError(
                f"plant_sim stopped at t = {t_end:g} s, before the end t = {run.end_s:g} s"
            )
        recorder.update_custom_data(completeness_data(True, t_end, run.end_s))
        return RunOutcome(dict(rec.received), True, t_end, run.end_s, run.run_id)
    except SystemRunError as exc:
        if recorder is not None:
            exc.bag_note = (
                f"bag {str(out)!r} closed at t = {rec.now_ns / wire.NS_PER_S:g} of "
                f"{run.end_s:g} s and marked incomplete"
            )
            recorder.update_custom_data(
                completeness_data(False, rec.now_ns / wire.NS_PER_S, run.end_s)
            )
        raise
    finally:
        run.stop_children()
        if recorder is not None:
            recorder.close()
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)


def command(argv: Sequence[str] | None = None) -> int:
    """``dcv-run``; returns an exit code.

    0: complete run (then the analysis's code); 1: a node died or the run did not finish
    (the bag is closed and marked incomplete); 2: bad input, another system on the domain;
    128 + signal number after SIGINT, SIGTERM or SIGHUP.
    """
    parser = argparse.ArgumentParser(
        prog="dcv-run",
        description="Run plant_sim, observer and controller (lockstep) and record an MCAP bag.",
    )
    parser.add_argument(
        "--params", action="append", help="ROS parameter YAML; repeat to layer files"
    )
    parser.add_argument(
        "--plant-params",
        action="append",
        help="parameter YAML layered over --params for plant_sim's plant only (model "
        "mismatch, as dcv-sim --plant-params: the observer and the controller keep the "
        "--params model; only what the plant reads may differ); repeat, later files win",
    )
    parser.add_argument("--out", type=Path, required=True, help="bag directory to create")
    parser.add_argument("--mode", choices=["processes", "composed"], default="processes")
    parser.add_argument(
        "--namespace",
        default="/",
        help="ROS namespace of the nodes and topics (default: none); systems in different "
        "namespaces share a ROS domain without cross-talk",
    )
    parser.add_argument("--duration", type=float, help="override sim.duration (s)")
    parser.add_argument(
        "--system",
        type=Path,
        metavar="FILE",
        help="run a general system file (params/systems/*.yaml, docs/general_systems.md) "
        "instead of the DCV: sets system.file for all three nodes",
    )
    parser.add_argument(
        "--cells", type=int, help="with --system: grid cells N (system.cells; default dt ~ 1 ms)"
    )
    parser.add_argument(
        "--wall-timeout",
        type=float,
        metavar="S",
        help="give up after S wall seconds (default: 120 + 30 x duration)",
    )
    parser.add_argument("--plots", type=Path, help="write figures to this directory")
    args = parser.parse_args(argv)
    overrides: dict[str, Any] = {}
    if args.duration is not None:
        overrides["sim.duration"] = float(args.duration)
    if args.cells is not None and args.system is None:
        parser.error("--cells needs --system")
    if args.system is not None:
        overrides["system.file"] = str(args.system.resolve())
        if args.cells is not None:
            overrides["system.cells"] = int(args.cells)
    try:
        start = time.perf_counter()
        outcome = run_system(
            args.params,
            args.out,
            mode=args.mode,
            overrides=overrides,
            wall_timeout_s=args.wall_timeout,
            namespace=args.namespace,
            plant_params=args.plant_params,
        )
        wall = time.perf_counter() - start
    except RunInterruptedError as exc:
        print(f"dcv-run: {exc}" + (f"; {exc.bag_note}" if exc.bag_note else ""), file=sys.stderr)
        return 128 + exc.signum
    except SystemRunError as exc:
        print(
            f"dcv-run: error: {exc}" + (f"; {exc.bag_note}" if exc.bag_note else ""),
            file=sys.stderr,
        )
        return EXIT_RUN_FAILED if exc.bag_note else 2
    except (ConfigError, ModelError, RecordingError) as exc:
        print(f"dcv-run: {exc}", file=sys.stderr)
        return 2
    print(f"dcv-run: recorded {args.out} in {wall:.1f} s wall (run id {outcome.run_id})")
    print(f"received per topic: {json.dumps(outcome.counts)}")
    from dcv_control.apps import analyze

    analyze_args = [str(args.out)]
    if args.plots is not None:
        analyze_args += ["--plots", str(args.plots)]
    return analyze.command(analyze_args)


def main() -> None:
    """Console script ``dcv-run``."""
    sys.exit(command())


if __name__ == "__main__":
    main()
