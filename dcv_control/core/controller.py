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

The design is in parts: the target system, G(s) and M_max
(:mod:`~dcv_control.core.controller_target`), the low-pass Omega and eq:w
(:mod:`~dcv_control.core.controller_filter`), the state functionals
(:mod:`~dcv_control.core.controller_weights`); this module builds the law from them, runs
it (:class:`Controller`) and keeps every name importable from here.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from dcv_control.core import characteristic_kernel, paper_design_cache
from dcv_control.core.controller_filter import (
    DEFAULT_OMEGA_C,
    DEFAULT_ZETA,
    OMEGA_SAFETY,
    EqWCheck,
    LowPassSpec,
    cached_expm,
    cached_smallest_omega_c,
    check_eq_w,
    design_filter,
    omega_response,
    paper_filter_check,
    paper_omega_c,
    smallest_omega_c,
)
from dcv_control.core.controller_kernels import ControllerKernels
from dcv_control.core.controller_target import (
    ComplexArray,
    ControllerError,
    FloatArray,
    MmaxResult,
    TargetCoefficients,
    _scalar,
    best_target_rate,
    cached_m_max,
    compute_M_max,
    m_max_key,
    pde_target_rate,
    target_coefficients,
    transfer_G,
)
from dcv_control.core.controller_weights import (
    LinearFunctional,
    cached_precompose,
    first_transformation,
    precompose,
)
from dcv_control.core.estimate import EstimateLike
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import (
    DEFAULT_GAINS,
    PAPER_GAINS,
    Gains,
    KernelError,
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
    "cached_expm",
    "cached_m_max",
    "cached_precompose",
    "cached_smallest_omega_c",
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


#: The default gains (:data:`dcv_control.core.model.DEFAULT_GAINS`).
TUNED_GAINS = DEFAULT_GAINS
#: The paper's Section 6 set (kept as a named preset; numerically unusable, see docs).
PAPER_GAIN_PRESET = PAPER_GAINS
#: Largest kernel relative residual accepted at start-up.
KERNEL_RESIDUAL_LIMIT = 1.0e-4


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
        any exceeds ``KERNEL_RESIDUAL_LIMIT`` (an O(N^2) quadrature; cached).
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
        kern = paper_design_cache.controller_kernels(system, gains, grid.N)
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
        wc_paper, eqw_paper = paper_filter_check(mres.M_max, Ah0, C0)
        fd = design_filter(filter, mres.M_max, Ah0, C0, self.period)
        wc, zeta, eqw = fd.omega_c, fd.zeta, fd.eq_w
        # the exact zero-order-hold discretisation of Omega (``_direct``: Omega = 1)
        self._Ad, self._Bd, self._direct = fd.Ad, fd.Bd, fd.direct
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


_RESIDUAL_CACHE: dict[object, dict[str, float]] = {}
#: M_max (the frequency sweep of eq:Gs, the costly part of a cold design) per :func:`m_max_key`.
_MMAX_CACHE: dict[object, MmaxResult] = {}
_CACHE_SIZE = 16
T = TypeVar("T")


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
        _RESIDUAL_CACHE, kern.key, lambda: paper_design_cache.kernel_residuals(kern)
    )
    return dict(hit)
