"""Low-pass filter, eq:w, the n = 1 reduction of eq:U, and M_max = sup |G(j omega)|."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dcv_control.core.config import load_scenario
from dcv_control.core.controller import (
    DEFAULT_OMEGA_C,
    TUNED_GAINS,
    Controller,
    ControllerError,
    LowPassSpec,
    check_eq_w,
    compute_M_max,
    omega_response,
    paper_omega_c,
    target_coefficients,
    transfer_G,
)
from dcv_control.core.controller_kernels import solve_controller_kernels
from dcv_control.core.model import Gains, design_matrices


def _scenario(sign: str = "paper", dt: float = 0.01):  # type: ignore[no-untyped-def]
    base = load_scenario(validate=False)
    return replace(base, payload_sign=sign, sim=replace(base.sim, dt=dt), gains=TUNED_GAINS)


@pytest.mark.parametrize("sign", ["paper", "passive"])
def test_eq_w_holds_on_frequency_grid(sign: str) -> None:
    """Recompute both sides of eq:w on a dense grid, independently of check_eq_w."""
    sc = _scenario(sign)
    ctrl = Controller(sc.system, sc.grid, TUNED_GAINS, check_residuals=False)
    d = ctrl.diagnostics
    assert d.eq_w.holds and d.omega_c == DEFAULT_OMEGA_C
    Ah0 = float(design_matrices(sc.system, TUNED_GAINS).Ahat0[0, 0])
    C0 = float(sc.system.C0[0, 0])
    om = np.concatenate([[0.0], np.geomspace(1e-4, 1e6, 200001)])
    s = 1j * om
    lhs = np.abs(
        1.0 - DEFAULT_OMEGA_C**2 / (s**2 + 2 * d.zeta * DEFAULT_OMEGA_C * s + DEFAULT_OMEGA_C**2)
    )
    sigma = np.abs(C0 / (s - Ah0))  # largest singular value of C0 (jw - Ahat0)^-1, n = 1
    rhs = 1.0 / (d.M_max * sigma)
    margin = float(np.min(rhs / np.maximum(lhs, 1e-300)))
    print(
        f"\n{sign}: M_max = {d.M_max:.6f} 1/s, omega_c = {d.omega_c} rad/s, eq:w margin "
        f"{margin:.4f} (module: {d.eq_w.margin:.4f}), paper eq:omrgac omega_c = "
        f"{d.omega_c_paper:.4f} rad/s"
    )
    assert margin > 1.0
    assert margin == pytest.approx(d.eq_w.margin, rel=2e-2)
    # the paper's cut-off formula eq:omrgac, 2 M_max + Ahat0, is not a valid frequency here
    assert d.omega_c_paper == pytest.approx(paper_omega_c(d.M_max, Ah0))
    assert d.omega_c_paper < 0.0 and not d.eq_w_paper.holds


def test_eq_w_fails_when_gain_exceeds_margin() -> None:
    """A case where the small-gain bound is violated: eq:w must fail for a slow filter."""
    chk = check_eq_w(M_max=50.0, Ahat0=-1.66, C0=2.0, omega_c=1.0, zeta=1.0)
    assert not chk.holds and chk.margin < 1.0
    # and is restored by a fast enough filter
    assert check_eq_w(M_max=50.0, Ahat0=-1.66, C0=2.0, omega_c=2000.0, zeta=1.0).holds


def test_scalar_reduction_W0_plus() -> None:
    """W0^+(s) C0 (sI - Ahat0)^-1 = 1/B0 for n = 1, with W0 = C0 (sI - Ahat0)^-1 B0."""
    sc = _scenario()
    m = design_matrices(sc.system, TUNED_GAINS)
    A, B, C = m.Ahat0, sc.system.B0, sc.system.C0
    for w in np.geomspace(1e-3, 1e4, 50):
        res = np.linalg.inv(1j * w * np.eye(1) - A)
        W0 = C @ res @ B
        W0p = W0.conj().T @ np.linalg.inv(W0 @ W0.conj().T)  # Moore-Penrose right inverse
        val = (W0p @ C @ res)[0, 0]
        assert val == pytest.approx(1.0 / B[0, 0], rel=1e-12)


def test_discrete_filter_matches_continuous_step_response() -> None:
    """The ZOH realisation reproduces 1 - (1 + wc t) e^{-wc t} (zeta = 1) at the nodes."""
    sc = _scenario()
    wc = 12.0
    ctrl = Controller(
        sc.system, sc.grid, TUNED_GAINS, filter=LowPassSpec(omega_c=wc), check_residuals=False
    )
    x = np.zeros(2)
    dt = sc.grid.dt
    for k in range(1, 200):
        x = ctrl._Ad @ x + ctrl._Bd * 1.0
        t = k * dt
        assert x[0] == pytest.approx(1.0 - (1.0 + wc * t) * math.exp(-wc * t), abs=1e-12)
    assert omega_response(np.array([0.0]), wc, 1.0)[0] == 1.0


def test_M_max_converged() -> None:
    """M_max under frequency-grid refinement/extension and spatial refinement."""
    sc = _scenario()
    gains = Gains.scalar(0.05, 0.1, 8.57e5, -20.0)
    vals = []
    for n in (200, 400, 800):
        kern = solve_controller_kernels(sc.system, gains, n)
        tc = target_coefficients(sc.system, gains, kern)
        r = compute_M_max(sc.system, tc, periods=20, points_per_period=200)
        vals.append(r.M_max)
        assert r.coarse == pytest.approx(r.M_max, rel=1e-6)
        assert r.short == pytest.approx(r.M_max, rel=1e-6)
        assert r.asymptote < r.M_max
    finer = compute_M_max(sc.system, tc, periods=80, points_per_period=800).M_max
    print(f"\nM_max (N = 200, 400, 800): {vals}; finer/longer frequency grid: {finer}")
    assert finer == pytest.approx(vals[-1], rel=1e-6)
    assert abs(vals[2] - vals[1]) < 0.3 * abs(vals[1] - vals[0]) + 1e-12
    assert abs(vals[2] - vals[1]) / vals[2] < 1e-4


def test_G_at_zero_matches_static_gain() -> None:
    """G(0) from the integral formula vs the static gain of the target system computed
    from its steady state: alpha = e^{-c1 x/q1} a0, beta = q e^{-c2 (1-x)/q2} alpha(1),
    Y = -B1 alpha(1)/Ahat1 and h(0) alpha(0) = xi."""
    sc = _scenario()
    s = sc.system
    kern = solve_controller_kernels(s, TUNED_GAINS, 400)
    tc = target_coefficients(s, TUNED_GAINS, kern)
    x = kern.x
    h0 = 1.0 - s.p * s.q * math.exp(-(s.c1 / s.q1 + s.c2 / s.q2))
    a0 = 1.0 / h0  # xi = 1
    al = a0 * np.exp(-s.c1 * x / s.q1)
    be = s.q * al[-1] * np.exp(-s.c2 * (1.0 - x) / s.q2)
    Y = -float(s.B1[0, 0]) * al[-1] / tc.Ahat1
    g0 = (
        tc.kz / float(s.C0[0, 0])  # xi^ = C0 Z^ = 1
        + tc.M_Y * Y
        + np.trapezoid(tc.M_alpha * al, x)
        + np.trapezoid(tc.M_beta * be, x)
        + tc.N1 * al[-1]
        + tc.N2 * be[0]
    )
    G0 = transfer_G(s, tc, np.array([0.0]))[0]
    assert abs(G0.imag) < 1e-14
    assert G0.real == pytest.approx(g0, rel=1e-10)


def test_filter_argument_validation() -> None:
    sc = _scenario()
    with pytest.raises(ControllerError, match="zeta"):
        LowPassSpec(zeta=0.0)
    with pytest.raises(ControllerError, match="omega_c"):
        LowPassSpec(omega_c=-1.0)
    with pytest.raises(ControllerError, match="filter"):
        Controller(sc.system, sc.grid, TUNED_GAINS, filter="butter", check_residuals=False)
    with pytest.raises(ControllerError, match="saturation"):
        Controller(sc.system, sc.grid, TUNED_GAINS, saturation=-1.0, check_residuals=False)


def test_cached_M_max_is_the_sweep_of_each_design() -> None:
    """Controllers for different gains, signs and grids each carry the M_max of their own
    target coefficients (the cache is keyed by everything the sweep reads)."""
    for sign, gains, dt in (
        ("paper", TUNED_GAINS, 0.01),
        ("paper", Gains.scalar(0.05, 0.1, 8.57e5, -20.0), 0.01),
        ("passive", TUNED_GAINS, 0.01),
        ("paper", TUNED_GAINS, 0.005),
    ):
        sc = replace(_scenario(sign, dt), gains=gains)
        for _ in range(2):  # the second build is served from the cache
            ctl = Controller(sc.system, sc.grid, gains)
            fresh = compute_M_max(sc.system, target_coefficients(sc.system, gains, ctl.kernels))
            assert ctl.diagnostics.M_max == fresh.M_max
