"""Exact transport on the characteristic grid (c1 = c2 = 0): no numerical diffusion."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dcv_control.core.config import Scenario, SimConfig
from dcv_control.core.discretisation import (
    DiscretisationError,
    SandwichState,
    StepCoefficients,
    sandwich_step,
)
from dcv_control.core.grid import characteristic_grid
from dcv_control.core.model import PhysicalParameters

UNDAMPED = PhysicalParameters(d_c=0.0)


def _scenario(dt: float, phys: PhysicalParameters = UNDAMPED) -> Scenario:
    return Scenario(physical=phys, sim=dataclasses.replace(SimConfig(), dt=dt))


def _bump(s: np.ndarray, centre: float, width: float) -> np.ndarray:
    r = (s - centre) / width
    out = np.where(np.abs(r) < 1.0, np.cos(0.5 * np.pi * r) ** 4, 0.0)
    return np.asarray(out, dtype=np.float64)


def test_w_pulse_injected_at_payload_reaches_crane_after_travel_time() -> None:
    sc = _scenario(4.0e-3)
    system, grid = sc.system, sc.grid
    assert system.c1 == 0.0 and system.c2 == 0.0
    N = grid.N
    # N steps of dt take exactly the one-way travel time L / c
    assert N * grid.dt == pytest.approx(sc.constants.travel_time, rel=1e-14)
    n_pulse = 40
    pulse = _bump(np.arange(3 * N, dtype=np.float64), centre=20.0, width=19.0)
    assert np.count_nonzero(pulse[n_pulse:]) == 0
    state = SandwichState(X=0.0, Y=0.0, z=np.zeros(N + 1), w=np.zeros(N + 1))
    w_at_crane = []
    for k in range(N + n_pulse + 5):
        # injection value at t_{k+1}
        state = sandwich_step(state, 0.0, system, grid, w1_injection=float(pulse[k + 1]))
        w_at_crane.append(float(state.w[0]))
    w0 = np.array(w_at_crane)  # w(0, t_{k+1})
    # w(0, t_k) = injection(t_k - L/c) = pulse[k - N]
    expected = np.array([pulse[k + 1 - N] if k + 1 - N >= 0 else 0.0 for k in range(w0.size)])
    assert np.max(np.abs(w0 - expected)) <= 1e-12
    peak_step = int(np.argmax(w0)) + 1
    assert peak_step * grid.dt == pytest.approx(20.0 * grid.dt + sc.constants.travel_time)


def test_interior_z_pulse_is_shifted_exactly_one_node_per_step() -> None:
    sc = _scenario(2.0e-3)
    system, grid = sc.system, sc.grid
    N = grid.N
    x = np.linspace(0.0, 1.0, N + 1)
    z0 = _bump(x, centre=0.15, width=0.1)
    state = SandwichState(X=0.0, Y=0.0, z=z0.copy(), w=np.zeros(N + 1))
    n_steps = int(0.7 * N)
    for _ in range(n_steps):
        state = sandwich_step(state, 0.0, system, grid)
    shifted = np.zeros(N + 1)
    shifted[n_steps:] = z0[: N + 1 - n_steps]
    assert np.max(np.abs(state.z - shifted)) <= 1e-12
    assert np.max(np.abs(state.w)) == 0.0  # nothing reached x = 1 yet
    # the pulse peak travelled 0.7 of the cable in 0.7 L / c
    travelled = (int(np.argmax(state.z)) - int(np.argmax(z0))) / N
    assert travelled == pytest.approx(n_steps * grid.dt / sc.constants.travel_time, abs=1e-12)


def test_pulse_crosses_and_reflects_through_plant_boundary() -> None:
    """A pulse entering at the crane arrives at the payload end exactly N steps later."""
    sc = _scenario(4.0e-3)
    system, grid = sc.system, sc.grid
    N = grid.N
    # z(0) = p w(0) + C0 X: drive a pulse in through X via a force input
    state = SandwichState(X=0.0, Y=0.0, z=np.zeros(N + 1), w=np.zeros(N + 1))
    z_at_crane = [0.0]
    z_at_payload = [0.0]
    forces = 1.0e6 * _bump(np.arange(2 * N, dtype=np.float64), centre=15.0, width=14.0)
    for k in range(N + 40):
        state = sandwich_step(state, float(forces[k]), system, grid)
        z_at_crane.append(float(state.z[0]))
        z_at_payload.append(float(state.z[-1]))
    zc = np.array(z_at_crane)
    zp = np.array(z_at_payload)
    assert np.max(np.abs(zc)) > 1e-3
    # z(1, t_k) = z(0, t_k - L/c) until the reflection from x = 1 comes back (2N steps)
    assert np.max(np.abs(zp[N:] - zc[: zp.size - N])) <= 1e-12
    assert np.max(np.abs(zp[:N])) == 0.0


def test_step_rejects_unsupported_systems_and_grids() -> None:
    sc = _scenario(4.0e-3)
    system, grid = sc.system, sc.grid
    with pytest.raises(DiscretisationError, match="q1 .* q2"):
        StepCoefficients.from_system(dataclasses.replace(system, q2=1.01 * system.q2), grid)
    wrong_grid = characteristic_grid(sc.constants.travel_time * 1.01, 4.0e-3, 0.1)
    with pytest.raises(DiscretisationError, match="q1 dt"):
        StepCoefficients.from_system(system, wrong_grid)
    two = dataclasses.replace(
        system,
        A0=np.eye(2),
        E0=np.ones((2, 1)),
        B0=np.ones((2, 1)),
        C0=np.ones((1, 2)),
    )
    with pytest.raises(DiscretisationError, match="n = m = 1"):
        StepCoefficients.from_system(two, grid)
    state = SandwichState(X=0.0, Y=0.0, z=np.zeros(grid.N), w=np.zeros(grid.N + 1))
    with pytest.raises(DiscretisationError, match="state.z"):
        sandwich_step(state, 0.0, system, grid)
    ok = SandwichState(X=0.0, Y=0.0, z=np.zeros(grid.N + 1), w=np.zeros(grid.N + 1))
    with pytest.raises(DiscretisationError, match="z_source"):
        sandwich_step(ok, 0.0, system, grid, z_source=np.zeros(3))
    assert math.isfinite(sandwich_step(ok, 1.0, system, grid).X)
