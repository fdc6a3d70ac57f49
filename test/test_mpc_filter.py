"""The ``mpc`` law's own filter (``mpc.load_walk``): the period map of its reduced model,
the shape of a current's load, and the load it recovers (docs/crane.md)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from dcv_control.core.config import scenario_from_params
from dcv_control.core.laws.mpc_filter import LoadFilter, cable_prior, period_map
from dcv_control.core.laws.mpc_model import load_response, reduced_model

WATER = {"model.payload_sign": "passive", "model.added_mass": 1.0,
         "model.payload_added_mass": 1.0, "model.drag_speed": 0.5}  # fmt: skip


def _model(**extra: Any):
    sc = scenario_from_params({"controller.law": "mpc", "sim.dt": 0.002} | WATER | extra)
    return sc.system, reduced_model(sc.system, 24, 10, 0.5)


def _augmented(A: np.ndarray, B: np.ndarray, Bd: np.ndarray, Bg: np.ndarray) -> np.ndarray:
    """The map of [xi, U, d, g] (U, g constant; d' = g) over one period."""
    r = A.shape[0]
    M = np.eye(r + 3)
    M[:r, :r], M[:r, r], M[:r, r + 1], M[:r, r + 2] = A, B, Bd, Bg
    return M


def _filter(m: Any, **start: Any) -> LoadFilter:
    """The filter of these tests: a 0.1 s period, the load walks of the current
    scenarios' order, ``start``: ``rate_std``, ``cable_std``, ``load_known``."""
    return LoadFilter(m, 0.1, (0.5, 0.01, 1.0e4), 1.0e5, (0.02, 0.05, 0.1), **start)


def _observed_step(
    f: LoadFilter, truth: np.ndarray, rng: np.random.Generator, hold_rate: bool = False
) -> np.ndarray:
    """Advance ``truth`` one period on the filter's own model (no force) and correct the
    filter with its measurements plus white noise of the filter's stds."""
    truth = f.F @ truth
    y = f.H @ truth + rng.normal(0.0, [0.02, 0.05, 0.1, 0.1])
    f.step(0.0, y[:3], y[3], hold_rate=hold_rate)
    return truth


def test_period_map_is_the_coarse_step_and_composes() -> None:
    _, m = _model()
    A, B, Bd, _ = period_map(m, m.coarse_dt)
    np.testing.assert_allclose(np.column_stack([A, B, Bd]), m.coarse, atol=1e-9 * 1e6)
    one = _augmented(*period_map(m, 0.37))
    one[m.modes + 1, m.modes + 2] = 0.37  # d += g T
    two = _augmented(*period_map(m, 0.74))
    two[m.modes + 1, m.modes + 2] = 0.74
    np.testing.assert_allclose(one @ one, two, rtol=1e-8, atol=1e-12)


def test_load_acts_on_cable_and_payload_with_the_drag_shape() -> None:
    """Over one coarse step from rest a unit load (1 N/m) accelerates the cable by
    1 / rho_lat (its interior, u_t' = -2 c1 u_t + 1 / rho_lat, by the trapezoid: u_t =
    dt / rho_lat / (1 + c1 dt)) and the payload by its share (payload drag area against
    the cable's drag per metre)."""
    system, _ = _model()
    n = 24
    x = load_response(system, n)
    dt = (1.0 / system.q1) / n
    rho_lat = 8.02 + 1024.0 * np.pi * 0.2**2 / 4.0
    ML = 4.0e5 + 1024.0 * np.pi / 4.0 * 5.0**2 * 10.0
    ratio = 1.0 * 5.0 * 10.0 / (1.2 * 0.2)
    u_t = 0.5 * (x[2 : n + 3] + x[n + 3 : 2 * n + 4])
    assert u_t[n // 2] == pytest.approx(dt / rho_lat / (1.0 + system.c1 * dt), rel=1e-9)
    assert x[1] == pytest.approx(ratio / ML * dt, rel=0.1)
    assert x[0] == pytest.approx(0.0, abs=1e-3 * dt / rho_lat)  # the crane feels it later
    free = scenario_from_params({"model.drag_cd": 0.0, "model.payload_drag_cd": 0.0})
    assert free.system.extra["load_payload_accel"] == 0.0  # no drag area, no payload share


def test_filter_is_stable_and_recovers_a_constant_load() -> None:
    """On its own model (a load of 30 N/m from t = 0, no force) the filter's error decays
    (the eigenvalues of F - K H F lie inside the unit circle) and d^ reaches the load, the
    crane's other force f^ staying near 0 (means over the last 300 s of 600 s)."""
    _, m = _model()
    f = _filter(m)
    assert np.max(np.abs(np.linalg.eigvals(f.F - f.K @ f.H @ f.F))) < 1.0
    rng = np.random.default_rng(3)
    truth = np.zeros(m.modes + 3)
    truth[-3] = 30.0
    f.start(np.zeros(m.modes), 0.0)
    loads: list[float] = []
    forces: list[float] = []
    for _ in range(6000):
        truth = _observed_step(f, truth, rng)
        loads.append(f.s[-3])
        forces.append(f.s[-1])
    late = slice(3000, None)  # the last 300 s
    assert np.mean(loads[late]) == pytest.approx(30.0, rel=0.03)
    assert abs(np.mean(forces[late])) < 0.05 * 30.0 * 1000.0  # not taken for a crane force


def test_deflection_row_integrates_the_slope() -> None:
    """A straight cable of slope s (z = -c s, w = c s) is deflected by L s; on the modal
    coordinates the row reads the deflection of a state in the kept span."""
    from dcv_control.core.laws.mpc_model import _deflection_row, modal_basis
    from dcv_control.core.step_map import one_step_map

    system, m = _model()
    n = 24
    c = system.q1 * system.length
    x = np.zeros(2 * n + 5)
    x[2 : n + 3], x[n + 3 : 2 * n + 4] = -c * 0.01, c * 0.01
    assert _deflection_row(system, n) @ x == pytest.approx(system.length * 0.01, rel=1e-12)
    A, _, dt = one_step_map(system, n)
    _, V, _ = modal_basis(A, dt, 10)
    np.testing.assert_allclose(m.c_D, _deflection_row(system, n) @ V, rtol=1e-9, atol=1e-12)


def test_a_payload_estimate_stated_unsure_is_read_as_such() -> None:
    """The estimate's own Var b_L^ widens the payload's measurements: a 1 m jump of b_L^
    stated with a 1 m std moves the load estimate far less than one stated with 0.1 m."""
    _, m = _model()
    moved = []
    for variance in (0.01, 1.0):
        f = _filter(m)
        f.start(np.zeros(m.modes), 0.0)
        f.step(0.0, np.array([0.0, 0.0, 1.0]), 1.0, variance)
        moved.append(abs(f.s[-3]))
    assert moved[1] < 0.05 * moved[0]


def test_a_rate_stated_unknown_at_the_start_is_learnt_sooner() -> None:
    """mpc.filter_rate_std: on its own model with a load growing at 0.3 N/m/s from the
    first call, the filter started with g's std widened by 0.3 N/m/s is nearer the rate
    after 30 s than the one started from the steady state alone; both start at g^ = 0."""
    _, m = _model()
    errors = []
    for rate_std in (0.0, 0.3):
        f = _filter(m, rate_std=rate_std)
        rng = np.random.default_rng(5)
        truth = np.zeros(m.modes + 3)
        truth[-2] = 0.3
        f.start(np.zeros(m.modes), 0.0)
        assert f.s[-2] == 0.0 and f.P[-2, -2] >= rate_std**2
        for _ in range(300):
            truth = _observed_step(f, truth, rng)
        errors.append(abs(f.s[-2] - 0.3))
    assert errors[1] < 0.5 * errors[0]


def test_the_cable_prior_is_a_covariance_scaled_by_its_std() -> None:
    """mpc.filter_cable_std: the start's prior P S P^T is symmetric, positive
    semi-definite, grows as std^2, and the stated Var b_L^ adds var p_e p_e^T (p_e: xi's
    response to e_b); with std 0 the start is the steady state's."""
    _, m = _model()
    one, two = cable_prior(m, 1.0), cable_prior(m, 2.0)
    np.testing.assert_allclose(one, one.T, atol=1e-12 * np.abs(one).max())
    assert np.linalg.eigvalsh(0.5 * (one + one.T)).min() > -1e-9 * np.abs(one).max()
    np.testing.assert_allclose(two, 4.0 * one, rtol=1e-12)
    plain = _filter(m)
    wide = _filter(m, cable_std=1.0)
    plain.start(np.zeros(m.modes), 0.0, 0.5)
    wide.start(np.zeros(m.modes), 0.0, 0.5)
    r, e = m.modes, m.P[:, -1]
    np.testing.assert_allclose(wide.P[:r, :r] - plain.P[:r, :r], one + 0.5 * np.outer(e, e),
                               rtol=1e-9, atol=1e-12 * np.abs(one).max())  # fmt: skip
    assert np.array_equal(plain.P, plain._P0)


def test_a_swing_stated_unknown_at_the_start_is_learnt_sooner() -> None:
    """mpc.filter_cable_std: on its own model, the cable swinging at the first call
    (z = 2 sin(pi x), w = 2 cos(pi x) m/s, projected on the kept modes) and both filters
    started from rest, the one whose start states a 2 m/s swing predicts the payload's
    position nearer the truth over 10-40 s."""
    _, m = _model()
    n1 = m.n_cells + 1
    x = np.linspace(0.0, 1.0, n1)
    swing = np.concatenate([[0.0, 0.0], 2.0 * np.sin(np.pi * x), 2.0 * np.cos(np.pi * x), [0.0]])
    errors = []
    for cable_std in (0.0, 2.0):
        f = _filter(m, cable_std=cable_std)
        rng = np.random.default_rng(7)
        truth = np.concatenate([m.P @ swing, [0.0, 0.0, 0.0]])
        f.start(np.zeros(m.modes), 0.0)
        worst = 0.0
        for k in range(400):
            truth = _observed_step(f, truth, rng)
            if k >= 100:
                worst = max(worst, abs(float(f.H[2] @ (f.s - truth))))
        errors.append(worst)
    assert errors[1] < 0.5 * errors[0]


def test_the_load_starts_known_and_an_early_drift_is_not_read_as_one() -> None:
    """mpc.filter_load_known: d is the change of the load since the first call, so the
    start's covariance has d's row and column zero. A payload estimate drifting 0.4 m
    over 7 s (the truth at rest; stated with a 0.3 m std, an accelerometer bias being
    learnt) moves d^ less than half as far as from the steady-state covariance, in which
    d is as uncertain as ever."""
    _, m = _model()
    r = m.modes
    moved = []
    for known in (True, False):
        f = _filter(m, load_known=known)
        f.start(np.zeros(r), 0.0)
        if known:
            assert not np.any(f.P[r]) and not np.any(f.P[:, r])
        else:
            assert f.P[r, r] > 1.0  # the steady state's variance of d (N/m)^2
        for k in range(70):
            drift = 0.4 * (k + 1) / 70
            f.step(0.0, np.array([0.0, 0.0, drift]), drift, 0.09)
        moved.append(abs(f.s[r]))
    assert moved[0] < 0.5 * moved[1]


def test_a_held_rate_is_kept_and_its_covariance_stays_consistent() -> None:
    """hold_rate (a transfer): on its own model with a load growing at 0.3 N/m/s the held
    filter keeps g^ as predicted (its start, 0) while d^ follows the load, and its
    covariance is the Joseph update of that gain: symmetric, positive semi-definite, and
    no smaller in g than the prediction's; released, g^ learns the rate within 60 s."""
    _, m = _model()
    f = _filter(m, rate_std=0.3)
    rng = np.random.default_rng(5)
    truth = np.zeros(m.modes + 3)
    truth[-2] = 0.3
    f.start(np.zeros(m.modes), 0.0)
    for _ in range(300):
        predicted = f.F @ f.P @ f.F.T + f.Q
        truth = _observed_step(f, truth, rng, hold_rate=True)
        assert f.s[-2] == 0.0
        assert f.P[-2, -2] >= predicted[-2, -2] - 1e-12
    np.testing.assert_allclose(f.P, f.P.T, atol=1e-9 * float(np.max(np.abs(f.P))))
    assert np.min(np.linalg.eigvalsh(0.5 * (f.P + f.P.T))) > -1e-9 * float(np.max(f.P))
    assert f.s[-3] > 0.25 * truth[-3]  # the load is still learnt, through d
    for _ in range(600):
        truth = _observed_step(f, truth, rng)
    assert abs(f.s[-2] - 0.3) < 0.1
