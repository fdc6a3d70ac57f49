"""Observed convergence order under grid refinement (the grid changes N with dt)."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from dcv_control.core.config import DisturbanceConfig, Scenario, SimConfig
from dcv_control.core.discretisation import SandwichState, sandwich_step
from dcv_control.core.grid import characteristic_grid
from dcv_control.core.model import SandwichedSystem
from dcv_plant_sim.core.plant import Plant

STEPS_MS = (4.0, 2.0, 1.0, 0.5)


def _orders(values: list[float]) -> list[float]:
    diffs = [abs(a - b) for a, b in itertools.pairwise(values)]
    return [math.log2(d0 / d1) for d0, d1 in itertools.pairwise(diffs)]


def _b_L_at(dt: float, n_travel: int, **plant_kw: object) -> tuple[float, int]:
    sc = Scenario(sim=dataclasses.replace(SimConfig(), dt=dt))
    plant = Plant(sc, **plant_kw)  # type: ignore[arg-type]
    plant.run(n_travel * plant.grid.N)  # end time n_travel L / c on every grid
    return plant.b_L, plant.grid.N


def test_payload_displacement_converges_at_second_order_damped_plant() -> None:
    """Paper plant (damped, paper sign), no disturbance, t = 2 L/c = 4.06 s."""
    results = [_b_L_at(ms * 1e-3, 2, disturbance_enabled=False) for ms in STEPS_MS]
    Ns = [n for _, n in results]
    assert Ns == [507, 1014, 2028, 4056]  # dt halves and N doubles
    orders = _orders([b for b, _ in results])
    assert min(orders) >= 1.8, orders


def test_payload_displacement_converges_with_deterministic_disturbance() -> None:
    """Disturbance on (per_mass, noise off so that P(t) = P0 on every grid), t = L/c."""
    dist = DisturbanceConfig(noise_std=0.0, scale="per_mass")
    b = []
    for ms in STEPS_MS:
        sc = Scenario(disturbance=dist, sim=dataclasses.replace(SimConfig(), dt=ms * 1e-3))
        plant = Plant(sc)
        plant.run(plant.grid.N)
        b.append(plant.b_L)
    orders = _orders(b)
    assert min(orders) >= 1.8, orders


def _manufactured(system: SandwichedSystem):  # type: ignore[no-untyped-def]
    """Exact smooth solution and the sources/inputs that make it solve the step's equations."""
    q, c1, c2 = system.q1, system.c1, system.c2
    p, qq = system.p, system.q
    A0, E0, B0, C0 = (float(m[0, 0]) for m in (system.A0, system.E0, system.B0, system.C0))
    A1, B1, C1 = (float(m[0, 0]) for m in (system.A1, system.B1, system.C1))

    def z(x: np.ndarray, t: float) -> np.ndarray:
        return np.asarray(np.sin(2.0 * x - 1.3 * t) + 0.5 * np.cos(x + 0.7 * t))

    def w(x: np.ndarray, t: float) -> np.ndarray:
        return np.asarray(np.cos(1.5 * x + 0.9 * t) - 0.3 * x * t)

    def z_t(x: np.ndarray, t: float) -> np.ndarray:
        return np.asarray(-1.3 * np.cos(2.0 * x - 1.3 * t) - 0.35 * np.sin(x + 0.7 * t))

    def z_x(x: np.ndarray, t: float) -> np.ndarray:
        return np.asarray(2.0 * np.cos(2.0 * x - 1.3 * t) - 0.5 * np.sin(x + 0.7 * t))

    def w_t(x: np.ndarray, t: float) -> np.ndarray:
        return np.asarray(-0.9 * np.sin(1.5 * x + 0.9 * t) - 0.3 * x)

    def w_x(x: np.ndarray, t: float) -> np.ndarray:
        return np.asarray(-1.5 * np.sin(1.5 * x + 0.9 * t) - 0.3 * t)

    def s_z(x: np.ndarray, t: float) -> np.ndarray:
        return np.asarray(z_t(x, t) + q * z_x(x, t) + c1 * (z(x, t) + w(x, t)))

    def s_w(x: np.ndarray, t: float) -> np.ndarray:
        return np.asarray(w_t(x, t) - q * w_x(x, t) + c2 * (z(x, t) + w(x, t)))

    zero, one = np.array([0.0]), np.array([1.0])

    def X(t: float) -> float:
        return float((z(zero, t)[0] - p * w(zero, t)[0]) / C0)

    def X_dot(t: float) -> float:
        return float((z_t(zero, t)[0] - p * w_t(zero, t)[0]) / C0)

    def Y(t: float) -> float:
        return math.sin(0.8 * t) + 0.2

    def Y_dot(t: float) -> float:
        return 0.8 * math.cos(0.8 * t)

    U = 3.0

    def X_in(t: float) -> float:
        return X_dot(t) - A0 * X(t) - E0 * float(w(zero, t)[0]) - B0 * U

    def Y_in(t: float) -> float:
        return Y_dot(t) - A1 * Y(t) - B1 * float(z(one, t)[0])

    def inj(t: float) -> float:
        return float(w(one, t)[0] - qq * z(one, t)[0] - C1 * Y(t))

    return z, w, X, Y, s_z, s_w, X_in, Y_in, inj, U


def test_sandwich_step_manufactured_solution_second_order() -> None:
    """All step inputs time-varying (source pairs, input pairs, injection), strong coupling."""
    system = SandwichedSystem(
        A0=np.array([[-0.8]]),
        E0=np.array([[0.4]]),
        B0=np.array([[0.1]]),
        C0=np.array([[2.0]]),
        p=-0.7,
        q1=1.0,
        q2=1.0,
        c1=0.6,
        c2=0.4,
        q=-0.9,
        A1=np.array([[0.5]]),
        B1=np.array([[-0.3]]),
        C1=np.array([[1.5]]),
        tau=0.0,
    )
    z, w, X, Y, s_z, s_w, X_in, Y_in, inj, U = _manufactured(system)
    errors = []
    for N in (20, 40, 80, 160):
        grid = characteristic_grid(1.0, 1.0 / N, 0.0)
        x = np.linspace(0.0, 1.0, N + 1)
        state = SandwichState(X=X(0.0), Y=Y(0.0), z=z(x, 0.0), w=w(x, 0.0))
        n_steps = 2 * N
        for k in range(n_steps):
            t0, t1 = k * grid.dt, (k + 1) * grid.dt
            state = sandwich_step(
                state,
                U,
                system,
                grid,
                z_source=(s_z(x, t0), s_z(x, t1)),
                w_source=(s_w(x, t0), s_w(x, t1)),
                X_input=(X_in(t0), X_in(t1)),
                Y_input=(Y_in(t0), Y_in(t1)),
                w1_injection=inj(t1),
            )
        T = n_steps * grid.dt
        err = max(
            float(np.max(np.abs(state.z - z(x, T)))),
            float(np.max(np.abs(state.w - w(x, T)))),
            abs(state.X - X(T)),
            abs(state.Y - Y(T)),
        )
        errors.append(err)
    orders = [math.log2(a / b) for a, b in itertools.pairwise(errors)]
    assert errors[-1] < 1e-4
    assert min(orders) >= 1.9, (errors, orders)
