"""Offline runner (no DDS): plant, observer and controller in one loop, recorded to a bag.

``dcv-sim`` runs one scenario and writes the same recorded output as the ROS run: a
rosbag2 directory with MCAP storage holding the same topics and layouts
(:mod:`dcv_control.io.topics`: one ``/dcv/payload/accel_batch``, ``/clock``, truth-row
message and force per control period). The loop per step k is exactly the one the ROS
nodes run in lockstep::

    a_k = plant.measurement()          # accelerometer sample arriving at t_k (stamp t_k - tau)
    U = loop.command(a_k)              # observer.update; law.force once per period (held)
    loop.apply(plant.step(U))          # the force the crane drive applied over [t_k, t_k + dt)

(:class:`dcv_control.core.loop.ClosedLoop`, the one closed-loop step), so the ROS path and
this path give the same numbers for the same inputs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.estimate_figures import estimate_figures
from dcv_control.apps.run_recorder import RunError, StepRecorder, checked_out, completeness_data
from dcv_control.core.config import ConfigError, Scenario
from dcv_control.core.estimate import EstimateLike
from dcv_control.core.laws import DEFAULT_LAW, ControlLaw
from dcv_control.core.loop import ClosedLoop
from dcv_control.core.metrics import (
    PAYLOAD_CHECK_AFTER_S,
    max_abs_after,
    state_decay_rate,
    state_norm,
)
from dcv_control.core.model import PAYLOAD_TOLERANCE_M
from dcv_control.core.observer import Estimate
from dcv_plant_sim.core.backends import PlantBackend, TruthView, make_plant
from dcv_plant_sim.core.bounds import check_run_resources
from dcv_plant_sim.core.mismatch import plant_grid_scenario
from dcv_plant_sim.core.plant import Plant

__all__ = [
    "RunError",
    "RunResult",
    "StepRecorder",
    "build_loop",
    "checked_out",
    "completeness_data",
    "feedback_step",
    "plant_grid_scenario",
    "run_scenario",
    "with_control",
]

FloatArray = NDArray[np.float64]


@dataclass
class RunResult:
    """Time series of one run (every step) and its status.

    Arrays have one entry per node time t_0..t_K; ``t`` counts from the run's start (the
    plant's clock read ``start_time`` + t, ``sim.start_time``, as a bag read by
    :func:`~dcv_control.io.recorded_run.load_run`); ``force[k]`` is U_k held over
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
    start_time: float = 0.0
    #: The estimator's figures (:mod:`dcv_control.apps.estimate_figures`): the recorded
    #: estimates (every ``sim.truth_decimation`` steps) against the truth, the last
    #: bias estimate and the true bias, the fixes.
    estimator: dict[str, Any] = field(default_factory=dict)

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
            **self.estimator,
        }


def feedback_step(
    plant: PlantBackend | Plant, law: ControlLaw | None, loop: ClosedLoop | None = None
) -> float:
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
    return ClosedLoop.for_law(
        scenario.law,
        scenario.law_context(),
        payload_velocity_at_start=scenario.payload_velocity_at_start,
        estimator=scenario.observer.estimator,
        estimator_values=scenario.estimator_values(),
        start_time=scenario.sim.start_time,
    )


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
    return StepRecorder(checked_out(out), scenario, n_steps, extra, plant)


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
        model's. The observer and the law always use ``scenario``. The plant is the
        backend of ``sim.plant`` (:func:`dcv_plant_sim.core.backends.make_plant`); it
        exchanges samples and forces with the loop at the model's step; the bag records
        its values that differ from the model's as ``plant.*`` custom_data.
    """
    scenario = with_control(scenario, control, constant_force)
    if out is not None:
        checked_out(out)  # before any work
    n_steps = _step_count(scenario, duration)
    check_run_resources(scenario, duration)  # before anything is allocated
    if plant_scenario is not None:
        check_run_resources(plant_grid_scenario(plant_scenario), duration)
    plant = make_plant(scenario, plant_scenario)
    loop = build_loop(scenario)
    extra = plant.metadata() | (custom_data or {})
    recorder = _open_recorder(out, scenario, n_steps, extra, plant.scenario)
    if recorder is not None:
        recorder.sensing_diagnostics = plant.accelerometer.diagnostics
    if recorder is not None and record_estimate_every is not None:
        recorder.estimate_every = int(record_estimate_every)
    series = _Series(n_steps + 1)
    start = time.perf_counter()
    try:
        _run_steps(plant, loop, n_steps, series, recorder, progress)
        if recorder is not None:
            t_end = float(series.t[-1]) - scenario.sim.start_time  # from the run's start
            done = completeness_data(True, t_end, n_steps * scenario.grid.dt)
            recorder.bag.update_custom_data(done)
    finally:
        wall = time.perf_counter() - start
        if recorder is not None:
            recorder.close()
    counts = {"nonfinite_forces": loop.counts.nonfinite_forces}
    # the steps that ended past a crane limit (the drive's force and rate win over its
    # speed and stroke governor): crane_speed_over, crane_stroke_over
    counts |= {k: int(v) for k, v in plant.diagnostics().items() if k.endswith("_over")}
    if recorder is not None:
        counts["recorded"] = recorder.recorded()
    result = series.result(wall, Path(out) if out is not None else None, counts, scenario.law)
    result.start_time = t0 = scenario.sim.start_time
    if t0:
        result.t = result.t - t0  # from the run's start
    return result


def _run_steps(
    plant: PlantBackend,
    loop: ClosedLoop,
    n_steps: int,
    series: _Series,
    recorder: StepRecorder | None,
    progress: Callable[[float], None] | None,
) -> None:
    """The loop of the module docstring for k = 0..n_steps (the last sample has no step)."""
    decim = plant.scenario.sim.truth_decimation
    series.round_trip = plant.round_trip_s
    series.every = plant.series_every
    last_force = 0.0
    for k in range(n_steps + 1):
        truth = plant.truth
        series.sample(k, truth)
        accel = plant.measurement() if k < n_steps else None
        arrived = plant.measurements() if k < n_steps else ()
        if recorder is not None:
            flush = loop.period_start or k == n_steps
            recorder.truth(k, truth, last_force, accel, flush, arrived)
        if accel is None:
            series.force[k] = last_force
            break
        start = loop.period_start
        U = loop.command(accel if math.isfinite(accel) else None, arrived)  # NaN: lost
        est = loop.estimate
        if est is not None and k % decim == 0:
            series.observer_error.append(_estimate_error(est, truth))
            series.estimates.append((truth.t, est.b_L_hat, est.b_L_variance, truth.b_L))
        series.fixes += sum(m.sensor == "position_fix" for m in arrived)
        if recorder is not None:
            recorder.step(k, plant.t, est if start else None, U, loop, start)
        series.force[k] = last_force = plant.step(U)
        loop.apply(last_force)  # the observer's input: the force the crane drive applied
        if progress is not None and k % 1000 == 0:
            progress(k / n_steps)
    obs = loop.observer
    series.sensing = plant.accelerometer.diagnostics() | (obs.diagnostics() if obs else {})


class _Series:
    """The per-step time series of a run.

    The cable's energy and the state norm read the cable's fields (z, w): on a backend
    whose field reads are costly (``PlantBackend.series_every`` > 1, MoorDyn) they are
    sampled every ``every`` steps and at the last, and linearly interpolated between in
    :meth:`result` (they are plotted and fitted over seconds); the rest every step.
    """

    def __init__(self, shape: int) -> None:
        self.t = np.empty(shape)
        self.X = np.empty(shape)
        self.Y = np.empty(shape)
        self.b_L = np.empty(shape)
        self.energy = np.empty(shape)
        self.force = np.zeros(shape)
        self.norm = np.empty(shape)
        self.round_trip = math.nan
        self.every = 1
        self.observer_error: list[float] = []
        self.estimates: list[tuple[float, float, float, float]] = []  # t, b_L^, var, b_L
        self.fixes = 0
        self.sensing: dict[str, str] = {}

    def sample(self, k: int, plant: TruthView) -> None:
        self.t[k], self.X[k], self.Y[k], self.b_L[k] = plant.t, plant.X, plant.Y, plant.b_L
        if self.every == 1 or k % self.every == 0 or k == self.t.size - 1:
            self.energy[k] = plant.cable_energy()
            self.norm[k] = state_norm(plant.X, plant.Y, plant.z, plant.w)

    def _fields(self) -> tuple[FloatArray, FloatArray]:
        """Energy and norm on every step (interpolated between the sampled steps)."""
        if self.every == 1:
            return self.energy, self.norm
        idx = np.arange(self.t.size)
        taken = (idx % self.every == 0) | (idx == idx[-1])
        return (
            np.interp(idx, idx[taken], self.energy[taken]),
            np.interp(idx, idx[taken], self.norm[taken]),
        )

    def result(self, wall: float, bag: Path | None, counts: dict[str, int], law: str) -> RunResult:
        energy, norm = self._fields()
        finite = bool(np.all(np.isfinite(energy)) and np.all(np.isfinite(self.force)))
        return RunResult(
            status=0 if finite else 1,
            message="ok" if finite else "non-finite values in the run",
            t=self.t,
            X=self.X,
            Y=self.Y,
            b_L=self.b_L,
            cable_energy=energy,
            force=self.force,
            observer_error=np.asarray(self.observer_error),
            wall_time_s=wall,
            bag=bag,
            counts=counts,
            control_law=law,
            state_norm=norm,
            round_trip_s=self.round_trip,
            estimator=self._estimator_figures(),
        )

    def _estimator_figures(self) -> dict[str, Any]:
        est = np.array(self.estimates, dtype=np.float64).reshape(-1, 4)
        t = est[:, 0] - float(self.t[0])
        return estimate_figures(t, est[:, 1], est[:, 3], est[:, 2], self.sensing, self.fixes)


def _estimate_error(est: Estimate, plant: EstimateLike) -> float:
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
