"""The ``mpc`` law (issue 25): its reduced model, the closed loop within the crane's
limits, the fallback of a late solve, its parameter errors."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from dcv_control.core.config import ConfigError, Scenario, scenario_from_params
from dcv_control.core.laws import LAWS, LawError, make_law
from dcv_control.core.laws.mpc import MpcLaw
from dcv_control.core.laws.mpc_model import modal_basis, reduced_model
from dcv_control.core.loop import ClosedLoop
from dcv_control.core.step_map import one_step_map
from dcv_plant_sim.core.backends import make_plant

LIMITS = {
    "crane.force_max": 2.5e6,
    "crane.force_rate_max": 1.0e6,
    "crane.speed_max": 2.0,
    "crane.stroke": 60.0,
}


def _scenario(**extra: Any) -> Scenario:
    params = {"controller.law": "mpc", "disturbance.enabled": False,
              "model.payload_sign": "passive", "sim.dt": 0.002}  # fmt: skip
    return scenario_from_params(params | LIMITS | extra)


def test_registered() -> None:
    assert LAWS["mpc"] is MpcLaw
    assert {"mpc.horizon", "mpc.modes", "mpc.q_i"} <= {p.name for p in MpcLaw.parameters}


def test_modal_truncation_keeps_the_slowest_modes_exactly() -> None:
    """P V = I; the reduced map P A V has the kept eigenvalues; the payload position's
    integrator (eigenvalue 1) is among them; all the map's modes reproduce A."""
    sc = _scenario()
    A, _, dt = one_step_map(sc.system, 24)
    P, V, rates = modal_basis(A, dt, 10)
    assert np.allclose(P @ V, np.eye(P.shape[0]), atol=1e-9)
    assert np.min(np.abs(rates)) < 1e-9  # the integrator
    lam = np.sort_complex(np.linalg.eigvals(P @ A @ V))
    assert np.allclose(lam, np.sort_complex(np.exp(rates * dt)), atol=1e-9)
    Pf, Vf, _ = modal_basis(A, dt, A.shape[0])
    assert np.allclose(Vf @ (Pf @ A @ Vf) @ Pf, A, atol=1e-8)


def test_reduced_model_predicts_the_crane_and_force() -> None:
    """A unit force rate held over one MPC step ramps U to v step and moves the crane."""
    sc = _scenario()
    m = reduced_model(sc.system, 24, 10, 0.5)
    z1 = m.Bv * 1.0e6  # 1 MN/s from rest
    assert z1[m.i_U] == pytest.approx(1.0e6 * m.step)
    assert float(m.c_X @ z1) > 0.0 and z1[m.i_b0] > 0.0


def test_closed_loop_places_the_payload_within_every_limit() -> None:
    """The paper's initial data, passive sign: the MPC brings b_L toward 0 inside the
    crane's limits (the drive never has to stop it at speed or stroke)."""
    sc = _scenario(**{"mpc.horizon": 15.0})
    loop = ClosedLoop.for_law("mpc", sc.law_context())
    plant = make_plant(sc)
    U, X, b0, bL = [], [], [], []
    for _ in range(round(30.0 / sc.grid.dt)):
        u = loop.command(plant.measurement(), plant.measurements())
        applied = plant.step(u)
        loop.apply(applied)
        tr = plant.truth
        U.append(applied), X.append(tr.X), b0.append(tr.b0), bL.append(tr.b_L)
    U_a, b_a = np.array(U), np.array(bL)
    assert np.all(np.isfinite(U_a)) and np.max(np.abs(U_a)) <= 2.5e6
    assert np.max(np.abs(np.diff(U_a))) <= 1.0e6 * sc.grid.dt * (1 + 1e-9)
    assert np.max(np.abs(X)) <= 2.0 and np.max(np.abs(b0)) <= 60.0
    t = (np.arange(b_a.size) + 1) * sc.grid.dt
    assert np.max(np.abs(b_a[t >= 25.0])) < 1.0  # open loop: 2.6 m at 20 s and growing
    diag = loop.law.diagnostics()
    solves = len(loop.law.solve_times)  # type: ignore[attr-defined]
    assert diag["mpc_fallbacks"] == diag["mpc_failed"] + diag["mpc_late"] <= 0.05 * solves
    assert plant.diagnostics()["crane_speed_over"] == 0


def test_a_late_solve_uses_the_fallback_and_is_counted() -> None:
    """A time budget no solve meets: every plan is refused, the force is held (finite),
    and every refusal is counted."""
    sc = _scenario(**{"mpc.time_budget": 1.0e-9, "mpc.horizon": 5.0})
    law = make_law("mpc", sc.law_context())
    assert isinstance(law, MpcLaw)
    plant = make_plant(sc)
    for _ in range(30):
        U = law.force(plant.truth)
        assert U == 0.0
    d = law.diagnostics()
    assert d["mpc_late"] == 3 and d["mpc_fallbacks"] == 3 and d["mpc_failed"] == 0


def test_the_reference_moves_at_its_rate_and_the_integral_waits() -> None:
    """mpc.setpoint_rate: the reference moves to the set point by rate x period per call,
    the integral stays 0 until it arrives, then integrates the error."""
    rate, goal = 0.5, -3.0
    sc = _scenario(**{"mpc.setpoint_rate": rate, "controller.payload_setpoint": goal,
                      "initial.z_amplitude": 0.0, "initial.w_amplitude": 0.0})  # fmt: skip
    law = make_law("mpc", sc.law_context())
    assert isinstance(law, MpcLaw)
    plant = make_plant(sc)
    step = rate * sc.control_period
    calls = round(abs(goal) / step)
    for k in range(1, calls + 1):
        law.force(plant.truth)
        d = law.diagnostics()
        assert d["payload_setpoint_m"] == goal
        assert d["mpc_reference_m"] == pytest.approx(max(goal, -k * step), abs=1e-12)
        assert law.q == 0.0 or k == calls
    law.force(plant.truth)
    assert law.diagnostics()["mpc_reference_m"] == goal and law.q != 0.0


def test_a_lagged_reference_slows_near_the_set_point_and_arrives() -> None:
    """mpc.setpoint_lag: at the rate while far, then gap x period / lag per call (each
    step smaller than the last), arriving within REFERENCE_ARRIVED_M."""
    from dcv_control.core.laws.mpc import REFERENCE_ARRIVED_M

    rate, lag, goal = 0.5, 2.0, -3.0
    sc = _scenario(**{"mpc.setpoint_rate": rate, "mpc.setpoint_lag": lag,
                      "controller.payload_setpoint": goal, "mpc.horizon": 5.0,
                      "initial.z_amplitude": 0.0, "initial.w_amplitude": 0.0})  # fmt: skip
    law = make_law("mpc", sc.law_context())
    assert isinstance(law, MpcLaw)
    truth = make_plant(sc).truth  # the law's states move; the estimate need not
    period = sc.control_period
    refs = [0.0]
    while law.setpoint != goal and len(refs) < 10_000:
        law.force(truth)
        refs.append(law.setpoint)
    steps = -np.diff(refs)
    gaps = np.array(refs[:-1]) - goal
    assert law.setpoint == goal and len(refs) < 10_000
    expected = np.minimum(rate * period, gaps * period / lag)
    np.testing.assert_allclose(steps[:-1], expected[:-1], rtol=1e-9, atol=1e-15)
    assert steps[0] == pytest.approx(rate * period) and abs(gaps[-1]) <= REFERENCE_ARRIVED_M


@pytest.mark.parametrize(
    ("name", "value"), [("mpc.modes", 1), ("mpc.horizon", 0.0), ("mpc.r_v", 0.0)]
)
def test_schema_refuses_bad_parameters(name: str, value: float) -> None:
    with pytest.raises(ConfigError, match=name):
        _scenario(**{name: value})


def test_law_refuses_a_horizon_shorter_than_its_step() -> None:
    sc = _scenario(**{"mpc.horizon": 0.2, "mpc.step": 1.0})
    with pytest.raises(LawError, match="mpc.horizon"):
        make_law("mpc", sc.law_context())


@pytest.mark.parametrize("goal, integrates", [(-0.5, True), (-2.0, False)])
def test_the_integral_grows_only_within_its_band(goal: float, integrates: bool) -> None:
    """mpc.integral_band 1 m: the payload at rest 0.5 m from the set point is integrated
    (q = calls x period x error), 2 m from it is not (q stays 0: no windup in a transfer);
    without a band both are."""
    params = {"controller.payload_setpoint": goal, "initial.z_amplitude": 0.0,
              "initial.w_amplitude": 0.0}  # fmt: skip
    for band in (1.0, 0.0):
        sc = _scenario(**params, **{"mpc.integral_band": band})
        law = make_law("mpc", sc.law_context())
        assert isinstance(law, MpcLaw)
        truth = make_plant(sc).truth  # at rest at b_L = 0: the error is -goal
        for _ in range(3):
            law.force(truth)
        expected = 3 * sc.control_period * -goal if integrates or band == 0.0 else 0.0
        assert law.q == pytest.approx(expected, rel=1e-12)
