"""Offline runner (no DDS): plant, observer and controller in one loop, recorded to a bag.

``dcv-sim`` runs one scenario and writes the same recorded output as the ROS run: a
rosbag2 directory with MCAP storage holding the same topics and layouts
(:mod:`dcv_control.io.topics`). The loop per step k is exactly the one the ROS nodes run
in lockstep::

    a_k = plant.measurement()          # accelerometer sample arriving at t_k (stamp t_k - tau)
    est = observer.update(a_k)         # estimate at t_k
    U_k = controller.force(est)        # crane force held over [t_k, t_k + dt)
    observer.advance(U_k)
    plant.step(U_k)

so the ROS path and this path give the same numbers for the same inputs.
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
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import ConfigError, Scenario, load_scenario
from dcv_control.core.model import ModelError
from dcv_control.io import topics, wire
from dcv_control.io.estimate_msg import physical_vector
from dcv_plant_sim.core.plant import Plant
from dcv_plant_sim.core.truth import truth_state_vector, truth_summary_vector

FloatArray = NDArray[np.float64]
Control = Literal["off", "paper", "constant"]


class RunError(ValueError):
    """A run could not be set up (bad option or output path)."""


class EstimateLike(Protocol):
    """What the controller reads and the recorder writes of an estimate."""

    t: float
    X: float
    Y: float
    z: FloatArray
    w: FloatArray
    v: FloatArray


class LoopObserver(Protocol):
    """Observer interface used by the loop."""

    def update(self, accel: float | None) -> Any: ...

    def advance(self, U: float) -> None: ...


@dataclass
class RunResult:
    """Time series of one run (every step) and its status.

    Arrays have one entry per node time t_0..t_K; ``force[k]`` is U_k held over
    [t_k, t_{k+1}) (the last entry repeats the last force).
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

    def summary(self) -> dict[str, Any]:
        """Headline numbers (JSON-serialisable)."""
        return {
            "status": self.status,
            "message": self.message,
            "t_end_s": float(self.t[-1]),
            "payload_displacement_final_m": float(self.b_L[-1]),
            "payload_tolerance_m": 2.5,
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


def feedback_step(plant: Plant, controller: Any, observer: Any = None) -> float:
    """One step of the loop without recording; returns the force U_k applied (N).

    Output feedback when ``observer`` is given (the order of the module docstring),
    otherwise full-state feedback ``controller.force(plant)`` (the plant exposes X, Y, z, w);
    ``controller = None`` is the open loop (U = 0).
    """
    if controller is None:
        U = 0.0
    elif observer is not None:
        U = float(controller.force(observer.update(plant.measurement())))
        observer.advance(U)
    else:
        U = float(controller.force(plant))
    plant.step(U)
    return U


def build_controller(scenario: Scenario, control: Control, constant_force: float = 0.0) -> Any:
    """The observer/controller pair for ``control`` (None, None for open loop)."""
    if control == "off":
        return None, None
    if control == "constant":
        return None, constant_force
    from dcv_control.core.controller import Controller
    from dcv_control.core.observer import Observer

    system, grid = scenario.system, scenario.grid
    observer = Observer(system, grid, scenario.gains)
    controller = Controller(system, grid, scenario.gains)
    return observer, controller


def run_scenario(
    scenario: Scenario,
    *,
    control: Control = "paper",
    duration: float | None = None,
    out: str | Path | None = None,
    constant_force: float = 0.0,
    progress: Callable[[float], None] | None = None,
    record_estimate_every: int | None = None,
    custom_data: dict[str, str] | None = None,
) -> RunResult:
    """Run one scenario offline; record it to ``out`` (a new bag directory) if given.

    Parameters
    ----------
    scenario : validated scenario (gains, disturbance, initial data, sim settings).
    control : ``"paper"`` (the paper's observer + controller), ``"off"`` (U = 0) or
        ``"constant"`` (U = ``constant_force`` N; a test input).
    duration : run length in s (default ``scenario.sim.duration``).
    out : bag directory to create (refused if it exists).
    record_estimate_every : record /dcv/observer/state every this many steps (default
        ``scenario.sim.truth_decimation``); the full estimate is 33 kB per step.
    custom_data : extra ``metadata.yaml`` custom_data entries; the bag always carries its
        scenario there (:func:`dcv_control.apps.replay.scenario_custom_data`).
    """
    if control not in ("off", "paper", "constant"):
        raise RunError(f"control = {control!r} must be 'off', 'paper' or 'constant'")
    grid = scenario.grid
    t_end = scenario.sim.duration if duration is None else float(duration)
    if not (math.isfinite(t_end) and t_end > 0.0):
        raise RunError(f"duration = {t_end!r} s must be positive")
    n_steps = round(t_end / grid.dt)
    decim = scenario.sim.truth_decimation
    est_every = decim if record_estimate_every is None else int(record_estimate_every)
    # u(x, t) is neither recorded nor returned: skip its per-step O(N) update
    plant = Plant(scenario, track_displacement=False)
    observer, controller = build_controller(scenario, control, constant_force)
    recorder = None
    if out is not None:
        from dcv_control.io.recording import BagRecorder

        out_path = Path(out)
        if out_path.exists():
            raise RunError(f"output path {str(out_path)!r} exists; refusing to overwrite it")
        from dcv_control.apps.replay import scenario_custom_data

        custom = scenario_custom_data(
            scenario, control=control, constant_force=constant_force, source="dcv-sim"
        )
        recorder = BagRecorder(out_path, custom_data=custom | (custom_data or {}))
    shape = n_steps + 1
    t = np.empty(shape)
    X = np.empty(shape)
    Y = np.empty(shape)
    bL = np.empty(shape)
    energy = np.empty(shape)
    force = np.zeros(shape)
    obs_err: list[float] = []
    counts = {"nonfinite_forces": 0}
    tau_ns = wire.seconds_to_ns(grid.tau)
    wave_speed = scenario.constants.wave_speed
    last_force = 0.0
    start = time.perf_counter()
    try:
        for k in range(shape):
            t[k], X[k], Y[k], bL[k] = plant.t, plant.X, plant.Y, plant.b_L
            energy[k] = plant.cable_energy()
            stamp = wire.seconds_to_ns(plant.t)
            if recorder is not None:
                recorder.write(topics.CLOCK, stamp, wire.clock(stamp))
                summary = truth_summary_vector(plant, last_force)
                recorder.write(topics.TRUTH, stamp, wire.truth_summary(summary))
                if k % decim == 0:
                    state = truth_state_vector(plant)
                    recorder.write(topics.TRUTH_STATE, stamp, _truth_state_bytes(state))
            if k == n_steps:
                force[k] = last_force
                break
            accel = plant.measurement()
            if recorder is not None:
                recorder.write(topics.ACCEL, stamp, wire.imu(stamp - tau_ns, accel))
            if observer is not None:
                est = observer.update(accel)
                U = float(controller.force(est))
                if k % decim == 0:
                    obs_err.append(_estimate_error(est, plant))
                if recorder is not None and k % est_every == 0:
                    recorder.write(
                        topics.ESTIMATE,
                        stamp,
                        wire.estimate(est.t, est.X, est.Y, est.b_L_hat, est.z, est.w, est.v),
                    )
                if recorder is not None and k % decim == 0:
                    vec = physical_vector(est, wave_speed)
                    recorder.write(
                        topics.ESTIMATE_PHYSICAL,
                        stamp,
                        wire.float64_array(vec, "estimate_physical"),
                    )
            elif controller is not None:
                U = float(controller)
            else:
                U = 0.0
            if not math.isfinite(U):
                counts["nonfinite_forces"] += 1
                U = 0.0
            if recorder is not None:
                recorder.write(topics.FORCE, stamp, wire.wrench(stamp, U))
            if observer is not None:
                observer.advance(U)
            plant.step(U)
            force[k] = U
            last_force = U
            if progress is not None and k % 1000 == 0:
                progress(k / n_steps)
            if recorder is not None and k % round(1.0 / grid.dt) == 0:
                status = wire.DiagnosticStatus(
                    name="dcv/offline_runner",
                    message=f"control {control}, step {k}/{n_steps}",
                    values={k2: str(v) for k2, v in counts.items()},
                )
                recorder.write(topics.DIAGNOSTICS, stamp, wire.diagnostic_array(stamp, [status]))
    finally:
        wall = time.perf_counter() - start
        if recorder is not None:
            recorder.close()
    finite = bool(np.all(np.isfinite(energy)) and np.all(np.isfinite(force)))
    return RunResult(
        status=0 if finite else 1,
        message="ok" if finite else "non-finite values in the run",
        t=t,
        X=X,
        Y=Y,
        b_L=bL,
        cable_energy=energy,
        force=force,
        observer_error=np.asarray(obs_err),
        wall_time_s=wall,
        bag=Path(out) if out is not None else None,
        counts=counts | ({} if recorder is None else {"recorded": sum(recorder.counts.values())}),
    )


def _truth_state_bytes(state: FloatArray) -> bytes:
    n = int(state[5])
    return wire.truth_state(
        state[0], state[1], state[2], state[3], state[4], state[6 : 7 + n], state[7 + n :]
    )


def _estimate_error(est: Any, plant: Plant) -> float:
    """Sup-norm of the estimate error over X, Y, z, w at the same node time."""
    return float(
        max(
            abs(est.X - plant.X),
            abs(est.Y - plant.Y),
            float(np.max(np.abs(est.z - plant.z))),
            float(np.max(np.abs(est.w - plant.w))),
        )
    )


def _scenario_for(args: argparse.Namespace) -> Scenario:
    scenario = load_scenario(args.params, validate=False)
    dist = replace(scenario.disturbance, enabled=args.disturbance != "off")
    if args.disturbance in ("literal", "per_mass"):
        dist = replace(dist, scale=args.disturbance)
    if args.seed is not None:
        dist = replace(dist, seed=args.seed)
    scenario = replace(scenario, disturbance=dist)
    if args.payload_sign is not None:
        scenario = replace(scenario, payload_sign=args.payload_sign)
    from dcv_control.core.config import check_scenario

    check_scenario(scenario, validate_gains=args.control == "paper")
    return scenario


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
    parser.add_argument("--duration", type=float, help="run length in s (default: sim.duration)")
    parser.add_argument("--control", choices=["off", "paper"], default="paper")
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
    args = parser.parse_args(argv)
    try:
        scenario = _scenario_for(args)
        result = run_scenario(
            scenario,
            control=args.control,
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


def _progress_bar(fraction: float) -> None:
    n = int(40 * fraction)
    sys.stderr.write(f"\r[{'#' * n}{'.' * (40 - n)}] {100 * fraction:5.1f}%")
    if fraction >= 1.0:
        sys.stderr.write("\n")


def main() -> None:
    """Console script ``dcv-sim``."""
    sys.exit(command())
