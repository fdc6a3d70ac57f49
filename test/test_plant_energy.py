"""Energy: conservation (no damping, passive sign) and the dissipation identity."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dcv_control.core.config import Scenario, SimConfig
from dcv_control.core.model import PayloadSign, PhysicalParameters
from dcv_plant_sim.core.plant import Plant


def _plant(phys: PhysicalParameters, sign: PayloadSign, dt: float) -> Plant:
    sc = Scenario(physical=phys, payload_sign=sign, sim=dataclasses.replace(SimConfig(), dt=dt))
    return Plant(sc, disturbance_enabled=False)


def test_energy_conserved_without_damping_passive_sign_paper_grid() -> None:
    plant = _plant(PhysicalParameters(d_c=0.0, d0=0.0, d_L=0.0), "passive", 1.0e-3)
    assert plant.grid.N == 2028
    E0 = plant.total_energy()
    # paper's initial data: rho/4 L (||z||^2 + ||w||^2) = rho/4 L (8 + 8) + M0 2 + ML 2
    phys = plant.phys
    assert E0 == pytest.approx(phys.rho * phys.L * 4.0 + 2.0 * phys.M0 + 2.0 * phys.ML, rel=1e-6)
    n = round(20.0 / plant.dt)
    worst = 0.0
    for k in range(n):
        plant.step(0.0)
        if k % 50 == 0:
            worst = max(worst, abs(plant.total_energy() - E0) / E0)
    worst = max(worst, abs(plant.total_energy() - E0) / E0)
    assert plant.t == pytest.approx(20.0, abs=plant.dt)
    assert worst <= 1e-6
    # the energy moved between cable, crane and payload: it is not trivially constant
    assert abs(plant.cable_energy() - (E0 - 2.0 * phys.M0 - 2.0 * phys.ML)) > 1e-3 * E0


def _identity_residual(sign: PayloadSign, dt: float, n_steps: int) -> tuple[float, float]:
    """max |E_{k+1} - E_k - dt/2 (rate_k + rate_{k+1})| and the total dissipated energy."""
    plant = _plant(PhysicalParameters(d_c=50.0), sign, dt)
    rng = np.random.default_rng(5)
    forces = 2.0e5 * np.sin(np.arange(n_steps) * dt * 3.0) + 1.0e4 * rng.standard_normal(n_steps)
    E = plant.total_energy()
    worst = 0.0
    dissipated = 0.0
    for k in range(n_steps):
        U = float(forces[k])
        rate_0 = plant.energy_rate(U)
        plant.step(U)
        rate_1 = plant.energy_rate(U)
        E_new = plant.total_energy()
        predicted = 0.5 * plant.dt * (rate_0 + rate_1)
        worst = max(worst, abs(E_new - E - predicted))
        dissipated += abs(predicted)
        E = E_new
    return worst, dissipated


@pytest.mark.parametrize("sign", ["passive", "paper"])
def test_energy_rate_matches_dissipation_terms_at_second_order(sign: PayloadSign) -> None:
    """dE/dt = -d_c ||u_t||^2 - d0 X^2 - d_L Y^2 + U X (+ 2 T0 u_x(L) Y, paper sign).

    Checked step by step against the trapezoid integral of the rate: the per-step
    residual is a local error of a second-order scheme, O(dt^3), so halving dt must shrink
    it by about 8 (asserted >= 2^2.7; observed 7.9).
    """
    horizon = 0.6  # s
    res = []
    for dt in (4.0e-3, 2.0e-3):
        n = round(horizon / dt)
        worst, dissipated = _identity_residual(sign, dt, n)
        assert worst <= 1e-4 * dissipated
        res.append(worst)
    assert res[0] / res[1] >= 2.0**2.7, res


@pytest.mark.parametrize(("sign", "guess"), [("paper", 0.007), ("passive", -0.0125)])
def test_late_time_energy_rate_equals_twice_the_slowest_root(
    sign: PayloadSign, guess: float
) -> None:
    """Open loop, Table 1: E(t) ~ exp(2 s1 t) with s1 the slowest root of the
    characteristic function (paper sign: s1 > 0, the plant is open-loop unstable)."""
    from dcv_plant_sim.core.modes import characteristic_function, refine_root

    sc = Scenario(payload_sign=sign, tau=0.0, sim=dataclasses.replace(SimConfig(), dt=0.02))
    root, converged = refine_root(sc.system, complex(guess))
    assert converged and abs(root.imag) < 1e-12
    assert abs(characteristic_function(sc.system, root)) < 1e-9
    assert (root.real > 0.0) == (sign == "paper")
    plant = Plant(sc, disturbance_enabled=False, track_displacement=False)
    n_a, n_b = round(400.0 / plant.dt), round(500.0 / plant.dt)
    plant.run(n_a)
    E_a, t_a = plant.total_energy(), plant.t
    plant.run(n_b - n_a)
    E_b, t_b = plant.total_energy(), plant.t
    rate = math.log(E_b / E_a) / (t_b - t_a)
    assert rate == pytest.approx(2.0 * root.real, rel=1e-4)
