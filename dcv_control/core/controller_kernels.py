"""Kernels of the controller's backstepping transformations (Wang & Krstic, Section 4).

First transformation (``eq:contran1a``-``eq:contran1b``), on the triangle
D = {0 <= x <= y <= 1}::

    alpha(x) = z(x) - int_x^1 K3(x,y) z(y) dy - int_x^1 J3(x,y) w(y) dy - gamma(x) Y
    beta(x)  = w(x) - int_x^1 K2(x,y) z(y) dy - int_x^1 J2(x,y) w(y) dy - lambda(x) Y

Kernel equations (``eq:Kerc1``-``eq:Kerc2a``; re-derived here, they are correct as printed)::

    -q1 K3_x - q1 K3_y + c2 J3 = 0,             q1 K3(x,1) = q2 q J3(x,1) + B1 gamma(x)
    -q1 J3_x + q2 J3_y + (c2 - c1) J3 + c1 K3 = 0,  J3(x,x) = c1 / (q1 + q2)
    -q1 gamma' - gamma (A1 + c1) - q2 C1 J3(x,1) = 0,  gamma(1) = -F1
     q2 J2_x + q2 J2_y + c1 K2 = 0,             q2 q J2(x,1) = q1 K2(x,1) - B1 lambda(x)
     q2 K2_x - q1 K2_y + (c1 - c2) K2 + c2 J2 = 0,  K2(x,x) = -c2 / (q1 + q2)
     q2 lambda' - lambda (A1 + c2) - q2 C1 J2(x,1) = 0,  lambda(1) = q gamma(1) + C1

Boundary kernels (``eq:barK1``-``eq:barK6``), Volterra equations of the second kind, as
re-derived by matching ``eq:targ5``-``eq:targ6`` with ``eq:observer1``-``eq:observer2``.
Two signs differ from the print (``eq:barK2``: +p J2(0,x) - J3(0,x); ``eq:barK4``:
+E0 K2(0,x)); the target-system residual test shows the printed signs are wrong::

    Kbar1(y) = p K2(0,y) - K3(0,y) + int_0^y [Kbar1(x) K3(x,y) + Kbar2(x) K2(x,y)] dx
    Kbar2(y) = p J2(0,y) - J3(0,y) + int_0^y [Kbar1(x) J3(x,y) + Kbar2(x) J2(x,y)] dx
    Kbar3    = p lambda(0) - gamma(0) + int_0^1 [Kbar1 gamma + Kbar2 lambda] dx
    Kbar4(y) = E0 K2(0,y) + int_0^y [Kbar4(x) K3(x,y) + Kbar5(x) K2(x,y)] dx
    Kbar5(y) = E0 J2(0,y) + int_0^y [Kbar4(x) J3(x,y) + Kbar5(x) J2(x,y)] dx
    Kbar6    = E0 lambda(0) + int_0^1 [Kbar4 gamma + Kbar5 lambda] dx

Numerics (scalar case n = m = 1 with q1 = q2 = Q, the DCV): on the nodes
(x_i, y_j) = (i/N, j/N) the characteristics of every kernel PDE are the grid diagonals.
K3 and J2 are carried along (1,1) from y = 1; J3 and K2 along (-1,1) from the diagonal
y = x (for j = i + 1 a half step from the diagonal mid-point). Every characteristic
integral, the gamma/lambda ODEs and the Volterra integrals use the trapezoid rule, so
the scheme is second order; at each node a 2x2 (3x3 at y = 1) linear system is solved in
closed form, vectorised along a row. Cost O(N^2) time and memory (four (N+1)^2 arrays).

Results are cached per parameter set (``functools.lru_cache`` on a hashable key of
floats). Nothing here imports ROS.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.model import Gains, KernelError, SandwichedSystem

__all__ = [
    "MAX_CELLS",
    "MIN_CELLS",
    "SPEED_RELATIVE_TOLERANCE",
    "ControllerKernels",
    "FloatArray",
    "GivenMatrices",
    "KernelKey",
    "KernelMatrices",
    "MatrixSource",
    "clear_cache",
    "kernel_residuals",
    "solve_controller_kernels",
]

FloatArray = NDArray[np.float64]

#: Largest allowed relative difference |q1 - q2| / q1 (the solver needs q1 = q2).
SPEED_RELATIVE_TOLERANCE = 1.0e-12
#: Smallest number of cells the solver accepts.
MIN_CELLS = 4
#: Largest number of cells the solver accepts (four (N+1)^2 float64 arrays).
MAX_CELLS = 20000


@dataclass(frozen=True)
class KernelKey:
    """Hashable parameter set of a kernel solve (all floats, scalar case)."""

    N: int
    Q: float
    c1: float
    c2: float
    p: float
    q: float
    E0: float
    A1: float
    B1: float
    C1: float
    F1: float

    @classmethod
    def from_system(cls, system: SandwichedSystem, gains: Gains, N: int) -> KernelKey:
        """Validate (n = m = 1, q1 = q2, q != 0, MIN_CELLS <= N <= MAX_CELLS) and build the key.

        Raises
        ------
        KernelError
            Naming the argument and the bound it broke.
        """
        if system.n != 1 or system.m != 1:
            raise KernelError(
                f"system must have n = m = 1 (got n = {system.n}, m = {system.m}); "
                "the kernel solver handles the scalar case only"
            )
        if abs(system.q1 - system.q2) > SPEED_RELATIVE_TOLERANCE * system.q1:
            raise KernelError(
                f"system.q1 = {system.q1!r} must equal system.q2 = {system.q2!r} "
                f"(relative tolerance {SPEED_RELATIVE_TOLERANCE:g})"
            )
        if system.q == 0.0:
            raise KernelError("system.q = 0 is not allowed (eq:Kerc2 divides by q)")
        if not isinstance(N, (int, np.integer)) or not MIN_CELLS <= int(N) <= MAX_CELLS:
            raise KernelError(f"N = {N!r} must be an integer in [{MIN_CELLS}, {MAX_CELLS}]")
        f1 = np.asarray(gains.F1, dtype=np.float64)
        if f1.size != 1 or not math.isfinite(float(f1.reshape(-1)[0])):
            raise KernelError(f"gains.F1 = {gains.F1!r} must be a finite 1x1 gain")
        return cls(
            N=int(N),
            Q=float(system.q1),
            c1=float(system.c1),
            c2=float(system.c2),
            p=float(system.p),
            q=float(system.q),
            E0=float(system.E0[0, 0]),
            A1=float(system.A1[0, 0]),
            B1=float(system.B1[0, 0]),
            C1=float(system.C1[0, 0]),
            F1=float(f1.reshape(-1)[0]),
        )


#: (K3, J3, K2, J2), each (N+1, N+1).
KernelMatrices = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


class GivenMatrices:
    """A :data:`MatrixSource` holding matrices already in memory (picklable)."""

    def __init__(self, matrices: KernelMatrices) -> None:
        self.matrices = matrices

    def __call__(self) -> KernelMatrices:
        """The matrices."""
        return self.matrices


#: Callable returning the kernel matrices; called at most once per ControllerKernels.
MatrixSource = Callable[[], KernelMatrices]


@dataclass(frozen=True, eq=False)
class ControllerKernels:
    """Node values of the controller kernels on x_i = i / N.

    Attributes
    ----------
    key : the parameter set.
    x : (N+1,) nodes.
    gamma, lam : (N+1,) gamma(x_i), lambda(x_i) (1/m... units of z per unit Y).
    Kbar1, Kbar2, Kbar4, Kbar5 : (N+1,) boundary kernels at the nodes.
    Kbar3, Kbar6 : the scalar boundary kernels.
    solve_time : wall time of the solve (s).
    matrix_source : returns (K3, J3, K2, J2); called on first access of :attr:`K3` ..
        :attr:`J2` (:class:`GivenMatrices` after a solve; a loader of the design cache,
        :mod:`dcv_control.core.design_cache`, after a warm start, which needs none of them).
    """

    key: KernelKey
    x: FloatArray
    gamma: FloatArray
    lam: FloatArray
    Kbar1: FloatArray
    Kbar2: FloatArray
    Kbar4: FloatArray
    Kbar5: FloatArray
    Kbar3: float
    Kbar6: float
    solve_time: float
    matrix_source: MatrixSource = field(repr=False)

    @property
    def N(self) -> int:
        """Number of cells."""
        return self.key.N

    @functools.cached_property
    def matrices(self) -> KernelMatrices:
        """(K3, J3, K2, J2): (N+1, N+1) read-only arrays, entry [i, j] = kernel(x_i, y_j)
        for j >= i (entries below the diagonal are 0 and unused)."""
        return self.matrix_source()

    @property
    def K3(self) -> FloatArray:
        """K3(x_i, y_j), (N+1, N+1)."""
        return self.matrices[0]

    @property
    def J3(self) -> FloatArray:
        """J3(x_i, y_j), (N+1, N+1)."""
        return self.matrices[1]

    @property
    def K2(self) -> FloatArray:
        """K2(x_i, y_j), (N+1, N+1)."""
        return self.matrices[2]

    @property
    def J2(self) -> FloatArray:
        """J2(x_i, y_j), (N+1, N+1)."""
        return self.matrices[3]


def _row_step(
    P: FloatArray,
    R: FloatArray,
    i: int,
    N: int,
    alp: float,
    b: float,
    d: float,
    r0: float,
    mu: float,
) -> tuple[float, float]:
    """Fill row i of (P, R) at the nodes j = i .. N-1 from row i + 1 (see :func:`_solve_pair`).

    Returns (r_known, wr): the boundary node (i, N) satisfies
    ``R = r_known + wr (b R + d P)`` (a full step, or a half step from the diagonal
    mid-point for i = N - 1), which closes with the boundary conditions at y = 1.
    """
    muh = 0.5 * mu  # trapezoid weight of a half step
    # diagonal node (i, i): R = r0, P along the diagonal (R = r0 at both ends)
    R[i, i] = r0
    P[i, i] = P[i + 1, i + 1] - 2.0 * alp * r0
    # node (i, i+1) if i + 1 < N: half step from the diagonal mid-point
    if i + 1 < N:
        pm = 0.5 * (P[i, i] + P[i + 1, i + 1])
        p1 = P[i + 1, i + 2] - alp * R[i + 1, i + 2]
        r_known = r0 + muh * (b * r0 + d * pm)
        # R = r_known + muh (b R + d P), P = p1 - alp R
        rr = (r_known + muh * d * p1) / (1.0 - muh * b + muh * d * alp)
        R[i, i + 1] = rr
        P[i, i + 1] = p1 - alp * rr
    # interior nodes j = i+2 .. N-1 (vectorised)
    if i + 2 <= N - 1:
        js = np.arange(i + 2, N)
        p1v = P[i + 1, js + 1] - alp * R[i + 1, js + 1]
        r1 = R[i + 1, js - 1]
        r_known_v = r1 + mu * (b * r1 + d * P[i + 1, js - 1])
        rv = (r_known_v + mu * d * p1v) / (1.0 - mu * b + mu * d * alp)
        R[i, js] = rv
        P[i, js] = p1v - alp * rv
    if N - i >= 2:
        r1 = R[i + 1, N - 1]
        return float(r1 + mu * (b * r1 + d * P[i + 1, N - 1])), mu
    # i = N - 1: half step from the diagonal mid-point
    pm = 0.5 * (P[i, i] + P[i + 1, i + 1])
    return float(r0 + muh * (b * r0 + d * pm)), muh


def _solve_pair(
    N: int,
    Q: float,
    a: float,
    b: float,
    d: float,
    r0: float,
    e: float,
    f: float,
    kappa: float,
    nu_r: float,
    nu_p: float,
    g1: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Generic characteristic solver for one kernel triple (P, R, g), q1 = q2 = Q.

    Equations on 0 <= x <= y <= 1::

        Q (P_x + P_y) = a R                      (P carried along (1,1) from y = 1)
        Q (-R_x + R_y) = b R + d P,  R(x,x) = r0 (R carried along (-1,1) from y = x)
        P(x,1) = e R(x,1) + f g(x)
        g'(x) = kappa g + nu_r R(x,1) + nu_p P(x,1),  g(1) = g1

    Returns P, R as (N+1, N+1) arrays [i, j] and g as (N+1,).
    """
    h = 1.0 / N
    P = np.zeros((N + 1, N + 1))
    R = np.zeros((N + 1, N + 1))
    g = np.zeros(N + 1)
    mu = h / (2.0 * Q)  # trapezoid weight of a full diagonal step
    alp = a * mu
    # corner
    R[N, N] = r0
    g[N] = g1
    P[N, N] = e * r0 + f * g1
    for i in range(N - 1, -1, -1):
        r_known, wr = _row_step(P, R, i, N, alp, b, d, r0, mu)
        # boundary node (i, N): unknowns (P, R, g), 3x3 linear system
        # g_i = g_{i+1} - h/2 [rhs_i + rhs_{i+1}]
        rhs1 = kappa * g[i + 1] + nu_r * R[i + 1, N] + nu_p * P[i + 1, N]
        g_known = g[i + 1] - 0.5 * h * rhs1
        hh = 0.5 * h
        mat = np.array(
            [
                [1.0, -e, -f],
                [-wr * d, 1.0 - wr * b, 0.0],
                [hh * nu_p, hh * nu_r, 1.0 + hh * kappa],
            ]
        )
        rhs = np.array([0.0, r_known, g_known])
        sol = np.linalg.solve(mat, rhs)
        P[i, N], R[i, N], g[i] = float(sol[0]), float(sol[1]), float(sol[2])
    return P, R, g


def _trap_weights(n_nodes: int, h: float) -> FloatArray:
    w = np.full(n_nodes, h)
    w[0] = w[-1] = 0.5 * h
    return w


def _solve_volterra(
    F: FloatArray, Mk: tuple[FloatArray, FloatArray, FloatArray, FloatArray], h: float
) -> FloatArray:
    """Solve V(y) = F(y) + int_0^y V(x) M(x,y) dx for row vectors V (two components).

    F : (N+1, r, 2) forcing for r independent right-hand sides; Mk = (M11, M12, M21, M22)
    with M = [[M11, M12], [M21, M22]] as (N+1, N+1) arrays [x-index, y-index].
    Trapezoid rule; a 2x2 solve per node. Returns V of shape (N+1, r, 2).
    """
    M11, M12, M21, M22 = Mk
    n_nodes = F.shape[0]
    V = np.zeros_like(F)
    V[0] = F[0]
    for j in range(1, n_nodes):
        wts = np.full(j, h)
        wts[0] = 0.5 * h
        v1 = V[:j, :, 0] * wts[:, None]
        v2 = V[:j, :, 1] * wts[:, None]
        s1 = v1.T @ M11[:j, j] + v2.T @ M21[:j, j]
        s2 = v1.T @ M12[:j, j] + v2.T @ M22[:j, j]
        hh = 0.5 * h
        a11 = 1.0 - hh * M11[j, j]
        a12 = -hh * M12[j, j]
        a21 = -hh * M21[j, j]
        a22 = 1.0 - hh * M22[j, j]
        # [v1 v2] [[a11, a12], [a21, a22]] = [F1 + s1, F2 + s2]
        det = a11 * a22 - a12 * a21
        b1 = F[j, :, 0] + s1
        b2 = F[j, :, 1] + s2
        V[j, :, 0] = (b1 * a22 - b2 * a21) / det
        V[j, :, 1] = (b2 * a11 - b1 * a12) / det
    return V


@functools.lru_cache(maxsize=8)
def _solve_cached(key: KernelKey) -> ControllerKernels:
    t0 = time.perf_counter()
    N, Q = key.N, key.Q
    c1, c2, p, q = key.c1, key.c2, key.p, key.q
    A1, B1, C1, F1, E0 = key.A1, key.B1, key.C1, key.F1, key.E0
    h = 1.0 / N
    # system 3: P = K3, R = J3, g = gamma
    K3, J3, gamma = _solve_pair(
        N,
        Q,
        a=c2,
        b=c1 - c2,
        d=-c1,
        r0=c1 / (2.0 * Q),
        e=q,
        f=B1 / Q,
        kappa=-(A1 + c1) / Q,
        nu_r=-C1,
        nu_p=0.0,
        g1=-F1,
    )
    # system 2: P = J2, R = K2, g = lambda
    J2, K2, lam = _solve_pair(
        N,
        Q,
        a=-c1,
        b=c1 - c2,
        d=c2,
        r0=-c2 / (2.0 * Q),
        e=1.0 / q,
        f=-B1 / (q * Q),
        kappa=(A1 + c2) / Q,
        nu_r=0.0,
        nu_p=C1,
        g1=q * (-F1) + C1,
    )
    F = np.zeros((N + 1, 2, 2))
    F[:, 0, 0] = p * K2[0, :] - K3[0, :]
    F[:, 0, 1] = p * J2[0, :] - J3[0, :]
    F[:, 1, 0] = E0 * K2[0, :]
    F[:, 1, 1] = E0 * J2[0, :]
    V = _solve_volterra(F, (K3, J3, K2, J2), h)
    kb1, kb2 = V[:, 0, 0].copy(), V[:, 0, 1].copy()
    kb4, kb5 = V[:, 1, 0].copy(), V[:, 1, 1].copy()
    wq = _trap_weights(N + 1, h)
    kb3 = p * lam[0] - gamma[0] + float(wq @ (kb1 * gamma + kb2 * lam))
    kb6 = E0 * lam[0] + float(wq @ (kb4 * gamma + kb5 * lam))
    elapsed = time.perf_counter() - t0
    arrays = (K3, J3, K2, J2, gamma, lam, kb1, kb2, kb4, kb5)
    for arr in arrays:
        arr.setflags(write=False)
    x = np.linspace(0.0, 1.0, N + 1)
    x.setflags(write=False)
    return ControllerKernels(
        key=key,
        x=x,
        gamma=gamma,
        lam=lam,
        Kbar1=kb1,
        Kbar2=kb2,
        Kbar4=kb4,
        Kbar5=kb5,
        Kbar3=float(kb3),
        Kbar6=float(kb6),
        solve_time=elapsed,
        matrix_source=GivenMatrices((K3, J3, K2, J2)),
    )


def solve_controller_kernels(system: SandwichedSystem, gains: Gains, N: int) -> ControllerKernels:
    """Solve every controller kernel on the N-cell grid (cached per parameter set).

    Parameters
    ----------
    system : sandwiched-system coefficients (n = m = 1, q1 = q2, q != 0).
    gains : only F1 enters the kernels (gamma(1) = -F1, lambda(1) = -q F1 + C1).
    N : number of cells; nodes x_i = i / N, i = 0..N.

    Returns
    -------
    ControllerKernels
        Node values; arrays are read-only (shared through the cache).

    Raises
    ------
    KernelError
        If the system, F1 or N is outside the supported range.
    """
    return _solve_cached(KernelKey.from_system(system, gains, N))


def clear_cache() -> None:
    """Drop every cached kernel solve."""
    _solve_cached.cache_clear()


# ----------------------------------------------------------------------------- residuals


def _rel(res: FloatArray, *terms: FloatArray | float) -> float:
    scale = max(float(np.max(np.abs(t))) if np.size(t) else 0.0 for t in terms)
    r = float(np.max(np.abs(res))) if np.size(res) else 0.0
    return r / scale if scale > 0.0 else r


def kernel_residuals(kern: ControllerKernels) -> dict[str, float]:
    """Relative residuals of every kernel equation and boundary condition.

    Each residual is max|lhs - rhs| / max(|terms|) over the nodes, evaluated with
    stencils that differ from the solver's: cell-centred box differences for the PDEs
    (the 4-corner average of the coupling term), central differences at interior nodes
    for the gamma/lambda ODEs, and Simpson's rule for the Volterra integrals. They are
    truncation errors of order h^2, not zeros by construction. The algebraic boundary
    conditions are reported too (they hold to rounding).

    Returns
    -------
    dict
        Keys ``pde_K3``, ``pde_J3``, ``pde_K2``, ``pde_J2``, ``bc_K3_y1`` (eq:Kerc1),
        ``bc_J3_diag`` (eq:q2q1), ``ode_gamma`` (eq:Kerc1a), ``bc_gamma1`` (eq:gammaF1),
        ``bc_J2_y1`` (eq:Kerc2), ``bc_K2_diag`` (eq:c2q1), ``ode_lambda`` (eq:q2lam),
        ``bc_lambda1`` (eq:Kerc2a), ``volterra_Kbar1`` .. ``volterra_Kbar5``,
        ``Kbar3``, ``Kbar6``.
    """
    from scipy.integrate import simpson  # imported here: only the residual check needs it

    k = kern.key
    N, Q, c1, c2 = k.N, k.Q, k.c1, k.c2
    h = 1.0 / N
    out: dict[str, float] = {}
    ii, jj = np.triu_indices(N, k=0)  # cells [i,i+1]x[j,j+1] with j >= i: lower-left corners
    mask = jj >= ii + 1  # the cell lies entirely in D when j >= i + 1
    ii, jj = ii[mask], jj[mask]

    def box(A: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        a00, a10 = A[ii, jj], A[ii + 1, jj]
        a01, a11 = A[ii, jj + 1], A[ii + 1, jj + 1]
        ax = (a10 + a11 - a00 - a01) / (2.0 * h)
        ay = (a01 + a11 - a00 - a10) / (2.0 * h)
        return ax, ay, 0.25 * (a00 + a10 + a01 + a11)

    k3x, k3y, k3c = box(kern.K3)
    j3x, j3y, j3c = box(kern.J3)
    k2x, k2y, k2c = box(kern.K2)
    j2x, j2y, j2c = box(kern.J2)
    out["pde_K3"] = _rel(-Q * k3x - Q * k3y + c2 * j3c, Q * k3x, Q * k3y, c2 * j3c)
    out["pde_J3"] = _rel(
        -Q * j3x + Q * j3y + (c2 - c1) * j3c + c1 * k3c, Q * j3x, Q * j3y, c1 * k3c, c1 * j3c
    )
    out["pde_J2"] = _rel(Q * j2x + Q * j2y + c1 * k2c, Q * j2x, Q * j2y, c1 * k2c)
    out["pde_K2"] = _rel(
        Q * k2x - Q * k2y + (c1 - c2) * k2c + c2 * j2c, Q * k2x, Q * k2y, c2 * j2c, c1 * k2c
    )
    g, lam = kern.gamma, kern.lam
    K31, J31 = kern.K3[:, N], kern.J3[:, N]
    K21, J21 = kern.K2[:, N], kern.J2[:, N]
    out["bc_K3_y1"] = _rel(Q * K31 - Q * J31 * k.q - g * k.B1, Q * K31, g * k.B1)
    diag = np.arange(N + 1)
    out["bc_J3_diag"] = _rel(kern.J3[diag, diag] - c1 / (2.0 * Q), c1 / (2.0 * Q))
    dg = (g[2:] - g[:-2]) / (2.0 * h)
    gi = g[1:-1]
    out["ode_gamma"] = _rel(
        -Q * dg - gi * (k.A1 + c1) - Q * J31[1:-1] * k.C1, Q * dg, gi * (k.A1 + c1)
    )
    out["bc_gamma1"] = _rel(np.array([g[N] + k.F1]), np.array([k.F1, 1.0]))
    out["bc_J2_y1"] = _rel(Q * k.q * J21 - Q * K21 + lam * k.B1, Q * K21, lam * k.B1)
    out["bc_K2_diag"] = _rel(kern.K2[diag, diag] + c2 / (2.0 * Q), c2 / (2.0 * Q))
    dl = (lam[2:] - lam[:-2]) / (2.0 * h)
    li = lam[1:-1]
    out["ode_lambda"] = _rel(
        Q * dl - li * (k.A1 + c2) - Q * J21[1:-1] * k.C1, Q * dl, li * (k.A1 + c2)
    )
    out["bc_lambda1"] = _rel(np.array([lam[N] - (k.q * g[N] + k.C1)]), np.array([lam[N], k.C1]))
    # Volterra equations with Simpson's rule
    x = kern.x
    res = {name: np.zeros(N + 1) for name in ("1", "2", "4", "5")}
    scale = {name: 0.0 for name in res}
    kb = {"1": kern.Kbar1, "2": kern.Kbar2, "4": kern.Kbar4, "5": kern.Kbar5}
    forcing = {
        "1": k.p * kern.K2[0] - kern.K3[0],
        "2": k.p * kern.J2[0] - kern.J3[0],
        "4": k.E0 * kern.K2[0],
        "5": k.E0 * kern.J2[0],
    }
    pairs = {
        "1": (kern.Kbar1, kern.Kbar2, kern.K3, kern.K2),
        "2": (kern.Kbar1, kern.Kbar2, kern.J3, kern.J2),
        "4": (kern.Kbar4, kern.Kbar5, kern.K3, kern.K2),
        "5": (kern.Kbar4, kern.Kbar5, kern.J3, kern.J2),
    }
    for j in range(2, N + 1):
        xs = x[: j + 1]
        for name, (va, vb, Ma, Mb) in pairs.items():
            integrand = va[: j + 1] * Ma[: j + 1, j] + vb[: j + 1] * Mb[: j + 1, j]
            integral = float(simpson(integrand, x=xs))
            res[name][j] = kb[name][j] - forcing[name][j] - integral
            scale[name] = max(scale[name], abs(integral), abs(forcing[name][j]))
    for name in res:
        sc = max(scale[name], float(np.max(np.abs(kb[name]))))
        out[f"volterra_Kbar{name}"] = float(np.max(np.abs(res[name]))) / sc if sc else 0.0
    kb3 = k.p * lam[0] - g[0] + float(simpson(kern.Kbar1 * g + kern.Kbar2 * lam, x=x))
    kb6 = k.E0 * lam[0] + float(simpson(kern.Kbar4 * g + kern.Kbar5 * lam, x=x))
    out["Kbar3"] = abs(kern.Kbar3 - kb3) / max(abs(kb3), abs(g[0]), abs(lam[0]))
    out["Kbar6"] = abs(kern.Kbar6 - kb6) / max(abs(kb6), abs(k.E0 * lam[0]), 1e-300)
    return out
