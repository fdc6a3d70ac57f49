"""Controller kernels (eq:Kerc1-eq:Kerc2a, eq:barK1-eq:barK6): residuals, order, references."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dcv_control.core.config import load_scenario
from dcv_control.core.controller import TUNED_GAINS, Controller
from dcv_control.core.controller_kernels import (
    KernelError,
    kernel_residuals,
    solve_controller_kernels,
)
from dcv_control.core.model import PAPER_GAINS, GainError, Gains, SandwichedSystem


@pytest.fixture(scope="module")
def scenario():  # type: ignore[no-untyped-def]
    return load_scenario(validate=False)


def _system(scenario, sign: str) -> SandwichedSystem:  # type: ignore[no-untyped-def]
    return replace(scenario, payload_sign=sign).system


@pytest.mark.parametrize("F1", [0.0, -20.0])
def test_residuals_default_grid(scenario, F1: float) -> None:  # type: ignore[no-untyped-def]
    """Every equation and boundary condition to <= 1e-6 (relative) on N = 2028."""
    gains = Gains.scalar(0.05, 0.1, 8.57e5, F1)
    kern = solve_controller_kernels(scenario.system, gains, scenario.grid.N)
    res = kernel_residuals(kern)
    print({k: f"{v:.2e}" for k, v in res.items()})
    assert len(res) == 18
    for name, value in res.items():
        assert value <= 1e-6, (name, value)


def test_residuals_passive_sign(scenario) -> None:  # type: ignore[no-untyped-def]
    kern = solve_controller_kernels(_system(scenario, "passive"), TUNED_GAINS, 1014)
    res = kernel_residuals(kern)
    assert max(res.values()) <= 4e-6


def test_residuals_shrink_at_second_order(scenario) -> None:  # type: ignore[no-untyped-def]
    gains = Gains.scalar(0.05, 0.1, 8.57e5, -20.0)
    r = [kernel_residuals(solve_controller_kernels(scenario.system, gains, n)) for n in (64, 128)]
    for name in ("pde_J3", "pde_K2", "ode_gamma", "ode_lambda", "volterra_Kbar1", "volterra_Kbar4"):
        order = math.log2(r[0][name] / r[1][name])
        assert 1.7 < order < 2.5, (name, order)


def test_observed_convergence_order(scenario) -> None:  # type: ignore[no-untyped-def]
    """Self-convergence at common nodes: order log2(e_N / e_2N) close to 2."""
    gains = Gains.scalar(0.05, 0.1, 8.57e5, -20.0)
    sols = [solve_controller_kernels(scenario.system, gains, n) for n in (50, 100, 200, 400)]

    def sample(k):  # type: ignore[no-untyped-def]
        s = k.N // 50
        return np.concatenate(
            [
                k.K3[0, ::s],
                k.J3[0, ::s],
                k.K2[0, ::s],
                k.J2[0, ::s],
                k.K3[::s, -1],
                k.J2[::s, -1],
                k.gamma[::s],
                k.lam[::s],
                k.Kbar1[::s],
                k.Kbar2[::s],
                k.Kbar4[::s],
                k.Kbar5[::s],
                [k.Kbar3, k.Kbar6],
            ]
        )

    vals = [sample(k) for k in sols]
    errs = [float(np.max(np.abs(vals[i] - vals[i + 1]))) for i in range(3)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    print("self-convergence errors", errs, "orders", orders)
    for o in orders:
        assert 1.8 < o < 2.3


def test_analytic_reference_without_coupling(scenario) -> None:  # type: ignore[no-untyped-def]
    """c1 = c2 = 0: J3 = K2 = 0, gamma, lambda exponentials, K3, J2 shifted copies of them."""
    s = replace(scenario.system, c1=0.0, c2=0.0)
    F1 = -20.0
    gains = Gains.scalar(0.05, 0.1, 8.57e5, F1)
    Q, q, A1 = s.q1, s.q, float(s.A1[0, 0])
    B1, C1 = float(s.B1[0, 0]), float(s.C1[0, 0])
    errs = []
    for n in (100, 200):
        k = solve_controller_kernels(s, gains, n)
        x = k.x
        gam = -F1 * np.exp(-A1 * (x - 1.0) / Q)
        kap = A1 / Q - C1 * B1 / (q * Q)
        lam = (q * (-F1) + C1) * np.exp(kap * (x - 1.0))
        assert np.max(np.abs(k.J3)) == 0.0 and np.max(np.abs(k.K2)) == 0.0
        i, j = np.triu_indices(n + 1)
        xi = n - j + i  # node of x + 1 - y on y = 1
        k3 = B1 * gam[xi] / Q
        j2 = -B1 * lam[xi] / (q * Q)
        e = max(
            float(np.max(np.abs(k.gamma - gam)) / np.max(np.abs(gam))),
            float(np.max(np.abs(k.lam - lam)) / np.max(np.abs(lam))),
            float(np.max(np.abs(k.K3[i, j] - k3)) / np.max(np.abs(k3))),
            float(np.max(np.abs(k.J2[i, j] - j2)) / np.max(np.abs(j2))),
        )
        errs.append(e)
    assert errs[0] < 1e-4
    assert 1.9 < math.log2(errs[0] / errs[1]) < 2.1


def test_cache_returns_same_object(scenario) -> None:  # type: ignore[no-untyped-def]
    a = solve_controller_kernels(scenario.system, TUNED_GAINS, 80)
    b = solve_controller_kernels(scenario.system, TUNED_GAINS, 80)
    c = solve_controller_kernels(scenario.system, Gains.scalar(0.05, 0.1, 8.57e5, -1.0), 80)
    assert a is b and c is not a
    assert not a.K3.flags.writeable


def test_validation_errors(scenario) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(KernelError, match="q1"):
        solve_controller_kernels(replace(scenario.system, q2=0.5), TUNED_GAINS, 50)
    with pytest.raises(KernelError, match="N = 2"):
        solve_controller_kernels(scenario.system, TUNED_GAINS, 2)
    with pytest.raises(KernelError, match="q = 0"):
        solve_controller_kernels(replace(scenario.system, q=0.0), TUNED_GAINS, 50)


def test_paper_gains_unusable(scenario) -> None:  # type: ignore[no-untyped-def]
    """F1 = -2.9e6: J2(y,y) ~ +5.8e4, so Kbar2 grows like exp(int J2(y,y) dy) ~ e^58145.

    The diagonal of the Volterra kernel of eq:barK2 drives V' = V M(y,y) + ...; with
    int_0^1 J2(y,y) dy > ln(max float64) = 709.8 the true solution overflows double
    precision, and on any feasible grid (h |J2| >> 1) the trapezoid solution does not
    converge: the residual is of order one and Kbar3 changes by orders of magnitude
    under refinement.
    """
    k1 = solve_controller_kernels(scenario.system, PAPER_GAINS, 200)
    k2 = solve_controller_kernels(scenario.system, PAPER_GAINS, 400)
    assert k1.gamma[-1] == pytest.approx(2.9e6)
    d = np.arange(k1.N + 1)
    growth = float(np.trapezoid(k1.J2[d, d], k1.x))
    print(
        f"paper gains: int J2(y,y) dy = {growth:.6g}, |Kbar3| N=200: {abs(k1.Kbar3):.3g}, "
        f"N=400: {abs(k2.Kbar3):.3g}"
    )
    assert growth > math.log(np.finfo(np.float64).max)
    assert abs(k2.Kbar3) > 1e3 * abs(k1.Kbar3)
    assert kernel_residuals(k1)["volterra_Kbar2"] > 0.5
    grid = replace(scenario, sim=replace(scenario.sim, dt=0.01)).grid
    with pytest.raises(KernelError, match="not usable"):
        Controller(scenario.system, grid, PAPER_GAINS)
    with pytest.raises(GainError, match="F1"):
        Controller(replace(scenario, payload_sign="passive").system, grid, PAPER_GAINS)
