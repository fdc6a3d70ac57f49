"""The precomputed scalars of one characteristic-grid step (scalar case n = m = 1).

:class:`StepCoefficients` checks a system/grid pair against the scheme of
:mod:`dcv_control.core.discretisation` and holds every exponential and determinant of one
step, so that the hot loop does no ``expm``; :func:`coefficients_for` caches them by the
identity of the pair.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import SandwichedSystem
from dcv_control.core.sandwich_state import DiscretisationError

__all__ = [
    "CFL_RELATIVE_TOLERANCE",
    "SPEED_RELATIVE_TOLERANCE",
    "StepCoefficients",
    "coefficients_for",
]

#: Largest allowed relative difference |q1 - q2| / q1 for the characteristic grid.
SPEED_RELATIVE_TOLERANCE = 1.0e-12
#: Largest allowed relative mismatch |q1 dt - dx| / dx.
CFL_RELATIVE_TOLERANCE = 1.0e-9


def _phi12(a: float) -> tuple[float, float]:
    """phi1(a) = (e^a - 1)/a and phi2(a) = (e^a - 1 - a)/a^2, accurate for small |a|."""
    if abs(a) < 1.0e-4:
        phi1 = 1.0 + a / 2.0 + a * a / 6.0 + a**3 / 24.0
        phi2 = 0.5 + a / 6.0 + a * a / 24.0 + a**3 / 120.0
        return phi1, phi2
    em1 = math.expm1(a)
    phi1 = em1 / a
    phi2 = (em1 - a) / (a * a)
    return phi1, phi2


@dataclass(frozen=True)
class StepCoefficients:
    """Precomputed scalars of one step of :func:`sandwich_step` (scalar case n = m = 1).

    Attributes
    ----------
    N : number of cells; arrays have N + 1 nodes.
    dt : step (s).
    p, q, C0, E0, B0, C1, B1 : plant coefficients as floats.
    a1, a2 : c1 dt / 2, c2 dt / 2 (trapezoid weights of the in-domain coupling).
    inv_det : 1 / (1 + a1 + a2), inverse determinant of the per-node implicit 2x2 system.
    half_dt : dt / 2 (source weight).
    eA0, W0_0, W1_0 : X update X' = eA0 X + W0_0 g(t_k) + W1_0 g(t_{k+1}).
    eA1, W0_1, W1_1 : Y update, same form.
    det0, det1 : determinants of the boundary 2x2 systems at x = 0 and x = 1.
    uncoupled : True if c1 = c2 = 0 (pure shift).
    """

    N: int
    dt: float
    p: float
    q: float
    C0: float
    E0: float
    B0: float
    C1: float
    B1: float
    a1: float
    a2: float
    inv_det: float
    half_dt: float
    eA0: float
    W0_0: float
    W1_0: float
    eA1: float
    W0_1: float
    W1_1: float
    det0: float
    det1: float
    uncoupled: bool

    @classmethod
    def from_system(cls, system: SandwichedSystem, grid: CharacteristicGrid) -> StepCoefficients:
        """Check the system/grid pair and precompute all step coefficients.

        Raises
        ------
        DiscretisationError
            If n != 1 or m != 1, if q1 != q2 (to ``SPEED_RELATIVE_TOLERANCE``), if
            q1 dt != dx (to ``CFL_RELATIVE_TOLERANCE``), or if N < 2.
        """
        if system.n != 1 or system.m != 1:
            raise DiscretisationError(
                f"the characteristic-grid step supports n = m = 1 only (got n = {system.n}, "
                f"m = {system.m})"
            )
        if abs(system.q1 - system.q2) > SPEED_RELATIVE_TOLERANCE * abs(system.q1):
            raise DiscretisationError(
                f"q1 = {system.q1!r} and q2 = {system.q2!r} must be equal (relative tolerance "
                f"{SPEED_RELATIVE_TOLERANCE:g}) for a shared characteristic grid"
            )
        if grid.N < 2:
            raise DiscretisationError(f"grid.N = {grid.N} must be at least 2")
        if abs(system.q1 * grid.dt - grid.dx) > CFL_RELATIVE_TOLERANCE * grid.dx:
            raise DiscretisationError(
                f"q1 dt = {system.q1 * grid.dt!r} must equal dx = {grid.dx!r} (relative "
                f"tolerance {CFL_RELATIVE_TOLERANCE:g}); build the grid from this system"
            )
        dt = float(grid.dt)
        a1 = 0.5 * system.c1 * dt
        a2 = 0.5 * system.c2 * dt
        det = 1.0 + a1 + a2
        A0 = float(system.A0[0, 0])
        A1 = float(system.A1[0, 0])
        eA0 = math.exp(A0 * dt)
        eA1 = math.exp(A1 * dt)
        p01, p02 = _phi12(A0 * dt)
        p11, p12 = _phi12(A1 * dt)
        W1_0, W0_0 = dt * p02, dt * (p01 - p02)
        W1_1, W0_1 = dt * p12, dt * (p11 - p12)
        p = float(system.p)
        q = float(system.q)
        C0 = float(system.C0[0, 0])
        E0 = float(system.E0[0, 0])
        B0 = float(system.B0[0, 0])
        C1 = float(system.C1[0, 0])
        B1 = float(system.B1[0, 0])
        det0 = (1.0 + a2 + a2 * p) + a2 * C0 * W1_0 * E0
        det1 = (1.0 + a1 + a1 * q) + a1 * C1 * W1_1 * B1
        for name, value in (("det0", det0), ("det1", det1)):
            if not (math.isfinite(value) and abs(value) > 1.0e-300):
                raise DiscretisationError(f"boundary system {name} = {value!r} is singular")
        return cls(
            N=int(grid.N),
            dt=dt,
            p=p,
            q=q,
            C0=C0,
            E0=E0,
            B0=B0,
            C1=C1,
            B1=B1,
            a1=a1,
            a2=a2,
            inv_det=1.0 / det,
            half_dt=0.5 * dt,
            eA0=eA0,
            W0_0=W0_0,
            W1_0=W1_0,
            eA1=eA1,
            W0_1=W0_1,
            W1_1=W1_1,
            det0=det0,
            det1=det1,
            uncoupled=(a1 == 0.0 and a2 == 0.0),
        )


_COEFF_CACHE: dict[tuple[int, int], tuple[SandwichedSystem, CharacteristicGrid, StepCoefficients]]
_COEFF_CACHE = {}
_COEFF_CACHE_SIZE = 16


def coefficients_for(system: SandwichedSystem, grid: CharacteristicGrid) -> StepCoefficients:
    """:meth:`StepCoefficients.from_system`, cached by the identity of (system, grid)."""
    key = (id(system), id(grid))
    hit = _COEFF_CACHE.get(key)
    if hit is not None and hit[0] is system and hit[1] is grid:
        return hit[2]
    coeffs = StepCoefficients.from_system(system, grid)
    if len(_COEFF_CACHE) >= _COEFF_CACHE_SIZE:
        _COEFF_CACHE.pop(next(iter(_COEFF_CACHE)))
    _COEFF_CACHE[key] = (system, grid, coeffs)
    return coeffs
