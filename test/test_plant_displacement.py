"""The displacement field u(x,t) integrates u_t = (z + w)/2 and matches both ends."""

from __future__ import annotations

import numpy as np
import pytest

from dcv_control.core.config import load_scenario
from dcv_plant_sim.core.plant import Plant, PlantError


def test_displacement_ends_are_crane_and_payload_positions() -> None:
    # u(0,t) = b0(t) and u(L,t) = b_L(t) (eq:5.2, eq:5.4): at the ends u_t is X and Y,
    # integrated by the same trapezoid rule as b0 and b_L.
    plant = Plant(load_scenario(), disturbance_enabled=True)
    for k in range(3000):
        plant.step(2.0e5 * np.sin(1.0e-3 * k))
    u = plant.u
    assert u[0] == pytest.approx(plant.b0, abs=1e-10 * max(1.0, abs(plant.b0)))
    assert u[-1] == pytest.approx(plant.b_L, abs=1e-10 * max(1.0, abs(plant.b_L)))


def test_displacement_is_the_trapezoid_integral_of_the_cable_velocity() -> None:
    plant = Plant(load_scenario(), disturbance_enabled=False)
    u_ref = plant.u.copy()
    for _ in range(500):
        ut_old = 0.5 * (plant.z + plant.w)
        plant.step(0.0)
        u_ref += 0.5 * plant.dt * (ut_old + 0.5 * (plant.z + plant.w))
    np.testing.assert_allclose(plant.u, u_ref, rtol=0, atol=1e-12)


def test_untracked_displacement_is_refused() -> None:
    plant = Plant(load_scenario(), track_displacement=False)
    with pytest.raises(PlantError, match="track_displacement=True"):
        _ = plant.u
