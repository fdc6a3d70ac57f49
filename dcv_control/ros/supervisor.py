"""The supervision of ``dcv-run``: the node processes (started as ``ros2 run`` starts
them, dying with this process) or the nodes composed in this one, the merged params file
they read, the stop signals, the check for another system on the domain, the recorder's
priority, and the loop that spins until the plant has finished
(``docs/faults.md``).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import secrets
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import yaml
from rclpy.context import Context
from rclpy.node import Node

from dcv_control.core.config import ParamsPaths, Scenario, load_params_file, load_params_files
from dcv_control.core.general.roles import GeneralSetup
from dcv_control.core.run_clock import RunClock
from dcv_control.core.schema import PLANT_PREFIX
from dcv_control.io import topics, wire
from dcv_control.ros import interfaces
from dcv_control.ros.recorder_node import RecorderNode
from dcv_control.ros.ros_io import PARENT_PID_ENV, RUN_ID_PARAMETER, ensure_log_dir

__all__ = [
    "DISCOVERY_WAIT_S",
    "EXECUTABLES",
    "ISOLATION_TOPICS",
    "MARKER_PREFIX",
    "PR_SET_PDEATHSIG",
    "RECORDER_NICE_REALTIME",
    "STOP_SIGNALS",
    "ChildExitError",
    "Run",
    "RunInterruptedError",
    "RunOutcome",
    "StopFlag",
    "SystemRunError",
    "check_domain_is_free",
    "describe_exit",
    "lowered_priority",
    "resolve_executable",
    "ros_env",
    "write_run_params",
]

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
#: At the end of a run the recorder stops waiting for a message after this long without
#: one (wall s): longer than a reliable writer's heartbeat period (Fast DDS: 3 s), after
#: which a lost sample is sent again.
DRAIN_QUIET_S = 4.0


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


def ros_env() -> dict[str, str]:
    """The environment of the node processes: this one, with the colcon install of this
    source tree and the built ``dcv_crane_msgs`` on the paths, discovery on localhost
    unless set, a writable ``ROS_LOG_DIR``, and this process's pid (:data:`PARENT_PID_ENV`)."""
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


class StopFlag:
    """SIGINT/SIGTERM/SIGHUP handlers that only note the signal (the run loop acts on it)."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def install(self) -> None:
        """Install the handlers (main thread only), keeping the previous ones."""
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in STOP_SIGNALS:
            self._previous[sig] = signal.signal(sig, self._note)

    def _note(self, signum: int, _frame: FrameType | None) -> None:
        if self.signum is None:
            self.signum = signum

    def check(self) -> None:
        """Raise :class:`RunInterruptedError` if a stop signal came."""
        if self.signum is not None:
            raise RunInterruptedError(self.signum)

    def restore(self) -> None:
        """Put the previous handlers back."""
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
    #: messages of the lockstep topics that never reached the recorder, by topic
    missing: dict[str, int] = field(default_factory=dict)


#: Nice increment of dcv-run's own threads (the recorder) while a realtime run's nodes
#: run in their own processes: a node that wakes takes a core from the recorder at once,
#: and the recorder (keep-all, reliable) catches up between periods
#: (``docs/performance.md``, "Realtime mode").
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


class Run:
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
        #: step index <-> stamp of the system's nodes (a general system starts at 0)
        self.clock = RunClock(scenario.sim.start_time if general is None else 0.0, self.dt)
        #: /clock of step 0 (ns): ``sim.start_time``
        self.start_ns = wire.seconds_to_ns(self.clock.start_time)

    def elapsed_s(self, now_ns: int) -> float:
        """The recorder's clock ``now_ns`` (ns) as time since the run's start (s)."""
        return (now_ns - self.start_ns) / wire.NS_PER_S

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
        self, executor: Any, rec: RecorderNode, stop: StopFlag, work: Path | None = None
    ) -> None:
        """Spin until the plant has finished; a child's exit before that is an error.

        ``work`` (the merged params file's directory) is removed once the plant steps: every
        node has read it by then, and a SIGKILL of dcv-run cannot leave it behind.
        """
        deadline = time.monotonic() + self.wall_timeout_s
        while True:
            stop.check()
            if work is not None and rec.now_ns > self.start_ns:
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
                    f"(reached t = {self.elapsed_s(rec.now_ns):g} of {self.end_s:g} s)"
                )
        self._drain(executor, rec)

    def _child_finished(self, stop: StopFlag) -> bool:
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

    def _expected(self) -> dict[str, int]:
        """The least count of the lockstep topics a closed loop of the DCV publishes: one
        force and (at least) one estimate per control period, a batch and a truth summary
        per period and one more for the last step."""
        if self.general is not None or self.scenario.sim.mode == "open_loop":
            return {}
        steps = round(self.end_s / self.dt)
        periods = -(-steps // self.scenario.period_steps)
        return {
            topics.FORCE.name: periods,
            topics.ESTIMATE.name: periods,
            topics.ACCEL_BATCH.name: periods + 1,
            topics.TRUTH.name: periods + 1,
        }

    def shortfall(self, rec: RecorderNode) -> dict[str, int]:
        """Messages of the lockstep topics the recorder lacks (after the drain), by topic."""
        got = rec.received
        return {t: n - got.get(t, 0) for t, n in self._expected().items() if got.get(t, 0) < n}

    def _drain(self, executor: Any, rec: RecorderNode) -> None:
        """Spin until the last step's messages are in: the clock at the end and every
        period's force, estimate, batch and truth summary (a sample lost under load comes
        again only with its writer's next heartbeat, which can be seconds away), while
        messages keep arriving (a loaded recorder may lag the plant by seconds); until
        DRAIN_QUIET_S pass without one, at most 30 s."""
        end_ns = self.start_ns + wire.seconds_to_ns(self.end_s)
        expected = self._expected()
        start = time.monotonic()
        last = start + 0.3
        seen, quiet_since = sum(rec.received.values()), start
        while time.monotonic() < start + 30.0:
            executor.spin_once(timeout_sec=0.02)
            now, count = time.monotonic(), sum(rec.received.values())
            if count != seen:
                seen, quiet_since = count, now
            complete = all(rec.received.get(t, 0) >= n for t, n in expected.items())
            if rec.now_ns >= end_ns - 1000 and now > last and complete:
                break
            if now - quiet_since > DRAIN_QUIET_S:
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
