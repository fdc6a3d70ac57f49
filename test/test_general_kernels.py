"""Kernels of general systems (n, m >= 1): residuals, order 2, closed forms, the scalar case."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from dcv_control.core.controller_kernels import solve_controller_kernels
from dcv_control.core.general.controller_kernels import (
    solve_vector_controller_kernels,
    vector_kernel_residuals,
)
from dcv_control.core.general.draw import draw_system
from dcv_control.core.general.reference import (
    uncoupled_controller_kernels,
    uncoupled_observer_kernels,
)
from dcv_control.core.general.system import GeneralSystem
from dcv_control.core.model import Gains, KernelError
from dcv_control.core.observer_kernels import kernel_residuals, solve_observer_kernels

DIMS = [(n, m) for n in (1, 2, 3) for m in (1, 2, 3)]
ALGEBRAIC = ("bc_K3_y1", "bc_J2_y1", "bc_gamma1", "bc_lambda1", "bc_J3_diag", "bc_K2_diag")


@pytest.mark.parametrize("sign", ["paper", "passive"])
@pytest.mark.parametrize("F1", [0.0, -20.0])
def test_scalar_case_equals_the_scalar_solver(sign: str, F1: float) -> None:
    dcv = GeneralSystem.dcv(payload_sign=sign)  # type: ignore[arg-type]
    gains = Gains.scalar(0.05, 0.1, 8.57e5, F1)
    vec = solve_vector_controller_kernels(dcv, gains, 203)
    ref = solve_controller_kernels(dcv.sandwiched(), gains, 203)
    for name in ("K3", "J3", "K2", "J2", "Kbar1", "Kbar2"):
        assert np.array_equal(getattr(vec, name), getattr(ref, name)), name
    for name in ("gamma", "lam", "Kbar4", "Kbar5"):
        assert np.array_equal(getattr(vec, name)[:, 0], getattr(ref, name)), name
    assert vec.Kbar3.shape == (1,) and vec.Kbar6.shape == (1, 1)
    # the quadratures of Kbar3, Kbar6 sum in another order: equal to the last bits
    assert vec.Kbar3[0] == pytest.approx(ref.Kbar3, rel=1e-14, abs=1e-300)
    assert vec.Kbar6[0, 0] == pytest.approx(ref.Kbar6, rel=1e-14, abs=1e-300)


def test_dcv_residuals_on_the_default_grid() -> None:
    dcv = GeneralSystem.dcv()
    res = vector_kernel_residuals(
        solve_vector_controller_kernels(dcv, Gains.scalar(0.05, 0.1, 8.57e5, 0.0), 2028)
    )
    assert max(res.values()) <= 1e-6, res


def _worst(res: dict[str, float]) -> float:
    return max(v for k, v in res.items() if k not in ALGEBRAIC)


@pytest.mark.parametrize(("n", "m"), DIMS)
def test_random_controller_kernels_residuals_are_second_order(n: int, m: int) -> None:
    d = draw_system(seed=100 * n + m, n=n, m=m)
    worst = []
    for N in (128, 256, 512):
        k = solve_vector_controller_kernels(d.system, d.gains, N)
        assert k.gamma.shape == (N + 1, m) and k.Kbar4.shape == (N + 1, n)
        assert k.Kbar3.shape == (m,) and k.Kbar6.shape == (n, m)
        res = vector_kernel_residuals(k)
        assert max(res[key] for key in ALGEBRAIC) <= 1e-13, res
        worst.append(_worst(res))
    orders = [math.log2(a / b) for a, b in itertools.pairwise(worst)]
    assert min(orders) >= 1.9, (worst, orders)
    assert worst[-1] <= 5e-5, worst  # N = 2048: <= 1.5e-6 (docs/general_systems.md)


@pytest.mark.parametrize(("n", "m"), [(1, 1), (2, 3), (3, 2), (3, 3)])
def test_uncoupled_controller_kernels_match_the_matrix_exponentials(n: int, m: int) -> None:
    d = draw_system(seed=100 * n + m, n=n, m=m)
    s = replace(d.system, c1=0.0, c2=0.0)
    errors = []
    for N in (64, 128, 256):
        k = solve_vector_controller_kernels(s, d.gains, N)
        ref = uncoupled_controller_kernels(s, d.gains, k.x)
        assert np.max(np.abs(k.J3)) == 0.0 and np.max(np.abs(k.K2)) == 0.0
        errors.append(max(float(np.max(np.abs(getattr(k, key) - ref[key]))) for key in ref))
    orders = [math.log2(a / b) for a, b in itertools.pairwise(errors)]
    assert min(orders) >= 1.95, (errors, orders)
    assert errors[-1] <= 1e-3


@pytest.mark.parametrize(("n", "m"), [(2, 1), (3, 3)])
def test_vector_kernels_self_converge_at_order_two(n: int, m: int) -> None:
    d = draw_system(seed=100 * n + m, n=n, m=m)
    ks = [solve_vector_controller_kernels(d.system, d.gains, N) for N in (100, 200, 400)]

    def summary(k: object) -> np.ndarray:
        return np.concatenate([k.Kbar3, k.Kbar6.ravel(), k.gamma[0]])

    e1 = float(np.max(np.abs(summary(ks[0]) - summary(ks[1]))))
    e2 = float(np.max(np.abs(summary(ks[1]) - summary(ks[2]))))
    assert math.log2(e1 / e2) == pytest.approx(2.0, abs=0.1)


@pytest.mark.parametrize(("n", "m"), DIMS)
def test_random_observer_kernels_residuals_are_second_order(n: int, m: int) -> None:
    """The observer kernels' solver (core.observer_kernels) is general in n: K1 (N+1, n)."""
    d = draw_system(seed=100 * n + m, n=n, m=m)
    worst = []
    for N in (128, 256, 512):
        k = solve_observer_kernels(d.system.sandwiched(), d.gains.L0, N, use_cache=False)
        assert k.K1.shape == (N + 1, n)
        r = kernel_residuals(k)
        assert max(r.diagonal, r.boundary, r.K1_initial) <= 1e-13
        worst.append(max(r.psi_pde, r.phi_pde, r.K1_ode))
    orders = [math.log2(a / b) for a, b in itertools.pairwise(worst)]
    assert min(orders) >= 1.9, (worst, orders)
    assert worst[-1] <= 1e-5, worst  # 1/s; N = 2048: <= 4e-7


@pytest.mark.parametrize(("n", "m"), [(1, 1), (2, 2), (3, 1)])
def test_uncoupled_observer_kernels_match_the_matrix_exponential(n: int, m: int) -> None:
    d = draw_system(seed=100 * n + m, n=n, m=m)
    s = replace(d.system, c1=0.0, c2=0.0)
    errors = []
    for N in (64, 128, 256):
        k = solve_observer_kernels(s.sandwiched(), d.gains.L0, N, use_cache=False)
        ref = uncoupled_observer_kernels(s, d.gains.L0, k.x)
        tri = np.triu(np.ones((N + 1, N + 1), dtype=bool))
        errors.append(
            max(
                float(np.max(np.abs(k.K1 - ref["K1"]))),
                float(np.max(np.abs(k.phi[tri] - ref["phi"][tri]))),
                float(np.max(np.abs(k.psi[tri]))),
            )
        )
    orders = [math.log2(a / b) for a, b in itertools.pairwise(errors)]
    assert min(orders) >= 1.95, (errors, orders)


def test_kernel_arguments_are_refused_by_name() -> None:
    d = draw_system(seed=203, n=2, m=3)
    with pytest.raises(KernelError, match=r"system.q1 = 1.0 must equal system.q2 = 1.5"):
        solve_vector_controller_kernels(replace(d.system, q2=1.5), d.gains, 64)
    bad = replace(d.gains, F1=np.zeros((1, 2)))
    with pytest.raises(KernelError, match=r"gains.F1 has shape \(1, 2\).*\(1, m\) = \(1, 3\)"):
        solve_vector_controller_kernels(d.system, bad, 64)
    with pytest.raises(KernelError, match="N = 2 must lie in"):
        solve_vector_controller_kernels(d.system, d.gains, 2)
