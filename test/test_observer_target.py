"""Observer error -> target system (eq:trans2a-eq:trans2b, eq:trans3 -> eq:targ31-eq:targ36).

The transformations are applied to the error of the delayed (tau = 0) observer, whose
error system is the paper's with tau = 0 (see docs/observer.md); the predicted error is
M^{n_delay} times it. Also: the literal observer's explicit discretisation is unstable.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dcv_control.core.config import default_params_path, load_scenario
from dcv_control.core.discretisation import SandwichState
from dcv_control.core.observer import Observer, literal_sensor_end_map
from dcv_plant_sim.core.plant import Plant


def coarse_scenario(N: int, nd: int):  # type: ignore[no-untyped-def]
    base = load_scenario(default_params_path())
    T = base.constants.travel_time
    dt = T / N
    return dataclasses.replace(base, sim=dataclasses.replace(base.sim, dt=dt), tau=nd * dt)


def invert_volterra(zt: np.ndarray, phi: np.ndarray, h: float) -> np.ndarray:
    """alpha from z~ = alpha - int_x^1 phi(x,y) alpha(y) dy (trapezoid, backward)."""
    N = zt.size - 1
    a = np.empty(N + 1)
    a[N] = zt[N]
    for i in range(N - 1, -1, -1):
        row = phi[i, i:]
        acc = 0.5 * row[-1] * a[N] + float(np.dot(row[1:-1], a[i + 1 : N]))
        a[i] = (zt[i] + h * acc) / (1.0 - 0.5 * h * row[0])
    return a


def trap(f: np.ndarray, h: float) -> float:
    return h * (float(np.sum(f)) - 0.5 * float(f[0] + f[-1]))


def smooth_initial_estimate(plant: Plant, sysm) -> SandwichState:  # type: ignore[no-untyped-def]
    """Plant initial state minus a smooth error that satisfies the error system's boundary
    conditions: wtilde(1) = 0 (what h4 enforces), ztilde(0) = p wtilde(0) + C0 Xtilde."""
    tr = plant.sandwich_state()
    x = np.linspace(0.0, 1.0, tr.z.size)
    wt = 0.3 * np.cos(0.5 * np.pi * x)
    Xt = 0.2
    zt0 = sysm.p * wt[0] + float(sysm.C0[0, 0]) * Xt
    zt = zt0 + 0.5 * x**2
    return SandwichState(X=tr.X - Xt, Y=tr.Y - 0.4, z=tr.z - zt, w=tr.w - wt)


def target_residuals(N: int, nd: int, t_end: float, smooth: bool) -> dict[str, float]:
    sc = coarse_scenario(N, nd)
    sysm, grid = sc.system, sc.grid
    assert grid.N == N and grid.n_delay == nd
    plant = Plant(sc, disturbance_enabled=False)
    init = smooth_initial_estimate(plant, sysm) if smooth else None
    obs = Observer(sysm, grid, sc.gains, initial=init)
    ker = obs.kernels
    h = 1.0 / N
    dt = grid.dt
    dm = obs.design
    Abar0, Abar1 = float(dm.Abar0[0, 0]), float(dm.Abar1[0, 0])
    q1, c1 = sysm.q1, sysm.c1
    C0, B1 = float(sysm.C0[0, 0]), float(sysm.B1[0, 0])
    K1 = ker.K1[:, 0]
    hist = []
    rec = []
    n_steps = round(t_end / dt)
    for _k in range(n_steps + 1):
        hist.append(plant.sandwich_state())
        obs.update(plant.measurement())
        d = obs.delayed_estimate
        if d.j >= 0:
            tr = hist[d.j]
            st = d.state
            zt, wt = tr.z - st.z, tr.w - st.w
            alpha = invert_volterra(zt, ker.phi, h)
            beta = wt + np.array(
                [trap(ker.psi[i, i:] * alpha[i:], h) if i < N else 0.0 for i in range(N + 1)]
            )
            Xt, Yt = tr.X - st.X, tr.Y - st.Y
            Z = Xt - trap(K1 * alpha, h)
            rec.append(
                (
                    d.j * dt,
                    Z,
                    alpha,
                    beta,
                    Yt,
                    d.epsilon - zt[N],
                    wt[N],
                    d.y_tilde - float(sysm.C1[0, 0]) * Yt,
                )
            )
        obs.advance(0.0)
        plant.step(0.0)
    t0 = 1.0 / sysm.q2  # delayed observer: tau = 0 in its own time
    # after 2 t0 the jumps of the incompatible initial data have left the domain
    idx = [i for i, r in enumerate(rec) if r[0] >= 2.0 * t0 + 0.1]
    res = {
        "Z": 0.0,
        "alpha0": 0.0,
        "alpha_pde": 0.0,
        "Y": 0.0,
        "beta": 0.0,
        "eps": 0.0,
        "w1": 0.0,
        "ytil": 0.0,
        "paper_h1_sign": 0.0,
    }
    for i in idx[1:-1]:
        _tm, Z, al, be, Yt = rec[i][:5]
        Zp, Zm = rec[i + 1][1], rec[i - 1][1]
        scale_Z = abs(Abar0 * Z)
        res["Z"] = max(res["Z"], abs((Zp - Zm) / (2 * dt) - Abar0 * Z) / scale_Z)
        # flipping h1 (the paper's eq:Tran1 sign) would leave 2 q1 K1(1) alpha(1) in eq:targ31
        res["paper_h1_sign"] = max(res["paper_h1_sign"], abs(2 * q1 * K1[-1] * al[-1]) / scale_Z)
        amax = float(np.max(np.abs(al)))
        res["alpha0"] = max(res["alpha0"], abs(al[0] - C0 * Z) / amax)
        nxt = rec[i + 1][2]
        # characteristic form of eq:targ33 over one step: alpha_{i+1}^{j+1} = e^{-c1 dt} alpha_i^j
        res["alpha_pde"] = max(
            res["alpha_pde"], float(np.max(np.abs(nxt[1:] - math.exp(-c1 * dt) * al[:-1]))) / amax
        )
        Yp, Ym = rec[i + 1][4], rec[i - 1][4]
        res["Y"] = max(
            res["Y"],
            abs((Yp - Ym) / (2 * dt) - Abar1 * Yt - B1 * al[-1])
            / (abs(Abar1 * Yt) + abs(B1 * al[-1])),
        )
        res["beta"] = max(res["beta"], float(np.max(np.abs(be))) / amax)
    for i in range(len(rec)):
        res["eps"] = max(res["eps"], abs(rec[i][5]))
        res["ytil"] = max(res["ytil"], abs(rec[i][7]))
        if i > 0:
            res["w1"] = max(res["w1"], abs(rec[i][6]))
    return res


@pytest.fixture(scope="module")
def residuals() -> dict[int, dict[str, float]]:
    return {N: target_residuals(N, nd, 9.0, smooth=True) for N, nd in ((64, 3), (128, 6))}


def test_target_system_residuals(residuals: dict[int, dict[str, float]]) -> None:
    for N, r in residuals.items():
        print("smooth initial error", N, {k: f"{v:.2e}" for k, v in r.items()})
    r = residuals[128]
    # exact by construction of the implicit innovation solve (rounding only)
    assert r["eps"] < 1e-10 and r["ytil"] < 1e-10 and r["w1"] < 1e-10
    # discretisation-level residuals (relative): O(h^2) of the characteristic scheme
    for name in ("Z", "alpha0", "alpha_pde", "Y", "beta"):
        assert r[name] < 2e-4, f"{name}: relative residual {r[name]:.3e}"
    # the paper's sign of h1 would not give the target system
    assert r["paper_h1_sign"] > 0.05


def test_target_system_from_zero_estimate() -> None:
    """Observer started at zero: the initial error is discontinuous (wtilde(1, 0) != 0 and
    the corner data are incompatible); the trapezoid rule integrates the in-domain coupling
    across the crossing jumps once, so the residuals are O(h) but still small."""
    r = target_residuals(128, 6, 9.0, smooth=False)
    print("zero initial estimate 128", {k: f"{v:.2e}" for k, v in r.items()})
    assert r["eps"] < 1e-10 and r["w1"] < 1e-10
    for name in ("Z", "alpha0", "alpha_pde", "Y", "beta"):
        assert r[name] < 2e-2, f"{name}: relative residual {r[name]:.3e}"


def test_target_residuals_shrink_with_grid(residuals: dict[int, dict[str, float]]) -> None:
    for name in ("Z", "Y", "beta", "alpha0"):
        o = math.log2(residuals[64][name] / residuals[128][name])
        print(name, f"order {o:.2f}")
        assert o > 1.5, f"{name} residual does not decrease at second order (order {o:.2f})"


def test_literal_observer_is_not_a_stable_causal_scheme() -> None:
    sc = load_scenario(default_params_path())
    M = literal_sensor_end_map(sc.system, sc.grid, sc.gains)
    ev = np.linalg.eigvals(M)
    rho = float(np.max(np.abs(ev)))
    # isolated sensor-end pair: lambda^2 - (1 - dt A1) lambda + 1 = 0 -> |lambda| = 1
    a1 = float(sc.system.A1[0, 0])
    pair = np.roots([1.0, -(1.0 - sc.grid.dt * a1), 1.0])
    print(
        f"literal map: spectral radius {rho:.6f}; sensor-end pair |lambda| = {np.abs(pair)}, "
        f"arg = {np.angle(pair)}"
    )
    assert np.allclose(np.abs(pair), 1.0, atol=1e-12)
    assert rho > 1.0 + 1e-3
    x = np.zeros(M.shape[0])
    x[0] = 1.0
    x[1:-1] = float(sc.system.C1[0, 0]) * np.exp(
        -sc.grid.tau * a1 * np.linspace(0, 1, sc.grid.n_delay + 1)
    )
    x[-1] = x[-2]
    norms = []
    for _ in range(2000):
        x = M @ x
        norms.append(float(np.max(np.abs(x))))
    print(f"literal error after 2000 steps: {norms[-1]:.3e}")
    assert norms[-1] > 1e3 * norms[0]
