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

Nothing here imports ROS. It runs the plant, so it sits in the apps layer.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Final, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog

from dcv_control.core.config import Scenario, load_scenario
from dcv_control.core.discretisation import SandwichState
from dcv_plant_sim.core.plant import Plant

FloatArray = NDArray[np.float64]

#: Largest allowed relative difference between the requested period and m dt.
PERIOD_RELATIVE_TOLERANCE: Final = 1.0e-3
#: Tolerance (in steps) for aligning a time with the node grid.
STEP_TOLERANCE: Final = 1.0e-9
#: Payload sign conventions of the package.
PAYLOAD_SIGNS: Final = ("paper", "passive")
#: The positioning notes' frontier (least force for b_L(20 s) = 0, N), section 4, measured
#: on an independent coarse model (N = 100, dt = 20.3 ms): {sign: {t0: force}}.
NOTES_FRONTIER: Final[dict[str, dict[float, float]]] = {
    "paper": {0.0: 3.1e6, 2.0: 4.1e6, 5.0: 6.4e6, 8.0: 1.1e7},
    "passive": {0.0: 1.6e6, 2.0: 2.1e6, 5.0: 3.2e6, 8.0: 5.5e6},
}

__all__ = [
    "NOTES_FRONTIER",
    "FrontierArgumentError",
    "FrontierCurve",
    "FrontierResult",
    "PulseResponse",
    "Scenario",
    "Schedule",
    "control_schedule",
    "free_response",
    "frontier",
    "frontier_curve",
    "load_scenario",
    "plot_frontier",
    "pulse_response",
    "simulate_b_L",
    "with_grid",
]


class FrontierArgumentError(ValueError):
    """An argument of the frontier functions is out of range; the message names it and its bound."""


# ------------------------------------------------------------------ argument checks
def _check_positive(name: str, value: float, unit: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise FrontierArgumentError(f"{name} = {value!r} {unit} must be finite and > 0")
    return v


def _check_u_max(value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise FrontierArgumentError(f"u_max = {value!r} N must be finite and >= 0")
    return v


def _check_t0(t0: float, horizon: float) -> float:
    v = float(t0)
    if not (math.isfinite(v) and 0.0 <= v < horizon):
        raise FrontierArgumentError(f"t0 = {t0!r} s must lie in [0, horizon = {horizon!r} s)")
    return v


def _check_sign(sign: str) -> Literal["paper", "passive"]:
    if sign == "paper":
        return "paper"
    if sign == "passive":
        return "passive"
    raise FrontierArgumentError(f"payload_sign = {sign!r} must be one of {PAYLOAD_SIGNS}")


# ------------------------------------------------------------------ schedule
@dataclass(frozen=True)
class Schedule:
    """Plant steps, control intervals and the interpolation of b_L at the horizon.

    Attributes
    ----------
    dt : plant step (s), ``scenario.grid.dt``.
    N : cells along the cable.
    steps_per_period : m, plant steps per control interval.
    period : effective control period m dt (s).
    horizon : T (s).
    K : T / dt = K + theta, K whole.
    theta : interpolation weight in [0, 1); b_L(T) = (1 - theta) b_L[K] + theta b_L[K + 1].
    n_nodes : node times needed after t = 0 (K if theta = 0, else K + 1).
    n_intervals : control intervals starting before T (t_j = j m dt < T).
    """

    dt: float
    N: int
    steps_per_period: int
    period: float
    horizon: float
    K: int
    theta: float
    n_nodes: int
    n_intervals: int

    @property
    def interval_starts(self) -> FloatArray:
        """t_j = j m dt (s), j = 0..n_intervals - 1."""
        starts: FloatArray = np.arange(self.n_intervals, dtype=np.float64) * self.period
        return starts

    def first_active(self, t0: float) -> int:
        """Index of the first control instant at or after t0 (to 1e-9 step)."""
        return max(0, math.ceil(t0 / self.period - STEP_TOLERANCE / self.steps_per_period))

    def at_horizon(self, b_nodes: FloatArray) -> float:
        """b_L(T) from nodal values b_nodes[n] = b_L(n dt), n = 0..n_nodes."""
        if self.theta == 0.0:
            return float(b_nodes[self.K])
        return float((1.0 - self.theta) * b_nodes[self.K] + self.theta * b_nodes[self.K + 1])


def control_schedule(scenario: Scenario, *, period: float, horizon: float) -> Schedule:
    """The :class:`Schedule` of a scenario's grid for a control period and horizon.

    Parameters
    ----------
    scenario : the package scenario (its grid gives dt and N).
    period : requested control (zero-order-hold) period (s); must be a whole number
        m >= 1 of plant steps to within ``PERIOD_RELATIVE_TOLERANCE`` (relative).
    horizon : T (s), > 0.

    Returns
    -------
    Schedule

    Raises
    ------
    FrontierArgumentError
        If period or horizon is not positive and finite, or the period is not a whole
        number of plant steps.
    """
    horizon = _check_positive("horizon", horizon, "s")
    period = _check_positive("period", period, "s")
    grid = scenario.grid
    dt = float(grid.dt)
    m = round(period / dt)
    if m < 1 or abs(m * dt - period) > PERIOD_RELATIVE_TOLERANCE * period:
        raise FrontierArgumentError(
            f"period = {period!r} s must be a whole number (>= 1) of plant steps dt = {dt:.9g} s "
            f"to within {PERIOD_RELATIVE_TOLERANCE:g} relative (nearest: {max(m, 1)} steps = "
            f"{max(m, 1) * dt:.9g} s)"
        )
    ratio = horizon / dt
    K = math.floor(ratio + STEP_TOLERANCE)
    theta = ratio - K
    if theta < STEP_TOLERANCE:
        theta = 0.0
    n_nodes = K if theta == 0.0 else K + 1
    # intervals j with j m < T / dt, i.e. j m <= K (theta > 0) or j m <= K - 1 (theta = 0)
    last = K // m if theta > 0.0 else (K - 1) // m
    return Schedule(
        dt=dt,
        N=int(grid.N),
        steps_per_period=m,
        period=m * dt,
        horizon=horizon,
        K=K,
        theta=theta,
        n_nodes=n_nodes,
        n_intervals=last + 1,
    )


# ------------------------------------------------------------------ plant runs
def _open_loop_plant(scenario: Scenario, *, from_rest: bool) -> Plant:
    """A Plant with the disturbance off; from rest (zero state, b0 = b_L = 0) if asked."""
    if not from_rest:
        return Plant(scenario, disturbance_enabled=False, track_displacement=False)
    n = int(scenario.grid.N) + 1
    rest = SandwichState(X=0.0, Y=0.0, z=np.zeros(n), w=np.zeros(n))
    sc = replace(scenario, initial=replace(scenario.initial, b0=0.0, bL=0.0))
    return Plant(sc, disturbance_enabled=False, initial_state=rest, track_displacement=False)


def _run_nodes(plant: Plant, forces: FloatArray) -> FloatArray:
    """b_L at every node: out[0] at t = 0, out[n + 1] after the step with forces[n]."""
    out = np.empty(forces.size + 1)
    out[0] = plant.b_L
    step = plant.step
    for n, u in enumerate(forces.tolist()):
        step(u)
        out[n + 1] = plant.b_L
    return out


def _step_forces(schedule: Schedule, inputs: FloatArray) -> FloatArray:
    """Per-step forces (n_nodes,) holding inputs[j] over the steps of interval j."""
    per_step = np.repeat(inputs, schedule.steps_per_period)
    forces: FloatArray = np.zeros(schedule.n_nodes)
    n = min(per_step.size, schedule.n_nodes)
    forces[:n] = per_step[:n]
    return forces


def free_response(scenario: Scenario, *, horizon: float = 20.0) -> float:
    """b_free = b_L(T) (m) of the open-loop run (U = 0) from the scenario's initial data.

    Disturbance off; b_L(T) linearly interpolated between the nodes around T.

    Raises
    ------
    FrontierArgumentError
        If horizon is not positive and finite.
    """
    sched = control_schedule(scenario, period=float(scenario.grid.dt), horizon=horizon)
    b = _run_nodes(_open_loop_plant(scenario, from_rest=False), np.zeros(sched.n_nodes))
    return sched.at_horizon(b)


def simulate_b_L(
    scenario: Scenario,
    inputs: ArrayLike,
    *,
    period: float = 0.01,
    horizon: float = 20.0,
    from_rest: bool = False,
) -> float:
    """b_L(T) (m) of a direct plant run with a zero-order-hold input sequence (brute force).

    Parameters
    ----------
    scenario : the package scenario.
    inputs : (n_intervals,) forces U_j (N), U_j held over [t_j, t_j + P).
    period, horizon : control period P (s) and T (s), see :func:`control_schedule`.
    from_rest : start from the zero state (b0 = b_L = 0) instead of the initial data.

    Returns
    -------
    float
        b_L(T) (m), disturbance off.

    Raises
    ------
    FrontierArgumentError
        If the schedule is invalid or ``inputs`` does not have n_intervals finite entries.
    """
    sched = control_schedule(scenario, period=period, horizon=horizon)
    u = np.asarray(inputs, dtype=np.float64)
    if u.shape != (sched.n_intervals,) or not np.all(np.isfinite(u)):
        raise FrontierArgumentError(
            f"inputs must hold n_intervals = {sched.n_intervals} finite forces, got shape {u.shape}"
        )
    b = _run_nodes(_open_loop_plant(scenario, from_rest=from_rest), _step_forces(sched, u))
    return sched.at_horizon(b)


@dataclass(frozen=True)
class PulseResponse:
    """Response of b_L from rest to a unit force held over the first control interval.

    Attributes
    ----------
    schedule : the :class:`Schedule` (dt, m, K, theta, intervals).
    payload_sign : the scenario's payload sign.
    h : (n_nodes + 1,) b_L(n dt) (m/N) after a 1 N force over steps 0..m-1, from rest.
    weights : (n_intervals,) g_j = d b_L(T) / d U_j (m/N) = h(T - t_j).
    """

    schedule: Schedule
    payload_sign: str
    h: FloatArray
    weights: FloatArray

    def gain_sum(self, t0: float) -> float:
        """S(t0) = sum_{j: t_j >= t0} |g_j| (m/N)."""
        j0 = self.schedule.first_active(t0)
        return float(np.sum(np.abs(self.weights[j0:])))


def pulse_response(
    scenario: Scenario, *, period: float = 0.01, horizon: float = 20.0
) -> PulseResponse:
    """All input weights g_j of b_L(T) from ONE plant run (time invariance).

    Runs the plant from rest with U = 1 N over the first control interval and 0 after,
    for the n_nodes steps up to T, and reads ``g_j = (1 - theta) h[K - j m] +
    theta h[K + 1 - j m]``.

    Parameters
    ----------
    scenario : the package scenario (grid, payload sign).
    period : control period (s), a whole number of plant steps.
    horizon : T (s).

    Returns
    -------
    PulseResponse

    Raises
    ------
    FrontierArgumentError
        If the schedule is invalid (see :func:`control_schedule`).
    """
    sched = control_schedule(scenario, period=period, horizon=horizon)
    forces: FloatArray = np.zeros(sched.n_nodes)
    forces[: sched.steps_per_period] = 1.0
    h = _run_nodes(_open_loop_plant(scenario, from_rest=True), forces)
    m = sched.steps_per_period
    idx = sched.K - m * np.arange(sched.n_intervals)
    g: FloatArray = (1.0 - sched.theta) * h[idx]
    if sched.theta > 0.0:
        g = g + sched.theta * h[idx + 1]
    return PulseResponse(schedule=sched, payload_sign=scenario.payload_sign, h=h, weights=g)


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
    u_max = _check_u_max(u_max)
    horizon = _check_positive("horizon", horizon, "s")
    t0 = _check_t0(t0, horizon)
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
    horizon = _check_positive("horizon", horizon, "s")
    t0 = _check_t0(t0, horizon)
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


def with_grid(
    scenario: Scenario, *, dt: float | None = None, payload_sign: str | None = None
) -> Scenario:
    """The scenario with another nominal step ``sim.dt`` (so N = round(L / (c dt))) and/or sign.

    Raises
    ------
    FrontierArgumentError
        If dt is not positive and finite or the sign is unknown (grid problems surface as
        the package's ModelError when the grid is built).
    """
    sc = scenario
    if dt is not None:
        sc = replace(sc, sim=replace(sc.sim, dt=_check_positive("dt", dt, "s")))
    if payload_sign is not None:
        sc = replace(sc, payload_sign=_check_sign(payload_sign))
    return sc


# ------------------------------------------------------------------ figure
def plot_frontier(
    scenario: Scenario,
    path: str | Path,
    *,
    t0_values: Sequence[float] = (0.0, 2.0, 5.0),
    payload_signs: Sequence[str] = PAYLOAD_SIGNS,
    u_range: tuple[float, float] = (1.0e5, 1.0e8),
    n_points: int = 400,
    horizon: float = 20.0,
    period: float = 0.01,
    show_notes: bool = True,
) -> Path:
    """Least reachable |b_L(T)| against u_max (log axis), curves per t0 and sign; PNG.

    Dots mark the package's u_max for b_L(T) = 0, open markers the positioning notes'
    figures (``NOTES_FRONTIER``, if ``show_notes`` and T = 20 s).

    Parameters
    ----------
    scenario : the package scenario (its sign is replaced by each of ``payload_signs``).
    path : output PNG path (parent directories are created).
    t0_values : control start times (s).
    payload_signs : signs to plot.
    u_range : (low, high) force bounds (N), 0 < low < high.
    n_points : points per curve (>= 2).
    horizon, period : T and the control period (s).
    show_notes : overlay the notes' frontier.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    FrontierArgumentError
        If u_range, n_points, a sign or a start time is out of range.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lo, hi = (float(u_range[0]), float(u_range[1]))
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise FrontierArgumentError(f"u_range = {u_range!r} N must satisfy 0 < low < high")
    if n_points < 2:
        raise FrontierArgumentError(f"n_points = {n_points!r} must be >= 2")
    for sign in payload_signs:
        _check_sign(sign)
    u = np.geomspace(lo, hi, n_points)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8.0, 5.0))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = {"paper": "-", "passive": "--"}
    for sign in payload_signs:
        sc = with_grid(scenario, payload_sign=sign)
        resp = pulse_response(sc, period=period, horizon=horizon)
        bf = free_response(sc, horizon=horizon)
        for i, t0 in enumerate(t0_values):
            cur = frontier_curve(
                sc, u_max=u, t0=t0, horizon=horizon, period=period, response=resp, b_free=bf
            )
            col = colours[i % len(colours)]
            ax.plot(
                u,
                cur.least_abs_b_L,
                styles.get(sign, "-"),
                color=col,
                label=f"{sign}, t0 = {t0:g} s (zero at {cur.u_max_for_zero:.3g} N)",
            )
            if lo <= cur.u_max_for_zero <= hi:
                ax.plot([cur.u_max_for_zero], [0.0], "o", color=col)
            notes = NOTES_FRONTIER.get(sign, {})
            if show_notes and horizon == 20.0 and float(t0) in notes:
                ax.plot(
                    [notes[float(t0)]],
                    [0.0],
                    "x" if sign == "paper" else "+",
                    color=col,
                    markersize=9,
                    mew=2,
                )
    ax.set_xscale("log")
    ax.set_xlim(lo, hi)
    ax.set_ylim(bottom=-0.15)
    ax.set_xlabel("force bound u_max (N)")
    ax.set_ylabel(f"least reachable |b_L({horizon:g} s)| (m)")
    sched = control_schedule(scenario, period=period, horizon=horizon)
    title = (
        f"Force frontier, package plant N = {sched.N}, dt = {sched.dt * 1e3:.4g} ms, "
        f"ZOH {sched.period * 1e3:.4g} ms"
    )
    if show_notes and horizon == 20.0:
        title += "\n(dots: this model; x / +: positioning notes §4, paper / passive)"
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


# ------------------------------------------------------------------ report
def main(argv: Sequence[str] | None = None) -> None:
    """``python -m dcv_control.apps.frontier [PNG]``: the figure "least reachable
    |b_L(20 s)| against Umax" (default ``docs/figures/frontier.png``) and the least force
    for b_L(20 s) = 0 (t0 = 0, 2, 5, 8 s, both signs) on the scenario's grid."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    base = load_scenario()
    for sign in PAYLOAD_SIGNS:
        sc = with_grid(base, payload_sign=sign)
        resp, bf = pulse_response(sc), free_response(sc)
        cells = []
        for t0 in (0.0, 2.0, 5.0, 8.0):
            r = frontier(sc, u_max=1.0e6, t0=t0, response=resp, b_free=bf)
            cells.append(f"t0 = {t0:g} s: {r.u_max_for_zero:.4e} N")
        print(f"{sign}: b_free = {bf:.6f} m; least Umax for b_L(20 s) = 0: " + ", ".join(cells))
    png = plot_frontier(base, Path(args[0] if args else "docs/figures/frontier.png"))
    print(f"figure: {png}")


if __name__ == "__main__":
    main()
