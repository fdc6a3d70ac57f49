"""``dcv-run``: plant, observer and controller as a ROS system, recorded to an MCAP bag.

Two ways to host the nodes:

- ``--mode processes`` (default): three processes started exactly as ``ros2 run`` would
  start them (``<prefix>/lib/dcv_crane/<exe>`` with ``prefix`` from
  ``ament_index_python.get_package_prefix('dcv_crane')``, ``--ros-args --params-file``),
  plus the recorder node in this process.
- ``--mode composed``: the three nodes and the recorder in one process, one executor.

The recorder (and in composed mode the nodes) spin on
:func:`dcv_control.ros.ros_io.make_executor`, like the node processes.

Lockstep by default (``sim.mode`` in the params file). The recorder subscribes to every
topic of :mod:`dcv_control.io.topics` (reliable, keep-all) and writes the raw CDR bytes with
the latest ``/clock`` time as the bag timestamp; ``/dcv/observer/state`` (33 kB, one per
control period) is recorded every ``sim.truth_decimation`` steps, like the offline runner. At the
end the summary (``dcv-analyze``) is printed and, with ``--plots``, figures are written.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterEvent
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray

from dcv_control.core.config import (
    ConfigError,
    ParamsPaths,
    load_params_file,
    load_params_files,
    scenario_from_params,
)
from dcv_control.core.model import ModelError
from dcv_control.io import topics, wire
from dcv_control.io.recording import BagRecorder
from dcv_control.io.scenario_record import scenario_custom_data
from dcv_control.ros.ros_io import make_executor

MESSAGE_CLASSES: dict[str, Any] = {
    "rosgraph_msgs/msg/Clock": Clock,
    "sensor_msgs/msg/Imu": Imu,
    "geometry_msgs/msg/WrenchStamped": WrenchStamped,
    "std_msgs/msg/Float64MultiArray": Float64MultiArray,
    "diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray,
    "rcl_interfaces/msg/ParameterEvent": ParameterEvent,
}
EXECUTABLES = ("plant_sim", "observer", "controller")


class SystemRunError(RuntimeError):
    """The system could not be started or did not finish."""


class RecorderNode(Node):
    """Subscribes to every DCV topic and writes raw CDR to a :class:`BagRecorder`."""

    def __init__(
        self, recorder: BagRecorder, *, estimate_every: int, context: Context | None = None
    ) -> None:
        super().__init__("dcv_recorder", context=context)
        self.recorder = recorder
        self.now_ns = 0
        self.estimate_every = max(1, estimate_every)
        self.received: dict[str, int] = {t.name: 0 for t in topics.ALL_TOPICS}
        for spec in topics.ALL_TOPICS:
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_ALL,
                reliability=(
                    ReliabilityPolicy.RELIABLE
                    if spec.reliability == "reliable"
                    else ReliabilityPolicy.BEST_EFFORT
                ),
            )
            self.create_subscription(
                MESSAGE_CLASSES[spec.msgtype], spec.name, self._writer_for(spec), qos, raw=True
            )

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
        if spec.name == topics.ESTIMATE.name and index % self.estimate_every:
            return
        if not self.recorder.closed:
            self.recorder.write(spec, self.now_ns, data)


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
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return env


def write_run_params(params: ParamsPaths, overrides: dict[str, Any], out_dir: Path) -> Path:
    """Merge params file(s) with dotted overrides into one file (nested keys), for all nodes."""
    flat = load_params_files(params)
    flat.update(overrides)
    tree: dict[str, Any] = {}
    for key, value in flat.items():
        node = tree
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    path = out_dir / "run_params.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": tree}}, sort_keys=False))
    return path


def run_system(
    params: ParamsPaths,
    out: Path,
    *,
    mode: str = "processes",
    overrides: dict[str, Any] | None = None,
    timeout_s: float = 900.0,
) -> dict[str, int]:
    """Run the three nodes until the plant finishes; record to ``out``. Returns counts."""
    if out.exists():
        raise SystemRunError(f"output path {str(out)!r} exists; refusing to overwrite it")
    merged = load_params_files(params)
    merged.update(overrides or {})
    scenario = scenario_from_params(merged)  # validate before starting anything
    work = Path(tempfile.mkdtemp(prefix="dcv-run-"))
    # the batch's subscribers before step 0: the observer and the recorder
    run_overrides = {"sim.start_subscribers": 2, **(overrides or {})}
    run_params = write_run_params(params, run_overrides, work)
    env = _ros_env()
    os.environ.update({k: v for k, v in env.items() if k.startswith(("ROS_", "AMENT"))})
    context = Context()
    rclpy.init(context=context)
    custom = scenario_custom_data(scenario, source="dcv-run", node_params=merged)
    recorder = BagRecorder(out, custom_data=custom)  # the bag carries its scenario
    procs: list[subprocess.Popen[bytes]] = []
    executor = make_executor(context)  # EventsExecutor unless DCV_EXECUTOR=single
    nodes: list[Node] = []
    try:
        # one estimate per control period: every truth_decimation steps, as offline
        every = max(1, scenario.sim.truth_decimation // scenario.period_steps)
        rec = RecorderNode(recorder, estimate_every=every, context=context)
        nodes.append(rec)
        executor.add_node(rec)
        plant_node = None
        if mode == "composed":
            from rclpy.parameter import Parameter

            from dcv_control.ros.controller_node import ControllerNode
            from dcv_control.ros.observer_node import ObserverNode
            from dcv_plant_sim.ros.plant_sim_node import PlantSimNode

            flat = load_params_file(run_params)
            plist = [Parameter(k, value=v) for k, v in flat.items()]
            for cls in (ObserverNode, ControllerNode):
                node: Node = cls(context=context, parameter_overrides=plist)
                nodes.append(node)
                executor.add_node(node)
            plant_node = PlantSimNode(context=context, parameter_overrides=plist)
            nodes.append(plant_node)
            executor.add_node(plant_node)
        elif mode == "processes":
            for exe in ("observer", "controller", "plant_sim"):
                cmd = [str(resolve_executable(exe)), "--ros-args", "--params-file", str(run_params)]
                procs.append(subprocess.Popen(cmd, env=env))
        else:
            raise SystemRunError(f"mode = {mode!r} must be 'processes' or 'composed'")
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if plant_node is not None and plant_node.done:
                break
            if procs and procs[-1].poll() is not None:
                break
            if any(p.poll() not in (None, 0) for p in procs):
                raise SystemRunError("a node exited with an error; see its output above")
        else:
            raise SystemRunError(f"the run did not finish within {timeout_s} s")
        drain_until = time.monotonic() + 1.0
        while time.monotonic() < drain_until:
            executor.spin_once(timeout_sec=0.02)
        return dict(rec.received)
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
        recorder.close()
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.shutdown(context=context)


def command(argv: Sequence[str] | None = None) -> int:
    """``dcv-run``; returns an exit code."""
    parser = argparse.ArgumentParser(
        prog="dcv-run",
        description="Run plant_sim, observer and controller (lockstep) and record an MCAP bag.",
    )
    parser.add_argument(
        "--params", action="append", help="ROS parameter YAML; repeat to layer files"
    )
    parser.add_argument("--out", type=Path, required=True, help="bag directory to create")
    parser.add_argument("--mode", choices=["processes", "composed"], default="processes")
    parser.add_argument("--duration", type=float, help="override sim.duration (s)")
    parser.add_argument("--plots", type=Path, help="write figures to this directory")
    args = parser.parse_args(argv)
    params = args.params
    overrides: dict[str, Any] = {}
    if args.duration is not None:
        overrides["sim.duration"] = float(args.duration)
    try:
        start = time.perf_counter()
        counts = run_system(params, args.out, mode=args.mode, overrides=overrides)
        wall = time.perf_counter() - start
    except (ConfigError, ModelError, SystemRunError) as exc:
        print(f"dcv-run: {exc}", file=sys.stderr)
        return 2
    print(f"dcv-run: recorded {args.out} in {wall:.1f} s wall")
    print(f"received per topic: {json.dumps(counts)}")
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
