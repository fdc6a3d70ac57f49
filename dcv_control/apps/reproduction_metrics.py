"""The metrics of the reproduction study: decimation and force tail of a run, the
energy crossing time t* and tail ratio, the amplitude fits (affine b_L, quadratic
energy), sample statistics and the open/closed comparison of a configuration."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.reproduction_cases import (
    BASE_A_D,
    DECIMATE,
    U_TAIL_FRACTION,
    U_TAIL_S,
    Trace,
)
from dcv_control.core.model import PAYLOAD_TOLERANCE_M

__all__ = [
    "PairMetrics",
    "Stats",
    "affine_residual",
    "crossing_amplitude",
    "decimation_indices",
    "eval_quadratic",
    "fit_amplitude",
    "pair_metrics",
    "quadratic_in_amplitude",
    "stats",
    "tail_max_abs",
    "tail_mean_ratio",
    "time_below",
]

FloatArray = NDArray[np.float64]


def decimation_indices(n: int, every: int = DECIMATE) -> NDArray[np.intp]:
    """Every ``every``-th of ``n`` sample indices, the last one always included."""
    idx = np.arange(0, n, every)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def tail_max_abs(t: FloatArray, x: FloatArray) -> float:
    """max |x| over the last min(U_TAIL_S, U_TAIL_FRACTION t_end) seconds."""
    tail = t >= t[-1] - min(U_TAIL_S, U_TAIL_FRACTION * t[-1])
    return float(np.max(np.abs(x[tail])))


def time_below(t: FloatArray, e_closed: FloatArray, e_open: FloatArray) -> float | None:
    """Earliest t* such that E_closed(s) < E_open(s) for every sample s >= t*.

    None if the closed-loop energy is not below the open-loop energy at the last sample.
    """
    below = np.asarray(e_closed) < np.asarray(e_open)
    if below.size == 0 or not below[-1]:
        return None
    not_below = np.flatnonzero(~below)
    if not_below.size == 0:
        return float(t[0])
    return float(t[not_below[-1] + 1])


def tail_mean_ratio(
    t: FloatArray, e_closed: FloatArray, e_open: FloatArray, window: float
) -> float:
    """mean(E_closed) / mean(E_open) over the last ``window`` seconds."""
    m = np.asarray(t) >= t[-1] - window
    return float(np.mean(e_closed[m]) / np.mean(e_open[m]))


def fit_amplitude(b_zero: float, b_base: float, target: float, base: float = BASE_A_D) -> float:
    """A_D with b_L(T; A_D) = target, from the affine map through (0, b_zero), (base, b_base).

    The result may be negative: a negative amplitude is the same as a phase shift of pi.

    Raises
    ------
    ZeroDivisionError
        If b_L(T) does not depend on A_D.
    """
    slope = (b_base - b_zero) / base
    if slope == 0.0:
        raise ZeroDivisionError("b_L(T) does not depend on A_D")
    return (target - b_zero) / slope


def affine_residual(x: Sequence[float], y: Sequence[float]) -> float:
    """Largest |residual| / max|y| of the least-squares line through (x, y)."""
    xa, ya = np.asarray(x, float), np.asarray(y, float)
    coef = np.polyfit(xa, ya, 1)
    return float(np.max(np.abs(np.polyval(coef, xa) - ya)) / max(np.max(np.abs(ya)), 1e-300))


def quadratic_in_amplitude(e0: FloatArray, e1: FloatArray, e2: FloatArray) -> FloatArray:
    """Coefficients (3, n) of E(k) = c0 + c1 k + c2 k^2 from E at k = 0, 1, 2 (k = A_D/400).

    Exact for a linear system: the energy is a quadratic form of a state affine in k.
    """
    c0 = np.asarray(e0, float)
    c2 = 0.5 * (np.asarray(e2, float) - 2.0 * np.asarray(e1, float) + c0)
    c1 = np.asarray(e1, float) - c0 - c2
    return np.vstack([c0, c1, c2])


def eval_quadratic(coef: FloatArray, k: float) -> FloatArray:
    """E(k) from :func:`quadratic_in_amplitude` coefficients."""
    out: FloatArray = coef[0] + k * coef[1] + k * k * coef[2]
    return out


def crossing_amplitude(
    t: FloatArray,
    coef_closed: FloatArray,
    coef_open: FloatArray,
    target: float,
    k_grid: FloatArray,
) -> float | None:
    """Smallest k on ``k_grid`` (refined by bisection) at which t*(k) >= ``target``.

    t*(k) is :func:`time_below` of the interpolated closed- and open-loop energies; a k with
    no crossing at all (closed loop never below) counts as t* = infinity.
    """

    def late(k: float) -> bool:
        tb = time_below(t, eval_quadratic(coef_closed, k), eval_quadratic(coef_open, k))
        return tb is None or tb >= target

    prev = None
    for k in k_grid:
        if late(float(k)):
            if prev is None:
                return float(k)
            lo, hi = prev, float(k)
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if late(mid) else (mid, hi)
            return hi
        prev = float(k)
    return None


@dataclass(frozen=True)
class Stats:
    """Summary of a sample; ``within_tol`` is the fraction with |x| <= the tolerance."""

    n: int
    mean: float
    std: float
    minimum: float
    median: float
    maximum: float
    within_tol: float


def stats(values: Sequence[float], tolerance: float = PAYLOAD_TOLERANCE_M) -> Stats:
    """Mean, sample std, min, median, max and fraction within ``tolerance``."""
    v = np.asarray(values, float)
    return Stats(
        n=int(v.size),
        mean=float(v.mean()),
        std=float(v.std(ddof=1)) if v.size > 1 else 0.0,
        minimum=float(v.min()),
        median=float(np.median(v)),
        maximum=float(v.max()),
        within_tol=float(np.mean(np.abs(v) <= tolerance)),
    )


@dataclass(frozen=True)
class PairMetrics:
    """Open/closed comparison numbers of one configuration."""

    bL_open: float
    bL_closed: float
    E_open: float
    E_closed: float
    t_below: float | None
    ratio: float
    U_max: float
    U_tail: float
    ok: bool

    @property
    def within(self) -> bool:
        """The closed loop ends within the payload tolerance."""
        return abs(self.bL_closed) <= PAYLOAD_TOLERANCE_M


def pair_metrics(ol: Trace, cl: Trace, window: float) -> PairMetrics:
    """Compare the open-loop run ``ol`` with the closed-loop run ``cl``."""
    return PairMetrics(
        bL_open=ol.bL_end,
        bL_closed=cl.bL_end,
        E_open=ol.E_end,
        E_closed=cl.E_end,
        t_below=time_below(cl.t, cl.energy, ol.energy),
        ratio=tail_mean_ratio(cl.t, cl.energy, ol.energy, window),
        U_max=cl.U_max,
        U_tail=cl.U_tail_max,
        ok=(cl.status == 0 and ol.status == 0 and cl.nonfinite_forces == 0),
    )
