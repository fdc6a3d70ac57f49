"""The delayed accelerometer: exactly n_delay steps (tau) late, zero before tau, seeded noise."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dcv_control.core.config import DisturbanceConfig, Scenario, SimConfig
from dcv_plant_sim.core.plant import Plant


def _scenario(noise_std: float = 0.0, seed: int = 2) -> Scenario:
    sim = dataclasses.replace(
        SimConfig(), dt=2.0e-3, measurement_noise_std=noise_std, noise_seed=seed
    )
    dist = DisturbanceConfig(scale="per_mass")
    return Scenario(sim=sim, tau=0.1, disturbance=dist)


def _run(plant: Plant, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    acc, meas, Y, t = [], [], [], []
    for k in range(n):
        acc.append(plant.payload_acceleration)
        meas.append(plant.measurement())
        Y.append(plant.Y)
        t.append(plant.t)
        plant.step(1.0e5 * np.sin(0.7 * k * plant.dt))
    return np.array(acc), np.array(meas), np.array(Y), np.array(t)


def test_measurement_is_true_acceleration_tau_earlier_and_zero_before() -> None:
    plant = Plant(_scenario())
    nd = plant.n_delay
    assert nd == 50
    assert nd * plant.dt == pytest.approx(plant.grid.tau, rel=1e-15)
    assert plant.grid.tau == pytest.approx(0.1, rel=1e-3)
    acc, meas, _, t = _run(plant, 600)
    assert np.all(meas[:nd] == 0.0)  # t < tau: no signal received yet
    assert np.all(t[:nd] < plant.grid.tau)
    # machine precision: identical floats
    assert np.array_equal(meas[nd:], acc[:-nd])
    assert np.max(np.abs(acc)) > 0.0


def test_acceleration_is_the_derivative_of_the_payload_velocity() -> None:
    """Independent check: the central difference of Y agrees with Y' to O(dt^2)."""
    errs = []
    for dt in (2.0e-3, 1.0e-3):
        sc = Scenario(
            sim=dataclasses.replace(SimConfig(), dt=dt),
            disturbance=DisturbanceConfig(scale="per_mass", noise_std=0.0),
        )
        plant = Plant(sc)
        acc, _, Y, _ = _run(plant, round(0.5 / dt))
        central = (Y[2:] - Y[:-2]) / (2.0 * plant.dt)
        # skip the first steps: the incompatible initial data put a kink at t = 0
        errs.append(float(np.max(np.abs(central[5:] - acc[1:-1][5:]))))
    assert errs[1] < 0.3 * errs[0], errs


def test_measurement_noise_is_seeded_and_has_the_configured_std() -> None:
    clean = Plant(_scenario())
    a, b = Plant(_scenario(0.05, seed=7)), Plant(_scenario(0.05, seed=7))
    c = Plant(_scenario(0.05, seed=8))
    _, m_clean, _, _ = _run(clean, 3000)
    _, m_a, _, _ = _run(a, 3000)
    _, m_b, _, _ = _run(b, 3000)
    _, m_c, _, _ = _run(c, 3000)
    nd = clean.n_delay
    assert np.array_equal(m_a, m_b)
    assert not np.array_equal(m_a[nd:], m_c[nd:])
    assert np.all(m_a[:nd] == 0.0)
    noise = m_a[nd:] - m_clean[nd:]
    assert np.std(noise) == pytest.approx(0.05, rel=0.1)
    assert abs(np.mean(noise)) < 4.0 * 0.05 / np.sqrt(noise.size)


def test_measurement_without_delay_is_the_current_acceleration() -> None:
    sc = dataclasses.replace(_scenario(), tau=0.0)
    plant = Plant(sc)
    assert plant.n_delay == 0
    for _ in range(20):
        plant.step(0.0)
        assert plant.measurement() == plant.payload_acceleration
