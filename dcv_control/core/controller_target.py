"""The target system of the paper's law and its transfer function (design, scalar case).

The coefficients of the target ODE ``eq:ta1`` (:func:`target_coefficients`, ``eq:N1``-
``eq:MY`` as re-derived in ``docs/controller.md``), G(j omega) of ``eq:Gs``
(:func:`transfer_G`), M_max = sup |G| with its convergence evidence (:func:`compute_M_max`,
cached on disk by :func:`cached_m_max`), and the decay rates the target can reach
(:func:`best_target_rate`, :func:`pde_target_rate`). Used by
:class:`dcv_control.core.controller.Controller` at design time.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dcv_control.core import design_cache
from dcv_control.core.controller_kernels import ControllerKernels
from dcv_control.core.model import Gains, ModelError, SandwichedSystem, design_matrices

__all__ = [
    "ComplexArray",
    "ControllerError",
    "FloatArray",
    "MmaxResult",
    "TargetCoefficients",
    "best_target_rate",
    "cached_m_max",
    "compute_M_max",
    "m_max_key",
    "pde_target_rate",
    "target_coefficients",
    "transfer_G",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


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


def m_max_key(system: SandwichedSystem, tc: TargetCoefficients) -> tuple[object, ...]:
    """Everything :func:`compute_M_max` reads: the PDE scalars, B1 and the target's
    coefficients (the arrays by their bytes), so that equal keys give equal M_max."""
    s = system
    scalars = (s.q1, s.q2, s.c1, s.c2, s.p, s.q, _scalar(s.B1))
    target = (tc.M_Y, tc.N1, tc.N2, tc.kz, tc.Ahat1)
    arrays = tuple(np.ascontiguousarray(a).tobytes() for a in (tc.x, tc.M_alpha, tc.M_beta))
    return (*scalars, *target, *arrays)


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
