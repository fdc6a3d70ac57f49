"""The transformed signals satisfy the target system eq:ta1-eq:targ8a along a trajectory.

Closed loop with full-state feedback (observer errors h_i = 0), plant from
dcv_plant_sim on coarse characteristic grids. At every step the plant state is mapped
through eq:contran1a-eq:contran1b and eq:contran2, and each target equation is checked
with a discretisation that is independent of the controller's (exact characteristic
shift for alpha, beta; trapezoid in time for the ODEs).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dcv_control.core.config import load_scenario
from dcv_control.core.controller import (
    Controller,
    first_transformation,
    precompose,
    target_coefficients,
)
from dcv_control.core.controller_kernels import _solve_volterra, _trap_weights
from dcv_control.core.model import Gains
from dcv_plant_sim.core.plant import Plant

GAINS = Gains.scalar(0.05, 0.1, 8.57e5, -20.0)


def _printed_sign_kernels(kern, system):  # type: ignore[no-untyped-def]
    """Kbar1..Kbar6 with the signs as printed in eq:barK2 (-p J2 + J3) and K4 (-E0 K2)."""
    N = kern.N
    h = 1.0 / N
    p, E0 = system.p, float(system.E0[0, 0])
    F = np.zeros((N + 1, 2, 2))
    F[:, 0, 0] = p * kern.K2[0] - kern.K3[0]
    F[:, 0, 1] = -p * kern.J2[0] + kern.J3[0]
    F[:, 1, 0] = -E0 * kern.K2[0]
    F[:, 1, 1] = E0 * kern.J2[0]
    V = _solve_volterra(F, (kern.K3, kern.J3, kern.K2, kern.J2), h)
    wq = _trap_weights(N + 1, h)
    kb1, kb2, kb4, kb5 = V[:, 0, 0], V[:, 0, 1], V[:, 1, 0], V[:, 1, 1]
    kb3 = p * kern.lam[0] - kern.gamma[0] + wq @ (kb1 * kern.gamma + kb2 * kern.lam)
    kb6 = E0 * kern.lam[0] + wq @ (kb4 * kern.gamma + kb5 * kern.lam)
    return replace(
        kern, Kbar1=kb1, Kbar2=kb2, Kbar4=kb4, Kbar5=kb5, Kbar3=float(kb3), Kbar6=float(kb6)
    )


def _target_residuals(dt_nominal: float, sign: str, steps: int) -> dict[str, float]:
    base = load_scenario(validate=False)
    sc = replace(base, payload_sign=sign, sim=replace(base.sim, dt=dt_nominal), gains=GAINS)
    system, grid = sc.system, sc.grid
    ctrl = Controller(system, grid, GAINS, check_residuals=False)
    kern = ctrl.kernels
    tc = ctrl.target
    Zp, gp, _, _ = precompose(
        system,
        _printed_sign_kernels(kern, system),
        target_coefficients(system, GAINS, _printed_sign_kernels(kern, system)),
    )
    plant = Plant(sc, disturbance_enabled=False)
    p, q, c1, c2 = system.p, system.q, system.c1, system.c2
    C0, B0, B1 = float(system.C0[0, 0]), float(system.B0[0, 0]), float(system.B1[0, 0])
    F0 = float(GAINS.F0[0, 0])
    dt = grid.dt
    rec = []
    U = 0.0
    for _k in range(steps + 1):
        z, w, X, Y = plant.z.copy(), plant.w.copy(), plant.X, plant.Y
        alpha, beta = first_transformation(kern, z, w, Y)
        Z, g = ctrl.transformed(plant)
        Zpr, gpr = Zp(X, z, w, Y), gp(X, z, w, Y)
        U = ctrl.force(plant)
        rec.append((alpha, beta, Y, Z, g, U, Zpr, gpr))
        plant.step(U)
    res = {k: 0.0 for k in ("bc0", "bc1", "alpha", "beta", "Y", "Z", "bc0_printed", "Z_printed")}
    sc_ = {k: 0.0 for k in res}
    for k in range(steps):
        a0, b0, Y0, Z0, g0, U0, Zp0, gp0 = rec[k]
        a1, b1, Y1, Z1, g1, _, Zp1, gp1 = rec[k + 1]
        res["bc0"] = max(res["bc0"], abs(a0[0] - p * b0[0] - C0 * Z0))
        sc_["bc0"] = max(sc_["bc0"], abs(a0[0]), abs(C0 * Z0))
        res["bc0_printed"] = max(res["bc0_printed"], abs(a0[0] - p * b0[0] - C0 * Zp0))
        sc_["bc0_printed"] = sc_["bc0"]
        res["bc1"] = max(res["bc1"], abs(b0[-1] - q * a0[-1]))
        sc_["bc1"] = max(sc_["bc1"], abs(b0[-1]))
        # exact characteristic shift of alpha_t = -q1 alpha_x - c1 alpha (q1 dt = dx)
        res["alpha"] = max(
            res["alpha"], float(np.max(np.abs(a1[1:] - math.exp(-c1 * dt) * a0[:-1])))
        )
        sc_["alpha"] = max(sc_["alpha"], float(np.max(np.abs(a0))))
        res["beta"] = max(res["beta"], float(np.max(np.abs(b1[:-1] - math.exp(-c2 * dt) * b0[1:]))))
        sc_["beta"] = max(sc_["beta"], float(np.max(np.abs(b0))))
        fy0 = tc.Ahat1 * Y0 + B1 * a0[-1]
        fy1 = tc.Ahat1 * Y1 + B1 * a1[-1]
        res["Y"] = max(res["Y"], abs(Y1 - Y0 - 0.5 * dt * (fy0 + fy1)))
        sc_["Y"] = max(sc_["Y"], dt * abs(tc.Ahat1 * Y0), dt * abs(B1 * a0[-1]))
        # dZ/dt = Ahat0 Z + g + B0 (U + F0 Z), U held over the step
        fz0 = tc.Ahat0 * Z0 + g0 + B0 * (U0 + F0 * Z0)
        fz1 = tc.Ahat0 * Z1 + g1 + B0 * (U0 + F0 * Z1)
        res["Z"] = max(res["Z"], abs(Z1 - Z0 - 0.5 * dt * (fz0 + fz1)))
        sc_["Z"] = max(sc_["Z"], dt * abs(tc.Ahat0 * Z0), dt * abs(g0), dt * abs(B0 * U0))
        fp0 = tc.Ahat0 * Zp0 + gp0 + B0 * (U0 + F0 * Zp0)
        fp1 = tc.Ahat0 * Zp1 + gp1 + B0 * (U0 + F0 * Zp1)
        res["Z_printed"] = max(res["Z_printed"], abs(Zp1 - Zp0 - 0.5 * dt * (fp0 + fp1)))
        sc_["Z_printed"] = sc_["Z"]
    return {k: res[k] / sc_[k] for k in res}


@pytest.mark.parametrize("sign", ["paper", "passive"])
def test_target_system_residuals(sign: str) -> None:
    """Relative residual of every target equation, bounded and shrinking under refinement."""
    coarse = _target_residuals(0.01, sign, steps=300)  # N = 203, 3 s
    fine = _target_residuals(0.005, sign, steps=600)  # N = 406, same 3 s
    print(sign, "coarse", {k: f"{v:.2e}" for k, v in coarse.items()})
    print(sign, "fine  ", {k: f"{v:.2e}" for k, v in fine.items()})
    assert coarse["bc1"] < 1e-12 and fine["bc1"] < 1e-12
    for name in ("bc0", "alpha", "beta", "Y", "Z"):
        assert fine[name] < 2e-3, (name, fine[name])
    for name in ("bc0", "alpha", "beta"):
        assert math.log2(coarse[name] / fine[name]) > 1.5, name
    # the printed signs of eq:barK2 / eq:barK4 break the boundary condition and the Z ODE
    assert fine["bc0_printed"] > 1e3 * fine["bc0"]
    assert fine["Z_printed"] > 10 * fine["Z"]
