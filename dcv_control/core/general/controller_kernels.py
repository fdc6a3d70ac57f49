"""Controller kernels of a general system: gamma, lambda (1, m) rows, Kbar4, Kbar5 (n,) columns.

The kernel equations ``eq:Kerc1``-``eq:Kerc2a`` (as re-derived in
:mod:`dcv_control.core.controller_kernels`) keep K3, J3, K2, J2 scalar fields on the
triangle D = {0 <= x <= y <= 1} for any n, m: the PDE pair is scalar. What becomes a vector
is the ODE boundary data::

    q1 K3(x,1) = q2 q J3(x,1) + gamma(x) B1                 gamma(x) in R^{1 x m}
    -q1 gamma' - gamma (A1 + c1 I) - q2 J3(x,1) C1 = 0,     gamma(1) = -F1
    q2 q J2(x,1) = q1 K2(x,1) - lambda(x) B1                lambda(x) in R^{1 x m}
    q2 lambda' - lambda (A1 + c2 I) - q2 J2(x,1) C1 = 0,    lambda(1) = q gamma(1) + C1

a matrix-valued linear ODE in x (the row vector is multiplied by (A1 + c I) from the
right) coupled to the scalar characteristics at y = 1 through the scalars gamma B1,
lambda B1 and driven by the scalar traces J3(x,1), J2(x,1). The boundary kernels::

    Kbar1, Kbar2 (scalar fields), Kbar4(y) = E0 K2(0,y) + ..., Kbar5(y) = E0 J2(0,y) + ...
    Kbar3 = p lambda(0) - gamma(0) + int [Kbar1 gamma + Kbar2 lambda]          (1, m)
    Kbar6 = E0 lambda(0) + int [Kbar4 gamma + Kbar5 lambda]                    (n, m)

Numerics: the same characteristic scheme as the scalar solver (q1 = q2 = Q, the grid
diagonals, trapezoid rule, second order); the rows of the triangle come from the scalar
solver's row step and only the node (i, 1) changes: its unknowns are (K3, J3, gamma) and
(J2, K2, lambda), a (2 + m) linear solve. The Volterra equations are the scalar solver's
with n + 1 right-hand sides (one row of Kbar1, Kbar2 and one of Kbar4, Kbar5 per
component of E0). For n = m = 1 every number equals the scalar solver's.

Nothing here imports ROS.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from dcv_control.core.controller_kernels import (
    MAX_CELLS,
    MIN_CELLS,
    SPEED_RELATIVE_TOLERANCE,
    _row_step,
    _solve_volterra,
    _trap_weights,
)
from dcv_control.core.general.system import FloatArray, GeneralSystem
from dcv_control.core.model import Gains, KernelError

__all__ = [
    "VOLTERRA_SAMPLES",
    "VectorControllerKernels",
    "check_kernel_arguments",
    "solve_vector_controller_kernels",
    "vector_kernel_residuals",
]


#: Nodes at which the residual check evaluates the Volterra equations.
VOLTERRA_SAMPLES = 129


@dataclass(frozen=True, eq=False)
class VectorControllerKernels:
    """Node values of the controller kernels of a general system on x_i = i / N.

    Attributes
    ----------
    system : the system; F1 : (m,) the gain row F1.
    x : (N+1,) nodes.
    K3, J3, K2, J2 : (N+1, N+1) fields, entry [i, j] = kernel(x_i, y_j) for j >= i (0 below).
    gamma, lam : (N+1, m) rows gamma(x_i), lambda(x_i).
    Kbar1, Kbar2 : (N+1,) scalar boundary kernels.
    Kbar4, Kbar5 : (N+1, n) vector boundary kernels (row i is Kbar(x_i) as a flat n-vector).
    Kbar3 : (m,) the row Kbar3; Kbar6 : (n, m).
    solve_time : wall time of the solve (s).
    """

    system: GeneralSystem
    F1: FloatArray
    x: FloatArray
    K3: FloatArray
    J3: FloatArray
    K2: FloatArray
    J2: FloatArray
    gamma: FloatArray
    lam: FloatArray
    Kbar1: FloatArray
    Kbar2: FloatArray
    Kbar4: FloatArray
    Kbar5: FloatArray
    Kbar3: FloatArray
    Kbar6: FloatArray
    solve_time: float

    @property
    def N(self) -> int:
        """Number of cells."""
        return int(self.x.size - 1)


def check_kernel_arguments(system: GeneralSystem, gains: Gains, N: int) -> FloatArray:
    """Validate what the characteristic solver needs; return F1 as an (m,) array.

    Raises
    ------
    KernelError
        If q1 != q2 (relative ``SPEED_RELATIVE_TOLERANCE``), q = 0, N is outside
        [``MIN_CELLS``, ``MAX_CELLS``] or F1 does not have shape (1, m) or is not finite.
    """
    if abs(system.q1 - system.q2) > SPEED_RELATIVE_TOLERANCE * system.q1:
        raise KernelError(
            f"system.q1 = {system.q1!r} must equal system.q2 = {system.q2!r} (relative "
            f"tolerance {SPEED_RELATIVE_TOLERANCE:g}): the characteristic solver runs on the "
            "grid diagonals"
        )
    if system.q == 0.0:
        raise KernelError("system.q = 0 is not allowed (eq:Kerc2 divides by q)")
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)):
        raise KernelError(f"N = {N!r} must be an integer number of cells")
    if not MIN_CELLS <= int(N) <= MAX_CELLS:
        raise KernelError(f"N = {N} must lie in [{MIN_CELLS}, {MAX_CELLS}]")
    f1 = np.array(gains.F1, dtype=np.float64, ndmin=2)
    if f1.shape != (1, system.m) or not np.all(np.isfinite(f1)):
        raise KernelError(
            f"gains.F1 has shape {f1.shape} (values {f1.tolist()}), expected a finite "
            f"(1, m) = (1, {system.m}) row"
        )
    return np.asarray(f1[0], dtype=np.float64)


@dataclass(frozen=True)
class _Triple:
    """One kernel triple (P, R, g) with g a row in R^m (scalar solver's names)::

    Q (P_x + P_y) = a R,  Q (-R_x + R_y) = b R + d P,  R(x,x) = r0,
    P(x,1) = e R(x,1) + f . g(x),  g' = g K + nu_r R(x,1) + nu_p P(x,1),  g(1) = g1.
    """

    a: float
    b: float
    d: float
    r0: float
    e: float
    f: FloatArray
    K: FloatArray
    nu_r: FloatArray
    nu_p: FloatArray
    g1: FloatArray


def _solve_triple(N: int, Q: float, t: _Triple) -> tuple[FloatArray, FloatArray, FloatArray]:
    """P, R (N+1, N+1) and g (N+1, m) on the characteristic grid (second order)."""
    m = t.g1.size
    h = 1.0 / N
    hh = 0.5 * h
    P = np.zeros((N + 1, N + 1))
    R = np.zeros((N + 1, N + 1))
    g = np.zeros((N + 1, m))
    mu = h / (2.0 * Q)
    alp = t.a * mu
    R[N, N] = t.r0
    g[N] = t.g1
    P[N, N] = t.e * t.r0 + float(t.f @ t.g1)
    mat = np.zeros((2 + m, 2 + m))
    mat[0, 0], mat[0, 1], mat[0, 2:] = 1.0, -t.e, -t.f
    mat[2:, 0] = hh * t.nu_p
    mat[2:, 1] = hh * t.nu_r
    mat[2:, 2:] = np.eye(m) + hh * t.K.T
    rhs = np.zeros(2 + m)
    for i in range(N - 1, -1, -1):
        r_known, wr = _row_step(P, R, i, N, alp, t.b, t.d, t.r0, mu)
        mat[1, 0], mat[1, 1] = -wr * t.d, 1.0 - wr * t.b
        rhs1 = g[i + 1] @ t.K + t.nu_r * R[i + 1, N] + t.nu_p * P[i + 1, N]
        rhs[1] = r_known
        rhs[2:] = g[i + 1] - hh * rhs1
        sol = np.linalg.solve(mat, rhs)
        P[i, N], R[i, N], g[i] = sol[0], sol[1], sol[2:]
    return P, R, g


def solve_vector_controller_kernels(
    system: GeneralSystem, gains: Gains, N: int
) -> VectorControllerKernels:
    """Solve every controller kernel of a general system on the N-cell grid.

    Parameters
    ----------
    system : a general system (q1 = q2, q != 0).
    gains : only F1 (1, m) enters the kernels.
    N : number of cells; nodes x_i = i / N.

    Returns
    -------
    VectorControllerKernels

    Raises
    ------
    KernelError
        See :func:`check_kernel_arguments`.
    """
    F1 = check_kernel_arguments(system, gains, N)
    t0 = time.perf_counter()
    s = system
    Q, m = s.q1, s.m
    C1, B1, eye = s.C1[0], s.B1[:, 0], np.eye(m)
    zero = np.zeros(m)
    K3, J3, gamma = _solve_triple(
        N,
        Q,
        _Triple(s.c2, s.c1 - s.c2, -s.c1, s.c1 / (2.0 * Q), s.q, B1 / Q,
                -(s.A1 + s.c1 * eye) / Q, -C1, zero, -F1),
    )  # fmt: skip
    J2, K2, lam = _solve_triple(
        N,
        Q,
        _Triple(-s.c1, s.c1 - s.c2, s.c2, -s.c2 / (2.0 * Q), 1.0 / s.q, -B1 / (s.q * Q),
                (s.A1 + s.c2 * eye) / Q, zero, C1, -s.q * F1 + C1),
    )  # fmt: skip
    h = 1.0 / N
    F = np.zeros((N + 1, 1 + s.n, 2))
    F[:, 0, 0] = s.p * K2[0, :] - K3[0, :]
    F[:, 0, 1] = s.p * J2[0, :] - J3[0, :]
    F[:, 1:, 0] = np.outer(K2[0, :], s.E0[:, 0])
    F[:, 1:, 1] = np.outer(J2[0, :], s.E0[:, 0])
    V = _solve_volterra(F, (K3, J3, K2, J2), h)
    kb1, kb2 = V[:, 0, 0].copy(), V[:, 0, 1].copy()
    kb4, kb5 = V[:, 1:, 0].copy(), V[:, 1:, 1].copy()
    wq = _trap_weights(N + 1, h)
    kb3 = s.p * lam[0] - gamma[0] + (wq * kb1) @ gamma + (wq * kb2) @ lam
    kb6 = np.outer(s.E0[:, 0], lam[0]) + (wq[:, None] * kb4).T @ gamma
    kb6 = kb6 + (wq[:, None] * kb5).T @ lam
    x = np.linspace(0.0, 1.0, N + 1)
    out = VectorControllerKernels(
        system=s, F1=F1, x=x, K3=K3, J3=J3, K2=K2, J2=J2, gamma=gamma, lam=lam,
        Kbar1=kb1, Kbar2=kb2, Kbar4=kb4, Kbar5=kb5, Kbar3=np.asarray(kb3),
        Kbar6=np.asarray(kb6), solve_time=time.perf_counter() - t0,
    )  # fmt: skip
    for arr in (x, K3, J3, K2, J2, gamma, lam, kb1, kb2, kb4, kb5, out.Kbar3, out.Kbar6):
        arr.setflags(write=False)
    return out


# ----------------------------------------------------------------------------- residuals


def _rel(res: FloatArray, *terms: FloatArray) -> float:
    """max |res| / max |terms| over the finite entries (NaN outside the stencils)."""
    r = float(np.nanmax(np.abs(res))) if np.size(res) else 0.0
    scale = max(float(np.nanmax(np.abs(t))) for t in terms)
    return r / scale if scale > 0.0 else r


def _field_residuals(k: VectorControllerKernels) -> dict[str, float]:
    """PDE residuals on the cells [x_i, x_i+1] x [y_j, y_j+1] inside D (j > i): centred
    differences of the cell's four corners and their average for the undifferentiated
    terms (not the solver's stencil, which steps along the diagonals)."""
    s, N = k.system, k.N
    h = 1.0 / N
    ii, jj = np.triu_indices(N, k=1)  # lower-left corners of the cells inside D

    def cell(a: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(d/dx, d/dy, corner average) on every cell."""
        c00, c10, c01, c11 = a[ii, jj], a[ii + 1, jj], a[ii, jj + 1], a[ii + 1, jj + 1]
        dx, dy = (c10 + c11 - c00 - c01) / (2 * h), (c01 + c11 - c00 - c10) / (2 * h)
        return Q * dx, Q * dy, 0.25 * (c00 + c10 + c01 + c11)

    Q, c1, c2 = s.q1, s.c1, s.c2
    (K3x, K3y, K3c), (J3x, J3y, J3c) = cell(k.K3), cell(k.J3)
    (K2x, K2y, K2c), (J2x, J2y, J2c) = cell(k.K2), cell(k.J2)
    return {
        "pde_K3": _rel(-K3x - K3y + c2 * J3c, K3x, K3y, c2 * J3c),
        "pde_J3": _rel(-J3x + J3y + (c2 - c1) * J3c + c1 * K3c, J3x, J3y, c1 * K3c, c1 * J3c),
        "pde_J2": _rel(J2x + J2y + c1 * K2c, J2x, J2y, c1 * K2c),
        "pde_K2": _rel(K2x - K2y + (c1 - c2) * K2c + c2 * J2c, K2x, K2y, c2 * J2c, c1 * K2c),
    }


def _boundary_residuals(k: VectorControllerKernels) -> dict[str, float]:
    """eq:Kerc1, eq:Kerc1a, eq:gammaF1, eq:Kerc2, eq:q2lam, eq:Kerc2a, eq:q2q1, eq:c2q1."""
    s, N = k.system, k.N
    h = 1.0 / N
    Q, B1, C1, eye = s.q1, s.B1[:, 0], s.C1[0], np.eye(s.m)
    gB, lB = k.gamma @ B1, k.lam @ B1
    K31, J31, K21, J21 = k.K3[:, N], k.J3[:, N], k.K2[:, N], k.J2[:, N]
    dg = np.gradient(k.gamma, h, axis=0, edge_order=2)
    dl = np.gradient(k.lam, h, axis=0, edge_order=2)
    ga, la = k.gamma @ (s.A1 + s.c1 * eye), k.lam @ (s.A1 + s.c2 * eye)
    diag = np.arange(N + 1)
    return {
        "bc_K3_y1": _rel(Q * K31 - Q * s.q * J31 - gB, Q * K31, gB),
        "bc_J2_y1": _rel(Q * s.q * J21 - Q * K21 + lB, Q * K21, lB),
        "ode_gamma": _rel(-Q * dg - ga - Q * np.outer(J31, C1), Q * dg, ga),
        "ode_lambda": _rel(Q * dl - la - Q * np.outer(J21, C1), Q * dl, la),
        "bc_gamma1": _rel(k.gamma[N] + k.F1, k.F1, np.ones(1)),
        "bc_lambda1": _rel(k.lam[N] - (s.q * k.gamma[N] + C1), k.lam[N], C1),
        "bc_J3_diag": _rel(k.J3[diag, diag] - s.c1 / (2 * Q), np.array([s.c1 / (2 * Q), 1e-300])),
        "bc_K2_diag": _rel(k.K2[diag, diag] + s.c2 / (2 * Q), np.array([s.c2 / (2 * Q), 1e-300])),
    }


def _volterra_residuals(k: VectorControllerKernels) -> dict[str, float]:
    """The Volterra equations eq:barK1-eq:barK6 with Simpson's rule (the solver: trapezoid),
    at ``VOLTERRA_SAMPLES`` nodes y_j spread over (0, 1] (each costs a quadrature of O(N))."""
    from scipy.integrate import simpson  # only the residual check needs it

    s, N, x = k.system, k.N, k.x
    E0 = s.E0[:, 0]
    V = np.column_stack([k.Kbar1, k.Kbar2, k.Kbar4, k.Kbar5])  # (N+1, 2 + 2n)
    n = s.n
    idx_a = [0, *range(2, 2 + n)]  # Kbar1, Kbar4: the z-weights
    idx_b = [1, *range(2 + n, 2 + 2 * n)]  # Kbar2, Kbar5: the w-weights
    forcing = np.column_stack(
        [s.p * k.K2[0] - k.K3[0], s.p * k.J2[0] - k.J3[0]]
        + [E0[c] * k.K2[0] for c in range(n)]
        + [E0[c] * k.J2[0] for c in range(n)]
    )
    integral = np.zeros_like(V)
    checked = np.unique(np.linspace(2, N, min(N - 1, VOLTERRA_SAMPLES)).astype(int))
    for j in checked:
        xs = x[: j + 1]
        va, vb = V[: j + 1][:, idx_a], V[: j + 1][:, idx_b]
        # (Kbar1, Kbar2) M and (Kbar4, Kbar5) M with M = [[K3, J3], [K2, J2]]
        first = va * k.K3[: j + 1, j, None] + vb * k.K2[: j + 1, j, None]
        second = va * k.J3[: j + 1, j, None] + vb * k.J2[: j + 1, j, None]
        integral[j, idx_a] = simpson(first, x=xs, axis=0)
        integral[j, idx_b] = simpson(second, x=xs, axis=0)
    res = (V - forcing - integral)[checked]
    out = {"volterra_Kbar": _rel(res, V[checked], forcing[checked], integral[checked])}
    kb3 = s.p * k.lam[0] - k.gamma[0]
    kb3 = kb3 + simpson(k.Kbar1[:, None] * k.gamma + k.Kbar2[:, None] * k.lam, x=x, axis=0)
    kb6 = np.outer(E0, k.lam[0]) + simpson(
        k.Kbar4[:, :, None] * k.gamma[:, None, :] + k.Kbar5[:, :, None] * k.lam[:, None, :],
        x=x,
        axis=0,
    )
    out["Kbar3"] = _rel(k.Kbar3 - kb3, kb3, k.gamma[0], k.lam[0])
    out["Kbar6"] = _rel(k.Kbar6 - kb6, kb6, np.outer(E0, k.lam[0]))
    return out


def vector_kernel_residuals(kern: VectorControllerKernels) -> dict[str, float]:
    """Relative residuals of every kernel equation (stencils differ from the solver's, so
    they are O(h^2) truncation errors, not zeros by construction; the algebraic boundary
    conditions hold to rounding)."""
    return {**_field_residuals(kern), **_boundary_residuals(kern), **_volterra_residuals(kern)}
