"""The target system of the general law along closed-loop trajectories (n = 2, m = 3).

Full-state feedback on a random system (the h_i terms vanish): Z^, g from the precomposed
functionals and (alpha, beta) from the first transformation must satisfy, up to the
discretisation's O(h^2),

    dZ^/dt = Ahat0 Z^ + g + B0 (U + F0 Z^)          (eq:ta1 with Ubar = U + F0 Z^)
    alpha(0) = p beta(0) + C0 Z^,   beta(1) = q alpha(1)
    dY/dt = Ahat1 Y + B1 alpha(1)
    alpha_t + q1 alpha_x + c1 alpha = 0   (along the characteristics: a shift per step)

which tests the vector target coefficients (kz, M_alpha, M_beta, M_Y, N1, N2) and the
precomposition independently of the scalar code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dcv_control.core.general.controller import (
    VectorController,
    VectorEstimate,
    first_transformation_vector,
)
from dcv_control.core.general.draw import draw_system
from dcv_control.core.general.plant import VectorPlant
from dcv_control.core.grid import CharacteristicGrid


def _residuals(N: int) -> dict[str, float]:
    d = draw_system(seed=203, n=2, m=3)
    s = d.system
    grid = CharacteristicGrid(N=N, dt=1.0 / N, dx=1.0 / N, n_delay=0, tau=0.0, tau_requested=0.0)
    vc = VectorController(s, grid, d.gains, omega_c=5.0)
    x = np.linspace(0.0, 1.0, N + 1)
    # smooth, compatible initial data: z(0) = p w(0) + C0 X, w(1) = q z(1) + C1 Y
    X0, Y0 = np.array([0.4, -0.3]), np.array([0.2, 0.1, -0.2])
    w = 0.5 * np.cos(np.pi * x)
    z0 = s.p * w[0] + float(s.C0[0] @ X0)
    z = z0 + (0.3 - z0) * x**2
    w = w + x**2 * (s.q * z[-1] + float(s.C1[0] @ Y0) - w[-1])
    plant = VectorPlant(s, N, VectorEstimate(X=X0, Y=Y0, z=z, w=w))
    dt = plant.dt
    rec: list[tuple[np.ndarray, ...]] = []
    forces = []
    t_check = (3 * N, 3 * N + 1, 3 * N + 2)  # after one round trip and a half
    for k in range(t_check[-1] + 1):
        st = plant.state
        U = vc.force(st)
        forces.append(U)
        if k in t_check:
            alpha, beta = first_transformation_vector(vc.kernels, st.z, st.w, st.Y)
            rec.append((vc.last_Z.copy(), vc.last_g.copy(), st.Y.copy(), alpha, beta))
        plant.step(U)
    (Zm, _, Ym, _, _), (Z, g, Y, a, b), (Zp, _, Yp, ap, _) = rec
    tc = vc.target
    F0 = np.asarray(d.gains.F0).reshape(-1)
    U_mid = 0.5 * (forces[t_check[0]] + forces[t_check[1]])  # U held over the two steps
    dZ = (Zp - Zm) / (2 * dt)
    rhs_Z = tc.Ahat0 @ Z + g + s.B0[:, 0] * (U_mid + float(F0 @ Z))
    dY = (Yp - Ym) / (2 * dt)
    rhs_Y = tc.Ahat1 @ Y + s.B1[:, 0] * a[-1]
    # alpha_t + q1 alpha_x = -c1 alpha along the characteristic (x_j-1, t_k) -> (x_j, t_k+1),
    # q1 dt = 1/N: a shift and a decay (kinks of incompatible data travel along it too)
    transport = ap[1:] - math.exp(-s.c1 * dt) * a[:-1]

    def rel(res: np.ndarray, *terms: np.ndarray) -> float:
        return float(np.max(np.abs(res)) / max(float(np.max(np.abs(t))) for t in terms))

    return {
        "Z_ode": rel(dZ - rhs_Z, dZ, tc.Ahat0 @ Z, g),
        "alpha0": rel(np.array([a[0] - s.p * b[0] - float(s.C0[0] @ Z)]), a[:1], s.C0[0] @ Z),
        "beta1": rel(np.array([b[-1] - s.q * a[-1]]), b[-1:], a[-1:]),
        "Y_ode": rel(dY - rhs_Y, dY, tc.Ahat1 @ Y),
        "alpha_pde": rel(transport, a),
    }


def test_target_system_holds_to_second_order() -> None:
    coarse, fine = _residuals(128), _residuals(256)
    for key in coarse:
        assert fine[key] <= 1e-4, (key, coarse, fine)
        if coarse[key] > 1e-10:  # not at rounding level: the residual must fall like h^2
            assert math.log2(coarse[key] / fine[key]) >= 1.7, (key, coarse, fine)


def test_a_wrong_coefficient_is_caught() -> None:
    """The check can fail: doubling N2 breaks the Z ODE residual by orders of magnitude (N1
    vanishes to rounding for this system, 7e-16)."""
    good = _residuals(128)["Z_ode"]
    original = VectorController.__init__

    def broken(self: VectorController, *args: object, **kwargs: object) -> None:
        original(self, *args, **kwargs)  # type: ignore[arg-type]
        from dataclasses import replace

        from dcv_control.core.general.controller import precompose_vector

        self.target = replace(self.target, N2=2.0 * self.target.N2)
        self.functionals = precompose_vector(self.system, self.kernels, self.target)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(VectorController, "__init__", broken)
        bad = _residuals(128)["Z_ode"]
    assert bad > 100.0 * good, (good, bad)
