"""The low-pass Omega(s) of the paper's law: eq:w, the cut-off, the exact discretisation.

Omega(s) = wc^2 / (s^2 + 2 zeta wc s + wc^2) (:class:`LowPassSpec`, :func:`omega_response`);
the condition ``eq:w`` on a frequency grid (:func:`check_eq_w`), the paper's cut-off
``eq:omrgac`` (:func:`paper_omega_c`) and the smallest one that satisfies ``eq:w``
(:func:`smallest_omega_c`); :func:`design_filter` picks the cut-off and discretises Omega
exactly (zero-order hold of g) at the control period. Used by
:class:`dcv_control.core.controller.Controller` at design time.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dcv_control.core import design_cache
from dcv_control.core.controller_target import ComplexArray, ControllerError, FloatArray

__all__ = [
    "DEFAULT_OMEGA_C",
    "DEFAULT_ZETA",
    "OMEGA_SAFETY",
    "EqWCheck",
    "FilterDesign",
    "LowPassSpec",
    "cached_expm",
    "cached_smallest_omega_c",
    "check_eq_w",
    "design_filter",
    "omega_response",
    "paper_filter_check",
    "paper_omega_c",
    "smallest_omega_c",
]

#: Default damping ratio of the second-order low-pass Omega(s).
DEFAULT_ZETA = 1.0
#: Safety factor applied to the smallest cut-off that satisfies eq:w.
OMEGA_SAFETY = 1.5
#: Default cut-off (rad/s): about 19 round-trip harmonics (spacing pi q1 = 1.55 rad/s for
#: the DCV), a tenth of the Nyquist frequency at dt = 10 ms. Raised if eq:w needs more.
DEFAULT_OMEGA_C = 30.0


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


def cached_smallest_omega_c(M_max: float, Ahat0: float, C0: float, zeta: float) -> float:
    """:func:`smallest_omega_c`, cached on disk (rad/s)."""

    def build() -> design_cache.Arrays:
        return {"omega_c": np.array([smallest_omega_c(M_max, Ahat0, C0, zeta)])}

    parts = (float(M_max), float(Ahat0), float(C0), float(zeta))
    return float(design_cache.cached_arrays("controller-omega-c", parts, build)["omega_c"][0])


def cached_expm(a: FloatArray) -> FloatArray:
    """``scipy.linalg.expm(a)``, cached on disk (the exact array; a warm start of a node
    does not import ``scipy.linalg``, kept off a warm start)."""

    def build() -> design_cache.Arrays:
        import scipy.linalg

        return {"expm": np.asarray(scipy.linalg.expm(a), dtype=np.float64)}

    return design_cache.cached_arrays("expm", (np.asarray(a, dtype=np.float64),), build)["expm"]


def paper_filter_check(M_max: float, Ah0: float, C0: float) -> tuple[float, EqWCheck]:
    """The paper's cut-off ``eq:omrgac`` and whether it satisfies ``eq:w``."""
    wc_paper = paper_omega_c(M_max, Ah0)
    zeta_p = 1.0 / math.sqrt(2.0)
    if wc_paper > 0.0:
        return wc_paper, check_eq_w(M_max, Ah0, C0, wc_paper, zeta_p)
    return wc_paper, EqWCheck(False, math.nan, math.nan, wc_paper, zeta_p)  # no valid cut-off


@dataclass(frozen=True)
class FilterDesign:
    """The low-pass Omega of a controller and its discretisation at the control period.

    Attributes
    ----------
    omega_c : cut-off (rad/s; inf for Omega = 1).
    zeta : damping ratio.
    eq_w : the check of eq:w at (omega_c, zeta).
    Ad, Bd : (2, 2), (2,) exact zero-order-hold discretisation x_f <- Ad x_f + Bd g
        (zeros for Omega = 1).
    direct : Omega = 1 (the law's output is g itself, no filter state).
    """

    omega_c: float
    zeta: float
    eq_w: EqWCheck
    Ad: FloatArray
    Bd: FloatArray
    direct: bool


def design_filter(
    filter: LowPassSpec | str | None, M_max: float, Ah0: float, C0: float, period: float
) -> FilterDesign:
    """(omega_c, zeta, eq:w check) of the low-pass Omega and its exact zero-order-hold
    discretisation ``Ad``, ``Bd`` at the control period ``period`` (s); ``direct`` for
    Omega = 1 (``filter="none"``).

    Raises
    ------
    ControllerError
        If ``filter`` is a string other than ``"none"``, or no cut-off satisfies eq:w.
    """
    if isinstance(filter, str):
        if filter != "none":
            raise ControllerError(f"filter = {filter!r} must be a LowPassSpec or 'none'")
        spec: LowPassSpec | None = None
    else:
        spec = filter if filter is not None else LowPassSpec()
    if spec is None:
        eqw = EqWCheck(True, math.inf, 0.0, math.inf, 1.0)
        return FilterDesign(math.inf, 1.0, eqw, np.zeros((2, 2)), np.zeros(2), True)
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
    aug[:2, :2] = Af * period
    aug[:2, 2] = Bf * period
    ex = cached_expm(aug)
    Ad = ex[:2, :2].copy()
    Bd = ex[:2, 2].copy()
    return FilterDesign(wc, zeta, check_eq_w(M_max, Ah0, C0, wc, zeta), Ad, Bd, False)
