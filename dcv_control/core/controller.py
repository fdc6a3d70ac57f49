"""Output-feedback boundary control law of Wang & Krstic, Section 4 (ROS-free core).

The law acts on the observer state (X^, z^, w^, Y^) on the characteristic grid.

1. First transformation ``eq:contran1a``-``eq:contran1b`` (kernels from
   :mod:`dcv_control.core.controller_kernels`): (z^, w^, Y^) -> (alpha, beta).
2. Second transformation ``eq:contran2``::

       Z^ = X^ + C0^+ [ int_0^1 Kbar1 alpha + int_0^1 Kbar2 beta + Kbar3 Y^ ],  C0^+ = 1/C0

3. Target system (re-derived; ``eq:ta1``)::

       dZ^/dt = Ahat0 Z^ + g(t) + B0 Ubar(t),   Ubar = U + F0 Z^
       g = q1 C0^+ Kbar1(0) C0 Z^ + M_Y Y^ + int M_alpha alpha + int M_beta beta
           + N1 alpha(1) + N2 beta(0)

   with ``eq:N1``-``eq:MY`` except that A0 (not Ahat0) multiplies C0^+ Kbar in M_alpha,
   M_beta, M_Y, and Ubar = U + F0 Z^ (the print has Ubar = U - F0 Z^, which with
   Ahat0 = A0 - B0 F0 and F0 = 8.57e5 would feed back +F0 Z^ and destabilise Z^;
   see docs/controller.md).
4. Frequency-domain law ``eq:Us``/``eq:U`` in the scalar case: W0^+(s) C0 (sI - Ahat0)^-1
   = (s - Ahat0)/(C0 B0) * C0/(s - Ahat0) = 1/B0 exactly, so::

       U(t) = -F0 Z^(t) - (1/B0) (Omega * g)(t)

   and the target ODE becomes dZ^/dt = Ahat0 Z^ + ((1 - Omega) * g)(t). g is evaluated
   from the observer state at each step (equal to G(s) xi^(s) of ``eq:Gs`` for zero
   initial data of the target system).
5. Omega(s) = wc^2 / (s^2 + 2 zeta wc s + wc^2), realised exactly (zero-order hold on
   g) at the grid step; the cut-off is chosen so that ``eq:w``,
   |1 - Omega(jw)| < sqrt(w^2 + Ahat0^2) / (|C0| M_max) for all w, holds on a frequency
   grid (the paper's ``eq:omrgac`` does not satisfy it: see :func:`check_eq_w`).

Every step costs O(N): Z^ and g are linear functionals of the state, precomposed at
start-up into weight vectors (four dot products of length N+1 plus a 2-state filter).

Nothing here imports ROS.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from dcv_control.core import characteristic_kernel, design_cache
from dcv_control.core.controller_kernels import (
    ControllerKernels,
)
from dcv_control.core.estimate import EstimateLike
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import (
    DEFAULT_GAINS,
    PAPER_GAINS,
    Gains,
    KernelError,
    ModelError,
    SandwichedSystem,
    design_matrices,
)

__all__ = [
    "DEFAULT_OMEGA_C",
    "DEFAULT_ZETA",
    "KERNEL_RESIDUAL_LIMIT",
    "OMEGA_SAFETY",
    "PAPER_GAIN_PRESET",
    "TUNED_GAINS",
    "ComplexArray",
    "Controller",
    "ControllerDiagnostics",
    "ControllerError",
    "EqWCheck",
    "FloatArray",
    "LinearFunctional",
    "LowPassSpec",
    "MmaxResult",
    "TargetCoefficients",
    "best_target_rate",
    "check_eq_w",
    "compute_M_max",
    "first_transformation",
    "m_max_key",
    "omega_response",
    "paper_omega_c",
    "pde_target_rate",
    "precompose",
    "smallest_omega_c",
    "target_coefficients",
    "transfer_G",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: The default gains (:data:`dcv_control.core.model.DEFAULT_GAINS`).
TUNED_GAINS = DEFAULT_GAINS
#: The paper's Section 6 set (kept as a named preset; numerically unusable, see docs).
PAPER_GAIN_PRESET = PAPER_GAINS
#: Largest kernel relative residual accepted at start-up.
KERNEL_RESIDUAL_LIMIT = 1.0e-4
#: Default damping ratio of the second-order low-pass Omega(s).
DEFAULT_ZETA = 1.0
#: Safety factor applied to the smallest cut-off that satisfies eq:w.
OMEGA_SAFETY = 1.5
#: Default cut-off (rad/s): about 19 round-trip harmonics (spacing pi q1 = 1.55 rad/s for
#: the DCV), a tenth of the Nyquist frequency at dt = 10 ms. Raised if eq:w needs more.
DEFAULT_OMEGA_C = 30.0


class ControllerError(ModelError):
    """A controller argument or design quantity is outside the range the law supports."""


def _scalar(a: FloatArray | float) -> float:
    return float(np.asarray(a, dtype=np.float64).reshape(-1)[0])


@dataclass(frozen=True)
class TargetCoefficients:
    """Coefficients of the target ODE ``eq:ta1`` (scalar case, as re-derived).

    Attributes
    ----------
    x : (N+1,) nodes.
    M_alpha, M_beta : (N+1,) weights of int alpha, int beta in g.
    M_Y, N1, N2 : scalars of ``eq:N1``-``eq:MY``.
    kz : q1 C0^+ Kbar1(0) C0, the coefficient of Z^ in g.
    Ahat0, Ahat1 : closed-loop ODE matrices (1/s).
    """

    x: FloatArray
    M_alpha: FloatArray
    M_beta: FloatArray
    M_Y: float
    N1: float
    N2: float
    kz: float
    Ahat0: float
    Ahat1: float


def target_coefficients(
    system: SandwichedSystem, gains: Gains, kern: ControllerKernels
) -> TargetCoefficients:
    """M_alpha, M_beta, M_Y, N1, N2 (``eq:N1``-``eq:MY`` with A0 in place of Ahat0)."""
    s = system
    mats = design_matrices(s, gains)
    A0, C0, E0 = _scalar(s.A0), _scalar(s.C0), _scalar(s.E0)
    B1 = _scalar(s.B1)
    Ah0, Ah1 = _scalar(mats.Ahat0), _scalar(mats.Ahat1)
    ci = 1.0 / C0
    h = 1.0 / kern.N
    kb1p = np.gradient(kern.Kbar1, h, edge_order=2)
    kb2p = np.gradient(kern.Kbar2, h, edge_order=2)
    m_alpha = kern.Kbar4 + s.q1 * ci * kb1p - (A0 + s.c1) * ci * kern.Kbar1
    m_beta = kern.Kbar5 - s.q2 * ci * kb2p - (A0 + s.c2) * ci * kern.Kbar2
    m_y = ci * kern.Kbar3 * Ah1 + kern.Kbar6 - A0 * ci * kern.Kbar3
    n1 = ci * kern.Kbar3 * B1 - s.q1 * ci * kern.Kbar1[-1] + s.q2 * ci * kern.Kbar2[-1] * s.q
    n2 = E0 - s.q2 * ci * kern.Kbar2[0] + s.q1 * ci * kern.Kbar1[0] * s.p
    return TargetCoefficients(
        x=np.asarray(kern.x),
        M_alpha=m_alpha,
        M_beta=m_beta,
        M_Y=float(m_y),
        N1=float(n1),
        N2=float(n2),
        kz=float(s.q1 * ci * kern.Kbar1[0] * C0),
        Ahat0=Ah0,
        Ahat1=Ah1,
    )


def _trap(n_nodes: int, h: float) -> FloatArray:
    w = np.full(n_nodes, h)
    w[0] = w[-1] = 0.5 * h
    return w


def transfer_G(system: SandwichedSystem, tc: TargetCoefficients, omega: FloatArray) -> ComplexArray:
    """G(j omega) of ``eq:Gs`` (scalar case), trapezoid quadrature of the integrals.

    Parameters
    ----------
    system : coefficients (q1, q2, c1, c2, p, q, B1).
    tc : target coefficients.
    omega : (k,) angular frequencies (rad/s).

    Returns
    -------
    (k,) complex G(j omega) (units of 1/s, it multiplies xi^ = C0 Z^).
    """
    s_ = system
    sv = 1j * np.asarray(omega, dtype=np.float64)
    y = tc.x
    wq = _trap(y.size, 1.0 / (y.size - 1))
    ea = np.exp(-(s_.c1 + sv) / s_.q1)  # e^{-(c1+s)/q1}
    eb = np.exp(-(s_.c2 + sv) / s_.q2)
    hs = 1.0 - s_.p * s_.q * ea * eb
    B1 = _scalar(s_.B1)
    ym = ea * tc.M_Y * B1 / (sv - tc.Ahat1)
    out = np.empty(sv.size, dtype=np.complex128)
    chunk = max(1, 4_000_000 // y.size)
    for k0 in range(0, sv.size, chunk):
        ss = sv[k0 : k0 + chunk, None]
        phase_a = np.exp(-(s_.c1 + ss) * y[None, :] / s_.q1)
        phase_b = np.exp(-(s_.c2 + ss) * (1.0 - y[None, :]) / s_.q2)
        ia = phase_a @ (wq * tc.M_alpha)
        ib = s_.q * ea[k0 : k0 + chunk] * (phase_b @ (wq * tc.M_beta))
        out[k0 : k0 + chunk] = ia + ib
    bracket = ym + out + tc.N1 * ea + tc.N2 * s_.q * eb * ea
    # G multiplies xi^ = C0 Z^: its constant is kz / C0 = q1 C0^+ Kbar1(0) (eq:Gs)
    return np.asarray(tc.kz / _scalar(s_.C0) + bracket / hs, dtype=np.complex128)


@dataclass(frozen=True)
class MmaxResult:
    """M_max = sup |G(j omega)| and its convergence evidence.

    Attributes
    ----------
    M_max : the sup on the finest grid (1/s).
    omega_at_max : where it is attained (rad/s).
    omega_max : upper end of the grid (rad/s).
    n_points : number of grid points of the finest grid.
    coarse : M_max on the grid with half the points (same range).
    short : M_max on half the range (same spacing).
    asymptote : sup over one period of the non-decaying part of G (omega -> infinity).
    """

    M_max: float
    omega_at_max: float
    omega_max: float
    n_points: int
    coarse: float
    short: float
    asymptote: float


def compute_M_max(
    system: SandwichedSystem,
    tc: TargetCoefficients,
    *,
    periods: int = 40,
    points_per_period: int = 400,
) -> MmaxResult:
    """sup |G(j omega)| on a uniform grid over ``periods`` periods of the round trip.

    G is (for omega -> infinity) periodic with period 2 pi q1 q2 / (q1 + q2) (the
    round-trip resonance of 1/h(s)) plus terms that decay like 1/omega; the grid
    covers [0, periods * period] with ``points_per_period`` points per period. The
    asymptote (non-decaying part) is evaluated separately over one period.
    """
    if periods < 2 or points_per_period < 8:
        raise ControllerError(
            f"periods = {periods} must be >= 2 and points_per_period = {points_per_period} >= 8"
        )
    s_ = system
    period = 2.0 * math.pi / (1.0 / s_.q1 + 1.0 / s_.q2)
    n = periods * points_per_period + 1
    om = np.linspace(0.0, periods * period, n)
    mag = np.abs(transfer_G(system, tc, om))
    k = int(np.argmax(mag))
    coarse = float(np.max(mag[::2]))
    short = float(np.max(mag[: n // 2 + 1]))
    # non-decaying part: kz / C0 + (N1 e_a + N2 q e_a e_b)/h
    om1 = np.linspace(0.0, period, 4 * points_per_period + 1)
    sv = 1j * om1
    ea = np.exp(-(s_.c1 + sv) / s_.q1)
    eb = np.exp(-(s_.c2 + sv) / s_.q2)
    asym = tc.kz / _scalar(s_.C0) + (tc.N1 * ea + tc.N2 * s_.q * eb * ea) / (
        1.0 - s_.p * s_.q * ea * eb
    )
    return MmaxResult(
        M_max=float(mag[k]),
        omega_at_max=float(om[k]),
        omega_max=float(om[-1]),
        n_points=n,
        coarse=coarse,
        short=short,
        asymptote=float(np.max(np.abs(asym))),
    )


@dataclass(frozen=True)
class LowPassSpec:
    """Second-order low-pass Omega(s) = wc^2 / (s^2 + 2 zeta wc s + wc^2).

    Attributes
    ----------
    omega_c : cut-off (rad/s); None: ``DEFAULT_OMEGA_C``, or, if eq:w fails there,
        the smallest value on a geometric search that satisfies it times ``OMEGA_SAFETY``.
    zeta : damping ratio (> 0).
    """

    omega_c: float | None = None
    zeta: float = DEFAULT_ZETA

    def __post_init__(self) -> None:
        if not (math.isfinite(self.zeta) and self.zeta > 0.0):
            raise ControllerError(f"filter zeta = {self.zeta!r} must be a positive number")
        if self.omega_c is not None and not (math.isfinite(self.omega_c) and self.omega_c > 0.0):
            raise ControllerError(f"filter omega_c = {self.omega_c!r} must be positive")


def omega_response(omega: FloatArray, omega_c: float, zeta: float) -> ComplexArray:
    """Omega(j omega) of the second-order low-pass."""
    s = 1j * np.asarray(omega, dtype=np.float64)
    return np.asarray(omega_c**2 / (s * s + 2.0 * zeta * omega_c * s + omega_c**2))


@dataclass(frozen=True)
class EqWCheck:
    """eq:w on a frequency grid: margin = min over omega of rhs / |1 - Omega|.

    Attributes
    ----------
    holds : margin > 1 on the grid.
    margin : min rhs(omega) / |1 - Omega(j omega)| (> 1 means eq:w holds).
    omega_worst : where the margin is smallest (rad/s).
    omega_c, zeta : the filter.
    """

    holds: bool
    margin: float
    omega_worst: float
    omega_c: float
    zeta: float


def check_eq_w(
    M_max: float, Ahat0: float, C0: float, omega_c: float, zeta: float, n_points: int = 20001
) -> EqWCheck:
    """Check eq:w, |1 - Omega(jw)| < 1 / (M_max |C0 (jw - Ahat0)^-1|), on a log grid.

    The grid spans [1e-6, 1e4] x max(omega_c, |Ahat0|, C0 M_max) rad/s. Above it
    |1 - Omega| -> 1 and the right-hand side grows like w / (|C0| M_max), so the
    condition cannot fail there.
    """
    top = max(omega_c, abs(Ahat0), abs(C0) * M_max)
    om = np.geomspace(1.0e-6 * top, 1.0e4 * top, n_points)
    rhs = np.sqrt(om**2 + Ahat0**2) / (abs(C0) * M_max)
    lhs = np.abs(1.0 - omega_response(om, omega_c, zeta))
    ratio = rhs / np.maximum(lhs, 1e-300)
    k = int(np.argmin(ratio))
    return EqWCheck(
        holds=bool(ratio[k] > 1.0),
        margin=float(ratio[k]),
        omega_worst=float(om[k]),
        omega_c=float(omega_c),
        zeta=float(zeta),
    )


def paper_omega_c(M_max: float, Ahat0: float) -> float:
    """eq:omrgac: wc = 2 M_max - d0/M0 - sqrt(T0 rho)/M0 - F0/M0 = 2 M_max + Ahat0."""
    return 2.0 * M_max + Ahat0


def smallest_omega_c(M_max: float, Ahat0: float, C0: float, zeta: float) -> float:
    """Smallest cut-off (geometric search, ratio 1.02) with eq:w holding on the grid."""
    wc = max(1e-6, 0.1 * abs(C0) * M_max)
    for _ in range(2000):
        if check_eq_w(M_max, Ahat0, C0, wc, zeta, n_points=4001).holds:
            return wc
        wc *= 1.02
    raise ControllerError(f"no cut-off below {wc:.6g} rad/s satisfies eq:w (M_max = {M_max})")


@dataclass
class ControllerDiagnostics:
    """Start-up figures and run-time counters of a :class:`Controller`."""

    M_max: float
    M_max_result: MmaxResult
    omega_c: float
    zeta: float
    omega_c_paper: float
    eq_w: EqWCheck
    eq_w_paper: EqWCheck
    kernel_solve_time: float
    residuals: dict[str, float]
    nyquist: float
    nonfinite_count: int = 0
    saturated_count: int = 0
    steps: int = 0
    extra: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class LinearFunctional:
    """f(X, z, w, Y) = cX X + wz . z + ww . w + cY Y (the precomposed weights)."""

    cX: float
    wz: FloatArray
    ww: FloatArray
    cY: float

    def __call__(self, X: float, z: FloatArray, w: FloatArray, Y: float) -> float:
        return float(self.cX * X + self.cY * Y + self.wz @ z + self.ww @ w)


def _transform_matrices(kern: ControllerKernels) -> tuple[FloatArray, ...]:
    """Quadrature matrices T with (T v)_i = int_{x_i}^1 Kernel(x_i, y) v(y) dy (trapezoid)."""
    N = kern.N
    h = 1.0 / N
    W = np.triu(np.full((N + 1, N + 1), h))
    W[np.arange(N + 1), np.arange(N + 1)] = 0.5 * h
    W[:, N] = 0.5 * h
    W[N, N] = 0.0
    return (W * kern.K3, W * kern.J3, W * kern.K2, W * kern.J2)


def first_transformation(
    kern: ControllerKernels, z: FloatArray, w: FloatArray, Y: float
) -> tuple[FloatArray, FloatArray]:
    """alpha, beta of ``eq:contran1a``-``eq:contran1b`` on the nodes (O(N^2), for checks)."""
    TK3, TJ3, TK2, TJ2 = _transform_matrices(kern)
    alpha = z - TK3 @ z - TJ3 @ w - kern.gamma * Y
    beta = w - TK2 @ z - TJ2 @ w - kern.lam * Y
    return alpha, beta


def precompose(
    system: SandwichedSystem, kern: ControllerKernels, tc: TargetCoefficients
) -> tuple[LinearFunctional, LinearFunctional, LinearFunctional, LinearFunctional]:
    """Weights of Z^ (eq:contran2), g (eq:ta1), alpha(1) and beta(0) as state functionals."""
    N = kern.N
    h = 1.0 / N
    wq = _trap(N + 1, h)
    C0 = _scalar(system.C0)
    TK3, TJ3, TK2, TJ2 = _transform_matrices(kern)

    def integral_of(ua: FloatArray, ub: FloatArray) -> tuple[FloatArray, FloatArray, float]:
        """int ua alpha + int ub beta = az . z + aw . w + aY Y."""
        va, vb = wq * ua, wq * ub
        az = va - TK3.T @ va - TK2.T @ vb
        aw = vb - TJ3.T @ va - TJ2.T @ vb
        aY = -float(va @ kern.gamma) - float(vb @ kern.lam)
        return az, aw, aY

    zz, zw, zY = integral_of(np.asarray(kern.Kbar1), np.asarray(kern.Kbar2))
    Zf = LinearFunctional(cX=1.0, wz=zz / C0, ww=zw / C0, cY=(zY + kern.Kbar3) / C0)
    # alpha(1) = z(1) - gamma(1) Y ; beta(0) = w(0) - int K2(0,.) z - int J2(0,.) w - lam(0) Y
    e_last = np.zeros(N + 1)
    e_last[N] = 1.0
    e_first = np.zeros(N + 1)
    e_first[0] = 1.0
    a1f = LinearFunctional(cX=0.0, wz=e_last, ww=np.zeros(N + 1), cY=-float(kern.gamma[N]))
    b0f = LinearFunctional(cX=0.0, wz=-TK2[0].copy(), ww=e_first - TJ2[0], cY=-float(kern.lam[0]))
    gz, gw, gY = integral_of(tc.M_alpha, tc.M_beta)
    gf = LinearFunctional(
        cX=tc.kz * Zf.cX,
        wz=tc.kz * Zf.wz + gz + tc.N1 * a1f.wz + tc.N2 * b0f.wz,
        ww=tc.kz * Zf.ww + gw + tc.N1 * a1f.ww + tc.N2 * b0f.ww,
        cY=tc.kz * Zf.cY + gY + tc.M_Y + tc.N1 * a1f.cY + tc.N2 * b0f.cY,
    )
    for f in (Zf, gf, a1f, b0f):
        f.wz.setflags(write=False)
        f.ww.setflags(write=False)
    return Zf, gf, a1f, b0f


def _usable_kernels(
    kern: ControllerKernels, gains: Gains, N: int, check_residuals: bool
) -> dict[str, float]:
    """The kernels' relative residuals (if checked); KernelError if they are not usable."""
    arrays = (kern.Kbar1, kern.Kbar2, kern.Kbar4, kern.Kbar5, kern.gamma, kern.lam)
    finite = all(bool(np.all(np.isfinite(a))) for a in arrays) and all(
        math.isfinite(v) for v in (kern.Kbar3, kern.Kbar6)
    )
    residuals = _cached_residuals(kern) if (check_residuals and finite) else {}
    worst = max(residuals.values()) if residuals else (0.0 if finite else math.inf)
    if not finite or worst > KERNEL_RESIDUAL_LIMIT:
        raise KernelError(
            f"controller kernels for F1 = {_scalar(gains.F1):.6g} are not usable on "
            f"N = {N}: |Kbar3| = {abs(kern.Kbar3):.3g}, max|Kbar1| = "
            f"{float(np.max(np.abs(kern.Kbar1))):.3g}, worst relative residual "
            f"{worst:.3g} > {KERNEL_RESIDUAL_LIMIT:g} (the Volterra equations "
            "eq:barK1-eq:barK2 grow like exp(max|kernel| y); use a moderate F1)"
        )
    return residuals


def _paper_filter_check(M_max: float, Ah0: float, C0: float) -> tuple[float, EqWCheck]:
    """The paper's cut-off ``eq:omrgac`` and whether it satisfies ``eq:w``."""
    wc_paper = paper_omega_c(M_max, Ah0)
    zeta_p = 1.0 / math.sqrt(2.0)
    if wc_paper > 0.0:
        return wc_paper, check_eq_w(M_max, Ah0, C0, wc_paper, zeta_p)
    return wc_paper, EqWCheck(False, math.nan, math.nan, wc_paper, zeta_p)  # no valid cut-off


class Controller:
    """The output-feedback law U = -F0 Z^ - (1/B0) (Omega * g), one call per control period.

    Parameters
    ----------
    system : sandwiched-system coefficients (n = m = 1, q1 = q2).
    grid : characteristic grid (N cells, step dt).
    gains : F0, F1 are used (L0, L1 are the observer's); must pass
        :func:`dcv_control.core.model.design_matrices`.
    filter : :class:`LowPassSpec` (default: second order, zeta = 1, cut-off
        ``DEFAULT_OMEGA_C`` if eq:w holds there), or the string ``"none"`` for
        Omega = 1 (the static law U = -F0 Z^ - g / B0).
    saturation : optional |U| limit (N); the output is clipped and counted.
    check_residuals : compute the kernel residuals at start-up and refuse the design if
        any exceeds ``KERNEL_RESIDUAL_LIMIT`` (costs about 1.5 s at N = 2028; cached).
    period : time between two calls of :meth:`force` (s, ``controller.period``; default
        ``grid.dt``): the filter Omega is discretised exactly (zero-order hold of g) at it.

    Raises
    ------
    GainError
        If a gain makes Ahat0 or Ahat1 (or Abar0, Abar1) non-Hurwitz.
    KernelError
        If the kernels cannot be solved accurately (e.g. the paper's F1 = -2.9e6, whose
        Kbar Volterra equations overflow).
    ControllerError
        For a bad filter or saturation argument.
    """

    def __init__(
        self,
        system: SandwichedSystem,
        grid: CharacteristicGrid,
        gains: Gains,
        *,
        filter: LowPassSpec | str | None = None,
        saturation: float | None = None,
        check_residuals: bool = True,
        period: float | None = None,
    ) -> None:
        if saturation is not None and not (math.isfinite(saturation) and saturation > 0.0):
            raise ControllerError(f"saturation = {saturation!r} must be a positive force (N)")
        if not (math.isfinite(grid.dt) and grid.dt > 0.0):
            raise ControllerError(f"grid.dt = {grid.dt!r} must be positive")
        mats = design_matrices(system, gains)
        h = grid.dt if period is None else float(period)
        if not (math.isfinite(h) and h >= grid.dt * (1.0 - 1e-9)):
            raise ControllerError(f"controller.period = {period!r} s must be >= grid.dt")
        #: Time between two calls of :meth:`force` (s): the filter's sampling period.
        self.period = h
        self.system = system
        self.grid = grid
        self.gains = gains
        self.saturation = saturation
        self.F0 = _scalar(gains.F0)
        self.B0 = _scalar(system.B0)
        t0 = time.perf_counter()
        kern = design_cache.controller_kernels(system, gains, grid.N)
        solve_time = time.perf_counter() - t0
        residuals = _usable_kernels(kern, gains, grid.N, check_residuals)
        self.kernels = kern
        self.target = target_coefficients(system, gains, kern)
        self.Zf, self.gf, self.alpha1f, self.beta0f = cached_precompose(system, kern, self.target)
        # the z and w weights of (Z^, g) stacked: one compiled pass per step (no BLAS threads)
        self._Wz = np.ascontiguousarray(np.stack([self.Zf.wz, self.gf.wz]))
        self._Ww = np.ascontiguousarray(np.stack([self.Zf.ww, self.gf.ww]))
        self._compiled = characteristic_kernel.AVAILABLE
        characteristic_kernel.warm_up()
        mres = _cached(
            _MMAX_CACHE,
            m_max_key(system, self.target),
            lambda: cached_m_max(system, self.target),
        )
        Ah0, C0 = _scalar(mats.Ahat0), _scalar(system.C0)
        wc_paper, eqw_paper = _paper_filter_check(mres.M_max, Ah0, C0)
        wc, zeta, eqw = self._filter_design(filter, mres.M_max, Ah0, C0)
        self._xf = np.zeros(2)
        # the filter update x_f <- Ad x_f + Bd g as Python floats (one step is a few flops)
        self._filter_coefficients = (*self._Ad.ravel().tolist(), *self._Bd.tolist())
        self.omega_c = wc
        self.zeta = zeta
        self.diagnostics = ControllerDiagnostics(
            M_max=mres.M_max,
            M_max_result=mres,
            omega_c=wc,
            zeta=zeta,
            omega_c_paper=wc_paper,
            eq_w=eqw,
            eq_w_paper=eqw_paper,
            kernel_solve_time=kern.solve_time,
            residuals=residuals,
            nyquist=math.pi / h,
        )
        self.diagnostics.extra["kernel_lookup_time"] = solve_time
        self.last_g = 0.0
        self.last_Z = 0.0

    def _filter_design(
        self, filter: LowPassSpec | str | None, M_max: float, Ah0: float, C0: float
    ) -> tuple[float, float, EqWCheck]:
        """(omega_c, zeta, eq:w check) of the low-pass Omega; sets its exact zero-order-hold
        discretisation ``_Ad``, ``_Bd`` at the control period (``_direct`` for Omega = 1)."""
        if isinstance(filter, str):
            if filter != "none":
                raise ControllerError(f"filter = {filter!r} must be a LowPassSpec or 'none'")
            spec: LowPassSpec | None = None
        else:
            spec = filter if filter is not None else LowPassSpec()
        if spec is None:
            self._Ad = np.zeros((2, 2))
            self._Bd = np.zeros(2)
            self._direct = True
            return math.inf, 1.0, EqWCheck(True, math.inf, 0.0, math.inf, 1.0)
        zeta = spec.zeta
        if spec.omega_c is not None:
            wc = spec.omega_c
        elif check_eq_w(M_max, Ah0, C0, DEFAULT_OMEGA_C, zeta).holds:
            wc = DEFAULT_OMEGA_C
        else:
            wc = OMEGA_SAFETY * cached_smallest_omega_c(M_max, Ah0, C0, zeta)
        Af = np.array([[0.0, 1.0], [-(wc**2), -2.0 * zeta * wc]])
        Bf = np.array([0.0, wc**2])
        # exact zero-order-hold discretisation via the augmented exponential
        aug = np.zeros((3, 3))
        aug[:2, :2] = Af * self.period
        aug[:2, 2] = Bf * self.period
        ex = cached_expm(aug)
        self._Ad = ex[:2, :2].copy()
        self._Bd = ex[:2, 2].copy()
        self._direct = False
        return wc, zeta, check_eq_w(M_max, Ah0, C0, wc, zeta)

    def reset(self) -> None:
        """Zero the filter state and the counters."""
        self._xf[:] = 0.0
        self.diagnostics.nonfinite_count = 0
        self.diagnostics.saturated_count = 0
        self.diagnostics.steps = 0

    def transformed(self, est: EstimateLike) -> tuple[float, float]:
        """(Z^, g) of the state (no side effects)."""
        X, Y = float(est.X), float(est.Y)
        z = np.asarray(est.z, dtype=np.float64)
        w = np.asarray(est.w, dtype=np.float64)
        return self.Zf(X, z, w, Y), self.gf(X, z, w, Y)

    def force(self, est: EstimateLike) -> float:
        """U_k (N) from the state at t_k; advances the filter state by one period.

        U_k = -F0 Z^_k - (1/B0) y_k with y_k the filter output at t_k (strictly proper:
        it depends on g_{k-1}, g_{k-2}, ...), then x_f <- Ad x_f + Bd g_k. With
        ``filter="none"`` y_k = g_k. Never returns a non-finite value: if U_k is not
        finite, 0.0 is returned, the filter state is reset to zero and
        ``diagnostics.nonfinite_count`` is incremented.

        Raises
        ------
        ControllerError
            If z or w does not have shape (N+1,).
        """
        n_nodes = self.grid.N + 1
        z = est.z
        w = est.w
        if type(z) is not np.ndarray or z.dtype != np.float64:
            z = np.asarray(z, dtype=np.float64)
        if type(w) is not np.ndarray or w.dtype != np.float64:
            w = np.asarray(w, dtype=np.float64)
        if z.shape != (n_nodes,) or w.shape != (n_nodes,):
            raise ControllerError(
                f"estimate z, w must have shape ({n_nodes},), got {z.shape}, {w.shape}"
            )
        X, Y = float(est.X), float(est.Y)
        # the functionals Zf, gf evaluated together (the same sums, grouped in two products)
        Zf, gf = self.Zf, self.gf
        if self._compiled:
            Zs, gs = characteristic_kernel.weighted_sums(self._Wz, self._Ww, z, w)
        else:
            Zz, gz = (self._Wz @ z).tolist()
            Zw, gw = (self._Ww @ w).tolist()
            Zs, gs = Zz + Zw, gz + gw
        Z = Zf.cX * X + Zf.cY * Y + Zs
        g = gf.cX * X + gf.cY * Y + gs
        self.last_g, self.last_Z = g, Z
        if self._direct:
            yk = g
        else:
            xf = self._xf
            f0, f1 = xf.tolist()
            a00, a01, a10, a11, b0, b1 = self._filter_coefficients
            yk = f0
            xf[:] = (a00 * f0 + a01 * f1 + b0 * g, a10 * f0 + a11 * f1 + b1 * g)
        U = -self.F0 * Z - yk / self.B0
        self.diagnostics.steps += 1
        if not math.isfinite(U):
            self.diagnostics.nonfinite_count += 1
            self._xf[:] = 0.0
            return 0.0
        if self.saturation is not None and abs(U) > self.saturation:
            self.diagnostics.saturated_count += 1
            U = math.copysign(self.saturation, U)
        return float(U)


# ------------------------------------------------------------ disk-cached design steps


def cached_precompose(
    system: SandwichedSystem, kern: ControllerKernels, tc: TargetCoefficients
) -> tuple[LinearFunctional, LinearFunctional, LinearFunctional, LinearFunctional]:
    """:func:`precompose`, cached on disk (O(N) numbers)."""
    C0 = float(np.asarray(system.C0, dtype=np.float64).reshape(-1)[0])
    parts = (
        dataclasses.astuple(kern.key),
        C0,
        (tc.M_alpha, tc.M_beta, tc.M_Y, tc.N1, tc.N2, tc.kz),
    )
    tags = ("Z", "g", "a1", "b0")

    def build() -> design_cache.Arrays:
        fs = precompose(system, kern, tc)
        out: design_cache.Arrays = {"scalars": np.array([v for f in fs for v in (f.cX, f.cY)])}
        for tag, f in zip(tags, fs, strict=True):
            out[f"{tag}_wz"], out[f"{tag}_ww"] = f.wz, f.ww
        return out

    got = design_cache.cached_arrays("controller-weights", parts, build)
    sc = got["scalars"]
    Zf, gf, a1f, b0f = (
        LinearFunctional(
            cX=float(sc[2 * i]), wz=got[f"{t}_wz"], ww=got[f"{t}_ww"], cY=float(sc[2 * i + 1])
        )
        for i, t in enumerate(tags)
    )
    return Zf, gf, a1f, b0f


def cached_m_max(system: SandwichedSystem, tc: TargetCoefficients) -> MmaxResult:
    """:func:`compute_M_max` (default grid), cached on disk."""

    def build() -> design_cache.Arrays:
        r = compute_M_max(system, tc)
        values = (r.M_max, r.omega_at_max, r.omega_max, r.coarse, r.short, r.asymptote)
        return {"values": np.array(values), "n_points": np.array([r.n_points])}

    got = design_cache.cached_arrays("controller-m-max", m_max_key(system, tc), build)
    v = [float(x) for x in got["values"]]
    return MmaxResult(
        M_max=v[0],
        omega_at_max=v[1],
        omega_max=v[2],
        n_points=int(got["n_points"][0]),
        coarse=v[3],
        short=v[4],
        asymptote=v[5],
    )


def cached_smallest_omega_c(M_max: float, Ahat0: float, C0: float, zeta: float) -> float:
    """:func:`smallest_omega_c`, cached on disk (rad/s)."""

    def build() -> design_cache.Arrays:
        return {"omega_c": np.array([smallest_omega_c(M_max, Ahat0, C0, zeta)])}

    parts = (float(M_max), float(Ahat0), float(C0), float(zeta))
    return float(design_cache.cached_arrays("controller-omega-c", parts, build)["omega_c"][0])


def cached_expm(a: FloatArray) -> FloatArray:
    """``scipy.linalg.expm(a)``, cached on disk (the exact array; a warm start of a node
    does not import ``scipy.linalg``, about 0.15 s)."""

    def build() -> design_cache.Arrays:
        import scipy.linalg

        return {"expm": np.asarray(scipy.linalg.expm(a), dtype=np.float64)}

    return design_cache.cached_arrays("expm", (np.asarray(a, dtype=np.float64),), build)["expm"]


_RESIDUAL_CACHE: dict[object, dict[str, float]] = {}
#: M_max (the frequency sweep of eq:Gs, about 2 s) per :func:`m_max_key`.
_MMAX_CACHE: dict[object, MmaxResult] = {}
_CACHE_SIZE = 16
T = TypeVar("T")


def m_max_key(system: SandwichedSystem, tc: TargetCoefficients) -> tuple[object, ...]:
    """Everything :func:`compute_M_max` reads: the PDE scalars, B1 and the target's
    coefficients (the arrays by their bytes), so that equal keys give equal M_max."""
    s = system
    scalars = (s.q1, s.q2, s.c1, s.c2, s.p, s.q, _scalar(s.B1))
    target = (tc.M_Y, tc.N1, tc.N2, tc.kz, tc.Ahat1)
    arrays = tuple(np.ascontiguousarray(a).tobytes() for a in (tc.x, tc.M_alpha, tc.M_beta))
    return (*scalars, *target, *arrays)


def _cached(cache: dict[object, T], key: object, compute: Callable[[], T]) -> T:
    """``cache[key]``, computed on a miss (the cache is cleared when it is full)."""
    hit = cache.get(key)
    if hit is None:
        hit = compute()
        if len(cache) >= _CACHE_SIZE:
            cache.clear()
        cache[key] = hit
    return hit


def _cached_residuals(kern: ControllerKernels) -> dict[str, float]:
    hit: dict[str, float] = _cached(
        _RESIDUAL_CACHE, kern.key, lambda: design_cache.kernel_residuals(kern)
    )
    return dict(hit)


def best_target_rate(system: SandwichedSystem, gains: Gains) -> float:
    """min(ODE rates, (c1/q1 + c2/q2 - ln|pq|) / (1/q1 + 1/q2)) (1/s): the target's decay."""
    mats = design_matrices(system, gains)
    ode = min(
        -float(np.max(np.linalg.eigvals(mats.Ahat0).real)),
        -float(np.max(np.linalg.eigvals(mats.Ahat1).real)),
    )
    return min(ode, pde_target_rate(system))


def pde_target_rate(system: SandwichedSystem) -> float:
    """(c1/q1 + c2/q2 - ln|pq|) / (1/q1 + 1/q2) (1/s): the bound no gain can move."""
    s = system
    return (s.c1 / s.q1 + s.c2 / s.q2 - math.log(abs(s.p * s.q))) / (1.0 / s.q1 + 1.0 / s.q2)
