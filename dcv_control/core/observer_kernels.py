"""Observer kernels psi(x,y), phi(x,y) and K1(y) of Wang & Krstic, Section 3.

The second and third observer transformations (``eq:trans2a``-``eq:trans2b``,
``eq:trans3``) need, on the triangle T = {0 <= x <= y <= 1},

    psi(x, x)               = c2 / (q1 + q2)                               (eq:t2c1)
    p psi(0, y) - phi(0, y) = C0 K1(y)                                    (eq:t2c1a)
    -q1 psi_y + q2 psi_x - (c2 - c1) psi - c2 phi = 0                     (eq:t2c2)
    -q1 phi_x - q1 phi_y - c1 psi = 0                                     (eq:t2c3)

coupled with the vector ODE (n x 1) on y in [0, 1]

    L0 - q1 K1(0) = 0                                                     (eq:K1c1)
    (Abar0 + c1) K1 - q1 K1' - E0 psi(0, y) + L0 C0 K1 = 0                (eq:K1c2)

(with Abar0 = A0 - L0 C0 the last equation is q1 K1' = (A0 + c1) K1 - E0 psi(0, y)).

Characteristics (q1 = q2 = q, the DCV)
--------------------------------------
* phi travels along y - x = const (direction (1, 1)) from the boundary x = 0 into T:
  d phi / dx = -(c1 / q) psi, starting from phi(0, d) = p psi(0, d) - C0 K1(d).
* psi travels along x + y = const (direction (1, -1)) from the diagonal, where it is known,
  to the boundary x = 0: d psi / dx = ((c2 - c1) psi + c2 phi) / q.
* K1 is integrated in y from K1(0) = L0 / q1 with the source -E0 psi(0, y) / q1.

On the grid x_i = i h, y_j = j h, h = 1/N, both families of characteristics pass through
nodes: phi steps (i-1, j-1) -> (i, j), psi steps (i+1, j-1) -> (i, j). A line x + y = (2k+1) h
meets the diagonal at the mid-point ((k+1/2) h, (k+1/2) h), where psi = c2/(q1+q2) and
phi(x, x) = phi(0, 0) - (c1/q) c2/(q1+q2) x are known exactly, so the first psi step off the
diagonal is a half step. Every step uses the trapezoid rule (second order). The unknowns are
ordered by the distance d = j - i from the diagonal: on the line d, psi(i, i+d) depends on line
d - 2 and on phi at the same node; phi(i, i+d) on phi, psi at (i-1, i+d-1) on the same line.
Eliminating psi gives a first-order constant-coefficient recursion for phi along the line,
phi_i = r phi_{i-1} + g_i (:func:`first_order_recursion`: compiled with numba, else
:func:`scipy.signal.lfilter`, the same floating-point operations); the node (0, d) adds
K1(d) (a small (n+2) linear solve, in closed form). Cost O(N^2) memory and time, O(N)
Python-level operations.

Only q1 = q2 is supported: with q1 != q2 the psi characteristics do not pass through the
nodes of the phi characteristics and the scheme would need interpolation
(:class:`KernelError` is raised).

Nothing here imports ROS.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dcv_control.core import jit
from dcv_control.core.model import KernelError, SandwichedSystem

__all__ = [
    "CACHE_SIZE",
    "MAX_CELLS",
    "SPEED_RELATIVE_TOLERANCE",
    "FieldSource",
    "FloatArray",
    "GivenFields",
    "KernelCoefficients",
    "KernelFields",
    "KernelResiduals",
    "ObserverKernels",
    "analytic_uncoupled_kernels",
    "clear_kernel_cache",
    "directional_derivative",
    "first_order_recursion",
    "kernel_coefficients",
    "kernel_error_against",
    "kernel_residuals",
    "solve_observer_kernels",
]

FloatArray = NDArray[np.float64]

#: Largest allowed relative difference |q1 - q2| / q1.
SPEED_RELATIVE_TOLERANCE = 1.0e-12
#: Largest grid accepted by the solver (memory: two (N+1)^2 float64 arrays).
MAX_CELLS = 16384
#: Number of solved kernel sets kept by the cache.
CACHE_SIZE = 6


@dataclass(frozen=True)
class KernelCoefficients:
    """The coefficients the kernels depend on (hashable cache key).

    A0 (n x n), E0 (n x 1), C0 (1 x n), L0 (n x 1) are stored as nested tuples.
    """

    A0: tuple[tuple[float, ...], ...]
    E0: tuple[tuple[float, ...], ...]
    C0: tuple[tuple[float, ...], ...]
    L0: tuple[tuple[float, ...], ...]
    p: float
    q1: float
    q2: float
    c1: float
    c2: float
    N: int

    @property
    def n(self) -> int:
        """Dimension of the proximal ODE."""
        return len(self.A0)


def _as_tuple(a: FloatArray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in np.asarray(a, dtype=np.float64))


def kernel_coefficients(
    system: SandwichedSystem, L0: FloatArray | float, N: int
) -> KernelCoefficients:
    """Validate and collect the kernel coefficients.

    Parameters
    ----------
    system : sandwiched-system coefficients (only A0, E0, C0, p, q1, q2, c1, c2 are used).
    L0 : observer gain, shape (n, 1) (a float for n = 1).
    N : number of cells of the kernel grid, 2 <= N <= ``MAX_CELLS``.

    Raises
    ------
    KernelError
        If N is out of range, L0 has the wrong shape or is not finite, or q1 != q2.
    """
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)):
        raise KernelError(f"N = {N!r} must be an integer number of cells")
    if not 2 <= int(N) <= MAX_CELLS:
        raise KernelError(f"N = {N} must lie in [2, {MAX_CELLS}]")
    L0a = np.array(L0, dtype=np.float64, ndmin=2)
    if L0a.shape == (1, system.n) and system.n > 1:
        L0a = L0a.T
    if L0a.shape != (system.n, 1):
        raise KernelError(f"L0 has shape {L0a.shape}, expected ({system.n}, 1)")
    if not np.all(np.isfinite(L0a)):
        raise KernelError(f"L0 = {L0a.tolist()} must be finite")
    if abs(system.q1 - system.q2) > SPEED_RELATIVE_TOLERANCE * abs(system.q1):
        raise KernelError(
            f"q1 = {system.q1!r} and q2 = {system.q2!r} must be equal (relative tolerance "
            f"{SPEED_RELATIVE_TOLERANCE:g}): the characteristic-grid kernel solver needs "
            "q1 = q2"
        )
    return KernelCoefficients(
        A0=_as_tuple(system.A0),
        E0=_as_tuple(system.E0),
        C0=_as_tuple(system.C0),
        L0=_as_tuple(L0a),
        p=float(system.p),
        q1=float(system.q1),
        q2=float(system.q2),
        c1=float(system.c1),
        c2=float(system.c2),
        N=int(N),
    )


#: (psi, phi), each (N+1, N+1).
KernelFields = tuple[FloatArray, FloatArray]


class GivenFields:
    """A :data:`FieldSource` holding psi, phi already in memory (picklable)."""

    def __init__(self, fields: KernelFields) -> None:
        self.fields = fields

    def __call__(self) -> KernelFields:
        """The fields."""
        return self.fields


#: Callable returning (psi, phi); called at most once per ObserverKernels.
FieldSource = Callable[[], KernelFields]


@dataclass(frozen=True, eq=False)
class ObserverKernels:
    """Solution of ``eq:t2c1``-``eq:t2c3``, ``eq:K1c1``-``eq:K1c2`` on the node grid.

    Attributes
    ----------
    coefficients : the coefficients and N they were solved for.
    x : (N+1,) nodes x_i = i / N (also the y nodes).
    K1 : (N+1, n) values K1(y_j). Read-only.
    traces : (3, N+1) read-only rows phi(x_i, 1), psi(x_i, 1), psi(0, y_j) (what the
        observer injections need, so that a warm start loads no (N+1)^2 array).
    field_source : returns (psi, phi), called on first access of :attr:`psi`, :attr:`phi`
        (:class:`GivenFields` after a solve, a loader of
        :mod:`dcv_control.core.design_cache` after a warm start).

    The boundary traces the observer injections need are :attr:`K1_at_1`,
    :attr:`phi_at_y1`, :attr:`psi_at_y1`.
    """

    coefficients: KernelCoefficients
    x: FloatArray
    K1: FloatArray
    traces: FloatArray
    field_source: FieldSource = field(repr=False)

    @property
    def N(self) -> int:
        """Number of cells."""
        return self.coefficients.N

    @functools.cached_property
    def fields(self) -> KernelFields:
        """(psi, phi): (N+1, N+1) read-only node values psi(x_i, y_j), phi(x_i, y_j) for
        i <= j; NaN below the diagonal (i > j)."""
        return self.field_source()

    @property
    def psi(self) -> FloatArray:
        """psi(x_i, y_j), (N+1, N+1)."""
        return self.fields[0]

    @property
    def phi(self) -> FloatArray:
        """phi(x_i, y_j), (N+1, N+1)."""
        return self.fields[1]

    @property
    def K1_at_1(self) -> FloatArray:
        """K1(1), shape (n,) (enters h1 = q1 K1(1) z~(1))."""
        return np.array(self.K1[-1], dtype=np.float64)

    @property
    def phi_at_y1(self) -> FloatArray:
        """phi(x_i, 1), shape (N+1,) (enters h2(x) = -q1 phi(x,1) z~(1))."""
        return np.array(self.traces[0], dtype=np.float64)

    @property
    def psi_at_y1(self) -> FloatArray:
        """psi(x_i, 1), shape (N+1,) (enters h3(x) = -q1 psi(x,1) z~(1))."""
        return np.array(self.traces[1], dtype=np.float64)

    @property
    def psi_at_x0(self) -> FloatArray:
        """psi(0, y_j), shape (N+1,) (the source of the K1 ODE)."""
        return np.array(self.traces[2], dtype=np.float64)


def _recursion_loop(r: float, drive: FloatArray, out: FloatArray) -> None:
    acc = 0.0
    for i in range(drive.shape[0]):
        acc = drive[i] + r * acc
        out[i] = acc


_recursion_compiled = jit.compiled(_recursion_loop, "recursion_loop")


def first_order_recursion(r: float, drive: FloatArray) -> FloatArray:
    """y_i = r y_{i-1} + drive_i with y_{-1} = 0 (``lfilter([1], [1, -r], drive)``).

    Compiled with numba when available (:mod:`dcv_control.core.jit`); otherwise
    :func:`scipy.signal.lfilter`, imported here only (a heavy import, kept off the warm start).
    Both evaluate ``drive_i + r * y_{i-1}`` in double precision (no fused multiply-add).
    """
    if jit.AVAILABLE:
        out = np.empty(drive.shape[0])
        _recursion_compiled(float(r), np.ascontiguousarray(drive, dtype=np.float64), out)
        return out
    import scipy.signal

    return np.asarray(scipy.signal.lfilter([1.0], [1.0, -r], drive), dtype=np.float64)


def _line(a: FloatArray, d: int, N: int) -> FloatArray:
    """Writable strided view of a[i, i + d], i = 0..N - d, of an (N+1, N+1) C array."""
    flat = a.reshape(-1)
    n_d = N - d + 1
    return flat[d : d + (n_d - 1) * (N + 2) + 1 : N + 2]


def _solve(co: KernelCoefficients) -> ObserverKernels:
    N = co.N
    n = co.n
    h = 1.0 / N
    q = co.q1
    c1, c2, p = co.c1, co.c2, co.p
    A0 = np.array(co.A0)
    E0 = np.array(co.E0).reshape(n)
    C0 = np.array(co.C0).reshape(n)
    L0 = np.array(co.L0).reshape(n)

    psi = np.full((N + 1, N + 1), np.nan)
    phi = np.full((N + 1, N + 1), np.nan)
    K1 = np.empty((N + 1, n))

    psi_d = c2 / (co.q1 + co.q2)  # eq:t2c1
    gam = c1 * h / (2.0 * q)  # phi: phi_i = phi_{i-1} - gam (psi_{i-1} + psi_i)
    mu = (c2 - c1) * h / (2.0 * q)  # psi: full step weights
    nu = c2 * h / (2.0 * q)

    # K1 trapezoid: Mk K1_d = Pk K1_{d-1} - (h / 2 q1) E0 (psi0_{d-1} + psi0_d)
    Ac = A0 + c1 * np.eye(n)
    wk = h / (2.0 * co.q1)
    Mk = np.eye(n) - wk * Ac
    Pk = np.eye(n) + wk * Ac
    import scipy.linalg  # imported here: a warm start reads the kernels from the cache

    Mk_lu = scipy.linalg.lu_factor(Mk)
    ke = -wk * scipy.linalg.lu_solve(Mk_lu, E0)  # K1_d = kr + ke psi0_d
    C0ke = float(C0 @ ke)

    # line d = 0: the diagonal
    K1[0] = L0 / co.q1  # eq:K1c1
    phi00 = p * psi_d - float(C0 @ K1[0])  # eq:t2c1a at (0, 0)
    x = np.linspace(0.0, 1.0, N + 1)
    _line(psi, 0, N)[:] = psi_d
    _line(phi, 0, N)[:] = phi00 - (c1 / q) * psi_d * x

    for d in range(1, N + 1):
        n_d = N - d + 1
        if d == 1:
            # half step from the diagonal mid-point ((i + 1/2) h, (i + 1/2) h)
            mu_s, nu_s = 0.5 * mu, 0.5 * nu
            phi_mid = phi00 - (c1 / q) * psi_d * (np.arange(n_d) + 0.5) * h
            a = ((1.0 - mu_s) * psi_d - nu_s * phi_mid) / (1.0 + mu_s)
        else:
            mu_s, nu_s = mu, nu
            psi_prev = _line(psi, d - 2, N)[1 : n_d + 1]
            phi_prev = _line(phi, d - 2, N)[1 : n_d + 1]
            a = ((1.0 - mu_s) * psi_prev - nu_s * phi_prev) / (1.0 + mu_s)
        beta = -nu_s / (1.0 + mu_s)  # psi_i = a_i + beta phi_i
        # node (0, d): psi0 = a0 + beta phi0, phi0 = p psi0 - C0 K1_d, K1_d = kr + ke psi0
        kr = scipy.linalg.lu_solve(Mk_lu, Pk @ K1[d - 1] - wk * E0 * psi[0, d - 1])
        den = 1.0 - beta * (p - C0ke)
        if abs(den) < 1.0e-14:
            raise KernelError(f"boundary node (0, {d}) gives a singular system (det = {den!r})")
        psi0 = (a[0] - beta * float(C0 @ kr)) / den
        K1[d] = kr + ke * psi0
        phi0 = p * psi0 - float(C0 @ K1[d])
        # phi recursion along the line: phi_i = r phi_{i-1} + g_i
        den_line = 1.0 + gam * beta
        r = (1.0 - gam * beta) / den_line
        drive = np.empty(n_d)
        drive[0] = phi0
        if n_d > 1:
            drive[1:] = -gam * (a[:-1] + a[1:]) / den_line
        phi_line = first_order_recursion(r, drive)
        _line(phi, d, N)[:] = phi_line
        _line(psi, d, N)[:] = a + beta * phi_line
    traces = np.stack([phi[:, -1], psi[:, -1], psi[0, :]])
    for arr in (psi, phi, K1, traces):
        arr.flags.writeable = False
    x.flags.writeable = False
    return ObserverKernels(
        coefficients=co, x=x, K1=K1, traces=traces, field_source=GivenFields((psi, phi))
    )


@functools.lru_cache(maxsize=CACHE_SIZE)
def _solve_cached(co: KernelCoefficients) -> ObserverKernels:
    return _solve(co)


def solve_observer_kernels(
    system: SandwichedSystem,
    L0: FloatArray | float,
    N: int,
    *,
    use_cache: bool = True,
) -> ObserverKernels:
    """Solve the observer kernels on the (N+1)^2 characteristic grid (second order in 1/N).

    Parameters
    ----------
    system : sandwiched-system coefficients (A0, E0, C0, p, q1 = q2, c1, c2 are used).
    L0 : observer gain at the proximal ODE, shape (n, 1) (float for n = 1), 1/s.
    N : number of cells (use ``grid.N`` so that the traces live on the simulation nodes).
    use_cache : reuse a solution for identical coefficients and N (``functools.lru_cache``
        on :class:`KernelCoefficients`, ``CACHE_SIZE`` entries; the arrays are read-only).

    Returns
    -------
    ObserverKernels

    Raises
    ------
    KernelError
        See :func:`kernel_coefficients`.
    """
    co = kernel_coefficients(system, L0, N)
    return _solve_cached(co) if use_cache else _solve(co)


def clear_kernel_cache() -> None:
    """Drop all cached kernel solutions."""
    _solve_cached.cache_clear()


# ---------------------------------------------------------------------------- residuals


@dataclass(frozen=True)
class KernelResiduals:
    """Max-norm residuals of every kernel equation, from finite differences on the nodes.

    Derivatives along the characteristic directions (1, 1) and (1, -1) use the centred
    three-point difference where both neighbours lie in the triangle, else the one-sided
    second-order three-point difference (a different stencil from the solver's two-point
    trapezoid, so none of these vanishes identically); K1' uses ``numpy.gradient`` with
    second-order edges. All residuals are O(h^2) for smooth kernels.

    Attributes
    ----------
    diagonal : max |psi(x,x) - c2/(q1+q2)|                       (eq:t2c1)
    boundary : max |p psi(0,y) - phi(0,y) - C0 K1(y)|            (eq:t2c1a)
    psi_pde : max |-q1 psi_y + q2 psi_x - (c2-c1) psi - c2 phi|  (eq:t2c2), 1/s
    phi_pde : max |-q1 phi_x - q1 phi_y - c1 psi|                (eq:t2c3), 1/s
    K1_initial : max |L0 - q1 K1(0)|                             (eq:K1c1), 1/s
    K1_ode : max |(Abar0 + c1) K1 - q1 K1' - E0 psi(0,y) + L0 C0 K1|   (eq:K1c2), 1/s
    """

    diagonal: float
    boundary: float
    psi_pde: float
    phi_pde: float
    K1_initial: float
    K1_ode: float

    def max(self) -> float:
        """Largest of all residuals."""
        return max(
            self.diagonal, self.boundary, self.psi_pde, self.phi_pde, self.K1_initial, self.K1_ode
        )


def directional_derivative(F: FloatArray, di: int, dj: int, h: float) -> FloatArray:
    """d/ds F(x + di s, y + dj s) at every node of the triangle (NaN where no stencil fits).

    Parameters
    ----------
    F : (N+1, N+1) node values, NaN outside the triangle i <= j.
    di, dj : integer direction (one of (1, 1), (1, -1)).
    h : node spacing (step of s per node).

    Returns
    -------
    (N+1, N+1) array: centred difference if both neighbours exist, else forward or backward
    second-order one-sided difference, else NaN.
    """
    n1 = F.shape[0]
    pad = 2
    G = np.full((n1 + 2 * pad, n1 + 2 * pad), np.nan)
    G[pad:-pad, pad:-pad] = F

    def sh(k: int) -> FloatArray:
        i0 = pad + k * di
        j0 = pad + k * dj
        return G[i0 : i0 + n1, j0 : j0 + n1]

    f0, fp1, fm1, fp2, fm2 = sh(0), sh(1), sh(-1), sh(2), sh(-2)
    central = (fp1 - fm1) / (2.0 * h)
    forward = (-3.0 * f0 + 4.0 * fp1 - fp2) / (2.0 * h)
    backward = (3.0 * f0 - 4.0 * fm1 + fm2) / (2.0 * h)
    out = np.where(np.isfinite(central), central, forward)
    out = np.where(np.isfinite(out), out, backward)
    out[~np.isfinite(f0)] = np.nan
    return np.asarray(out, dtype=np.float64)


def kernel_residuals(kernels: ObserverKernels) -> KernelResiduals:
    """Residual of every kernel equation and boundary condition (see :class:`KernelResiduals`).

    Parameters
    ----------
    kernels : a solution from :func:`solve_observer_kernels`.
    """
    co = kernels.coefficients
    N = co.N
    h = 1.0 / N
    n = co.n
    psi, phi, K1 = kernels.psi, kernels.phi, kernels.K1
    A0 = np.array(co.A0)
    E0 = np.array(co.E0).reshape(n)
    C0 = np.array(co.C0).reshape(n)
    L0 = np.array(co.L0).reshape(n)
    Abar0 = A0 - np.outer(L0, C0)

    diag = float(np.max(np.abs(np.diagonal(psi) - co.c2 / (co.q1 + co.q2))))
    bnd = float(np.max(np.abs(co.p * psi[0, :] - phi[0, :] - K1 @ C0)))
    # q2 psi_x - q1 psi_y with q1 = q2 = q: q d/ds psi(x + s, y - s)
    dpsi = directional_derivative(psi, 1, -1, h)
    r_psi = co.q1 * dpsi - (co.c2 - co.c1) * psi - co.c2 * phi
    dphi = directional_derivative(phi, 1, 1, h)
    r_phi = -co.q1 * dphi - co.c1 * psi
    K1p = np.gradient(K1, h, axis=0, edge_order=2)
    r_K1 = (
        K1 @ (Abar0 + co.c1 * np.eye(n)).T
        - co.q1 * K1p
        - np.outer(psi[0, :], E0)
        + K1 @ np.outer(L0, C0).T
    )
    return KernelResiduals(
        diagonal=diag,
        boundary=bnd,
        psi_pde=float(np.nanmax(np.abs(r_psi))),
        phi_pde=float(np.nanmax(np.abs(r_phi))),
        K1_initial=float(np.max(np.abs(L0 - co.q1 * K1[0]))),
        K1_ode=float(np.max(np.abs(r_K1))),
    )


def kernel_error_against(coarse: ObserverKernels, fine: ObserverKernels) -> dict[str, float]:
    """Max-norm difference of psi, phi, K1 on the coarse nodes (fine.N a multiple of coarse.N).

    Raises
    ------
    KernelError
        If the coefficients differ or fine.N is not a multiple of coarse.N.
    """
    a, b = coarse.coefficients, fine.coefficients
    if (a.A0, a.E0, a.C0, a.L0, a.p, a.q1, a.q2, a.c1, a.c2) != (
        b.A0,
        b.E0,
        b.C0,
        b.L0,
        b.p,
        b.q1,
        b.q2,
        b.c1,
        b.c2,
    ):
        raise KernelError("coarse and fine kernels were solved for different coefficients")
    if b.N % a.N != 0:
        raise KernelError(f"fine N = {b.N} must be a multiple of coarse N = {a.N}")
    s = b.N // a.N
    tri = np.triu(np.ones((a.N + 1, a.N + 1), dtype=bool))
    out = {}
    for name in ("psi", "phi"):
        c = getattr(coarse, name)
        f = getattr(fine, name)[::s, ::s]
        out[name] = float(np.max(np.abs(c[tri] - f[tri])))
    out["K1"] = float(np.max(np.abs(coarse.K1 - fine.K1[::s])))
    return out


def analytic_uncoupled_kernels(
    system: SandwichedSystem, L0: float, x: FloatArray
) -> dict[str, FloatArray]:
    """Closed-form kernels for c1 = c2 = 0, n = 1 (reference for tests).

    Then psi = 0, K1(y) = (L0 / q1) exp(A0 y / q1) and phi(x, y) = -C0 K1(y - x).

    Raises
    ------
    KernelError
        If c1 or c2 is non-zero or n != 1.
    """
    if system.c1 != 0.0 or system.c2 != 0.0 or system.n != 1:
        raise KernelError("the closed form needs c1 = c2 = 0 and n = 1")
    a0 = float(system.A0[0, 0])
    c0 = float(system.C0[0, 0])
    K1 = (L0 / system.q1) * np.exp(a0 * x / system.q1)
    X, Yg = np.meshgrid(x, x, indexing="ij")
    D = Yg - X
    phi = np.where(
        D >= 0.0, -c0 * (L0 / system.q1) * np.exp(a0 * np.maximum(D, 0) / system.q1), np.nan
    )
    psi = np.where(D >= 0.0, 0.0, np.nan)
    return {"psi": psi, "phi": phi, "K1": K1}
