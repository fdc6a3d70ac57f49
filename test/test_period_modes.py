"""The period map's modes (``core.period_modes``): the plant itself, driven by any held force,
moves an uncontrollable modal coordinate as mu^j and a controllable one by the input."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from dcv_control.core.config import Scenario, load_scenario
from dcv_control.core.discretisation import SandwichState
from dcv_control.core.period_modes import PeriodModeError, period_map, period_modes
from dcv_plant_sim.core.plant import Plant

N_SMALL = 40
SIGNS = ("paper", "passive")


def _scenario(sign: str, n_cells: int = N_SMALL) -> Scenario:
    sc = load_scenario(validate=False)
    dt = sc.constants.travel_time / n_cells
    return replace(
        sc,
        payload_sign=sign,  # type: ignore[arg-type]
        sim=replace(sc.sim, dt=dt),
        tau=2.0 * dt,  # a whole number of steps on the coarse grid
        disturbance=replace(sc.disturbance, enabled=False),
    )


def _random_state(sc: Scenario, rng: np.random.Generator) -> SandwichState:
    """A random state satisfying the boundary conditions eq:x4, eq:x5."""
    n = sc.grid.N + 1
    s = sc.system
    z, w = rng.normal(size=n), rng.normal(size=n)
    X, Y = float(rng.normal()), float(rng.normal())
    z[0] = s.p * w[0] + float(s.C0[0, 0]) * X
    w[-1] = s.q * z[-1] + float(s.C1[0, 0]) * Y
    return SandwichState(X=X, Y=Y, z=z, w=w)


def _vec(plant: Plant) -> np.ndarray:
    return np.concatenate([[plant.X, plant.Y], plant.z, plant.w])


def _run(sc: Scenario, s0: SandwichState, forces: np.ndarray, m: int) -> list[np.ndarray]:
    """The plant's state at the period starts, each force held over m steps."""
    plant = Plant(sc, initial_state=s0.copy(), track_displacement=False)
    out = [_vec(plant)]
    for U in forces:
        for _ in range(m):
            plant.step(float(U))
        out.append(_vec(plant))
    return out


def _left_vector(A: np.ndarray, lam: complex) -> np.ndarray:
    vals, W = scipy.linalg.eig(A, left=True, right=False)
    i = int(np.argmin(np.abs(vals - lam)))
    w = W[:, i]
    return np.asarray(w / np.linalg.norm(w))


@pytest.mark.parametrize("sign", SIGNS)
def test_uncontrollable_coordinate_moves_as_mu_to_the_j(sign: str) -> None:
    """N = 40, force held over m = 4 steps: the grid's Nyquist mode (lambda ~ -1, sum of
    lambda^i over the period ~ 0) is uncontrollable to < 1e-8; along it the plant run with
    random forces of 1e6 N keeps zeta_j = mu^j zeta_0 to < 1e-8 of the input's reach, while
    the same forces move the state by O(1) and a controllable coordinate by the input."""
    sc = _scenario(sign)
    m = 4
    pm = period_modes(sc.system, N_SMALL, m)
    modes = np.flatnonzero(pm.modes)
    weak = modes[np.argmin(pm.controllability[modes])]
    assert abs(pm.eigenvalues[weak] + 1.0) < 1e-6
    assert pm.controllability[weak] < 1e-8
    assert pm.uncontrollable_rate(1e-8) < 1e-5  # it does not decay
    strong = modes[np.argmax(pm.controllability[modes])]
    assert pm.controllability[strong] > 1e-2

    A, _, gamma, _ = period_map(sc.system, N_SMALL, m)
    rng = np.random.default_rng(12)
    s0 = _random_state(sc, rng)
    forces = rng.normal(0.0, 1e6, size=30)
    xs = _run(sc, s0, forces, m)
    free = _run(sc, s0, np.zeros_like(forces), m)
    reach = float(np.linalg.norm(gamma)) * float(np.sum(np.abs(forces)))
    scale = max(float(np.max(np.abs(x))) for x in xs)
    # the input matters: the forced run leaves the free run by O(1) of its size
    assert np.linalg.norm(xs[-1] - free[-1]) > 0.1 * np.linalg.norm(free[-1])

    for idx, ok in ((weak, True), (strong, False)):
        lam = complex(pm.eigenvalues[idx])
        w = _left_vector(A, lam)
        mu = lam**m
        zeta = np.array([w.conj() @ x for x in xs])
        pred = zeta[0] * mu ** np.arange(zeta.size)
        dev = float(np.max(np.abs(zeta - pred)))
        if ok:
            assert dev <= 1e-8 * reach + 1e-12 * scale, (dev, reach)
        else:
            assert dev > 1e-3 * reach, (dev, reach)
            # and the modal input w^H Gamma accounts for it, step by step
            g = complex(w.conj() @ gamma)
            step = zeta[1:] - mu * zeta[:-1] - g * forces
            assert float(np.max(np.abs(step))) <= 1e-10 * reach + 1e-12 * scale


@pytest.mark.parametrize("sign", SIGNS)
def test_odd_period_controls_the_nyquist_mode(sign: str) -> None:
    """The same mode with m = 5 (odd: sum of (-1)^i = 1) or m = 1 is controllable, so the
    m = 4 result is the held force's, not the mode's."""
    sc = _scenario(sign)
    for m in (1, 5):
        pm = period_modes(sc.system, N_SMALL, m)
        i = int(np.argmin(np.abs(pm.eigenvalues + 1.0)))
        assert pm.controllability[i] > 1e-3
        assert math.isinf(pm.uncontrollable_rate(1e-8))


def test_bounds_and_errors() -> None:
    sc = _scenario("paper")
    s0 = _random_state(sc, np.random.default_rng(1))
    x0 = np.concatenate([[s0.X, s0.Y], s0.z, s0.w])
    pm = period_modes(sc.system, N_SMALL, 4, initial=x0)
    # the bound at t = 0 is the largest modal content, below the state norm itself
    n0 = math.sqrt((s0.z @ s0.z + s0.w @ s0.w) / N_SMALL + s0.X**2 + s0.Y**2)
    lb, _ = pm.norm_lower_bound(0.0, 6.7e6)
    assert 0.0 < lb <= n0 * (1 + 1e-12)
    # the Nyquist mode keeps its content for any force: the bound does not fall to 0
    i = int(np.argmin(np.abs(pm.eigenvalues + 1.0)))
    assert pm.norm_lower_bound(120.0, 6.7e6)[0] >= 0.5 * pm.initial_content[i]  # type: ignore[index]
    # above ~2e-9 m/s no force within 6.7e6 N makes it decay at 0.3 1/s; every other mode
    # allows amplitudes 1e5 times larger
    lim = pm.amplitude_limit(0.3, 6.7e6)
    assert lim[i] < 1e-5 * float(np.min(np.delete(lim, i)))
    with pytest.raises(PeriodModeError, match="period_steps"):
        period_modes(sc.system, N_SMALL, 0)
    with pytest.raises(PeriodModeError, match="u_max"):
        pm.amplitude_limit(0.3, -1.0)
    with pytest.raises(PeriodModeError, match="initial"):
        period_modes(sc.system, N_SMALL, 4, initial=x0[:-1])
    with pytest.raises(PeriodModeError, match="norm_lower_bound"):
        period_modes(sc.system, N_SMALL, 4).norm_lower_bound(1.0, 1.0)
