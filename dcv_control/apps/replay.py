"""``dcv-replay BAG``: re-run the observer and controller on a recorded bag; what-if tuning.

A bag recorded by ``dcv-sim`` or ``dcv-run`` holds the measurement stream
``/dcv/payload/accel`` (sensor_msgs/Imu, stamp t_k - tau, ``linear_acceleration.x`` =
a_k) and the force stream ``/dcv/crane/force`` (geometry_msgs/WrenchStamped, stamp t_k,
``force.x`` = U_k), and its scenario: the flattened parameters in ``metadata.yaml``
``custom_data`` (see :func:`scenario_custom_data`). ``dcv-replay`` runs a fresh
:class:`~dcv_control.core.observer.Observer` and :class:`~dcv_control.core.controller.Controller`
on that data, with the recorded parameters (the forces are then reproduced; the maximum
absolute and relative differences are reported) or with changed ones
(``--set L1=0.2``, ``--set F0=9e5``, ``--params FILE``): "what would this controller
have done".

Two modes
---------
**Open-loop replay** (default). The recorded samples a_0 .. a_{K-1} are fed in order to
the observer; the loop of the runner becomes::

    est   = observer.update(a_k)          # recorded measurement
    U'_k  = controller.force(est)         # the replayed controller's force
    observer.advance(U_k or U'_k)         # --observer-input recorded | replayed

The plant is not simulated: the measurements are those the plant produced under the
*recorded* forces U_k. ``--observer-input recorded`` (the default) advances the observer
with U_k, the force that really acted; the observer then stays consistent with the
measurements (its estimate of the recorded state converges as its gains L0, L1 dictate)
and U'_k is the force the replayed controller would command *in the recorded state*,
reported beside U_k. ``--observer-input replayed`` advances it with U'_k, what a
deployed observer would believe was applied; with changed gains the observer's model then
disagrees with the measurements (they reflect U_k, not U'_k) and the estimate is biased
by the difference. It is offered to show that sensitivity, not as a prediction. With
the recorded parameters both choices give the same numbers (U'_k = U_k). The grid (dt,
tau, N) must stay as recorded: the samples are on it.

**Closed-loop replay** (``--closed-loop``). The plant is re-simulated from the bag's
scenario with the (changed) parameters by the offline runner
(:func:`dcv_control.apps.runner.run_scenario`, same loop, same numbers), for the
recorded number of steps; U'_k is the new closed loop's force. Its response (b_L, cable
energy) is in the result. Any parameter may change here, including the grid. A bag of a
mismatched plant (``dcv-sim``/``dcv-run --plant-params``) records the plant's own values
(``plant.*`` custom_data): the plant is re-simulated with them (its other values follow the
replayed model's, as in the recorded run), on its own grid, and the recorded forces are
reproduced; ``--params`` files may hold ``plant.*`` entries too. The open-loop replay of
such a bag needs no plant: its samples are at the model's steps.

A force message the recorder lost (``dcv-run --mode processes`` may miss the first) is
bridged: the observer is advanced with U'_k there and the step is not compared
(``force_missing_steps``). The accelerometer stream must be complete.

Same bag and same flags give identical numbers (the replay is deterministic). With no
flags the recorded forces are reproduced (acceptance: max |U' - U| <= 1e-9 max |U|);
a replay with the recorded parameters that misses this returns status 1.

``--out NEWBAG`` writes the replay as a new bag (refused if the path exists), same
topics and layouts. Open loop: every message of the source bag is copied in order with
its timestamp, except ``/dcv/crane/force`` (the replayed U'_k) and
``/dcv/observer/state`` (the replayed estimate at the same steps); the truth topics
stay those of the recorded plant (driven by U_k). Closed loop: the runner's bag of the
new run. Its ``custom_data`` holds the replayed scenario and ``dcv.replay.*`` keys.

Nothing here imports ROS.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.replay_params import ReplayError
from dcv_control.apps.replay_plan import ReplayPlan, check_recorded_grid, plan_replay
from dcv_control.apps.replay_result import ReplayResult, verdict
from dcv_control.apps.replay_streams import RecordedStreams, read_streams, step_of
from dcv_control.core.config import (
    Scenario,
)
from dcv_control.core.laws import DEFAULT_LAW, law_class
from dcv_control.core.loop import ClosedLoop
from dcv_control.io import markers, topics, wire
from dcv_control.io.scenario_record import (
    scenario_custom_data,
)
from dcv_plant_sim.core.mismatch import plant_scenario

__all__ = ["DEFAULT_TOLERANCE", "ObserverInput", "command", "main", "replay"]

FloatArray = NDArray[np.float64]
ObserverInput = Literal["recorded", "replayed"]

#: Acceptance of a replay with the recorded parameters: max |U' - U| / max |U|.
DEFAULT_TOLERANCE = 1.0e-9


def _is_replay_of_replay(custom: Mapping[str, Any]) -> bool:
    return (
        custom.get("dcv.replay.mode") == "open-loop"
        and custom.get("dcv.replay.observer_input") == "recorded"
    )


def replay(
    bag: str | os.PathLike[str],
    *,
    set_values: Sequence[str] | Mapping[str, Any] = (),
    params: Sequence[str | os.PathLike[str]] | None = None,
    closed_loop: bool = False,
    observer_input: ObserverInput = "recorded",
    out: str | os.PathLike[str] | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
) -> ReplayResult:
    """Replay a recorded bag (see the module docstring for the two modes).

    Parameters
    ----------
    bag : bag directory recorded by ``dcv-sim`` / ``dcv-run``.
    set_values : overrides, ``["L1=0.2", ...]`` or ``{"L1": 0.2}``; names as in
        :func:`resolve_name`.
    params : parameter files layered over the bag's scenario (later files win), before
        ``set_values``; needed if the bag carries no scenario.
    closed_loop : re-simulate the plant instead of replaying the measurements.
    observer_input : open loop: advance the observer with the ``recorded`` force U_k
        (default) or the ``replayed`` U'_k.
    out : new bag directory for the replayed streams (refused if it exists).
    tolerance : relative acceptance of the force reproduction.

    Raises
    ------
    ReplayError
        Bad bag, option, ``--set`` entry, or existing ``out``.
    dcv_control.core.config.ConfigError, dcv_control.core.model.ModelError
        If the replayed parameters fail the scenario or model checks (same messages as
        the params files get, e.g. ``gains rejected: L1 = -0.3 must exceed ...``).
    """
    start = time.perf_counter()
    if observer_input not in ("recorded", "replayed"):
        raise ReplayError(f"observer_input = {observer_input!r} must be 'recorded' or 'replayed'")
    if not (math.isfinite(tolerance) and tolerance >= 0.0):
        raise ReplayError(f"tolerance = {tolerance!r} must be a non-negative number")
    out_path = Path(out) if out is not None else None
    if out_path is not None and out_path.exists():
        raise ReplayError(f"output path {str(out_path)!r} exists; refusing to overwrite it")
    plan = plan_replay(Path(bag), set_values, params)
    expect = plan.expect
    if closed_loop:
        streams, rep, extra = _replay_closed_loop(plan, out_path)
    else:
        check_recorded_grid(plan)
        streams, rep, extra = _replay_open_loop(plan, observer_input, out_path)
        expect = expect and law_class(plan.scenario.law).needs_estimate
    if _is_replay_of_replay(plan.custom):
        # its forces are U'_k, but its measurements were made under the source bag's U_k
        expect = False
        streams.warnings.append(
            "this bag is an open-loop replay with observer input 'recorded': its forces did "
            f"not drive its measurements; replay {plan.custom.get('dcv.replay.bag')!r} instead"
        )
    ok, message, abs_diff, rel = verdict(plan, streams.force, rep, expect, tolerance)
    if not expect and plan.recorded is not None and plan.recorded_control != plan.scenario.law:
        streams.warnings.append(
            f"the bag was recorded with control {plan.recorded_control!r}: its forces are not "
            f"those of the replayed law {plan.scenario.law!r}"
        )
    return ReplayResult(
        status=0 if ok else 1,
        message=message,
        mode="closed-loop" if closed_loop else "open-loop",
        observer_input=None if closed_loop else observer_input,
        bag=plan.path,
        out=out_path,
        overrides=plan.changed,
        expect_reproduction=expect,
        tolerance=tolerance,
        t=np.arange(streams.force.size, dtype=np.float64) * plan.scenario.grid.dt,
        accel=streams.accel,
        recorded_force=streams.force,
        replayed_force=rep,
        max_abs_diff=abs_diff,
        rel_diff=rel,
        recorded_control=plan.recorded_control,
        params_source=plan.source,
        wall_time_s=time.perf_counter() - start,
        warnings=streams.warnings,
        **extra,
    )


def _open_loop_law(plan: ReplayPlan) -> Scenario:
    """The scenario whose law the open-loop replay runs: the replayed law, or the paper law
    for a bag whose law reads no estimate (off, constant): what the controller would do."""
    scenario = plan.scenario
    if law_class(scenario.law).needs_estimate:
        return scenario
    return scenario.with_law(DEFAULT_LAW)


def _replay_open_loop(
    plan: ReplayPlan, observer_input: ObserverInput, out: Path | None
) -> tuple[RecordedStreams, FloatArray, dict[str, Any]]:
    scenario = _open_loop_law(plan)
    streams = read_streams(plan.path, scenario)
    loop = ClosedLoop.for_law(
        scenario.law, scenario.law_context(), start_time=scenario.sim.start_time
    )
    K = streams.accel.size
    rep = np.empty(K)
    est_X, est_Y, est_bL = np.empty(K), np.empty(K), np.empty(K)
    est_bytes: dict[int, bytes] = {}
    cable_bytes: dict[int, bytes] = {}  # /dcv/estimate/cable of the replayed estimate
    scene = markers.CableScene.of(scenario)
    use_recorded = observer_input == "recorded"
    accel, rec = streams.accel, streams.force
    for k in range(K):
        U = loop.command(float(accel[k]))
        U_rec = float(rec[k])
        loop.apply(U_rec if use_recorded and math.isfinite(U_rec) else U)
        rep[k] = U
        est = loop.estimate
        assert est is not None  # the law reads an estimate (_open_loop_law)
        est_X[k], est_Y[k], est_bL[k] = est.X, est.Y, est.b_L_hat
        if out is not None and k in streams.estimate_steps:
            est_bytes[k] = wire.estimate(est.t, est.X, est.Y, est.b_L_hat, est.z, est.w, est.v)
        if out is not None and scene.due(k):
            stamp = wire.seconds_to_ns(est.t)
            cable_bytes[k] = scene.estimate(stamp, est.z, est.w, est.b_L_hat)
    if out is not None:
        # the truth topics are copied: those of the recorded plant (its own values, if any)
        recorded_plant = plant_scenario(plan.recorded) if plan.recorded else None
        custom = scenario_custom_data(scenario, source="dcv-replay", plant=recorded_plant)
        custom |= {
            "dcv.replay.bag": str(plan.path),
            "dcv.replay.mode": "open-loop",
            "dcv.replay.observer_input": observer_input,
        }
        _write_open_loop_bag(plan.path, out, scenario, streams, rep, est_bytes, custom, cable_bytes)
    extra = {"estimate_X": est_X, "estimate_Y": est_Y, "estimate_bL": est_bL}
    return streams, rep, extra


def _write_open_loop_bag(
    bag: Path,
    out: Path,
    scenario: Scenario,
    streams: RecordedStreams,
    rep: FloatArray,
    est_bytes: Mapping[int, bytes],
    custom: Mapping[str, str],
    cable_bytes: Mapping[int, bytes] | None = None,
) -> None:
    """Copy ``bag`` to ``out`` in order, the force (commanded and applied) and estimate
    streams replaced (``/dcv/estimate/cable`` too, by ``cable_bytes`` per step)."""
    from rosbags.rosbag2 import Reader

    from dcv_control.io.recording import BagRecorder

    specs = {t.name: t for t in (*topics.ALL_TOPICS, *topics.VIZ_TOPICS)}
    dt = scenario.grid.dt
    dt_ns = dt * wire.NS_PER_S
    t0, t0_ns = scenario.sim.start_time, wire.seconds_to_ns(scenario.sim.start_time)
    K = rep.size
    with Reader(bag) as reader, BagRecorder(out, specs.values(), custom_data=custom) as rec:
        conns = [c for c in reader.connections if c.topic in specs]
        skipped = sorted({c.topic for c in reader.connections} - set(specs))
        if skipped:
            streams.warnings.append(f"--out: topics not copied: {', '.join(skipped)}")
        for conn, ts, raw in reader.messages(connections=conns):
            spec = specs[conn.topic]
            data: bytes | memoryview = raw
            if spec.name == topics.FORCE.name:
                stamp, _fx = wire.decode_wrench(raw)
                k = step_of(stamp - t0_ns, dt_ns)
                if k >= K:
                    continue
                data = wire.wrench(stamp, float(rep[k]))
            elif spec.name == topics.ACCEL_BATCH.name:  # the replayed force was applied
                b = wire.decode_accel_batch(raw, conn.msgtype)
                if conn.msgtype == wire.LEGACY_ARRAY_TYPE:
                    b = replace(b, stamp_ns=ts)
                forces = [float(rep[b.k_force + i]) for i in range(len(b.forces))]
                if b.k_force + len(forces) > K:
                    forces = forces[: max(0, K - b.k_force)]
                data = wire.accel_batch(replace(b, forces=tuple(forces)))
            elif spec.name == topics.ESTIMATE.name:
                arr = wire.layout_vector(conn.msgtype, raw)
                k = round((float(arr[0]) - t0) / dt) if arr.size else -1
                if k not in est_bytes:
                    continue
                data = est_bytes[k]
            elif spec.name == topics.ESTIMATE_CABLE.name:
                k = step_of(markers.decode_marker_array(raw)[0] - t0_ns, dt_ns)
                if k not in (cable_bytes or {}):
                    continue
                data = (cable_bytes or {})[k]
            elif conn.msgtype == wire.LEGACY_ARRAY_TYPE:  # an old bag: written typed
                data = wire.from_layout_vector(spec.msgtype, wire.layout_vector(conn.msgtype, raw))
            rec.write(spec, ts, data)


def _replay_closed_loop(
    plan: ReplayPlan, out: Path | None
) -> tuple[RecordedStreams, FloatArray, dict[str, Any]]:
    from dcv_control.apps.runner import run_scenario

    streams = read_streams(plan.path, plan.rec_scenario or plan.scenario)
    K = streams.force.size
    custom = {
        "dcv.replay.bag": str(plan.path),
        "dcv.replay.mode": "closed-loop",
        "dcv.source": "dcv-replay",
    }
    scenario = plan.scenario
    run = run_scenario(
        scenario,
        duration=K * scenario.grid.dt,
        out=out,
        custom_data=custom,
        plant_scenario=plan.plant,
    )
    rep = np.asarray(run.force[:K], dtype=np.float64)
    if rep.size != K:
        raise ReplayError(
            f"closed-loop replay made {rep.size} steps on the replayed grid, the bag has {K}"
        )
    return streams, rep, {"b_L": run.b_L, "cable_energy": run.cable_energy}


# --------------------------------------------------------------------------- CLI


def command(argv: Sequence[str] | None = None) -> int:
    """``dcv-replay``: replay a bag; returns an exit code (0 ok, 1 not reproduced, 2 error)."""
    parser = argparse.ArgumentParser(
        prog="dcv-replay",
        description=(
            "Re-run the observer and controller offline on a recorded bag's accelerometer "
            "and force streams; with changed gains: what would this controller have done."
        ),
    )
    parser.add_argument("bag", help="bag directory (recorded by dcv-sim or dcv-run)")
    parser.add_argument(
        "--set",
        dest="set_values",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a parameter: L0, L1, F0, F1 or a dotted name (gains.L1, model.ML, "
        "controller.saturation); repeatable",
    )
    parser.add_argument(
        "--params",
        action="append",
        help="ROS parameter YAML layered over the bag's scenario; repeatable",
    )
    parser.add_argument(
        "--closed-loop",
        action="store_true",
        help="re-simulate the plant from the bag's scenario (default: open-loop replay of "
        "the recorded measurements)",
    )
    parser.add_argument(
        "--plant",
        metavar="NAME",
        help="--closed-loop: re-simulate on this plant backend (sim.plant; default: the bag's)",
    )
    parser.add_argument(
        "--observer-input",
        choices=["recorded", "replayed"],
        default=None,
        help="open loop: advance the observer with the recorded force (default; consistent "
        "with the measurements) or with the replayed controller's force",
    )
    parser.add_argument("--out", help="write the replayed streams to this new bag directory")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=DEFAULT_TOLERANCE,
        help=f"relative acceptance of the force reproduction (default {DEFAULT_TOLERANCE:g})",
    )
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = parser.parse_args(argv)
    try:
        if args.closed_loop and args.observer_input is not None:
            raise ReplayError("--observer-input applies to open-loop replay, not --closed-loop")
        if args.plant is not None and not args.closed_loop:
            raise ReplayError("--plant applies to --closed-loop replay (the plant re-simulated)")
        plant = [f"sim.plant={args.plant}"] if args.plant is not None else []
        result = replay(
            args.bag,
            set_values=[*args.set_values, *plant],
            params=args.params,
            closed_loop=args.closed_loop,
            observer_input=args.observer_input or "recorded",
            out=args.out,
            tolerance=args.tolerance,
        )
    except ValueError as exc:  # ReplayError, ConfigError, ModelError, RunError, WireError
        print(f"dcv-replay: {exc}", file=sys.stderr)
        return 2
    for note in result.warnings:
        print(f"dcv-replay: warning: {note}", file=sys.stderr)
    summary = result.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            print(f"{key:40s} {value}")
    return result.status


def main() -> None:
    """Console script ``dcv-replay``."""
    sys.exit(command())


if __name__ == "__main__":
    main()
