"""Observer error decay in the nominal plant; boundedness under the paper's disturbance."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dcv_control.core.config import default_params_path, load_scenario
from dcv_control.core.model import GainError, Gains
from dcv_control.core.observer import Estimate, Observer, ObserverError
from dcv_plant_sim.core.plant import Plant


@pytest.fixture(scope="module")
def scenario():  # type: ignore[no-untyped-def]
    return load_scenario(default_params_path())


def run(sc, t_end, *, disturbance=False, scale=None, y0=None, drop_every=0, sample_every=50):  # type: ignore[no-untyped-def]
    plant = Plant(sc, disturbance_enabled=disturbance, disturbance_scale=scale)
    kw = {} if y0 is None else {"payload_velocity_at_start": y0}
    obs = Observer(sc.system, sc.grid, sc.gains, **kw)
    nd = sc.grid.n_delay
    n = round(t_end / sc.grid.dt)
    Yhist = np.zeros(n + 1)
    out = []
    for k in range(n + 1):
        Yhist[k] = plant.Y
        a = plant.measurement()
        if drop_every and k >= nd and k % drop_every == 0:
            a = None
        est = obs.update(a)
        if k % sample_every == 0 or k == n:
            ks = np.arange(k, k - nd - 1, -1)
            vtrue = np.where(ks >= 0, 2.0 * Yhist[np.maximum(ks, 0)], np.nan)
            out.append(
                (
                    est.t,
                    abs(plant.X - est.X),
                    abs(plant.Y - est.Y),
                    float(np.max(np.abs(plant.z - est.z))),
                    float(np.max(np.abs(plant.w - est.w))),
                    float(np.nanmax(np.abs(vtrue - est.v))) if k >= nd else math.nan,
                    abs(plant.b_L - est.b_L_hat),
                    max(
                        abs(plant.X),
                        abs(plant.Y),
                        float(np.max(np.abs(plant.z))),
                        float(np.max(np.abs(plant.w))),
                    ),
                )
            )
        obs.advance(0.0)
        plant.step(0.0)
    return np.array(out), obs


@pytest.fixture(scope="module")
def nominal(scenario):  # type: ignore[no-untyped-def]
    return run(scenario, 20.0)


def fit_rate(t: np.ndarray, e: np.ndarray) -> float:
    return -float(np.polyfit(t, np.log(e), 1)[0])


def test_error_decays_to_1e_minus_3(nominal) -> None:  # type: ignore[no-untyped-def]
    rec, _ = nominal
    names = ["X", "Y", "z", "w"]
    first = rec[0, 1:5]
    last = rec[-1, 1:5]
    for nm, e0, e1 in zip(names, first, last, strict=True):
        print(f"{nm}: |error(0)| = {e0:.3e}, |error(20 s)| = {e1:.3e}, ratio {e1 / e0:.2e}")
        assert e1 <= 1e-3 * e0
    i_tau = np.argmax(np.isfinite(rec[:, 5]))
    print(f"v: error at tau {rec[i_tau, 5]:.3e}, at 20 s {rec[-1, 5]:.3e}")
    assert rec[-1, 5] <= 1e-3 * rec[i_tau, 5]
    print(f"b_L: max error {np.max(rec[:, 6]):.3e}, at 20 s {rec[-1, 6]:.3e} m")
    assert rec[-1, 6] < 1e-3 * np.max(rec[:, 6])


def test_decay_rates_match_Abar(scenario, nominal) -> None:  # type: ignore[no-untyped-def]
    rec, obs = nominal
    lam0 = -float(obs.design.Abar0[0, 0])
    lam1 = -float(obs.design.Abar1[0, 0])
    t0 = scenario.grid.tau + scenario.constants.travel_time
    t = rec[:, 0]
    m = t >= t0 + 1.0
    rX = fit_rate(t[m], rec[m, 1])
    rz = fit_rate(t[m], rec[m, 3])
    mY = t >= 10.0
    rY = fit_rate(t[mY], rec[mY, 2])
    rsup = fit_rate(t[mY], np.max(rec[mY, 1:5], axis=1))
    print(f"-eig(Abar0) = {lam0:.5f}, fitted X~ {rX:.5f}, z~ {rz:.5f}")
    print(f"-eig(Abar1) = {lam1:.5f}, fitted Y~ {rY:.5f}, sup-norm {rsup:.5f}")
    # X~ = Ztilde + int K1 alpha is a pure e^{Abar0 t} mode for t >= t0: 1 %
    assert abs(rX - lam0) <= 0.01 * lam0
    # z~ mixes both modes (w~(1) = q z~(1) + C1 Y~ in the prediction): between the rates
    assert 0.98 * lam1 <= rz <= 1.05 * lam0
    # Y~ = c1 e^{Abar1 t} + c0 e^{Abar0 t}: the faster mode biases a late fit by
    # ~ (lam0 - lam1) r e^{-(lam0 - lam1) t}; 2 % covers it on [10, 20] s
    assert abs(rY - lam1) <= 0.02 * lam1
    assert abs(rsup - lam1) <= 0.05 * lam1


@pytest.mark.parametrize("scale", ["literal", "per_mass"])
def test_bounded_under_disturbance(scenario, scale) -> None:  # type: ignore[no-untyped-def]
    rec, _ = run(scenario, 10.0, disturbance=True, scale=scale, sample_every=100)
    assert np.all(np.isfinite(rec[:, 1:5]))
    late = rec[:, 0] >= 5.0
    err = np.max(rec[late, 1:5])
    state = np.max(rec[late, 7])
    print(
        f"{scale}: max error (t >= 5 s) {err:.3e} m/s vs max |state| {state:.3e} m/s "
        f"(ratio {err / state:.3e}); X~ {np.max(rec[late, 1]):.3e}, Y~ {np.max(rec[late, 2]):.3e}"
    )
    assert err <= 2.0 * state


def test_wrong_initial_velocity_gives_constant_offset(scenario) -> None:  # type: ignore[no-untyped-def]
    b = 0.1
    rec, _ = run(scenario, 16.0, y0=-2.0 + b, sample_every=200)
    i12 = np.argmin(np.abs(rec[:, 0] - 12.0))
    eY12, eY16 = rec[i12, 2], rec[-1, 2]
    print(
        f"bias {b} m/s: |Y~| at 12 s {eY12:.4e}, at 16 s {eY16:.4e}; |X~| {rec[-1, 1]:.3e}, "
        f"z~ {rec[-1, 3]:.3e}, w~ {rec[-1, 4]:.3e}; b_L error {rec[i12, 6]:.3e} -> {rec[-1, 6]:.3e}"
    )
    assert abs(eY16 - eY12) < 1e-2 * eY16  # converged to a constant offset
    assert 0.05 * b < eY16 < 20 * b
    assert rec[-1, 6] > rec[i12, 6]  # displacement estimate drifts


def test_missing_samples(scenario) -> None:  # type: ignore[no-untyped-def]
    rec, obs = run(scenario, 12.0, drop_every=7, sample_every=200)
    n = round(12.0 / scenario.grid.dt)
    expected = len([k for k in range(scenario.grid.n_delay, n + 1) if k % 7 == 0])
    assert obs.missing_samples == expected
    print(f"missing {obs.missing_samples} samples: errors at 12 s {rec[-1, 1:5]}")
    assert np.all(rec[-1, 1:5] <= 1e-3 * rec[0, 1:5])


def test_estimate_array_round_trip(scenario, nominal) -> None:  # type: ignore[no-untyped-def]
    _, obs = nominal
    est = obs.estimate
    arr = est.as_array()
    N, nd = scenario.grid.N, scenario.grid.n_delay
    assert arr.shape == (4 + 2 * (N + 1) + nd + 1,)
    assert arr[0] == est.t and arr[3] == est.b_L_hat and arr[4 + N + 1] == est.w[0]
    back = Estimate.from_array(arr, N=N, wave_speed=est.wave_speed)
    assert np.array_equal(back.as_array(), arr)
    c = scenario.constants.wave_speed
    assert np.allclose(back.u_x, (est.w - est.z) / (2 * c))
    assert np.allclose(back.u_t, 0.5 * (est.z + est.w))
    with pytest.raises(ObserverError, match="too short"):
        Estimate.from_array(arr[:10], N=N, wave_speed=c)


def test_validation(scenario) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(GainError, match="L1"):
        Observer(scenario.system, scenario.grid, Gains.scalar(0.05, -0.3, 8.57e5, -2.9e6))
    with pytest.raises(ObserverError, match="tau"):
        Observer(dataclasses.replace(scenario.system, tau=0.2), scenario.grid, scenario.gains)
    obs = Observer(scenario.system, scenario.grid, scenario.gains)
    with pytest.raises(ObserverError, match="advance"):
        obs.advance(0.0)
    obs.update(0.0)
    with pytest.raises(ObserverError, match="twice"):
        obs.update(0.0)
    with pytest.raises(ObserverError, match="finite"):
        obs.advance(math.inf)


def test_consume_is_update_without_the_estimate(scenario) -> None:  # type: ignore[no-untyped-def]
    """consume() leaves the same state as update(), bit for bit (random samples, missing
    ones, random forces); its estimate is built on demand until advance(), not after."""
    a = Observer(scenario.system, scenario.grid, scenario.gains)
    b = Observer(scenario.system, scenario.grid, scenario.gains)
    rng = np.random.default_rng(3)
    for k in range(scenario.grid.n_delay + 300):
        accel = None if k % 11 == 5 else float(rng.normal())
        ea = a.update(accel)
        b.consume(accel)
        if k % 10 == 0:
            assert np.array_equal(ea.as_array(), b.estimate.as_array())
        U = float(rng.normal()) * 1.0e5
        a.advance(U)
        b.advance(U)
    assert np.array_equal(a.update(0.0).as_array(), b.update(0.0).as_array())
    a.advance(0.0)
    a.consume(0.0)
    a.advance(0.0)
    with pytest.raises(ObserverError, match="consume"):
        _ = a.estimate
