"""The MoorDyn plant's current: profiles, heading, ramp (current.*, issue 23)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dcv_control.core.config import ConfigError, scenario_from_params
from dcv_plant_sim.core.backends import make_plant
from dcv_plant_sim.core.backends.moordyn_model import current_speed, current_velocity

BASE = {"sim.plant": "moordyn", "model.payload_sign": "passive", "disturbance.enabled": False}
STILL = {"initial.z_amplitude": 0.0, "initial.w_amplitude": 0.0, "moordyn.segments": 10}


def _sc(**extra: object):
    return scenario_from_params({**BASE, **extra})


def test_profiles_and_heading() -> None:
    depth = np.array([0.0, 500.0, 1000.0])
    vel, acc = current_velocity(_sc(**{"current.speed": 1.0}), depth, 0.0)
    np.testing.assert_allclose(vel, [[1.0, 0.0, 0.0]] * 3)
    assert not acc.any()
    lin = _sc(**{"current.speed": 1.0, "current.profile": "linear"})
    np.testing.assert_allclose(current_velocity(lin, depth, 0.0)[0][:, 0], [1.0, 0.55, 0.1])
    power = _sc(**{"current.speed": 2.0, "current.profile": "power", "current.exponent": 0.5})
    got = current_velocity(power, depth, 0.0)[0][:, 0]
    np.testing.assert_allclose(got, 2.0 * np.sqrt(1.0 - depth / 2000.0))
    across = _sc(**{"current.speed": 1.0, "current.direction": 90.0})
    np.testing.assert_allclose(
        current_velocity(across, depth, 0.0)[0][0], [0.0, 1.0, 0.0], atol=1e-15
    )
    with pytest.raises(ConfigError, match="current.profile"):
        _sc(**{"current.profile": "tidal"})


def test_ramp_of_the_speed() -> None:
    sc = _sc(**{"current.ramp_to": 1.0, "current.ramp_start": 2.0, "current.ramp_time": 4.0})
    assert current_speed(sc, 1.0) == (0.0, 0.0)
    assert current_speed(sc, 4.0) == pytest.approx((0.5, 0.25))
    assert current_speed(sc, 7.0) == (1.0, 0.0)


def test_a_ramped_current_pushes_the_payload_downstream() -> None:
    ramp = {"current.ramp_to": 1.0, "current.ramp_time": 4.0}
    plant = make_plant(_sc(**STILL, **ramp))
    still = make_plant(_sc(**STILL))
    for _ in range(round(8.0 / plant.dt)):
        plant.step(0.0)
        still.step(0.0)
    assert abs(still.truth.b_L) < 1e-6
    assert plant.truth.b_L > 0.05  # downstream (+b) under the payload's and cable's drag
    assert math.isfinite(plant.truth.cable_energy())
