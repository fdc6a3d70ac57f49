"""The force frontier: least reachable |b_L(T)| under a force bound, on the package's plant.

Problem
-------
From the paper's initial data, with the disturbance off, the crane force U is a
zero-order-hold sequence U_0, U_1, ... on the control instants t_j = j P (P the control
period, a whole number m of plant steps), U_j = 0 for t_j < t0 and |U_j| <= u_max
otherwise. Which |b_L(T)| can be reached, and what is the least u_max that reaches
b_L(T) = 0?

Derivation
----------
Without disturbance the discretised plant (:class:`dcv_plant_sim.plant.Plant`, exact
transport along characteristics, exponential integrators for the ODEs, trapezoid rule
for b_L) is a linear time-invariant recursion ``s_{n+1} = A s_n + B U_n`` in the state
s = (X, Y, z, w, b0, b_L). Hence

    b_L(T) = b_free + sum_j g_j U_j,

b_free the open-loop (U = 0) value from the initial data and g_j the value produced from
rest by a unit force held over control interval j. By time invariance the response from
rest to a unit force over interval j is the response h to a unit force over interval 0,
delayed by j m steps, so one run gives every weight: ``g_j = h(T - t_j)``. T need not be
a node time: b_L(T) is the linear interpolation between the two nodes around T (affine
in U again), so ``g_j = (1 - theta) h[K - j m] + theta h[K + 1 - j m]`` with
``T / dt = K + theta``.

Over the box |U_j| <= u_max (active j) the affine value b_free + g . U takes exactly the
interval [b_free - u_max S, b_free + u_max S], S = sum_active |g_j| (the extremes at the
vertices U_j = +-u_max sign g_j, the interval by connectedness of the box). Therefore

    least |b_L(T)| = max(0, |b_free| - u_max S),   u_max for zero = |b_free| / S

(infinite if S = 0, e.g. T - t0 shorter than the travel time L / c). The same minimum is
solved as a linear program, min s subject to -s <= b_free + g . U <= s, |U_j| <= u_max,
with :func:`scipy.optimize.linprog` (HiGHS), as a cross-check (variables scaled by u_max).

Nothing here imports ROS. It runs the plant (:mod:`dcv_control.apps.frontier_response`),
so it sits in the apps layer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog

from dcv_control.apps.frontier_response import (
    FrontierArgumentError,
    PulseResponse,
    check_positive,
    check_t0,
    check_u_max,
    control_schedule,
    free_response,
    pulse_response,
)
from dcv_control.core.config import Scenario

FloatArray = NDArray[np.float64]

__all__ = ["NOTES_FRONTIER", "FrontierCurve", "FrontierResult", "frontier", "frontier_curve"]

#: The positioning notes' frontier (least force for b_L(20 s) = 0, N), section 4, computed
#: on an independent coarse model (N = 100, dt = 20.3 ms): {sign: {t0: force}}.
NOTES_FRONTIER: Final[dict[str, dict[float, float]]] = {
    "paper": {0.0: 3.1e6, 2.0: 4.1e6, 5.0: 6.4e6, 8.0: 1.1e7},
    "passive": {0.0: 1.6e6, 2.0: 2.1e6, 5.0: 3.2e6, 8.0: 5.5e6},
}


# ------------------------------------------------------------------ the frontier
@dataclass(frozen=True)
class FrontierResult:
    """Least reachable |b_L(T)| under |U| <= u_max from t0, closed form and LP.

    Attributes
    ----------
    payload_sign : "paper" or "passive".
    N, dt : grid cells and plant step (s).
    period, steps_per_period : effective control period m dt (s) and m.
    horizon : T (s).
    t0 : requested start (s); t_start : first control instant >= t0 (s).
    n_active : number of free inputs (intervals with t_j >= t0, t_j < T).
    u_max : force bound (N).
    b_free : open-loop b_L(T) (m).
    gain_sum : S = sum_active |g_j| (m/N); u_max S is the largest shift of b_L(T).
    least_abs_b_L : max(0, |b_free| - u_max S) (m), the closed form.
    u_max_for_zero : |b_free| / S (N), inf if S = 0 and b_free != 0.
    lp_value : optimum of the LP min |b_free + g . U| (m), HiGHS.
    lp_status, lp_message : ``linprog`` status (0 = optimal) and message.
    lp_input : (n_intervals,) an optimal U (N), zero before t_start.
    lp_b_L : b_free + g . lp_input (m), the signed b_L(T) the LP input predicts.
    lp_variables : number of LP variables (inputs, or blocks with ``aggregate``, plus 1).
    """

    payload_sign: str
    N: int
    dt: float
    period: float
    steps_per_period: int
    horizon: float
    t0: float
    t_start: float
    n_active: int
    u_max: float
    b_free: float
    gain_sum: float
    least_abs_b_L: float
    u_max_for_zero: float
    lp_value: float
    lp_status: int
    lp_message: str
    lp_input: FloatArray
    lp_b_L: float
    lp_variables: int


def _sign_blocks(g: FloatArray) -> list[tuple[int, int, float]]:
    """Maximal runs [a, b) of consecutive entries with the same nonzero sign: (a, b, sign)."""
    s = np.sign(g)
    blocks: list[tuple[int, int, float]] = []
    a = 0
    n = g.size
    while a < n:
        b = a + 1
        while b < n and s[b] == s[a]:
            b += 1
        if s[a] != 0.0:
            blocks.append((a, b, float(s[a])))
        a = b
    return blocks


def _solve_lp(
    b_free: float, g: FloatArray, u_max: float, aggregate: bool
) -> tuple[float, int, str, FloatArray, int]:
    """min s s.t. -s <= b_free + g . U <= s, |U| <= u_max (HiGHS); U scaled by u_max.

    Returns (value, status, message, U, number of variables).
    """
    n = g.size
    if n == 0 or u_max == 0.0:
        return abs(b_free), 0, "no free input (trivial)", np.zeros(n), 1
    if aggregate:
        blocks = _sign_blocks(g)
        coef = np.array([u_max * float(np.sum(np.abs(g[a:b]))) for a, b, _ in blocks])
    else:
        blocks = []
        coef = u_max * g
    nv = coef.size
    c = np.zeros(nv + 1)
    c[-1] = 1.0
    a_ub = np.zeros((2, nv + 1))
    a_ub[0, :nv] = coef
    a_ub[1, :nv] = -coef
    a_ub[:, -1] = -1.0
    b_ub = np.array([-b_free, b_free])
    bounds = [(-1.0, 1.0)] * nv + [(0.0, None)]
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
    status = int(res.status)
    message = str(res.message)
    if res.x is None:
        return math.nan, status, message, np.full(n, math.nan), nv + 1
    v = np.asarray(res.x[:nv], dtype=np.float64)
    if aggregate:
        u = np.zeros(n)
        for (a, b, sgn), vb in zip(blocks, v.tolist(), strict=True):
            u[a:b] = u_max * sgn * vb
    else:
        u = u_max * v
    return float(res.fun), status, message, u, nv + 1


def frontier(
    scenario: Scenario,
    *,
    u_max: float,
    t0: float,
    horizon: float = 20.0,
    period: float = 0.01,
    response: PulseResponse | None = None,
    b_free: float | None = None,
    aggregate: bool = False,
) -> FrontierResult:
    """Least |b_L(T)| reachable with |U_j| <= u_max from t0 (U = 0 before), and the LP check.

    Parameters
    ----------
    scenario : the package scenario (grid, payload sign, initial data); disturbance off.
    u_max : force bound (N), >= 0.
    t0 : control start (s), 0 <= t0 < horizon; inputs on the control instants t_j >= t0.
    horizon : T (s).
    period : zero-order-hold period (s), a whole number of plant steps (default 10 ms;
        1 ms = one step on the default grid).
    response : a precomputed :func:`pulse_response` for the same scenario, period and
        horizon (skips the pulse run).
    b_free : a precomputed :func:`free_response` (skips the open-loop run).
    aggregate : solve the LP on one variable per run of same-sign weights (exact
        reduction: within a run the reachable sums of g_j U_j form [-u_max S_b, u_max S_b]);
        default: one variable per input.

    Returns
    -------
    FrontierResult

    Raises
    ------
    FrontierArgumentError
        If u_max, t0, horizon or period is out of range, or ``response`` does not match
        the scenario's grid, payload sign, period or horizon.
    """
    u_max = check_u_max(u_max)
    horizon = check_positive("horizon", horizon, "s")
    t0 = check_t0(t0, horizon)
    sched = control_schedule(scenario, period=period, horizon=horizon)
    if response is None:
        response = pulse_response(scenario, period=period, horizon=horizon)
    elif response.schedule != sched or response.payload_sign != scenario.payload_sign:
        raise FrontierArgumentError(
            "response must come from pulse_response on the same scenario grid, payload sign, "
            "period and horizon"
        )
    bf = free_response(scenario, horizon=horizon) if b_free is None else float(b_free)
    j0 = sched.first_active(t0)
    g_all = response.weights
    g = g_all[j0:]
    S = float(np.sum(np.abs(g)))
    least = max(0.0, abs(bf) - u_max * S)
    if S > 0.0:
        u_zero = abs(bf) / S
    else:
        u_zero = 0.0 if bf == 0.0 else math.inf
    value, status, message, u_act, nvar = _solve_lp(bf, g, u_max, aggregate)
    u_full = np.zeros(sched.n_intervals)
    u_full[j0:] = u_act
    return FrontierResult(
        payload_sign=scenario.payload_sign,
        N=sched.N,
        dt=sched.dt,
        period=sched.period,
        steps_per_period=sched.steps_per_period,
        horizon=horizon,
        t0=t0,
        t_start=j0 * sched.period,
        n_active=int(g.size),
        u_max=u_max,
        b_free=bf,
        gain_sum=S,
        least_abs_b_L=least,
        u_max_for_zero=u_zero,
        lp_value=value,
        lp_status=status,
        lp_message=message,
        lp_input=u_full,
        lp_b_L=bf + float(np.dot(g_all, u_full)),
        lp_variables=nvar,
    )


@dataclass(frozen=True)
class FrontierCurve:
    """Least reachable |b_L(T)| against the force bound, for one sign and start time.

    Attributes
    ----------
    payload_sign : "paper" or "passive".
    t0, t_start : requested start and first control instant (s).
    horizon, period : T and the effective control period (s).
    u_max : (n,) force bounds (N).
    least_abs_b_L : (n,) max(0, |b_free| - u_max S) (m).
    b_free : open-loop b_L(T) (m).
    gain_sum : S (m/N).
    u_max_for_zero : |b_free| / S (N).
    lp_value : (n,) the LP optimum at each bound (m), or None if not checked.
    """

    payload_sign: str
    t0: float
    t_start: float
    horizon: float
    period: float
    u_max: FloatArray
    least_abs_b_L: FloatArray
    b_free: float
    gain_sum: float
    u_max_for_zero: float
    lp_value: FloatArray | None


def frontier_curve(
    scenario: Scenario,
    *,
    u_max: ArrayLike,
    t0: float,
    horizon: float = 20.0,
    period: float = 0.01,
    response: PulseResponse | None = None,
    b_free: float | None = None,
    check_lp: bool = False,
) -> FrontierCurve:
    """The frontier at many force bounds (closed form; one pulse and one open-loop run).

    Parameters
    ----------
    scenario : the package scenario.
    u_max : (n,) force bounds (N), each finite and >= 0.
    t0, horizon, period : as in :func:`frontier`.
    response, b_free : precomputed runs (see :func:`frontier`), reused across bounds.
    check_lp : also solve the LP at every bound (``lp_value``).

    Returns
    -------
    FrontierCurve

    Raises
    ------
    FrontierArgumentError
        If a bound is negative or not finite, ``u_max`` is not one-dimensional, or t0,
        horizon, period are out of range.
    """
    u = np.atleast_1d(np.asarray(u_max, dtype=np.float64))
    if u.ndim != 1 or u.size == 0:
        raise FrontierArgumentError(f"u_max must be a non-empty 1-D array, got shape {u.shape}")
    if not np.all(np.isfinite(u)) or np.any(u < 0.0):
        bad = u[~(np.isfinite(u) & (u >= 0.0))][0]
        raise FrontierArgumentError(f"u_max entry {bad!r} N must be finite and >= 0")
    horizon = check_positive("horizon", horizon, "s")
    t0 = check_t0(t0, horizon)
    if response is None:
        response = pulse_response(scenario, period=period, horizon=horizon)
    bf = free_response(scenario, horizon=horizon) if b_free is None else float(b_free)
    first = frontier(
        scenario,
        u_max=float(u[0]),
        t0=t0,
        horizon=horizon,
        period=period,
        response=response,
        b_free=bf,
    )
    S = first.gain_sum
    least: FloatArray = np.maximum(0.0, abs(bf) - u * S)
    lp: FloatArray | None = None
    if check_lp:
        lp = np.array(
            [
                frontier(
                    scenario,
                    u_max=float(ui),
                    t0=t0,
                    horizon=horizon,
                    period=period,
                    response=response,
                    b_free=bf,
                ).lp_value
                for ui in u
            ]
        )
    return FrontierCurve(
        payload_sign=scenario.payload_sign,
        t0=t0,
        t_start=first.t_start,
        horizon=horizon,
        period=first.period,
        u_max=u,
        least_abs_b_L=least,
        b_free=bf,
        gain_sum=S,
        u_max_for_zero=first.u_max_for_zero,
        lp_value=lp,
    )
