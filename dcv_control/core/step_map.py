"""The package's characteristic step as a matrix: the linear map of one grid step.

Used by the designs that need the discrete plant itself (the positioning law's LQR, the
control-period modes of :mod:`dcv_control.core.period_modes`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dcv_control.core.estimate import FloatArray
from dcv_control.core.grid import characteristic_grid
from dcv_control.core.model import SandwichedSystem

if TYPE_CHECKING:
    from dcv_control.core.step_coefficients import StepCoefficients

__all__ = ["coarse_coefficients", "one_step_map"]


def one_step_map(system: SandwichedSystem, n_cells: int) -> tuple[FloatArray, FloatArray, float]:
    """The package's step on a coarse grid as a matrix, augmented with b_L.

    Parameters
    ----------
    system : sandwiched-system coefficients (n = m = 1, q1 = q2).
    n_cells : cells n of the coarse characteristic grid (dt_d = (1/q1) / n).

    Returns
    -------
    A : (2n + 5, 2n + 5) map of x = [X, Y, z_0..z_n, w_0..w_n, b_L].
    B : (2n + 5,) response to a unit force (1 N) held over the step.
    dt : the coarse step dt_d (s).
    """
    from dcv_control.core.discretisation import SandwichState, sandwich_step_into

    co, dt = coarse_coefficients(system, n_cells)
    n1 = n_cells + 1
    n = 2 * n1 + 2
    A = np.zeros((n + 1, n + 1))
    B = np.zeros(n + 1)
    zo, wo = np.empty(n1), np.empty(n1)

    def step(v: FloatArray, U: float) -> FloatArray:
        st = SandwichState(X=float(v[0]), Y=float(v[1]), z=v[2 : 2 + n1].copy(), w=v[2 + n1 :])
        X, Y = sandwich_step_into(st, U, co, zo, wo)
        return np.concatenate([[X, Y], zo, wo])

    e = np.zeros(n)
    for i in range(n):
        e[:] = 0.0
        e[i] = 1.0
        A[:n, i] = step(e, 0.0)
    B[:n] = step(np.zeros(n), 1.0)
    A[n, :] = 0.5 * dt * A[1, :]
    A[n, 1] += 0.5 * dt
    A[n, n] = 1.0
    B[n] = 0.5 * dt * B[1]
    return A, B, dt


def coarse_coefficients(system: SandwichedSystem, n_cells: int) -> tuple[StepCoefficients, float]:
    """The step's coefficients on the coarse grid of ``n_cells`` cells and its step dt_d (s),
    dt_d = (1 / q1) / n_cells, no delay."""
    from dcv_control.core.discretisation import StepCoefficients

    travel = 1.0 / system.q1
    grid = characteristic_grid(travel, travel / n_cells, 0.0)
    return StepCoefficients.from_system(system, grid), float(grid.dt)
