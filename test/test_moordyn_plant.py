"""The MoorDyn plant backend (sim.plant: moordyn): start, truth, refusals, faults."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dcv_control.core.config import scenario_from_params
from dcv_plant_sim.core.backends import PlantBackendError, make_plant
from dcv_plant_sim.core.backends.moordyn_model import CableSetup

BASE = {
    "sim.plant": "moordyn",
    "model.payload_sign": "passive",
    "disturbance.enabled": False,
    "moordyn.segments": 10,
}


def _plant(**extra: object):
    return make_plant(scenario_from_params({**BASE, **extra}))


def test_paper_sign_and_paper_disturbance_are_refused_by_name() -> None:
    with pytest.raises(PlantBackendError, match="model.payload_sign"):
        make_plant(scenario_from_params({**BASE, "model.payload_sign": "paper"}))
    with pytest.raises(PlantBackendError, match="disturbance.enabled"):
        make_plant(scenario_from_params({**BASE, "disturbance.enabled": True}))


def test_start_maps_the_paper_data_and_hangs_in_static_equilibrium() -> None:
    plant = _plant()
    truth = plant.truth
    assert (truth.X, truth.Y) == (2.0, -2.0)
    assert abs(truth.b0) < 1e-12 and abs(truth.b_L) < 1e-12
    # u_t = (z + w) / 2 on the nodes is the paper's 2 (sin + cos)(pi x / L)
    depth = truth.nodes()[0]
    s = depth / plant.scenario.physical.L
    ut = 0.5 * (truth.z + truth.w)
    np.testing.assert_allclose(ut, 2.0 * (np.sin(np.pi * s) + np.cos(np.pi * s)), atol=1e-5)
    setup = CableSetup.from_scenario(plant.scenario)
    tension = plant.tension()
    # still water: the payload's net weight at the bottom, less the cable's buoyancy above
    # (the end nodes carry their end segment's tension)
    segments = setup.segment_tensions()
    assert tension[-1] == pytest.approx(segments[-1], rel=5e-3)
    assert tension[0] == pytest.approx(segments[0], rel=5e-3)
    assert segments[-1] - segments[0] == pytest.approx(
        -setup.wet_weight * setup.unstretched * (1 - 1 / setup.segments), rel=1e-9
    )
    assert depth[-1] == pytest.approx(plant.scenario.physical.L, rel=1e-9)


def test_accelerometer_is_the_payload_acceleration_delayed_tau() -> None:
    plant = _plant()
    n_delay = round(plant.scenario.tau / plant.dt)
    accel = [plant.truth.payload_acceleration]
    samples = [plant.measurement()]
    for _ in range(n_delay + 5):
        plant.step(1.0e5)
        accel.append(plant.truth.payload_acceleration)
        samples.append(plant.measurement())
    assert samples[:n_delay] == [0.0] * n_delay
    assert samples[n_delay:] == accel[: len(samples) - n_delay]
    assert all(math.isfinite(a) for a in accel)


def test_crane_force_moves_the_crane_then_the_payload_follows() -> None:
    plant = _plant(**{"initial.z_amplitude": 0.0, "initial.w_amplitude": 0.0})
    assert (plant.truth.X, plant.truth.Y) == (0.0, 0.0)
    for _ in range(round(10.0 / plant.dt)):
        plant.step(1.0e6)
    assert plant.truth.b0 > 1.0
    assert 0.0 < plant.truth.b_L < plant.truth.b0
    assert math.isfinite(plant.truth.cable_energy()) and plant.truth.cable_energy() > 0.0


def test_metadata_records_the_backend_and_its_version() -> None:
    meta = _plant().metadata()
    assert meta["plant_backend"] == "moordyn"
    assert meta["plant_backend.moordyn_version"] == "2.7.2"
    assert float(meta["plant_backend.moordyn_step_s"]) > 0.0


def test_truth_riemann_variables_use_second_order_slopes_and_the_model_c() -> None:
    plant = _plant()
    for _ in range(200):
        plant.step(2.0e5)
    depth, u, ut = plant.truth.nodes()
    ux = np.gradient(u, depth, edge_order=2)
    c = plant.model.constants.wave_speed
    np.testing.assert_allclose(plant.truth.z, ut - c * ux, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(plant.truth.w, ut + c * ux, rtol=1e-12, atol=1e-12)
    s = plant.truth.z**2 + plant.truth.w**2
    energy = 0.25 * 8.02 * np.trapezoid(s, depth)
    assert plant.truth.cable_energy() == pytest.approx(energy, rel=1e-12)


def test_reset_starts_moordyn_again_from_the_initial_data() -> None:
    plant = _plant()
    first = [plant.advance(1.0e5, 5).samples for _ in range(3)]
    b_L = plant.truth.b_L
    plant.reset()
    assert plant.k == 0 and plant.truth.b_L == 0.0 and plant.truth.X == 2.0
    again = [plant.advance(1.0e5, 5).samples for _ in range(3)]
    assert again == first and plant.truth.b_L == b_L
