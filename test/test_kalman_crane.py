"""``kalman.crane_velocity_gain``: the kalman estimator corrects its crane velocity X^ with
the crane's own readings (``sim.sensors: crane_state``), docs/sensing.md.

The case: the linear plant in a steady 0.5 m/s current (the design model, with its drag
linearised about 0.5 m/s, has no current: the load on the cable pulls the crane where
the observer's crane ODE does not), the mpc law, tactical_lbl sensors, a coarse grid."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.runner import build_loop
from dcv_control.core.config import load_params_files, scenario_from_params
from dcv_plant_sim.core.backends import make_plant

ROOT = Path(__file__).resolve().parents[1]
CASE = {
    "sim.plant": "linear",
    "sim.dt": 0.01,
    "controller.period": 0.01,
    "initial.settled": False,
    "current.ramp_time": 0.0,
    "current.ramp_to": 0.5,
    "model.drag_speed": 0.5,
    "mpc.load_walk": 0.0,  # the law projects the estimate: only the estimator differs
}
DURATION = 100.0


def _run(sensors: str, gain: float) -> tuple[np.ndarray, np.ndarray]:
    """(forces, |X^ - X| after 20 s) of one run."""
    params = load_params_files([ROOT / "params" / "scenarios" / "current_hold.yaml"])
    values = CASE | {"sim.sensors": sensors, "kalman.crane_velocity_gain": gain}
    sc = scenario_from_params(params | values)
    plant, loop = make_plant(sc, None), build_loop(sc)
    forces, errors = [], []
    for _ in range(round(DURATION / sc.grid.dt)):
        truth = plant.truth
        U = loop.command(plant.measurement(), plant.measurements())
        forces.append(U)
        if truth.t >= 20.0:
            errors.append(abs(loop.estimate.X - truth.X))
        loop.apply(plant.step(U))
    return np.array(forces), np.array(errors)


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    return {
        "none": _run("position_fix", 1.0),
        "off": _run("position_fix,crane_state", 0.0),
        "fused": _run("position_fix,crane_state", 1.0),
    }


def test_gain_zero_is_the_estimator_without_the_sensor(runs) -> None:
    np.testing.assert_array_equal(runs["off"][0], runs["none"][0])


def test_fused_readings_cut_the_crane_velocity_error(runs) -> None:
    off, fused = runs["off"][1], runs["fused"][1]
    assert np.median(fused) <= 0.5 * np.median(off)
    assert np.max(fused) < np.max(off)
    assert np.median(fused) <= 0.03  # m/s: the readings' 0.005 m/s noise plus the lag


def test_observer_gains_grow_as_exp_c1_travel_time() -> None:
    """The paper observer's cable injection grows as exp(c1 L / c) with the design's drag
    (docs/sensing.md, the known limit): the slope of ln max|h2| against c1 / q1 (the
    damping times the travel time) is about 1 between drag_speed 0.25 and 1.0 m/s."""
    from dcv_control.core.observer import Observer

    params = load_params_files([ROOT / "params" / "scenarios" / "paper_real.yaml"])
    points = []
    for speed in (0.25, 0.5, 0.75, 1.0):
        sc = scenario_from_params(params | {"model.drag_speed": speed})
        h2 = Observer(sc.system, sc.grid, sc.gains).injections.h2
        points.append((sc.system.c1 / sc.system.q1, np.log(np.max(np.abs(h2)))))
    x, y = np.array(points).T
    slopes = np.diff(y) / np.diff(x)
    assert np.all((slopes > 0.9) & (slopes < 1.3)), slopes
