"""Observer kernels psi, phi, K1 (eq:t2c1-eq:t2c3, eq:K1c1-eq:K1c2): residuals and order."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dcv_control.core.config import default_params_path, load_scenario
from dcv_control.core.observer_kernels import (
    KernelError,
    analytic_uncoupled_kernels,
    kernel_error_against,
    kernel_residuals,
    solve_observer_kernels,
)


@pytest.fixture(scope="module")
def scenario():  # type: ignore[no-untyped-def]
    return load_scenario(default_params_path())


def test_residuals_on_paper_grid(scenario) -> None:  # type: ignore[no-untyped-def]
    N = scenario.grid.N
    assert N == 2028
    k = solve_observer_kernels(scenario.system, scenario.gains.L0, N)
    r = kernel_residuals(k)
    print(f"N = {N} residuals: {r}")
    for name, value in dataclasses.asdict(r).items():
        assert value <= 1e-6, f"{name} residual {value:.3e} exceeds 1e-6"
    # the residuals are not trivially zero: the PDE ones are O(h^2) truncation
    assert r.psi_pde > 0.0 and r.K1_ode > 0.0
    # the traces used by the injections have the right shapes
    assert k.phi_at_y1.shape == (N + 1,) and k.psi_at_y1.shape == (N + 1,)
    assert k.K1_at_1.shape == (1,)
    assert math.isclose(k.K1[0, 0], scenario.gains.L0[0, 0] / scenario.system.q1)


def test_second_order_convergence(scenario) -> None:  # type: ignore[no-untyped-def]
    sysm, L0 = scenario.system, scenario.gains.L0
    ref = solve_observer_kernels(sysm, L0, 4096, use_cache=False)
    Ns = [64, 128, 256, 512]
    errs = [kernel_error_against(solve_observer_kernels(sysm, L0, n), ref) for n in Ns]
    for name in ("psi", "phi", "K1"):
        e = [d[name] for d in errs]
        orders = [math.log2(e[i] / e[i + 1]) for i in range(len(e) - 1)]
        print(name, [f"{v:.3e}" for v in e], "orders", [f"{o:.3f}" for o in orders])
        for o in orders:
            assert 1.8 <= o <= 2.3, f"{name}: observed order {o:.3f} is not 2"


def test_residuals_shrink_at_second_order(scenario) -> None:  # type: ignore[no-untyped-def]
    r1 = kernel_residuals(solve_observer_kernels(scenario.system, scenario.gains.L0, 128))
    r2 = kernel_residuals(solve_observer_kernels(scenario.system, scenario.gains.L0, 256))
    for name in ("psi_pde", "K1_ode"):
        o = math.log2(getattr(r1, name) / getattr(r2, name))
        print(name, getattr(r1, name), getattr(r2, name), o)
        assert 1.7 <= o <= 2.3


def test_closed_form_without_coupling(scenario) -> None:  # type: ignore[no-untyped-def]
    sysm = dataclasses.replace(scenario.system, c1=0.0, c2=0.0)
    L0 = 0.05
    errs = []
    for N in (64, 128):
        k = solve_observer_kernels(sysm, L0, N, use_cache=False)
        ref = analytic_uncoupled_kernels(sysm, L0, k.x)
        tri = np.triu(np.ones((N + 1, N + 1), dtype=bool))
        assert np.max(np.abs(k.psi[tri])) == 0.0
        e = max(
            float(np.max(np.abs(k.phi[tri] - ref["phi"][tri]))),
            float(np.max(np.abs(k.K1[:, 0] - ref["K1"]))),
        )
        errs.append(e)
    order = math.log2(errs[0] / errs[1])
    print("closed form errors", errs, "order", order)
    assert errs[1] < 1e-5
    assert 1.9 <= order <= 2.1


def test_validation_and_cache(scenario) -> None:  # type: ignore[no-untyped-def]
    sysm = scenario.system
    with pytest.raises(KernelError, match="q1 .* q2"):
        solve_observer_kernels(dataclasses.replace(sysm, q2=1.1 * sysm.q1), 0.05, 64)
    with pytest.raises(KernelError, match="N = 1"):
        solve_observer_kernels(sysm, 0.05, 1)
    with pytest.raises(KernelError, match="L0"):
        solve_observer_kernels(sysm, np.array([[0.05, 0.1]]), 64)
    with pytest.raises(ValueError):
        solve_observer_kernels(sysm, math.nan, 64)
    a = solve_observer_kernels(sysm, 0.05, 96)
    b = solve_observer_kernels(sysm, np.array([[0.05]]), 96)
    assert a is b
    assert not a.psi.flags.writeable
