"""The frontier with every crane limit (dcv_control/apps/frontier_limits.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from dcv_control.apps.frontier_limits import LimitedFrontier, _sampled
from dcv_control.apps.frontier_response import FrontierArgumentError
from dcv_control.core.config import Scenario, scenario_from_params
from dcv_control.core.crane_limits import CraneLimits

REAL = CraneLimits(force_max=2.5e6, force_rate_max=1.0e6, speed_max=2.0, stroke=60.0)


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return scenario_from_params(
        {"model.payload_sign": "passive", "disturbance.enabled": False, "sim.dt": 0.005}
    )


@pytest.fixture(scope="module")
def frontier(scenario: Scenario) -> LimitedFrontier:
    return LimitedFrontier(scenario, slot=0.5, horizon=24.0, limits=REAL)


def test_superposition_is_the_plant(scenario: Scenario, frontier: LimitedFrontier) -> None:
    """free + G U equals a direct plant run of the same slot forces (the plant is LTI)."""
    rng = np.random.default_rng(3)
    U = rng.uniform(-2e6, 2e6, frontier.n)
    every = round(frontier.slot / scenario.grid.dt)
    direct = _sampled(scenario, np.repeat(U, every), every, from_rest=False)
    for y in ("b_L", "X", "b0"):
        pred = frontier.free[y] + frontier.G[y] @ (U / 1e6)
        assert np.allclose(pred, direct[y], rtol=1e-9, atol=1e-9 * np.max(np.abs(direct[y])))


def test_limits_cost_reach(scenario: Scenario, frontier: LimitedFrontier) -> None:
    """Without limits b_L(20 s) = 0 is reachable; with the real crane's it is not exactly,
    a slower crane reaches less, and the hold band after T is at least |b_L(T)|."""
    free = LimitedFrontier(scenario, slot=0.5, horizon=24.0, limits=CraneLimits())
    assert free.best_at(20.0) == pytest.approx(0.0, abs=1e-6)
    best = frontier.best_at(20.0)
    band = frontier.hold_band_after(20.0)
    assert best is not None and band is not None and band >= best - 1e-9
    slow = LimitedFrontier(scenario, slot=0.5, horizon=24.0, limits=replace(REAL, speed_max=1.5))
    slow_best = slow.best_at(20.0)
    assert slow_best is not None and slow_best > best


def test_earliest_hold_is_monotone_in_the_band(frontier: LimitedFrontier) -> None:
    wide = frontier.earliest_hold(2.5)
    narrow = frontier.earliest_hold(0.5)
    assert wide is not None and narrow is not None and wide <= narrow
    band = frontier.hold_band_after(narrow)
    assert band is not None and band <= 0.5 + 1e-6


def test_bad_arguments_name_themselves(scenario: Scenario, frontier: LimitedFrontier) -> None:
    with pytest.raises(FrontierArgumentError, match="T = 99"):
        frontier.best_at(99.0)
    with pytest.raises(FrontierArgumentError, match="horizon"):
        LimitedFrontier(scenario, slot=0.5, horizon=0.6)
