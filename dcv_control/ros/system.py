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

The recorder node is :mod:`dcv_control.ros.recorder_node`, the supervision of the nodes
:mod:`dcv_control.ros.supervisor`; their names are importable from here too.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from dcv_control.apps.runner import completeness_data
from dcv_control.core.config import (
    ConfigError,
    ParamsPaths,
    load_params_files,
    scenario_from_params,
)
from dcv_control.core.general.roles import GeneralSetup, setup_from_file
from dcv_control.core.model import ModelError
from dcv_control.core.schema import PLANT_PREFIX
from dcv_control.io import topics
from dcv_control.io.live import LiveView, add_live_arguments, live_view
from dcv_control.io.recording import BagRecorder, RecordingError, check_output_path
from dcv_control.io.scenario_record import scenario_custom_data
from dcv_control.ros.recorder_node import (
    MESSAGE_CLASSES,
    RECORDER_GATE_CLOSED_LOOP,
    RECORDER_GATE_GENERAL,
    RECORDER_GATE_OPEN_LOOP,
    RecorderNode,
)
from dcv_control.ros.ros_io import freeze_startup_objects, make_executor
from dcv_control.ros.supervisor import (
    DISCOVERY_WAIT_S,
    EXECUTABLES,
    ISOLATION_TOPICS,
    MARKER_PREFIX,
    PR_SET_PDEATHSIG,
    RECORDER_NICE_REALTIME,
    STOP_SIGNALS,
    ChildExitError,
    Run,
    RunInterruptedError,
    RunOutcome,
    StopFlag,
    SystemRunError,
    check_domain_is_free,
    describe_exit,
    lowered_priority,
    resolve_executable,
    ros_env,
    write_run_params,
)
from dcv_plant_sim.core.backends import backend_class
from dcv_plant_sim.core.bounds import check_run_resources
from dcv_plant_sim.core.mismatch import plant_overrides_from_files, plant_scenario

__all__ = [
    "DISCOVERY_WAIT_S",
    "EXECUTABLES",
    "EXIT_RUN_FAILED",
    "ISOLATION_TOPICS",
    "MARKER_PREFIX",
    "MESSAGE_CLASSES",
    "MISSING_KEY",
    "PR_SET_PDEATHSIG",
    "RECORDER_GATE_CLOSED_LOOP",
    "RECORDER_GATE_GENERAL",
    "RECORDER_GATE_OPEN_LOOP",
    "RECORDER_NICE_REALTIME",
    "STOP_SIGNALS",
    "ChildExitError",
    "RecorderNode",
    "Run",
    "RunInterruptedError",
    "RunOutcome",
    "StopFlag",
    "SystemRunError",
    "check_domain_is_free",
    "command",
    "default_wall_timeout",
    "describe_exit",
    "general_custom_data",
    "lowered_priority",
    "main",
    "resolve_executable",
    "ros_env",
    "run_system",
    "write_run_params",
]

#: Exit code of dcv-run when a node died or the run did not finish.
EXIT_RUN_FAILED = 1
#: Bag custom data: JSON {topic: count} of the lockstep topics' messages (a force, an
#: estimate, a batch and a truth summary per control period) that never reached the
#: recorder; ``{}`` when none.
MISSING_KEY = "dcv.missing_messages"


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

    A lockstep run takes a few wall s per simulated s (``docs/figures.md``); 30 leaves
    room for a loaded machine.
    """
    return 120.0 + 30.0 * duration_s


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
    live: LiveView | None = None,
) -> RunOutcome:
    """Run the three nodes until the plant finishes; record to ``out``; ``live``: stream
    every message the recorder records there too (``--live``).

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
    run = Run(scenario, mode, timeout, namespace, general, plant)
    stop = StopFlag()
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
                live,
            )
    finally:
        stop.restore()


def _run_recorded(
    run: Run,
    params: ParamsPaths,
    overrides: dict[str, Any],
    merged: dict[str, Any],
    work: Path,
    out: Path,
    stop: StopFlag,
    discovery_wait_s: float,
    live: LiveView | None = None,
) -> RunOutcome:
    # the batch's subscribers before step 0: the observer and the recorder
    run_params = write_run_params(
        params, {"sim.start_subscribers": 2, "sim.recorders": 1, **overrides}, work
    )
    env = ros_env()
    os.environ.update({k: v for k, v in env.items() if k.startswith(("ROS_", "AMENT"))})
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = make_executor(context)  # EventsExecutor unless DCV_EXECUTOR=single
    marker = f"{MARKER_PREFIX}{time.time_ns():020d}_{run.run_id}"
    # the recorder's subscriptions exist from the start (announced with the participant);
    # it writes nothing until the bag exists, after the check for another system
    # the estimate of every truth_decimation-th step, as offline (the observer publishes one
    # per control period; a general system's, one per step)
    closed_loop = run.scenario.sim.mode != "open_loop"
    rec = RecorderNode(
        None,
        estimate_every=run.scenario.sim.truth_decimation,
        clock=run.clock,
        context=context,
        closed_loop=closed_loop,
        namespace=run.namespace,
        general=run.general is not None,
    )
    rec.live = live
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
        else:  # the plant backend, as dcv-sim's bags record it
            backend = (run.plant or run.scenario).sim.plant
            custom |= backend_class(backend).describe(run.scenario, run.plant)
        recorder = BagRecorder(
            out,
            custom_data=custom,
            handle_signals=False,
            namespace=run.namespace,
            topics=rec.recorded_topics,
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
        t_end = run.elapsed_s(rec.now_ns)  # from the run's start (sim.start_time)
        if t_end + 0.5 * run.dt < run.end_s:
            raise ChildExitError(
                f"plant_sim stopped at t = {t_end:g} s, before the end t = {run.end_s:g} s"
            )
        missing = run.shortfall(rec)
        recorder.update_custom_data(
            completeness_data(True, t_end, run.end_s) | {MISSING_KEY: json.dumps(missing)}
        )
        return RunOutcome(dict(rec.received), True, t_end, run.end_s, run.run_id, missing=missing)
    except SystemRunError as exc:
        if recorder is not None:
            exc.bag_note = (
                f"bag {str(out)!r} closed at t = {run.elapsed_s(rec.now_ns):g} of "
                f"{run.end_s:g} s and marked incomplete"
            )
            recorder.update_custom_data(
                completeness_data(False, run.elapsed_s(rec.now_ns), run.end_s)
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
        "--plant", metavar="NAME", help="plant_sim's plant backend (sim.plant; default linear)"
    )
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
    parser.add_argument(
        "--discovery-wait",
        type=float,
        default=DISCOVERY_WAIT_S,
        metavar="S",
        help="look this long (wall s) for another system on the ROS domain before starting "
        f"(default {DISCOVERY_WAIT_S:g}; the check ends as soon as one is found)",
    )
    parser.add_argument("--plots", type=Path, help="write figures to this directory")
    add_live_arguments(parser)
    args = parser.parse_args(argv)
    if not (math.isfinite(args.discovery_wait) and args.discovery_wait >= 0.0):
        wait = args.discovery_wait
        print(f"dcv-run: error: --discovery-wait = {wait!r} s must be finite and >= 0",
              file=sys.stderr)  # fmt: skip
        return 2
    overrides: dict[str, Any] = {}
    if args.duration is not None:
        overrides["sim.duration"] = float(args.duration)
    if args.plant is not None:
        overrides["sim.plant"] = str(args.plant)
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
            live=live_view(args),
            discovery_wait_s=args.discovery_wait,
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
    for topic, n in outcome.missing.items():
        print(
            f"dcv-run: warning: {n} message(s) of {topic} never reached the recorder "
            f"(bag custom data {MISSING_KEY})",
            file=sys.stderr,
        )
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
