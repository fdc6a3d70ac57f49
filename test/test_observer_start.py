"""observer.payload_velocity_at_start reaches the estimator offline as in the node."""

from __future__ import annotations

import pytest

from dcv_control.apps.runner import build_loop
from dcv_control.core.config import scenario_from_params
from dcv_plant_sim.core.backends import make_plant


@pytest.mark.parametrize("estimator", ["paper", "kalman"])
def test_the_offline_estimator_integrates_from_the_parameter(estimator: str) -> None:
    runs = []
    for y0 in (-2.0, 0.0):
        scenario = scenario_from_params(
            {"observer.payload_velocity_at_start": y0, "observer.estimator": estimator}
        )
        assert scenario.payload_velocity_at_start == y0
        loop = build_loop(scenario)
        assert loop.observer is not None
        plant = make_plant(scenario, None)
        for _ in range(500):
            loop.apply(plant.step(loop.command(plant.measurement(), plant.measurements())))
        assert loop.estimate is not None
        runs.append(loop.estimate.Y)
    assert runs[0] != runs[1]  # the start of the integrated velocity reaches the estimate
