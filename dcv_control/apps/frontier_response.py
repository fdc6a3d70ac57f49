"""The plant runs of the force frontier (:mod:`dcv_control.apps.frontier_lp`): the
control schedule on the plant's grid, the open-loop response b_L(T) to a held force
sequence, the free response and the pulse response h that gives every weight g_j, and
the scenario on a chosen grid and payload sign. Arguments out of range raise
:class:`FrontierArgumentError`."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Final, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dcv_control.core.config import Scenario
from dcv_control.core.discretisation import SandwichState
from dcv_plant_sim.core.plant import Plant

FloatArray = NDArray[np.float64]


__all__ = [
    "PAYLOAD_SIGNS",
    "PERIOD_RELATIVE_TOLERANCE",
    "STEP_TOLERANCE",
    "FrontierArgumentError",
    "PulseResponse",
    "Schedule",
    "check_positive",
    "check_sign",
    "check_t0",
    "check_u_max",
    "control_schedule",
    "free_response",
    "pulse_response",
    "simulate_b_L",
    "with_grid",
]

#: Largest allowed relative difference between the requested period and m dt.
PERIOD_RELATIVE_TOLERANCE: Final = 1.0e-3
#: Tolerance (in steps) for aligning a time with the node grid.
STEP_TOLERANCE: Final = 1.0e-9
#: Payload sign conventions of the package.
PAYLOAD_SIGNS: Final = ("paper", "passive")


class FrontierArgumentError(ValueError):
    """An argument of the frontier functions is out of range; the message names it and its bound."""


# ------------------------------------------------------------------ argument checks
def check_positive(name: str, value: float, unit: str) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise FrontierArgumentError(f"{name} = {value!r} {unit} must be finite and > 0")
    return v


def check_u_max(value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise FrontierArgumentError(f"u_max = {value!r} N must be finite and >= 0")
    return v


def check_t0(t0: float, horizon: float) -> float:
    v = float(t0)
    if not (math.isfinite(v) and 0.0 <= v < horizon):
        raise FrontierArgumentError(f"t0 = {t0!r} s must lie in [0, horizon = {horizon!r} s)")
    return v


def check_sign(sign: str) -> Literal["paper", "passive"]:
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
    horizon = check_positive("horizon", horizon, "s")
    period = check_positive("period", period, "s")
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
        sc = replace(sc, sim=replace(sc.sim, dt=check_positive("dt", dt, "s")))
    if payload_sign is not None:
        sc = replace(sc, payload_sign=check_sign(payload_sign))
    return sc
