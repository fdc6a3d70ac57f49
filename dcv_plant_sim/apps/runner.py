"""Offline runner (no DDS): plant, observer and controller in one loop, recorded to a bag.

``dcv-sim`` runs one scenario and writes the same recorded output as the ROS run: a
rosbag2 directory with MCAP storage holding the same topics and layouts
(:mod:`dcv_control.io.topics`: one ``/dcv/payload/accel_batch``, ``/clock``, truth-row
message and force per control period). The loop per step k is exactly the one the ROS
nodes run in lockstep::

    a_k = plant.measurement()          # accelerometer sample arriving at t_k (stamp t_k - tau)
    U = loop.step(a_k)                 # observer.update; law.force once per period (held)
    plant.step(U)                      # crane force held over [t_k, t_k + dt)

(:class:`dcv_control.core.loop.ClosedLoop`, the one closed-loop step), so the ROS path and
this path give the same numbers for the same inputs.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import (
    ConfigError,
    Scenario,
    check_scenario,
    default_params_path,
    load_params_files,
    scenario_from_params,
)
from dcv_control.core.laws import DEFAULT_LAW, ControlLaw, law_names
from dcv_control.core.loop import ClosedLoop
from dcv_control.core.metrics import (
    PAYLOAD_CHECK_AFTER_S,
    max_abs_after,
    state_decay_rate,
    state_norm,
)
from dcv_control.core.model import PAYLOAD_TOLERANCE_M, ModelError
from dcv_control.core.observer import Estimate
from dcv_control.io import markers, topics, wire
from dcv_control.io.estimate_msg import estimate_message, physical_message
from dcv_plant_sim.core.bounds import check_run_resources
from dcv_plant_sim.core.mismatch import (
    ZeroOrderHold,
    plant_grid_scenario,
    plant_overrides_from_files,
    plant_scenario,
)
from dcv_plant_sim.core.plant import Plant
from dcv_plant_sim.core.schedule import PeriodBatch
from dcv_plant_sim.core.truth import truth_state_vector, truth_summary_vector

__all__ = [
    "RunError",
    "RunResult",
    "StepRecorder",
    "ZeroOrderHold",
    "build_loop",
    "command",
    "feedback_step",
    "plant_grid_scenario",
    "plant_scenario_for",
    "run_scenario",
    "with_control",
]

FloatArray = NDArray[np.float64]


class RunError(ValueError):
    """A run could not be set up (bad option or output path)."""


@dataclass
class RunResult:
    """Time series of one run (every step) and its status.

    Arrays have one entry per node time t_0..t_K; ``force[k]`` is U_k held over
    [t_k, t_{k+1}) (the last entry repeats the last force). ``state_norm`` is the plant's
    sqrt(||z||^2/N + ||w||^2/N + X^2 + Y^2) (m/s, :func:`dcv_control.core.metrics.state_norm`)
    and ``round_trip_s`` the plant's 2 L / c (s), the window of the decay-rate fit.
    """

    status: int
    message: str
    t: FloatArray
    X: FloatArray
    Y: FloatArray
    b_L: FloatArray
    cable_energy: FloatArray
    force: FloatArray
    observer_error: FloatArray
    wall_time_s: float
    bag: Path | None = None
    counts: dict[str, int] = field(default_factory=dict)
    control_law: str = DEFAULT_LAW
    state_norm: FloatArray = field(default_factory=lambda: np.zeros(0))
    round_trip_s: float = math.nan

    def summary(self) -> dict[str, Any]:
        """Headline numbers (JSON-serialisable)."""
        return {
            "status": self.status,
            "message": self.message,
            "control_law": self.control_law,
            "t_end_s": float(self.t[-1]),
            "payload_displacement_final_m": float(self.b_L[-1]),
            "payload_tolerance_m": PAYLOAD_TOLERANCE_M,
            "payload_displacement_max_abs_after_12s_m": max_abs_after(
                self.t, self.b_L, PAYLOAD_CHECK_AFTER_S
            ),
            "state_decay_rate_per_s": (
                state_decay_rate(self.t, self.state_norm, self.round_trip_s)
                if self.state_norm.size == self.t.size
                else None
            ),
            "cable_energy_initial_J": float(self.cable_energy[0]),
            "cable_energy_final_J": float(self.cable_energy[-1]),
            "force_max_abs_N": float(np.max(np.abs(self.force))),
            "force_final_abs_N": float(abs(self.force[-1])),
            "observer_error_linf_final": (
                float(self.observer_error[-1]) if self.observer_error.size else None
            ),
            "real_time_factor": float(self.t[-1] / max(self.wall_time_s, 1e-12)),
            "bag": str(self.bag) if self.bag else None,
        }


def feedback_step(plant: Plant, law: ControlLaw | None, loop: ClosedLoop | None = None) -> float:
    """One step of the loop without recording; returns the force U_k applied (N).

    Output feedback through ``loop`` when given (:class:`ClosedLoop`: observer + law),
    otherwise full-state feedback ``law.force(plant)`` (the plant exposes X, Y, z, w);
    both None is the open loop (U = 0).
    """
    if loop is not None:
        U = loop.step(plant.measurement())
    elif law is not None:
        U = float(law.force(plant))
    else:
        U = 0.0
    plant.step(U)
    return U


def with_control(
    scenario: Scenario, control: str | None, constant_force: float | None = None
) -> Scenario:
    """``scenario`` with ``controller.law = control`` (None: keep the scenario's law) and,
    for ``constant``, ``constant.force = constant_force``."""
    values: dict[str, Any] = {}
    if constant_force is not None:
        values["constant.force"] = float(constant_force)
    if control is None and not values:
        return scenario
    try:
        return scenario.with_law(control or scenario.law, values)
    except ConfigError as exc:
        raise RunError(str(exc)) from None


def build_loop(scenario: Scenario) -> ClosedLoop:
    """The scenario's law (``controller.law``) and, if it reads an estimate, its observer."""
    return ClosedLoop.for_law(scenario.law, scenario.law_context())


def _step_count(scenario: Scenario, duration: float | None) -> int:
    t_end = scenario.sim.duration if duration is None else float(duration)
    if not (math.isfinite(t_end) and t_end > 0.0):
        raise RunError(f"duration = {t_end!r} s must be positive")
    return round(t_end / scenario.grid.dt)


def _open_recorder(
    out: str | Path | None,
    scenario: Scenario,
    n_steps: int,
    extra: dict[str, str] | None,
    plant: Scenario,
) -> StepRecorder | None:
    if out is None:
        return None
    return StepRecorder(_checked_out(out), scenario, n_steps, extra, plant)


def run_scenario(
    scenario: Scenario,
    *,
    control: str | None = None,
    duration: float | None = None,
    out: str | Path | None = None,
    constant_force: float | None = None,
    progress: Callable[[float], None] | None = None,
    record_estimate_every: int | None = None,
    custom_data: dict[str, str] | None = None,
    plant_scenario: Scenario | None = None,
) -> RunResult:
    """Run one scenario offline; record it to ``out`` (a new bag directory) if given.

    Parameters
    ----------
    scenario : validated scenario (gains, law, disturbance, initial data, sim settings).
    control : a registered law name (``paper``, ``off``, ``constant``, ...;
        :func:`dcv_control.core.laws.law_names`), overriding the scenario's
        ``controller.law``; None keeps it.
    duration : run length in s (default ``scenario.sim.duration``).
    out : bag directory to create (refused if it exists).
    constant_force : ``constant.force`` (N) for the ``constant`` law (a test input).
    record_estimate_every : record /dcv/observer/state every this many steps (default
        ``scenario.sim.truth_decimation``); the full estimate is 33 kB per step.
    custom_data : extra ``metadata.yaml`` custom_data entries; the bag always carries its
        scenario there (:func:`dcv_control.io.scenario_record.scenario_custom_data`).
    plant_scenario : the plant's own scenario (model mismatch, ``--plant-params``; from
        :func:`dcv_plant_sim.core.mismatch.plant_scenario`); None: the plant runs the
        model's. The observer and the law always use ``scenario``. The plant then runs on
        its own grid and exchanges samples and forces with the loop at the model's step
        (:class:`~dcv_plant_sim.core.mismatch.ZeroOrderHold`); the bag records its values
        that differ from the model's as ``plant.*`` custom_data.
    """
    scenario = with_control(scenario, control, constant_force)
    if out is not None:
        _checked_out(out)  # before any work
    n_steps = _step_count(scenario, duration)
    check_run_resources(scenario, duration)  # before anything is allocated
    if plant_scenario is not None:
        check_run_resources(plant_grid_scenario(plant_scenario), duration)
    # u(x, t) is neither recorded nor returned: skip its per-step O(N) update
    plant = Plant(plant_grid_scenario(plant_scenario or scenario), track_displacement=False)
    hold = ZeroOrderHold(plant, scenario.grid.dt)
    loop = build_loop(scenario)
    recorder = _open_recorder(out, scenario, n_steps, custom_data, plant.scenario)
    if recorder is not None and record_estimate_every is not None:
        recorder.estimate_every = int(record_estimate_every)
    series = _Series(n_steps + 1)
    start = time.perf_counter()
    try:
        _run_steps(hold, loop, n_steps, series, recorder, progress)
        if recorder is not None:
            done = completeness_data(True, float(series.t[-1]), n_steps * scenario.grid.dt)
            recorder.bag.update_custom_data(done)
    finally:
        wall = time.perf_counter() - start
        if recorder is not None:
            recorder.close()
    counts = {"nonfinite_forces": loop.counts.nonfinite_forces}
    if recorder is not None:
        counts["recorded"] = recorder.recorded()
    return series.result(wall, Path(out) if out is not None else None, counts, scenario.law)


def _run_steps(
    hold: ZeroOrderHold,
    loop: ClosedLoop,
    n_steps: int,
    series: _Series,
    recorder: StepRecorder | None,
    progress: Callable[[float], None] | None,
) -> None:
    """The loop of the module docstring for k = 0..n_steps (the last sample has no step)."""
    plant = hold.plant
    decim = plant.scenario.sim.truth_decimation
    last_force = 0.0
    for k in range(n_steps + 1):
        series.sample(k, plant)
        accel = hold.measurement() if k < n_steps else None
        if recorder is not None:
            recorder.truth(k, plant, last_force, accel, loop.period_start or k == n_steps)
        if accel is None:
            series.force[k] = last_force
            break
        start = loop.period_start
        U = loop.step(accel)
        est = loop.estimate
        if est is not None and k % decim == 0:
            series.observer_error.append(_estimate_error(est, plant))
        if recorder is not None:
            recorder.step(k, hold.t, est if start else None, U, loop, start)
        hold.step(U)
        series.force[k] = last_force = U
        if progress is not None and k % 1000 == 0:
            progress(k / n_steps)


class _Series:
    """The per-step time series of a run."""

    def __init__(self, shape: int) -> None:
        self.t = np.empty(shape)
        self.X = np.empty(shape)
        self.Y = np.empty(shape)
        self.b_L = np.empty(shape)
        self.energy = np.empty(shape)
        self.force = np.zeros(shape)
        self.norm = np.empty(shape)
        self.round_trip = math.nan
        self.observer_error: list[float] = []

    def sample(self, k: int, plant: Plant) -> None:
        self.t[k], self.X[k], self.Y[k], self.b_L[k] = plant.t, plant.X, plant.Y, plant.b_L
        self.energy[k] = plant.cable_energy()
        self.norm[k] = state_norm(plant.X, plant.Y, plant.z, plant.w)
        self.round_trip = 2.0 * plant.grid.N * plant.dt

    def result(self, wall: float, bag: Path | None, counts: dict[str, int], law: str) -> RunResult:
        finite = bool(np.all(np.isfinite(self.energy)) and np.all(np.isfinite(self.force)))
        return RunResult(
            status=0 if finite else 1,
            message="ok" if finite else "non-finite values in the run",
            t=self.t,
            X=self.X,
            Y=self.Y,
            b_L=self.b_L,
            cable_energy=self.energy,
            force=self.force,
            observer_error=np.asarray(self.observer_error),
            wall_time_s=wall,
            bag=bag,
            counts=counts,
            control_law=law,
            state_norm=self.norm,
            round_trip_s=self.round_trip,
        )


class StepRecorder:
    """Writes one offline run to a bag: the topics and layouts of the ROS run."""

    def __init__(
        self,
        out: Path,
        scenario: Scenario,
        n_steps: int,
        extra: dict[str, str] | None,
        plant: Scenario | None = None,
    ) -> None:
        from dcv_control.io.recording import BagRecorder
        from dcv_control.io.scenario_record import scenario_custom_data

        custom = scenario_custom_data(scenario, source="dcv-sim", plant=plant)
        custom |= completeness_data(False, 0.0, n_steps * scenario.grid.dt)
        recorded = (*topics.ALL_TOPICS, *topics.VIZ_TOPICS)
        self.bag = BagRecorder(out, recorded, custom_data=custom | (extra or {}))
        self.cable = markers.CableScene.of(scenario, plant)
        self.scenario = scenario
        self.decim = scenario.sim.truth_decimation
        self.estimate_every = self.decim
        self.dt = scenario.grid.dt
        self.batch = PeriodBatch()
        self.steps_per_s = round(1.0 / scenario.grid.dt)
        self.n_steps = n_steps

    def truth(
        self, k: int, plant: Plant, last_force: float, accel: float | None, flush: bool
    ) -> None:
        """The truth row and the sample (None at the end) of step k into the period's
        batch, the full truth (decimated); at a period boundary (``flush``) ``/clock``, the
        batch and the truth rows, as plant_sim publishes them, stamped t_k = k dt (the
        model's step; a plant on its own grid is at its node nearest t_k)."""
        stamp = wire.seconds_to_ns(k * self.dt)
        if accel is not None:
            self.batch.sample(k, accel)
        self.batch.row(truth_summary_vector(plant, last_force))
        if k % self.decim == 0:
            state = truth_state_vector(plant)
            self.bag.write(topics.TRUTH_STATE, stamp, _truth_state_bytes(state))
        if self.cable.due(k):
            p = plant
            cable, tf = self.cable.truth(stamp, p.z, p.w, p.b0, p.b_L, p.current)
            self.bag.write(topics.TRUTH_CABLE, stamp, cable)
            self.bag.write(topics.TF, stamp, tf)
        if not flush:
            return
        self.bag.write(topics.CLOCK, stamp, wire.clock(stamp))
        ks, samples, kf, forces, rows = self.batch.flush()
        batch = wire.AccelBatch(ks, tuple(samples), kf, tuple(forces), self.dt, stamp_ns=stamp)
        self.bag.write(topics.ACCEL_BATCH, stamp, wire.accel_batch(batch))
        self.bag.write(topics.TRUTH, stamp, wire.truth_summary(np.concatenate(rows), stamp))

    def step(
        self,
        k: int,
        t: float,
        est: Estimate | None,
        U: float,
        loop: ClosedLoop,
        period_start: bool,
    ) -> None:
        """The force held over step k into the batch; at a period start the estimate
        (decimated) and the commanded force; (every 1 s) diagnostics."""
        stamp = wire.seconds_to_ns(t)
        self.batch.force(k, U)
        if period_start:
            if est is not None:
                self._estimate(k, stamp, est)
            self.bag.write(topics.FORCE, stamp, wire.wrench(stamp, U))
        if k % self.steps_per_s == 0:
            counts = {"nonfinite_forces": loop.counts.nonfinite_forces}
            status = wire.DiagnosticStatus(
                name="dcv/offline_runner",
                message=f"control {loop.law.name}, step {k}/{self.n_steps}",
                values={k2: str(v) for k2, v in counts.items()},
            )
            self.bag.write(topics.DIAGNOSTICS, stamp, wire.diagnostic_array(stamp, [status]))

    def _estimate(self, k: int, stamp: int, est: Estimate) -> None:
        if k % self.estimate_every == 0:
            self.bag.write(topics.ESTIMATE, stamp, estimate_message(est))
        if k % self.decim == 0:
            data = physical_message(est, self.scenario.constants.wave_speed)
            self.bag.write(topics.ESTIMATE_PHYSICAL, stamp, data)
        if self.cable.due(k):
            cable = self.cable.estimate(stamp, est.z, est.w, est.b_L_hat)
            self.bag.write(topics.ESTIMATE_CABLE, stamp, cable)

    def recorded(self) -> int:
        """Messages written so far."""
        return sum(self.bag.counts.values())

    def close(self) -> None:
        """Finish the bag (metadata.yaml)."""
        self.bag.close()


def completeness_data(complete: bool, t_end_s: float, duration_s: float) -> dict[str, str]:
    """The ``custom_data`` entries that say whether a recorded run is complete.

    ``complete`` (``true``/``false``), ``t_end_s`` (the last step's time) and
    ``duration_requested_s`` (the number of steps asked for times dt); a bag is created
    with ``complete: false`` and marked complete only after its last step.
    """
    return {
        "complete": "true" if complete else "false",
        "t_end_s": repr(float(t_end_s)),
        "duration_requested_s": repr(float(duration_s)),
    }


def _checked_out(out: str | Path) -> Path:
    from dcv_control.io.recording import RecordingError, check_output_path

    try:
        return check_output_path(out)
    except RecordingError as exc:
        raise RunError(str(exc)) from None


def _truth_state_bytes(state: FloatArray) -> bytes:
    n = int(state[5])
    return wire.truth_state(
        state[0], state[1], state[2], state[3], state[4], state[6 : 7 + n], state[7 + n :]
    )


def _estimate_error(est: Estimate, plant: Plant) -> float:
    """Sup-norm of the estimate error over X, Y, z, w at the same node time (X, Y only
    when the plant has a grid of its own)."""
    if est.z.shape != plant.z.shape:
        return float(max(abs(est.X - plant.X), abs(est.Y - plant.Y)))
    return float(
        max(
            abs(est.X - plant.X),
            abs(est.Y - plant.Y),
            float(np.max(np.abs(est.z - plant.z))),
            float(np.max(np.abs(est.w - plant.w))),
        )
    )


def _cli_adjust(args: argparse.Namespace) -> Callable[[Scenario], Scenario]:
    """The command-line overrides (``--disturbance``, ``--seed``, ``--payload-sign``), for
    the model's scenario and the plant's alike."""

    def adjust(scenario: Scenario) -> Scenario:
        dist = replace(scenario.disturbance, enabled=args.disturbance != "off")
        if args.disturbance in ("literal", "per_mass"):
            dist = replace(dist, scale=args.disturbance)
        if args.seed is not None:
            dist = replace(dist, seed=args.seed)
        scenario = replace(scenario, disturbance=dist)
        if args.payload_sign is not None:
            scenario = replace(scenario, payload_sign=args.payload_sign)
        return scenario

    return adjust


def _params_of(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--params`` files layered, with the ``--plant-params`` files' values as
    ``plant.*`` entries on top (:func:`plant_overrides_from_files`)."""
    params = load_params_files(args.params or [default_params_path()])
    if args.plant_params:
        params |= plant_overrides_from_files(params, load_params_files(args.plant_params))
    return params


def _scenario_for(args: argparse.Namespace) -> Scenario:
    """The model's scenario: the ``--params`` files, then the command-line overrides."""
    params = load_params_files(args.params or [default_params_path()])
    scenario = scenario_from_params(params, validate=False)  # every value checked
    scenario = with_control(_cli_adjust(args)(scenario), args.control)
    check_scenario(scenario, validate_gains=scenario.law == "paper")
    return scenario


def plant_scenario_for(args: argparse.Namespace) -> Scenario | None:
    """The plant's scenario of ``--plant-params`` (their values over the ``--params`` files,
    later files winning, and any ``plant.*`` entries of those, with the same command-line
    overrides; :func:`dcv_plant_sim.core.mismatch.plant_scenario`); None without them."""
    return plant_scenario(_params_of(args), adjust=_cli_adjust(args))


def command(argv: Sequence[str] | None = None) -> int:
    """``dcv-sim``: run a scenario offline; returns an exit code."""
    parser = argparse.ArgumentParser(
        prog="dcv-sim",
        description="Run the DCV crane scenario offline (no DDS) and record it to an MCAP bag.",
    )
    parser.add_argument(
        "--params",
        action="append",
        help="ROS parameter YAML; repeat to layer files (default: installed dcv_paper.yaml)",
    )
    parser.add_argument(
        "--plant-params",
        action="append",
        help="parameter YAML layered over --params for the plant only (model mismatch: the "
        "observer and the law keep the --params model; only what the plant reads may "
        "differ, docs/parameters.md); repeat to layer, later files win",
    )
    parser.add_argument("--duration", type=float, help="run length in s (default: sim.duration)")
    parser.add_argument(
        "--control",
        choices=law_names(),
        default=None,
        help="the control law (default: controller.law of the params, paper)",
    )
    parser.add_argument(
        "--disturbance",
        choices=["off", "paper", "literal", "per_mass"],
        default="paper",
        help="off; paper (as in the params file); or force the scale convention",
    )
    parser.add_argument("--payload-sign", choices=["paper", "passive"], default=None)
    parser.add_argument("--seed", type=int, help="disturbance seed")
    parser.add_argument("--out", help="bag directory to create (must not exist)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument(
        "--system",
        help="a general system file (params/systems/*.yaml, docs/general_systems.md): run it "
        "instead of the DCV scenario (nominal, a force every step; --control paper or off)",
    )
    parser.add_argument(
        "--cells", type=int, help="with --system: grid cells N (default: dt ~ 1 ms)"
    )
    args = parser.parse_args(argv)
    if args.system is None and args.params:  # a params file's system.file, as for dcv-run
        try:
            layered = load_params_files(args.params)
            general = scenario_from_params(layered, validate=False)  # every value checked
        except (ConfigError, ModelError) as exc:
            print(f"dcv-sim: {exc}", file=sys.stderr)
            return 2
        if general.general.file:
            args.system = general.general.file
            if args.cells is None and general.general.cells:
                args.cells = general.general.cells
            if args.duration is None and "sim.duration" in layered:
                args.duration = general.sim.duration
    if args.system is not None:
        return _general_command(args)
    try:
        if args.out is not None:
            _checked_out(args.out)  # before any design work
        scenario = _scenario_for(args)
        result = run_scenario(
            scenario,
            plant_scenario=plant_scenario_for(args),
            duration=args.duration,
            out=args.out,
            progress=_progress_bar if sys.stderr.isatty() else None,
        )
    except (ConfigError, ModelError, RunError) as exc:
        print(f"dcv-sim: {exc}", file=sys.stderr)
        return 2
    summary = result.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            print(f"{key:32s} {value}")
    return result.status


def _general_command(args: argparse.Namespace) -> int:
    """``dcv-sim --system FILE``: the general system's run (core.general.run)."""
    from dcv_control.core.general.run import run_system
    from dcv_control.core.general.system_file import load_system_file

    control = {None: "paper", "paper": "paper", "off": "off"}.get(args.control)
    try:
        if control is None:
            raise RunError(f"--control {args.control} is not available with --system (paper, off)")
        file = load_system_file(args.system)
        result = run_system(
            file,
            duration=20.0 if args.duration is None else args.duration,
            control=control,  # type: ignore[arg-type]
            cells=args.cells,
        )
    except (ModelError, RunError) as exc:
        print(f"dcv-sim: {exc}", file=sys.stderr)
        return 2
    summary = {"system": file.system.name, **result.summary()}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            print(f"{key:32s} {value}")
    return 0


def _progress_bar(fraction: float) -> None:
    n = int(40 * fraction)
    sys.stderr.write(f"\r[{'#' * n}{'.' * (40 - n)}] {100 * fraction:5.1f}%")
    if fraction >= 1.0:
        sys.stderr.write("\n")


def main() -> None:
    """Console script ``dcv-sim``."""
    sys.exit(command())


if __name__ == "__main__":  # pragma: no cover
    main()
