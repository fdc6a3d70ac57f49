"""The bag of an offline run: the topics and layouts plant_sim and the nodes publish."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import Scenario
from dcv_control.core.loop import ClosedLoop
from dcv_control.core.measurement import Measurement
from dcv_control.core.observer import Estimate
from dcv_control.core.run_clock import RunClock
from dcv_control.io import markers, topics, wire
from dcv_control.io.estimate_msg import estimate_message, physical_message
from dcv_control.io.wire_sensors import PeriodSensors
from dcv_plant_sim.core.backends import TruthView
from dcv_plant_sim.core.schedule import PeriodBatch
from dcv_plant_sim.core.truth import truth_state_vector, truth_summary_vector, truth_tension

__all__ = ["RunError", "StepRecorder", "checked_out", "completeness_data"]

FloatArray = NDArray[np.float64]


class RunError(ValueError):
    """A run could not be set up (bad option or output path)."""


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
        self.plant_scenario = plant if plant is not None else scenario
        self.decim = scenario.sim.truth_decimation
        self.estimate_every = self.decim
        self.dt = scenario.grid.dt
        #: Step -> stamp: t_k = sim.start_time + k dt, as plant_sim stamps.
        self.clock = RunClock(scenario.sim.start_time, self.dt)
        self.batch = PeriodBatch()
        self.period_sensors = PeriodSensors(plant or scenario, scenario.grid)
        #: The plant's sensor figures for /diagnostics (the accelerometer's true bias).
        self.sensing_diagnostics: Callable[[], dict[str, str]] = dict
        self.steps_per_s = round(1.0 / scenario.grid.dt)
        self.n_steps = n_steps

    def truth(
        self,
        k: int,
        plant: TruthView,
        last_force: float,
        accel: float | None,
        flush: bool,
        arrived: Sequence[Measurement] = (),
    ) -> None:
        """The truth row and the sample (None at the end) of step k into the period's
        batch, the full truth (decimated); at a period boundary (``flush``) ``/clock``, the
        batch and the truth rows, as plant_sim publishes them, stamped t_k = t_0 + k dt
        (the model's step; a plant on its own grid is at its node nearest t_k)."""
        stamp = wire.seconds_to_ns(self.clock.time(k))
        if accel is not None:
            self.batch.sample(k, accel)
        self.batch.measure(arrived)
        self.batch.row(truth_summary_vector(plant, last_force))
        if k % self.decim == 0:
            state = truth_state_vector(plant)
            self.bag.write(topics.TRUTH_STATE, stamp, _truth_state_bytes(state))
            depth, tension = truth_tension(plant, self.plant_scenario)
            self.bag.write(topics.TRUTH_TENSION, stamp, wire.truth_tension(plant.t, depth, tension))
        if self.cable.due(k):  # a backend without an ocean current has none (NaN)
            p, current = plant, float(getattr(plant, "current", math.nan))
            cable, tf = self.cable.truth(stamp, p.z, p.w, p.b0, p.b_L, current)
            self.bag.write(topics.TRUTH_CABLE, stamp, cable)
            self.bag.write(topics.TF, stamp, tf)
        if not flush:
            return
        self.bag.write(topics.CLOCK, stamp, wire.clock(stamp))
        ks, samples, kf, forces, rows = self.batch.flush()
        batch = wire.AccelBatch(
            ks,
            tuple(samples),
            kf,
            tuple(forces),
            self.dt,
            stamp_ns=stamp,
            measurements=self.batch.take_measurements(),
        )
        self.bag.write(topics.ACCEL_BATCH, stamp, wire.accel_batch(batch))
        for spec, _log, data in self.period_sensors.messages(batch):
            self.bag.write(spec, stamp, data)  # logged with the period, as plant_sim sends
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
            values = {k2: str(v) for k2, v in counts.items()} | self.sensing_diagnostics()
            if loop.observer is not None:
                values |= loop.observer.diagnostics()
            status = wire.DiagnosticStatus(
                name="dcv/offline_runner",
                message=f"control {loop.law.name}, step {k}/{self.n_steps}",
                values=values,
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

    ``complete`` (``true``/``false``), ``t_end_s`` (the last step's time, from the run's
    start ``sim.start_time``) and
    ``duration_requested_s`` (the number of steps asked for times dt); a bag is created
    with ``complete: false`` and marked complete only after its last step.
    """
    return {
        "complete": "true" if complete else "false",
        "t_end_s": repr(float(t_end_s)),
        "duration_requested_s": repr(float(duration_s)),
    }


def checked_out(out: str | Path) -> Path:
    """``out`` checked as a new bag directory (RunError naming it otherwise)."""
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
