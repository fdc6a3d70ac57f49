"""Ocean-current disturbance: seeded process, bounds, profile, eq:fxt / eq:fL, scale conventions."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dcv_control.core.config import DisturbanceConfig, Scenario, SimConfig
from dcv_control.core.model import PhysicalParameters
from dcv_plant_sim.core.disturbances import (
    DisturbanceError,
    OceanCurrent,
    OceanDisturbance,
    amplitudes,
    depth_profile,
    payload_drag,
    reflect_into,
)
from dcv_plant_sim.core.plant import Plant

PHYS = PhysicalParameters()


def _path(config: DisturbanceConfig, n: int, dt: float = 1.0e-3) -> np.ndarray:
    cur = OceanCurrent(config, dt)
    return np.array([cur.value] + [cur.advance() for _ in range(n)])


def test_current_is_reproducible_from_the_seed() -> None:
    cfg = DisturbanceConfig(seed=11)
    a, b = _path(cfg, 5000), _path(cfg, 5000)
    c = _path(dataclasses.replace(cfg, seed=12), 5000)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert a[0] == cfg.P0


def test_current_stays_in_bounds_and_reflects() -> None:
    # strong noise so that the bounds are hit many times
    cfg = DisturbanceConfig(noise_std=3.0, seed=3)
    path = _path(cfg, 20000)
    assert np.all(path >= cfg.P_min) and np.all(path <= cfg.P_max)
    assert np.min(path) < cfg.P_min + 0.02 and np.max(path) > cfg.P_max - 0.02
    # reflection (not clipping): the bounds are not sticky
    assert np.count_nonzero(path == cfg.P_min) + np.count_nonzero(path == cfg.P_max) < 5
    assert reflect_into(2.5, 1.6, 2.4) == pytest.approx(2.3)
    assert reflect_into(1.5, 1.6, 2.4) == pytest.approx(1.7)
    assert reflect_into(3.3, 1.6, 2.4) == pytest.approx(1.7)  # twice: 3.3 -> 1.5 -> 1.7


def test_gauss_markov_increments_have_the_exact_discrete_law() -> None:
    """Without active bounds: P_{k+1} - e^{-mu dt} P_k ~ N(0, s^2 (1 - e^{-2 mu dt}) / (2 mu))."""
    mu, sigma, dt = 0.5, 0.2, 0.01
    cfg = DisturbanceConfig(mu=mu, noise_std=sigma, P_min=-1e3, P_max=1e3, P0=2.0, seed=4)
    path = _path(cfg, 40000, dt)
    innov = path[1:] - math.exp(-mu * dt) * path[:-1]
    expected_std = sigma * math.sqrt(-math.expm1(-2.0 * mu * dt) / (2.0 * mu))
    assert np.std(innov) == pytest.approx(expected_std, rel=0.02)
    assert abs(np.mean(innov)) < 4.0 * expected_std / math.sqrt(innov.size)
    # mu = 0 (paper): random walk with step std sigma sqrt(dt)
    rw = _path(dataclasses.replace(cfg, mu=0.0), 40000, dt)
    assert np.std(np.diff(rw)) == pytest.approx(sigma * math.sqrt(dt), rel=0.02)


def test_depth_profile_matches_the_paper_formula() -> None:
    depth = np.array([0.0, 150.0, 300.0, 500.0, 1000.0])
    prof = depth_profile(depth, 1000.0, 300.0, 0.1)
    paper = np.where(depth <= 300.0, 1.0, (970.0 - 0.9 * depth) / 700.0)
    assert np.allclose(prof, paper, rtol=0.0, atol=1e-15)
    assert prof[0] == 1.0 and prof[2] == 1.0
    assert prof[-1] == pytest.approx(0.1, abs=1e-15)
    dist = OceanDisturbance(DisturbanceConfig(), PHYS, 100, 1.0e-3)
    assert dist.depth[30] == pytest.approx(300.0)
    assert dist.profile[0] == 1.0 and dist.profile[30] == 1.0
    assert dist.profile[-1] == pytest.approx(0.1, abs=1e-15)


@pytest.mark.parametrize("t", [0.0, 0.37, 5.123, 19.9])
@pytest.mark.parametrize("P", [1.6, 2.0, 2.4])
def test_cable_and_payload_drag_match_eq_fxt_and_eq_fL(t: float, P: float) -> None:
    cfg = DisturbanceConfig(scale="literal")
    dist = OceanDisturbance(cfg, PHYS, 2028, 1.0e-3)
    f = dist.cable_source(t, P)
    Px = P * (np.where(dist.depth <= 300.0, 1.0, (970.0 - 0.9 * dist.depth) / 700.0))
    ref = 0.5 * 1024.0 * 1.0 * Px**2 * 0.2 * 400.0 * np.cos(4 * np.pi * 0.2 * Px * t / 0.2 + np.pi)
    assert np.max(np.abs(f - ref)) <= 1e-11 * 0.5 * 1024.0 * P**2 * 0.2 * 400.0
    PL = 0.1 * P
    assert dist.payload_input(P) == pytest.approx(0.5 * 1.0 * 1024.0 * 10.0 * 5.0 * PL * PL)
    assert payload_drag(-PL, cfg, PHYS) == pytest.approx(-dist.payload_input(P))


def test_amplitudes_of_both_conventions() -> None:
    a = amplitudes(DisturbanceConfig(), PHYS, 2.0)
    assert a.cable_force == pytest.approx(1.6384e5)
    assert a.cable_frequency == pytest.approx(4.0)
    assert a.per_mass_cable_source == pytest.approx(1.6384e5 / 8.02)
    assert a.payload_force == pytest.approx(1024.0)
    assert a.per_mass_payload_input == pytest.approx(1024.0 / 4.0e5)
    # at t = 0 with phase pi the surface nodes carry exactly -amplitude
    dist = OceanDisturbance(DisturbanceConfig(scale="literal"), PHYS, 50, 1.0e-3)
    assert dist.cable_source(0.0, 2.0)[0] == pytest.approx(-a.literal_cable_source, rel=1e-15)


def test_scale_conventions_differ_by_exactly_rho_and_payload_mass() -> None:
    lit = OceanDisturbance(DisturbanceConfig(scale="literal"), PHYS, 400, 1.0e-3)
    per = OceanDisturbance(DisturbanceConfig(scale="per_mass"), PHYS, 400, 1.0e-3)
    for t, P in ((0.2, 2.0), (3.7, 1.75)):
        f_lit, f_per = lit.cable_source(t, P), per.cable_source(t, P)
        assert np.allclose(f_per, f_lit / PHYS.rho, rtol=1e-13, atol=0.0)
        assert per.payload_input(P) == pytest.approx(lit.payload_input(P) / PHYS.ML, rel=1e-14)
    assert per.cable_scale == 1.0 / PHYS.rho and per.payload_scale == 1.0 / PHYS.ML
    # in the plant: the payload acceleration carries f_L in the chosen convention
    sc = Scenario(sim=dataclasses.replace(SimConfig(), dt=4.0e-3))
    p_lit, p_per = Plant(sc, disturbance_scale="literal"), Plant(sc, disturbance_scale="per_mass")
    p_off = Plant(sc, disturbance_enabled=False)
    fL = payload_drag(0.1 * sc.disturbance.P0, sc.disturbance, PHYS)
    assert p_lit.payload_acceleration - p_off.payload_acceleration == pytest.approx(fL)
    assert p_per.payload_acceleration - p_off.payload_acceleration == pytest.approx(fL / PHYS.ML)


def test_plant_disturbance_run_is_reproducible_and_switchable() -> None:
    sc = Scenario(sim=dataclasses.replace(SimConfig(), dt=4.0e-3))
    runs = []
    for _ in range(2):
        plant = Plant(sc, disturbance_scale="per_mass")
        plant.run(300)
        runs.append(plant.full_state())
    assert np.array_equal(runs[0].z, runs[1].z) and runs[0].b_L == runs[1].b_L
    off = Plant(sc, disturbance_enabled=False)
    off.run(300)
    assert math.isnan(off.current)
    assert not np.allclose(off.full_state().z, runs[0].z)


def test_invalid_disturbance_config_is_rejected() -> None:
    with pytest.raises(DisturbanceError, match="scale"):
        OceanCurrent(DisturbanceConfig(scale="per_unit"), 1.0e-3)
    with pytest.raises(DisturbanceError, match="P0"):
        OceanCurrent(DisturbanceConfig(P0=3.0), 1.0e-3)
    with pytest.raises(DisturbanceError, match="dt"):
        OceanCurrent(DisturbanceConfig(), 0.0)
