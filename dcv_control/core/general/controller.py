"""The paper's output-feedback law for a general system (X in R^n, Y in R^m).

Target coefficients (``eq:ta1``, ``eq:N1``-``eq:MY`` with A0 in place of Ahat0 and
Ubar = U + F0 Z^, as re-derived in ``docs/controller.md`` section 3), with
C0^+ = C0^T / (C0 C0^T) (n,)::

    dZ^/dt = Ahat0 Z^ + g + B0 Ubar
    g = kz Z^ + M_Y Y^ + int M_alpha alpha + int M_beta beta + N1 alpha(1) + N2 beta(0)
    kz = q1 C0^+ Kbar1(0) C0                                     (n, n)
    M_alpha(x) = Kbar4 + q1 C0^+ Kbar1' - Kbar1 (A0 + c1 I) C0^+  (n,) per x
    M_beta(x)  = Kbar5 - q2 C0^+ Kbar2' - Kbar2 (A0 + c2 I) C0^+
    M_Y = C0^+ Kbar3 Ahat1 + Kbar6 - A0 C0^+ Kbar3                (n, m)
    N1 = C0^+ Kbar3 B1 - q1 C0^+ Kbar1(1) + q2 q C0^+ Kbar2(1)    (n,)
    N2 = E0 - q2 C0^+ Kbar2(0) + q1 p C0^+ Kbar1(0)               (n,)

G(s) (``eq:Gs``, an n-vector multiplying xi^ = C0 Z^) with (sI - Ahat1)^-1 B1 by solves;
M_max = sup ||G(jw)||_2; ``eq:w`` with sigma(C0 (jwI - Ahat0)^-1) by solves.

Time-domain law (derivation: ``docs/general_systems.md``). With W0(s) = C0 (sI - Ahat0)^-1 B0
= n_w(s)/d(s), d = det(sI - Ahat0), n_w of degree n - r (r the relative degree) and
W0^+ = 1/W0::

    Ubar(s) = -Omega(s) W0(s)^-1 C0 (sI - Ahat0)^-1 g(s) = T(s) g(s),
    T(s) = -Omega(s) C0 adj(sI - Ahat0) / n_w(s)                     (1 x n, rational)

whose poles are the filter's and the invariant zeros of (C0, A0, B0) (state feedback does
not move zeros; Assumption 3 puts them in the open left half-plane). T is strictly proper
when Omega has relative degree >= r: Omega = wc^2/(s^2 + 2 zeta wc s + wc^2) times
(wc/(s + wc))^(r - 2) for r > 2. T is realised once (observable canonical form, order
max(2, r) + n - r) and discretised exactly with g held over the control period; per step
U_k = -F0 Z^_k + C_T x_k, x_{k+1} = A_d x_k + B_d g_k, with Z^, g linear functionals of the
estimate (weights precomposed once): O((n + m) N) per step. For n = 1, T = -Omega / B0:
the scalar law U = -F0 Z^ - (1/B0) (Omega * g).

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal
from numpy.typing import NDArray

from dcv_control.core.general.controller_kernels import (
    VectorControllerKernels,
    solve_vector_controller_kernels,
)
from dcv_control.core.general.system import FloatArray, GeneralSystem, relative_degree
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import Gains, ModelError, design_matrices

__all__ = [
    "ComplexArray",
    "LawRealisation",
    "VectorController",
    "VectorControllerError",
    "VectorEstimate",
    "VectorFunctionals",
    "VectorTarget",
    "eq_w_margin",
    "first_transformation_vector",
    "law_realisation",
    "m_max",
    "precompose_vector",
    "transfer_G_vector",
    "vector_target",
]

ComplexArray = NDArray[np.complex128]


class VectorControllerError(ModelError):
    """An argument of the general law is outside what it supports."""


@dataclass(frozen=True)
class VectorTarget:
    """Coefficients of the target ODE of a general system (see the module docstring)."""

    x: FloatArray
    C0p: FloatArray
    kz: FloatArray
    M_alpha: FloatArray
    M_beta: FloatArray
    M_Y: FloatArray
    N1: FloatArray
    N2: FloatArray
    Ahat0: FloatArray
    Ahat1: FloatArray


def vector_target(
    system: GeneralSystem, gains: Gains, kern: VectorControllerKernels
) -> VectorTarget:
    """kz (n, n), M_alpha, M_beta (N+1, n), M_Y (n, m), N1, N2 (n,)."""
    s = system
    mats = design_matrices(s.sandwiched(), gains)
    C0 = s.C0[0]
    C0p = C0 / float(C0 @ C0)
    h = 1.0 / kern.N
    kb1p = np.gradient(kern.Kbar1, h, edge_order=2)
    kb2p = np.gradient(kern.Kbar2, h, edge_order=2)
    eye = np.eye(s.n)
    a_c1 = (s.A0 + s.c1 * eye) @ C0p
    a_c2 = (s.A0 + s.c2 * eye) @ C0p
    m_alpha = kern.Kbar4 + s.q1 * np.outer(kb1p, C0p) - np.outer(kern.Kbar1, a_c1)
    m_beta = kern.Kbar5 - s.q2 * np.outer(kb2p, C0p) - np.outer(kern.Kbar2, a_c2)
    kb3 = kern.Kbar3
    m_y = np.outer(C0p, kb3 @ mats.Ahat1) + kern.Kbar6 - np.outer(s.A0 @ C0p, kb3)
    n1 = C0p * (float(kb3 @ s.B1[:, 0]) - s.q1 * kern.Kbar1[-1] + s.q2 * s.q * kern.Kbar2[-1])
    n2 = s.E0[:, 0] + C0p * (-s.q2 * kern.Kbar2[0] + s.q1 * s.p * kern.Kbar1[0])
    return VectorTarget(
        x=np.asarray(kern.x),
        C0p=C0p,
        kz=s.q1 * kern.Kbar1[0] * np.outer(C0p, C0),
        M_alpha=m_alpha,
        M_beta=m_beta,
        M_Y=m_y,
        N1=n1,
        N2=n2,
        Ahat0=mats.Ahat0,
        Ahat1=mats.Ahat1,
    )


def _trap(n_nodes: int) -> FloatArray:
    w = np.full(n_nodes, 1.0 / (n_nodes - 1))
    w[0] = w[-1] = 0.5 / (n_nodes - 1)
    return w


def transfer_G_vector(system: GeneralSystem, tc: VectorTarget, omega: FloatArray) -> ComplexArray:
    """G(j omega) of ``eq:Gs``: (k, n) complex, the coefficient of xi^ = C0 Z^ in g.

    (j omega I - Ahat1)^-1 B1 is solved per frequency (no inverse is formed); the integrals
    use the trapezoid rule on the kernel nodes.
    """
    s = system
    sv = 1j * np.asarray(omega, dtype=np.float64)
    y = tc.x
    wq = _trap(y.size)
    ea = np.exp(-(s.c1 + sv) / s.q1)
    eb = np.exp(-(s.c2 + sv) / s.q2)
    hs = 1.0 - s.p * s.q * ea * eb
    m = s.m
    pencil = sv[:, None, None] * np.eye(m)[None] - tc.Ahat1[None]
    rhs = np.broadcast_to(s.B1.astype(complex), (sv.size, m, 1))
    resolvent_b1 = np.linalg.solve(pencil, rhs)[:, :, 0]  # (k, m), one solve per frequency
    out = (resolvent_b1 @ tc.M_Y.T) * ea[:, None]
    chunk = max(1, 2_000_000 // y.size)
    for k0 in range(0, sv.size, chunk):
        ss = sv[k0 : k0 + chunk, None]
        phase_a = np.exp(-(s.c1 + ss) * y[None, :] / s.q1)
        phase_b = np.exp(-(s.c2 + ss) * (1.0 - y[None, :]) / s.q2)
        out[k0 : k0 + chunk] += phase_a @ (wq[:, None] * tc.M_alpha)
        out[k0 : k0 + chunk] += (s.q * ea[k0 : k0 + chunk, None]) * (
            phase_b @ (wq[:, None] * tc.M_beta)
        )
    out += np.outer(ea, tc.N1) + np.outer(s.q * ea * eb, tc.N2)
    const = tc.kz @ tc.C0p  # q1 C0^+ Kbar1(0) (kz = q1 Kbar1(0) C0^+ C0, C0 C0^+ = 1)
    return np.asarray(const[None, :] + out / hs[:, None], dtype=np.complex128)


def m_max(
    system: GeneralSystem, tc: VectorTarget, *, periods: int = 40, points_per_period: int = 400
) -> tuple[float, float]:
    """(M_max, omega at the max): sup ||G(j omega)||_2 on a uniform grid over ``periods``
    round-trip periods 2 pi / (1/q1 + 1/q2) (as the scalar :func:`compute_M_max`)."""
    period = 2.0 * math.pi / (1.0 / system.q1 + 1.0 / system.q2)
    om = np.linspace(0.0, periods * period, periods * points_per_period + 1)
    mag = np.linalg.norm(transfer_G_vector(system, tc, om), axis=1)
    k = int(np.argmax(mag))
    return float(mag[k]), float(om[k])


def _filter_polynomials(omega_c: float, zeta: float, r: int) -> tuple[FloatArray, FloatArray]:
    """Omega = num / den (descending coefficients): second order, times (wc/(s+wc))^(r-2)."""
    num = np.array([omega_c**2])
    den = np.array([1.0, 2.0 * zeta * omega_c, omega_c**2])
    for _ in range(max(0, r - 2)):
        num = num * omega_c
        den = np.polymul(den, [1.0, omega_c])
    return num, den


def eq_w_margin(
    M: float, Ahat0: FloatArray, C0: FloatArray, omega_c: float, zeta: float, r: int
) -> tuple[float, float]:
    """(min over omega of rhs / |1 - Omega(j omega)|, where): ``eq:w`` holds if > 1.

    rhs = 1 / (M sigma(C0 (j omega I - Ahat0)^-1)), the row's norm by one solve per
    frequency, on a log grid spanning 1e-6 .. 1e4 times max(omega_c, ||Ahat0||, ||C0|| M).
    """
    num, den = _filter_polynomials(omega_c, zeta, r)
    top = max(omega_c, float(np.linalg.norm(Ahat0, 2)), float(np.linalg.norm(C0)) * M)
    om = np.geomspace(1.0e-6 * top, 1.0e4 * top, 8001)
    n = Ahat0.shape[0]
    pencil = np.transpose(1j * om[:, None, None] * np.eye(n)[None] - Ahat0[None], (0, 2, 1))
    rhs = np.broadcast_to(C0.T.astype(complex), (om.size, n, 1))
    rows = np.linalg.solve(pencil, rhs)[:, :, 0]  # C0 (j w I - Ahat0)^-1, transposed
    rhs = 1.0 / (M * np.linalg.norm(rows, axis=1))
    sv = 1j * om
    lhs = np.abs(1.0 - np.polyval(num, sv) / np.polyval(den, sv))
    ratio = rhs / np.maximum(lhs, 1e-300)
    k = int(np.argmin(ratio))
    return float(ratio[k]), float(om[k])


@dataclass(frozen=True)
class LawRealisation:
    """T(s) = -Omega C0 adj(sI - Ahat0) / n_w as x' = A x + B g, Ubar = C x; and its exact
    zero-order-hold discretisation (Ad, Bd) at the control period.

    Attributes
    ----------
    A : (K, K), B : (K, n), C : (K,) observable canonical form, K = max(2, r) + n - r.
    Ad, Bd : discretisation at ``period`` (g held over the period).
    r : relative degree of W0 = C0 (sI - Ahat0)^-1 B0.
    zeros : roots of n_w (the invariant zeros of (C0, A0, B0)): poles of T besides Omega's.
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    Ad: FloatArray
    Bd: FloatArray
    r: int
    zeros: ComplexArray
    period: float


def law_realisation(
    system: GeneralSystem, Ahat0: FloatArray, omega_c: float, zeta: float, period: float
) -> LawRealisation:
    """Realise T(s) (module docstring) and discretise it at ``period`` (s).

    Raises
    ------
    VectorControllerError
        If W0 vanishes identically (Assumption 3 fails) or T has a pole with Re >= 0.
    """
    s = system
    n = s.n
    r = relative_degree(Ahat0, s.B0, s.C0)
    if r is None:
        raise VectorControllerError("W0 = C0 (sI - Ahat0)^-1 B0 vanishes: no left inverse")
    rows = []
    for k in range(n):
        e = np.zeros((n, 1))
        e[k, 0] = 1.0
        num_k, _ = scipy.signal.ss2tf(Ahat0, e, s.C0, np.zeros((1, 1)))
        rows.append(np.asarray(num_k[0], dtype=np.float64)[1:])  # degree <= n - 1
    P = np.array(rows)  # (n, n) descending coefficients of C0 adj(sI - Ahat0) e_k
    nw = (s.B0[:, 0] @ P)[r - 1 :]  # C0 adj B0: degree n - r, leading C0 Ahat0^(r-1) B0
    zeros = np.asarray(np.roots(nw) if nw.size > 1 else np.zeros(0), dtype=np.complex128)
    if zeros.size and float(np.max(zeros.real)) >= 0.0:
        raise VectorControllerError(f"T(s) has poles {zeros.tolist()} with Re >= 0")
    fnum, fden = _filter_polynomials(omega_c, zeta, r)
    den = np.polymul(fden, nw)
    lead = den[0]
    den = den / lead
    K = den.size - 1
    A = np.zeros((K, K))
    A[1:, :-1] = np.eye(K - 1)
    A[:, -1] = -den[::-1][:-1]
    B = np.zeros((K, n))
    for k in range(n):
        numk = -np.polymul(fnum, P[k]) / lead  # degree <= n - 1 < K
        B[: numk.size, k] = numk[::-1]
    C = np.zeros(K)
    C[-1] = 1.0
    aug = np.zeros((K + n, K + n))
    aug[:K, :K] = A * period
    aug[:K, K:] = B * period
    ex = scipy.linalg.expm(aug)
    return LawRealisation(
        A=A, B=B, C=C, Ad=ex[:K, :K], Bd=ex[:K, K:], r=r, zeros=zeros, period=period
    )


@dataclass(frozen=True)
class VectorFunctionals:
    """Z^ and g as linear functionals of (X, z, w, Y): rows 0..n-1 give Z^, n..2n-1 give g.

    value = cX @ X + Wz @ z + Ww @ w + cY @ Y with cX (2n, n), Wz, Ww (2n, N+1), cY (2n, m).
    """

    cX: FloatArray
    Wz: FloatArray
    Ww: FloatArray
    cY: FloatArray

    def __call__(self, X: FloatArray, z: FloatArray, w: FloatArray, Y: FloatArray) -> FloatArray:
        return np.asarray(self.cX @ X + self.Wz @ z + self.Ww @ w + self.cY @ Y)


def _quadrature_kernels(kern: VectorControllerKernels) -> tuple[FloatArray, ...]:
    """T with (T v)_i = int_{x_i}^1 kernel(x_i, y) v(y) dy by the trapezoid rule."""
    N = kern.N
    W = np.triu(np.full((N + 1, N + 1), 1.0 / N))
    W[np.diag_indices(N + 1)] *= 0.5
    W[:, N] *= 0.5
    W[N, N] = 0.0
    return tuple(W * a for a in (kern.K3, kern.J3, kern.K2, kern.J2))


def first_transformation_vector(
    kern: VectorControllerKernels, z: FloatArray, w: FloatArray, Y: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """alpha, beta of ``eq:contran1a``-``eq:contran1b`` on the nodes (O(N^2), for checks)."""
    TK3, TJ3, TK2, TJ2 = _quadrature_kernels(kern)
    alpha = z - TK3 @ z - TJ3 @ w - kern.gamma @ Y
    beta = w - TK2 @ z - TJ2 @ w - kern.lam @ Y
    return alpha, beta


def precompose_vector(
    system: GeneralSystem, kern: VectorControllerKernels, tc: VectorTarget
) -> VectorFunctionals:
    """The weights of Z^ (``eq:contran2``) and g (``eq:ta1``) on the estimate (O(N^2) once)."""
    s, N = system, kern.N
    TK3, TJ3, TK2, TJ2 = _quadrature_kernels(kern)
    wq = _trap(N + 1)

    def integral_of(ua: FloatArray, ub: FloatArray) -> tuple[FloatArray, ...]:
        """int ua alpha + int ub beta for (N+1, k) weights: (k, N+1), (k, N+1), (k, m)."""
        va, vb = (wq[:, None] * ua).T, (wq[:, None] * ub).T
        az = va - va @ TK3 - vb @ TK2
        aw = vb - va @ TJ3 - vb @ TJ2
        return az, aw, -(va @ kern.gamma) - (vb @ kern.lam)

    az, aw, aY = integral_of(kern.Kbar1[:, None], kern.Kbar2[:, None])
    C0p = tc.C0p
    Zz, Zw = np.outer(C0p, az[0]), np.outer(C0p, aw[0])
    ZY = np.outer(C0p, aY[0] + kern.Kbar3)
    gz, gw, gY = integral_of(tc.M_alpha, tc.M_beta)
    # alpha(1) = z(1) - gamma(1) Y; beta(0) = w(0) - (TK2 z)(0) - (TJ2 w)(0) - lambda(0) Y
    a1z = np.zeros(N + 1)
    a1z[N] = 1.0
    b0w = -TJ2[0].copy()
    b0w[0] += 1.0
    gz = gz + tc.kz @ Zz + np.outer(tc.N1, a1z) + np.outer(tc.N2, -TK2[0])
    gw = gw + tc.kz @ Zw + np.outer(tc.N2, b0w)
    gY = gY + tc.kz @ ZY + tc.M_Y - np.outer(tc.N1, kern.gamma[N]) - np.outer(tc.N2, kern.lam[0])
    return VectorFunctionals(
        cX=np.vstack([np.eye(s.n), tc.kz]),
        Wz=np.ascontiguousarray(np.vstack([Zz, gz])),
        Ww=np.ascontiguousarray(np.vstack([Zw, gw])),
        cY=np.vstack([ZY, gY]),
    )


@dataclass(frozen=True)
class VectorEstimate:
    """A state of a general system on the nodes: X (n,), Y (m,), z, w (N+1,)."""

    X: FloatArray
    Y: FloatArray
    z: FloatArray
    w: FloatArray


class VectorController:
    """U = -F0 Z^ + (T * g): the paper's law for a general system, one call per period.

    Parameters
    ----------
    system : a general system (q1 = q2).
    grid : the characteristic grid (N cells; the estimate lives on its nodes).
    gains : L0 (n, 1), L1 (m, 1), F0 (1, n), F1 (1, m); must pass ``design_matrices``.
    omega_c, zeta : the low-pass Omega (rad/s, > 0); ``eq:w`` is checked and reported in
        :attr:`eq_w` (margin, where), not enforced.
    period : time between two calls of :meth:`force` (s; default ``grid.dt``).

    Raises
    ------
    GainError, KernelError, VectorControllerError
        For gains that are not Hurwitz, kernels the solver refuses, a bad filter or period.
    """

    def __init__(
        self,
        system: GeneralSystem,
        grid: CharacteristicGrid,
        gains: Gains,
        *,
        omega_c: float = 30.0,
        zeta: float = 1.0,
        period: float | None = None,
    ) -> None:
        for name, value in (("omega_c", omega_c), ("zeta", zeta)):
            if not (math.isfinite(value) and value > 0.0):
                raise VectorControllerError(f"{name} = {value!r} must be positive")
        h = grid.dt if period is None else float(period)
        if not (math.isfinite(h) and h > 0.0):
            raise VectorControllerError(f"period = {period!r} s must be positive")
        self.system, self.grid, self.gains, self.period = system, grid, gains, h
        self.kernels = solve_vector_controller_kernels(system, gains, grid.N)
        self.target = vector_target(system, gains, self.kernels)
        self.functionals = precompose_vector(system, self.kernels, self.target)
        self.law = law_realisation(system, self.target.Ahat0, omega_c, zeta, h)
        self.M_max, self.omega_at_max = m_max(system, self.target)
        self.eq_w = eq_w_margin(self.M_max, self.target.Ahat0, system.C0, omega_c, zeta, self.law.r)
        self.F0 = np.asarray(gains.F0, dtype=np.float64).reshape(-1)
        self._xf = np.zeros(self.law.A.shape[0])
        self.last_Z = np.zeros(system.n)
        self.last_g = np.zeros(system.n)

    def reset(self) -> None:
        """Zero the law's filter state."""
        self._xf[:] = 0.0

    def force(self, est: VectorEstimate) -> float:
        """U_k (N) from the estimate at t_k; then the filter state advances by one period
        with g_k held (strictly proper: U_k depends on g_{k-1}, g_{k-2}, ...).

        Raises
        ------
        VectorControllerError
            If a part of the estimate has the wrong shape.
        """
        n, m, n_nodes = self.system.n, self.system.m, self.grid.N + 1
        X = np.asarray(est.X, dtype=np.float64).reshape(-1)
        Y = np.asarray(est.Y, dtype=np.float64).reshape(-1)
        z = np.asarray(est.z, dtype=np.float64)
        w = np.asarray(est.w, dtype=np.float64)
        if X.shape != (n,) or Y.shape != (m,) or z.shape != (n_nodes,) or w.shape != z.shape:
            raise VectorControllerError(
                f"estimate X, Y, z, w must have shapes ({n},), ({m},), ({n_nodes},), "
                f"({n_nodes},); got {X.shape}, {Y.shape}, {z.shape}, {w.shape}"
            )
        values = self.functionals(X, z, w, Y)
        Z, g = values[:n], values[n:]
        self.last_Z, self.last_g = Z, g
        ubar = float(self.law.C @ self._xf)
        self._xf = self.law.Ad @ self._xf + self.law.Bd @ g
        return float(-self.F0 @ Z + ubar)
