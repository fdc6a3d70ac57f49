"""Tests of the force frontier (frontier.py) on the package's characteristic plant.

Coarse grids (sim.dt = 4-5 ms, N = 406-507) keep the suite fast; one test compares the
default grid (N = 2028) with a coarse one.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dcv_control.apps import frontier as fr
from dcv_control.apps import frontier_response

HORIZON = 20.0


@pytest.fixture(scope="module")
def base() -> fr.Scenario:
    return fr.load_scenario()


@pytest.fixture(scope="module", params=fr.PAYLOAD_SIGNS)
def coarse(request: pytest.FixtureRequest, base: fr.Scenario) -> fr.Scenario:
    """N = 406 (dt = 4.9956 ms): the 10 ms period is 2 steps."""
    return fr.with_grid(base, dt=0.005, payload_sign=request.param)


@pytest.fixture(scope="module")
def coarse_runs(coarse: fr.Scenario) -> tuple[fr.PulseResponse, float]:
    return fr.pulse_response(coarse, period=0.01, horizon=HORIZON), fr.free_response(coarse)


# ------------------------------------------------------------------ LP = closed form
@pytest.mark.parametrize("aggregate", [False, True])
@pytest.mark.parametrize("t0", [0.0, 2.0, 5.0, 8.0, 17.5])
def test_lp_equals_closed_form(
    coarse: fr.Scenario, coarse_runs: tuple[fr.PulseResponse, float], t0: float, aggregate: bool
) -> None:
    resp, bf = coarse_runs
    u_zero = fr.frontier(coarse, u_max=1.0, t0=t0, response=resp, b_free=bf).u_max_for_zero
    for scale in (0.0, 0.1, 0.5, 0.9, 0.999, 1.0, 1.5, 10.0):
        r = fr.frontier(
            coarse, u_max=scale * u_zero, t0=t0, response=resp, b_free=bf, aggregate=aggregate
        )
        assert r.lp_status == 0, r.lp_message
        assert r.least_abs_b_L == pytest.approx(max(0.0, abs(bf) * (1.0 - scale)), abs=1e-12)
        assert r.lp_value == pytest.approx(r.least_abs_b_L, abs=1e-7)
        # the LP's input is admissible and achieves its value
        assert np.all(np.abs(r.lp_input) <= r.u_max * (1.0 + 1e-9))
        j0 = resp.schedule.first_active(t0)
        assert np.all(r.lp_input[:j0] == 0.0)
        assert abs(r.lp_b_L) == pytest.approx(r.lp_value, abs=1e-7)


# ------------------------------------------------------------------ linearity, time invariance
def test_linearity_and_separable_initial_data(
    coarse: fr.Scenario, coarse_runs: tuple[fr.PulseResponse, float]
) -> None:
    resp, bf = coarse_runs
    n = resp.schedule.n_intervals
    rng = np.random.default_rng(7)
    u1 = 2.0e6 * rng.uniform(-1.0, 1.0, n)
    u2 = 2.0e6 * rng.uniform(-1.0, 1.0, n)
    b1 = fr.simulate_b_L(coarse, u1)
    b2 = fr.simulate_b_L(coarse, u2)
    b12 = fr.simulate_b_L(coarse, 0.3 * u1 - 1.7 * u2)
    # affine: b(a u1 + c u2) = b_free + a (b(u1) - b_free) + c (b(u2) - b_free)
    assert b12 == pytest.approx(bf + 0.3 * (b1 - bf) - 1.7 * (b2 - bf), rel=1e-10, abs=1e-10)
    # initial data separable: run from data = free run + run from rest
    rest1 = fr.simulate_b_L(coarse, u1, from_rest=True)
    assert b1 == pytest.approx(bf + rest1, rel=1e-10, abs=1e-10)
    # and the weights from the single pulse run predict the direct run
    assert b1 == pytest.approx(bf + float(np.dot(resp.weights, u1)), rel=1e-9, abs=1e-9)
    assert fr.simulate_b_L(coarse, np.zeros(n)) == bf


def test_time_invariance_two_pulses(
    coarse: fr.Scenario, coarse_runs: tuple[fr.PulseResponse, float]
) -> None:
    resp, _ = coarse_runs
    sched = resp.schedule
    m = sched.steps_per_period
    for j in (37, 411):
        inputs = np.zeros(sched.n_intervals)
        inputs[j] = 1.0
        plant = frontier_response._open_loop_plant(coarse, from_rest=True)
        trace = frontier_response._run_nodes(plant, frontier_response._step_forces(sched, inputs))
        shifted = np.zeros_like(trace)
        shifted[j * m :] = resp.h[: trace.size - j * m]
        scale = float(np.max(np.abs(resp.h)))
        assert np.max(np.abs(trace - shifted)) <= 1e-12 * scale
        assert fr.simulate_b_L(coarse, inputs, from_rest=True) == pytest.approx(
            resp.weights[j], rel=1e-12, abs=1e-15 * scale
        )


def test_causality_travel_time(
    coarse: fr.Scenario, coarse_runs: tuple[fr.PulseResponse, float]
) -> None:
    """A force cannot reach the payload before L / c: g_j = 0 for t_j > T - L / c."""
    resp, _ = coarse_runs
    travel = coarse.constants.travel_time
    t = resp.schedule.interval_starts
    late = t > HORIZON - travel + 1e-9
    assert np.all(resp.weights[late] == 0.0)
    assert np.all(resp.weights[t < HORIZON - travel - resp.schedule.dt] != 0.0)


# ------------------------------------------------------------------ monotonicity
def test_frontier_decreasing_in_u_max_and_increasing_in_t0(
    coarse: fr.Scenario, coarse_runs: tuple[fr.PulseResponse, float]
) -> None:
    resp, bf = coarse_runs
    u = np.geomspace(1e4, 1e8, 200)
    zeros = []
    for t0 in (0.0, 2.0, 5.0, 8.0, 12.0):
        cur = fr.frontier_curve(coarse, u_max=u, t0=t0, response=resp, b_free=bf, check_lp=True)
        assert np.all(np.diff(cur.least_abs_b_L) <= 0.0)
        assert cur.least_abs_b_L[0] < abs(bf)
        assert cur.least_abs_b_L[-1] == 0.0
        assert cur.lp_value is not None
        np.testing.assert_allclose(cur.lp_value, cur.least_abs_b_L, atol=1e-7)
        zeros.append(cur.u_max_for_zero)
    assert all(a < b for a, b in itertools.pairwise(zeros))


# ------------------------------------------------------------------ brute force
def test_brute_force_tiny_case(base: fr.Scenario) -> None:
    """N = 507, T = 4 s, P = 0.5 s: all 2^8 bang-bang sequences by direct plant runs."""
    sc = fr.with_grid(base, dt=0.004, payload_sign="paper")
    T, P = 4.0, 0.5
    resp = fr.pulse_response(sc, period=P, horizon=T)
    n = resp.schedule.n_intervals
    assert n == 8
    bf = fr.free_response(sc, horizon=T)
    u_zero = fr.frontier(sc, u_max=1.0, t0=0.0, horizon=T, period=P).u_max_for_zero
    for t0 in (0.0, 1.0):
        j0 = resp.schedule.first_active(t0)
        for u_max in (0.3 * u_zero, 0.8 * u_zero, 1.3 * u_zero):
            r = fr.frontier(sc, u_max=u_max, t0=t0, horizon=T, period=P)
            values = []
            for signs in itertools.product((-1.0, 1.0), repeat=n - j0):
                inputs = np.zeros(n)
                inputs[j0:] = u_max * np.array(signs)
                values.append(fr.simulate_b_L(sc, inputs, period=P, horizon=T))
            lo, hi = min(values), max(values)
            scale = 1e-9 * (abs(bf) + 1.0)
            # the vertices span exactly [b_free - u_max S, b_free + u_max S]
            assert lo == pytest.approx(bf - u_max * r.gain_sum, abs=scale)
            assert hi == pytest.approx(bf + u_max * r.gain_sum, abs=scale)
            brute = 0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi))
            assert r.least_abs_b_L == pytest.approx(brute, abs=scale)
            assert r.lp_value == pytest.approx(brute, abs=1e-7)
            # random admissible inputs never beat it
            rng = np.random.default_rng(3)
            for _ in range(20):
                inputs = np.zeros(n)
                inputs[j0:] = u_max * rng.uniform(-1.0, 1.0, n - j0)
                b = fr.simulate_b_L(sc, inputs, period=P, horizon=T)
                assert abs(b) >= r.least_abs_b_L - scale


# ------------------------------------------------------------------ reaching zero
@pytest.mark.parametrize("t0", [0.0, 5.0])
def test_reaches_zero_at_u_max_for_zero(
    coarse: fr.Scenario, coarse_runs: tuple[fr.PulseResponse, float], t0: float
) -> None:
    resp, bf = coarse_runs
    u0 = fr.frontier(coarse, u_max=1.0, t0=t0, response=resp, b_free=bf).u_max_for_zero
    r = fr.frontier(coarse, u_max=u0, t0=t0, response=resp, b_free=bf)
    assert r.least_abs_b_L == 0.0
    assert r.lp_value == pytest.approx(0.0, abs=1e-7)
    # the bang-bang input at exactly u0, run through the plant, lands on b_L(T) = 0
    j0 = resp.schedule.first_active(t0)
    inputs = np.zeros(resp.schedule.n_intervals)
    inputs[j0:] = -math.copysign(u0, bf) * np.sign(resp.weights[j0:])
    assert fr.simulate_b_L(coarse, inputs) == pytest.approx(0.0, abs=1e-8)
    # and the LP's own input, too
    assert fr.simulate_b_L(coarse, r.lp_input) == pytest.approx(0.0, abs=1e-6)
    below = fr.frontier(coarse, u_max=0.999 * u0, t0=t0, response=resp, b_free=bf)
    assert below.least_abs_b_L == pytest.approx(0.001 * abs(bf), rel=1e-9)


def test_unreachable_when_horizon_shorter_than_travel_time(base: fr.Scenario) -> None:
    sc = fr.with_grid(base, dt=0.005)
    r = fr.frontier(sc, u_max=1e9, t0=0.0, horizon=1.5)
    assert r.gain_sum == 0.0
    assert r.u_max_for_zero == math.inf
    assert r.least_abs_b_L == abs(r.b_free)
    assert r.lp_value == pytest.approx(abs(r.b_free), abs=1e-9)


# ------------------------------------------------------------------ grid, period
def test_grid_and_period_convergence(base: fr.Scenario) -> None:
    full = fr.frontier(base, u_max=1e6, t0=2.0)
    fine_zoh = fr.frontier(base, u_max=1e6, t0=2.0, period=base.grid.dt)
    coarse = fr.frontier(fr.with_grid(base, dt=0.002), u_max=1e6, t0=2.0)
    assert full.N == 2028 and full.steps_per_period == 10 and fine_zoh.steps_per_period == 1
    assert coarse.u_max_for_zero == pytest.approx(full.u_max_for_zero, rel=1e-3)
    assert fine_zoh.u_max_for_zero == pytest.approx(full.u_max_for_zero, rel=1e-3)
    assert coarse.b_free == pytest.approx(full.b_free, rel=1e-5)


# ------------------------------------------------------------------ arguments
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"u_max": -1.0, "t0": 0.0}, "u_max"),
        ({"u_max": math.inf, "t0": 0.0}, "u_max"),
        ({"u_max": 1.0, "t0": -0.1}, "t0"),
        ({"u_max": 1.0, "t0": 20.0}, "t0"),
        ({"u_max": 1.0, "t0": 0.0, "horizon": 0.0}, "horizon"),
        ({"u_max": 1.0, "t0": 0.0, "period": 0.0123}, "period"),
        ({"u_max": 1.0, "t0": 0.0, "period": 0.001}, "period"),
        ({"u_max": 1.0, "t0": 0.0, "period": math.nan}, "period"),
    ],
)
def test_argument_errors_name_the_argument(
    base: fr.Scenario, kwargs: dict[str, Any], name: str
) -> None:
    sc = fr.with_grid(base, dt=0.005)  # dt = 5 ms: a 1 ms period is not a whole step
    with pytest.raises(fr.FrontierArgumentError, match=rf"^{name} = ") as info:
        fr.frontier(sc, **kwargs)
    assert isinstance(info.value, ValueError)


def test_curve_and_plot_argument_errors(base: fr.Scenario) -> None:
    sc = fr.with_grid(base, dt=0.005)
    with pytest.raises(fr.FrontierArgumentError, match="u_max entry"):
        fr.frontier_curve(sc, u_max=[1.0, -2.0], t0=0.0)
    with pytest.raises(fr.FrontierArgumentError, match="payload_sign"):
        fr.with_grid(sc, payload_sign="upside_down")
    with pytest.raises(fr.FrontierArgumentError, match="u_range"):
        fr.plot_frontier(sc, "unused.png", u_range=(1e8, 1e5))
    with pytest.raises(fr.FrontierArgumentError, match="response must come"):
        other = fr.pulse_response(sc, period=0.01, horizon=10.0)
        fr.frontier(sc, u_max=1.0, t0=0.0, response=other)


def test_plot_writes_png(base: fr.Scenario, tmp_path: Path) -> None:
    sc = fr.with_grid(base, dt=0.005)
    out = fr.plot_frontier(sc, tmp_path / "f.png", n_points=20)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
