"""Nominal closed loop (no disturbance, paper's initial data): exponential decay at the
rate the target system allows, for both payload signs; full-state and output feedback."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dcv_control.apps.runner import feedback_step
from dcv_control.core.config import load_scenario
from dcv_control.core.controller import TUNED_GAINS, best_target_rate
from dcv_control.core.laws import make_law
from dcv_control.core.loop import ClosedLoop
from dcv_plant_sim.core.plant import Plant

DT = 0.01  # N = 203 characteristic grid (the default grid is exercised by the benchmark)
T_END = 120.0
TOL_BL = 2.5  # m, the paper's positioning tolerance


def _scenario(sign: str):  # type: ignore[no-untyped-def]
    base = load_scenario(validate=False)
    return replace(base, payload_sign=sign, sim=replace(base.sim, dt=DT), gains=TUNED_GAINS)


def _run(sign: str, mode: str) -> dict[str, float]:
    sc = _scenario(sign)
    system, grid = sc.system, sc.grid
    plant = Plant(sc, disturbance_enabled=False)
    law = make_law("paper", sc.law_context())
    loop = None
    if mode == "output":
        from dcv_control.core.observer import Observer

        loop = ClosedLoop(law, Observer(system, grid, TUNED_GAINS))
    n = round(T_END / grid.dt)
    ts, norms, forces = np.empty(n), np.empty(n), np.empty(n)
    b_l20 = math.nan
    for k in range(n):
        U = feedback_step(plant, None if mode == "open" else law, loop)
        ts[k] = plant.t
        z, w = plant.z, plant.w
        norms[k] = math.sqrt(float(z @ z + w @ w) / grid.N + plant.X**2 + plant.Y**2)
        forces[k] = abs(U)
        if math.isnan(b_l20) and plant.t >= 20.0 - 1e-9:
            b_l20 = plant.b_L
    # envelope over one round trip (2 L / c = 4.06 s), log-linear fit on [40 s, T_END]
    win = round(2.0 * sc.constants.travel_time / grid.dt)
    starts = np.arange(int(40.0 / grid.dt), n - win, win)
    t_env = ts[starts + win // 2]
    env = np.array([norms[s : s + win].max() for s in starts])
    u_env = np.array([forces[s : s + win].max() for s in starts])
    rate = -float(np.polyfit(t_env, np.log(env), 1)[0])
    u_rate = -float(np.polyfit(t_env, np.log(u_env), 1)[0]) if u_env.min() > 0 else math.nan
    return {
        "rate": rate,
        "u_rate": u_rate,
        "best": best_target_rate(system, TUNED_GAINS),
        "b_L20": b_l20,
        "norm0": float(norms[0]),
        "norm_end": float(norms[-1]),
        "U_max": float(forces.max()),
        "U_end": float(forces[-win:].max()),
        "nonfinite": float(law.diagnostics()["nonfinite_forces"]),
    }


@pytest.mark.parametrize("sign", ["paper", "passive"])
def test_full_state_feedback_decays_at_target_rate(sign: str) -> None:
    closed = _run(sign, "full")
    opened = _run(sign, "open")
    print(
        f"\n{sign}: closed rate {closed['rate']:.4f} 1/s (U {closed['u_rate']:.4f}), best "
        f"{closed['best']:.4f}; open rate {opened['rate']:.4f}; |b_L(20 s)| closed "
        f"{abs(closed['b_L20']):.3f} m, open {abs(opened['b_L20']):.3f} m (tolerance "
        f"{TOL_BL} m); max|U| {closed['U_max']:.3g} N, last round trip {closed['U_end']:.3g} N"
    )
    assert closed["best"] == pytest.approx(0.0312, abs=5e-4)
    assert 0.85 * closed["best"] < closed["rate"] < 1.2 * closed["best"]
    assert 0.7 * closed["best"] < closed["u_rate"] < 1.4 * closed["best"]
    assert closed["norm_end"] < 0.05 * closed["norm0"]
    assert closed["nonfinite"] == 0.0
    # the uncontrolled plant decays slower (passive) or grows (paper sign)
    assert opened["rate"] < 0.5 * closed["rate"]


@pytest.mark.parametrize("sign", ["paper", "passive"])
def test_output_feedback_decays(sign: str) -> None:
    pytest.importorskip("dcv_control.core.observer")
    res = _run(sign, "output")
    print(
        f"\noutput feedback ({sign} sign): rate {res['rate']:.4f} 1/s, best {res['best']:.4f}, "
        f"|b_L(20 s)| {abs(res['b_L20']):.3f} m, U rate {res['u_rate']:.4f}"
    )
    assert 0.8 * res["best"] < res["rate"] < 1.25 * res["best"]
    assert res["norm_end"] < 0.05 * res["norm0"]
