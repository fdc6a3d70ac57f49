"""``controller.law: mpc`` — linear MPC within the crane's limits, solved by OSQP.

Model: :mod:`dcv_control.core.laws.mpc_model` (modal truncation of the design model on a
coarse grid, the force piecewise linear: its rate v is the decision; the crane position
b0 and the integral q of the payload error e_b = b_L^ - b_set are states). At every call
(one control period) the law

1. projects the estimate onto the modal coordinates (z, w sampled at the coarse nodes),
   and advances its own states: q += period e_b, b0 += period X^ (the crane position
   relative to its position at the first call), U = its last force; with
   ``mpc.load_walk`` > 0 its own filter (:mod:`~dcv_control.core.laws.mpc_filter`) gives
   the modal state instead, with a current's load d, its rate g and a force f on the
   crane, which the prediction carries (b0 then from the estimate's ``b0_hat`` when it
   has one);
2. solves, over ``mpc.horizon`` (s) in steps of ``mpc.step`` (s), the QP

       min  sum_k [ q_b e_k^2 + q_i q_k^2 + q_X X_k^2 ] + r_v sum_k (v_k / 1 MN/s)^2
            + slack terms
       s.t. |v_k| <= crane.force_rate_max, |U_k| <= the force bound,
            |X_k| <= crane.speed_max (1 - margin) + s_X, |b0_k| <= crane.stroke (1 - margin) + s_b,

   (a limit of 0 drops its rows; speed and stroke are soft, their slacks s >= 0 priced by
   ``mpc.slack_weight``), warm-started from the last solution (OSQP's own warm start);
3. sends U + v_0 period: the force ramps at the planned rate, never faster than
   ``crane.force_rate_max``.

A new set point is a new task (integral, plan and solver start again). The plan regulates
b_L^ to a reference that moves to the set point at once or, with ``mpc.setpoint_rate`` > 0,
by at most that rate x period per call, from the set point before the move; the integral
waits until the reference arrives (it would otherwise integrate the lag behind a moving
reference); with ``mpc.filter_rate_hold`` the law's filter holds the load's rate meanwhile
(a transfer's own drag is not a current that strengthens). The reference is the law's own
state: no clock.

The integral state rejects a steady force on the payload (a current): at rest with
e_b = 0 only q can hold the force that cancels it. With ``mpc.integral_band`` B > 0 it
integrates only while |e_b| <= B: a transfer's metres of error do not wind it up.
A solve that fails (not "solved") or takes longer than ``mpc.time_budget`` of the
control period (wall time) is not used: the fallback continues the last solution's plan
(its rate at this call), or holds the force when there is none; both are counted
(``diagnostics``: ``mpc_failed``, ``mpc_late``, ``mpc_fallbacks``, and the solve-time
percentiles). No clock: the force depends on the estimate, the set point and these
states only.
"""

from __future__ import annotations

import math
import time
from typing import Any, ClassVar

import numpy as np

from dcv_control.core.estimate import EstimateLike, FloatArray
from dcv_control.core.laws.base import ControlLaw, LawContext, LawError
from dcv_control.core.laws.mpc_filter import LoadFilter
from dcv_control.core.laws.mpc_model import ReducedModel, reduced_model
from dcv_control.core.laws.setpoint import SetpointSchedule, payload_position
from dcv_control.core.parameters import ParameterSpec, ParameterValue

__all__ = ["MPC_MARGIN", "MpcLaw", "MpcProblem"]

#: The MPC aims at (1 - MPC_MARGIN) of speed_max and stroke: room for the model's error.
MPC_MARGIN = 0.05
#: A moving reference this close to its set point (m) has arrived.
REFERENCE_ARRIVED_M = 1.0e-3
#: The decision's unit: 1 MN/s.
_RS = 1.0e6
_CTL = ("controller",)


def _spec(name: str, default: ParameterValue, unit: str, text: str,
          bounds: tuple[float, float]) -> ParameterSpec:  # fmt: skip
    return ParameterSpec(name, default, unit, text, bounds=bounds, scope="controller")


class MpcProblem:
    """The condensed QP of one model, horizon and weights; :meth:`solve` per call."""

    def __init__(self, model: ReducedModel, steps: int, weights: dict[str, float],
                 limits: dict[str, float | None]) -> None:  # fmt: skip
        import osqp
        import scipy.sparse as sp

        self.model, self.steps, self.limits = model, steps, limits
        nz = model.A.shape[0]
        powers = [np.eye(nz)]
        for _ in range(steps):
            powers.append(model.A @ powers[-1])

        def rows(c: FloatArray) -> tuple[FloatArray, FloatArray]:
            phi = np.array([c @ powers[k] for k in range(1, steps + 1)])
            h = np.array([c @ powers[k] @ model.Bv for k in range(steps)]) * _RS
            gam = np.zeros((steps, steps))
            for k in range(steps):
                gam[k, : k + 1] = h[k::-1]
            return phi, gam

        unit = np.eye(nz)
        self.out = {
            "e": rows(model.c_e),
            "q": rows(unit[model.i_q]),
            "X": rows(model.c_X),
            "U": rows(unit[model.i_U]),
            "b0": rows(unit[model.i_b0]),
        }
        n = steps + 2
        H = np.zeros((n, n))
        self._lin = np.zeros((n, nz))
        for key, w in (("e", weights["q_b"]), ("q", weights["q_i"]), ("X", weights["q_X"])):
            phi, gam = self.out[key]
            H[:steps, :steps] += 2.0 * w * gam.T @ gam
            self._lin[:steps] += 2.0 * w * gam.T @ phi
        H[:steps, :steps] += 2.0 * weights["r_v"] * np.eye(steps)
        rho = weights["slack"]
        H[steps:, steps:] = 2.0 * rho * np.eye(2)
        self._q_slack = np.full(2, rho)
        A, self._bounds = self._constraints()
        self._H, self._A = sp.csc_matrix(np.triu(H)), sp.csc_matrix(A)
        self._osqp = osqp.OSQP
        self.restart()

    def restart(self) -> None:
        """A fresh solver (no warm start, no adapted step size): a new task."""
        nz = self.model.A.shape[0]
        lo, hi = self.bounds(np.zeros(nz))
        self.solver = self._osqp()
        self.solver.setup(
            self._H, self.linear(np.zeros(nz)), self._A, lo, hi, warm_starting=True,
            verbose=False, polishing=False, eps_abs=1e-3, eps_rel=1e-3, max_iter=4000,
        )  # fmt: skip

    def _constraints(self) -> tuple[FloatArray, list[tuple[str, float, float, float]]]:
        """Rows of A and, per row group, (output, side, slack column, limit)."""
        m, lim = self.steps, self.limits
        blocks: list[FloatArray] = []
        spec: list[tuple[str, float, float, float]] = []
        eye = np.hstack([np.eye(m), np.zeros((m, 2))])
        blocks.append(eye)
        spec.append(("v", 0.0, 0.0, (lim["rate"] or 1e9) / _RS))
        if lim["force"] is not None:
            blocks.append(np.hstack([self.out["U"][1] / 1e6, np.zeros((m, 2))]))
            spec.append(("U", 0.0, 0.0, lim["force"] / 1e6))
        for key, col, name in (("X", 0, "speed"), ("b0", 1, "stroke")):
            value = lim[name]
            if value is None:
                continue
            for side in (-1.0, 1.0):
                s = np.zeros((m, 2))
                s[:, col] = side
                blocks.append(np.hstack([self.out[key][1], s]))
                spec.append((key, side, float(col), value * (1.0 - MPC_MARGIN)))
        blocks.append(np.hstack([np.zeros((2, m)), np.eye(2)]))
        spec.append(("s", 0.0, 0.0, 0.0))
        return np.vstack(blocks), spec

    def bounds(self, z0: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of every row for the state ``z0``."""
        lo: list[FloatArray] = []
        hi: list[FloatArray] = []
        m, inf = self.steps, np.full(self.steps, np.inf)
        for key, side, _col, value in self._bounds:
            if key == "v":
                lo.append(np.full(m, -value))
                hi.append(np.full(m, value))
            elif key == "U":
                free = self.out["U"][0] @ z0 / 1e6
                lo.append(-value - free)
                hi.append(value - free)
            elif key == "s":
                lo.append(np.zeros(2))
                hi.append(np.full(2, np.inf))
            else:
                free = self.out[key][0] @ z0
                if side < 0.0:  # X - s <= limit
                    lo.append(-inf)
                    hi.append(value - free)
                else:  # X + s >= -limit
                    lo.append(-value - free)
                    hi.append(inf)
        return np.concatenate(lo), np.concatenate(hi)

    def linear(self, z0: FloatArray) -> FloatArray:
        """The QP's linear term for the state ``z0``."""
        q = self._lin @ z0
        q[self.steps :] += self._q_slack
        return q

    def solve(self, z0: FloatArray) -> tuple[FloatArray | None, float]:
        """(the planned rates v_k (N/s) or None if the solve failed, wall time (s))."""
        t0 = time.perf_counter()
        lo, hi = self.bounds(z0)
        self.solver.update(q=self.linear(z0), l=lo, u=hi)
        res = self.solver.solve(raise_error=False)
        wall = time.perf_counter() - t0
        x = res.x
        self.last_status = str(res.info.status)
        if str(res.info.status) != "solved" or x is None or not np.all(np.isfinite(x)):
            return None, wall
        return np.asarray(x[: self.steps], dtype=np.float64) * _RS, wall


class MpcLaw(ControlLaw):
    """Linear MPC on the reduced design model within the crane's limits (module docstring)."""

    name: ClassVar[str] = "mpc"
    parameters: ClassVar[tuple[ParameterSpec, ...]] = (
        _spec("mpc.horizon", 20.0, "s", "mpc: prediction horizon", (0.1, 600.0)),
        _spec("mpc.step", 0.5, "s", "mpc: prediction step (rounded to whole coarse steps)",
              (1e-3, 60.0)),
        _spec("mpc.n_design", 40, "-", "mpc: cells of the coarse design grid", (8, 400)),
        _spec("mpc.modes", 16, "-", "mpc: slowest modes of the design model kept", (2, 805)),
        _spec("mpc.q_b", 1.0, "1/m^2", "mpc: weight on (b_L - b_set)^2", (0.0, 1e12)),
        _spec("mpc.q_i", 1.0e-4, "1/(m s)^2", "mpc: weight on the integral of b_L - b_set, "
              "squared (the integral action)", (0.0, 1e12)),
        _spec("mpc.integral_band", 0.0, "m", "mpc: the integral of b_L - b_set grows only "
              "while abs(b_L - b_set) is within this band (conditional integration, against "
              "windup in a transfer); 0 = always", (0.0, 1e6)),
        _spec("mpc.q_X", 0.0, "s^2/m^2", "mpc: weight on the crane's speed squared (damps "
              "the crane's motion)", (0.0, 1e12)),
        _spec("mpc.r_v", 0.05, "-", "mpc: weight on (force rate / 1 MN/s)^2", (1e-12, 1e12)),
        _spec("mpc.slack_weight", 100.0, "-", "mpc: price of a speed or stroke overrun "
              "(m/s or m; linear and squared)", (0.0, 1e12)),
        _spec("mpc.solve_every", 10, "-", "mpc: control periods per solve (the outer loop); "
              "between solves the force follows the plan's rate", (1, 100000)),
        _spec("mpc.time_budget", 1.0, "-", "mpc: a solve longer than this fraction of the "
              "outer period (mpc.solve_every control periods, wall time) is late: its plan is "
              "not used (fallback); 0 = no budget", (0.0, 1e6)),
        _spec("mpc.load_walk", 0.0, "N/m/sqrt(s)", "mpc: random-walk density of a current's "
              "load in the law's own filter (mpc_filter); 0 = no filter: the law projects "
              "the whole estimate", (0.0, 1e6)),
        _spec("mpc.load_rate_walk", 0.0, "N/m/s/sqrt(s)", "mpc filter: random-walk density "
              "of the load's rate", (0.0, 1e6)),
        _spec("mpc.force_walk", 1.0e4, "N/sqrt(s)", "mpc filter: random-walk density of a "
              "force on the crane besides the law's", (1e-9, 1e9)),
        _spec("mpc.filter_rate_std", 0.0, "N/m/s", "mpc filter: std of the load's rate at "
              "the first call, beyond the steady state's (a current may already be "
              "changing)", (0.0, 1e6)),
        _spec("mpc.filter_cable_std", 0.0, "m/s", "mpc filter: std of X, Y and the cable's "
              "z and w at the first call, beyond the steady state's (a swing the estimate "
              "has not rebuilt; e_b then takes the estimate's stated variance); 0 = the "
              "filter trusts the estimate it starts from", (0.0, 1e3)),
        ParameterSpec("mpc.filter_load_known", False, "-", "mpc filter: the load starts "
                      "known (d is the change since the first call, zero then) instead of "
                      "at the steady state's variance", scope="controller"),
        ParameterSpec("mpc.filter_rate_hold", False, "-", "mpc filter: hold the load's "
                      "rate g while the reference moves (a transfer's own drag is not a "
                      "current that strengthens)", scope="controller"),
        _spec("mpc.filter_force_std", 1.0e5, "N", "mpc filter: std of the force error over "
              "an outer period", (1e-6, 1e9)),
        _spec("mpc.filter_velocity_std", 0.02, "m/s", "mpc filter: std of X^",
              (1e-9, 1e3)),
        _spec("mpc.filter_payload_velocity_std", 0.05, "m/s", "mpc filter: std of Y^",
              (1e-9, 1e3)),
        _spec("mpc.filter_position_std", 0.1, "m", "mpc filter: std of b_L^", (1e-9, 1e3)),
        _spec("mpc.setpoint_rate", 0.0, "m/s", "mpc: the reference moves to a new set point "
              "at most this fast (the integral waits until it arrives); 0 = at once",
              (0.0, 100.0)),
        _spec("mpc.setpoint_lag", 0.0, "s", "mpc: with mpc.setpoint_rate, the reference "
              "also moves at most gap / this per second: it slows down near the set point "
              "(a first-order approach); 0 = at the rate to the end", (0.0, 1e4)),
    )  # fmt: skip

    def __init__(self, context: LawContext) -> None:
        super().__init__(context)
        v = context.value
        steps = round(v("mpc.horizon") / v("mpc.step"))
        if steps < 1:
            raise LawError("parameter mpc.horizon must be at least one mpc.step")
        self.model = reduced_model(context.system, int(v("mpc.n_design")),
                                   int(v("mpc.modes")), v("mpc.step"))  # fmt: skip
        cr = context.crane
        limits = {"force": self.saturation, "rate": cr.bound("force_rate_max"),
                  "speed": cr.bound("speed_max"), "stroke": cr.bound("stroke")}  # fmt: skip
        weights = {"q_b": v("mpc.q_b"), "q_i": v("mpc.q_i"), "q_X": v("mpc.q_X"),
                   "r_v": v("mpc.r_v"),
                   "slack": v("mpc.slack_weight")}  # fmt: skip
        self.problem = MpcProblem(self.model, steps, weights, limits)
        self.schedule = SetpointSchedule(context)
        #: the reference the plan regulates b_L^ to, and the set point it moves to
        # (from the set point before the move: a task from the first call ramps from there)
        self.setpoint = self.goal = self.schedule.initial
        self._period = float(context.period)
        self._reference_step = v("mpc.setpoint_rate") * self._period
        self._reference_lag = v("mpc.setpoint_lag") if self._reference_step > 0.0 else 0.0
        self._integral_band = v("mpc.integral_band") or math.inf
        self._rate_hold = bool(context.values["mpc.filter_rate_hold"])
        self.solve_every = int(v("mpc.solve_every"))
        if self.solve_every < 1:
            raise LawError(f"parameter mpc.solve_every = {self.solve_every} must be >= 1")
        self._budget = v("mpc.time_budget") * self._period * self.solve_every
        self._nodes = np.linspace(0.0, 1.0, self.model.n_cells + 1)
        self._fine = np.linspace(0.0, 1.0, context.grid.N + 1)
        self.filter: LoadFilter | None = None
        if v("mpc.load_walk") > 0.0:
            self.filter = LoadFilter(
                self.model, self._period * self.solve_every,
                (v("mpc.load_walk"), v("mpc.load_rate_walk"), v("mpc.force_walk")),
                v("mpc.filter_force_std"),
                (v("mpc.filter_velocity_std"), v("mpc.filter_payload_velocity_std"),
                 v("mpc.filter_position_std")),
                rate_std=v("mpc.filter_rate_std"), cable_std=v("mpc.filter_cable_std"),
                load_known=bool(context.values["mpc.filter_load_known"]),
            )  # fmt: skip
        self.reset()

    def reset(self) -> None:
        """Zero the counters, the law's states (U, b0, q) and the plan."""
        super().reset()
        self.U = self.b0 = self.q = 0.0
        self._sent, self._sent_n, self._filtering = 0.0, 0, False
        self._home: float | None = None
        self.plan: FloatArray | None = None
        self._plan_age = 0
        self._since_solve = self.solve_every
        self.counts = {"mpc_failed": 0, "mpc_late": 0, "mpc_fallbacks": 0}
        self.solve_times: list[float] = []

    def modal_state(self, est: EstimateLike, error: float) -> FloatArray:
        """z = [xi, U, b0, q, d, f, g] of the estimate (module docstring, step 1): xi the
        projection of the whole estimate and d = f = g = 0, or, with the law's own filter,
        its filtered xi, load, crane force and load rate."""
        load = rate = force = 0.0
        if self.filter is None or not self._filtering:  # the filter starts from it
            z_c = np.interp(self._nodes, self._fine, est.z)
            w_c = np.interp(self._nodes, self._fine, est.w)
            x = np.concatenate([[float(est.X), float(est.Y)], z_c, w_c, [error]])
            xi = self.model.P @ x
        if self.filter is not None:
            b0 = float(getattr(est, "b0_hat", math.nan))
            if math.isfinite(b0):  # the crane's own reading: b0 from it, not from X^
                if self._home is None:
                    self._home = b0
                self.b0 = b0 - self._home
            relative = error + self.setpoint - self.b0  # b_L^ - b0
            variance = float(getattr(est, "b_L_variance", math.nan))
            if self._filtering:
                y = np.array([float(est.X), float(est.Y), error])
                # in a transfer the cable's own drag is not a current's change of rate
                moving = self._rate_hold and self.setpoint != self.goal
                U = self._sent / max(self._sent_n, 1)
                s = self.filter.step(U, y, relative, variance, hold_rate=moving)
                xi, (load, rate, force) = s[:-3], s[-3:]
            else:
                self.filter.start(xi, relative, variance)
                self._filtering = True
            self._sent, self._sent_n = 0.0, 0
        return np.concatenate([xi, [self.U, self.b0, self.q, load, force, rate]])

    def _force(self, est: EstimateLike) -> float:
        goal = self.schedule.value(self.steps)
        if goal != self.goal:  # a new task: integral, plan and solver start again
            self.goal, self.q, self.plan = goal, 0.0, None
            self._since_solve = self.solve_every
            self.problem.restart()
        self._move_reference()
        error = payload_position(est) - self.setpoint
        if self._since_solve >= self.solve_every:
            self._since_solve = 0
            rate = self._solved_rate(self.modal_state(est, error))
        else:
            rate = self._plan_rate()
        self._since_solve += 1
        self.U = self.U + rate * self._period
        self._sent += self.U
        self._sent_n += 1
        if self.setpoint == self.goal and abs(error) <= self._integral_band:
            # no integral of the lag behind a moving reference, nor of a transient's
            # error outside the band (anti-windup: the state's, not a clock's)
            self.q += self._period * error
        self.b0 += self._period * float(est.X)
        return self.U

    def _move_reference(self) -> None:
        """Move the reference ``setpoint`` to the goal: at once, or by at most
        ``mpc.setpoint_rate`` x period per call, and with ``mpc.setpoint_lag`` by at most
        gap x period / lag; within REFERENCE_ARRIVED_M it arrives (the law's own state,
        no clock)."""
        gap = self.goal - self.setpoint
        step = self._reference_step
        if self._reference_lag > 0.0:  # slower near the goal: a first-order approach
            step = min(step, abs(gap) * self._period / self._reference_lag)
        reference = (
            self.goal
            if step <= 0.0 or abs(gap) <= max(step, REFERENCE_ARRIVED_M)
            else self.setpoint + math.copysign(step, gap)
        )
        if reference != self.setpoint:
            if self.filter is not None:  # the filter's e_b moves with the reference
                self.filter.shift(self.model.P[:, -1] * (self.setpoint - reference))
            self.setpoint = reference

    def _solved_rate(self, z0: FloatArray) -> float:
        """The first rate of a new plan for the state ``z0``; the fallback (the last plan
        continued) when the solve fails or is late, counted."""
        plan, wall = self.problem.solve(z0)
        self.solve_times.append(wall)
        if plan is None or wall > self._budget > 0.0:
            self.counts["mpc_failed" if plan is None else "mpc_late"] += 1
            self.counts["mpc_fallbacks"] += 1
            return self._plan_rate()
        self.plan, self._plan_age = plan, 0
        return float(plan[0])

    def _plan_rate(self) -> float:
        """The current plan's rate at this call (0, a held force, past its end or with no
        plan)."""
        self._plan_age += 1
        if self.plan is None:
            return 0.0
        k = int(self._plan_age * self._period / self.model.step)
        return float(self.plan[k]) if k < self.plan.size else 0.0

    def diagnostics(self) -> dict[str, ParameterValue]:
        times = np.array(self.solve_times) if self.solve_times else np.zeros(1)
        out: dict[str, Any] = {**super().diagnostics(), **self.counts}
        out |= {
            "mpc_solve_p50_s": float(np.percentile(times, 50)),
            "mpc_solve_p99_s": float(np.percentile(times, 99)),
            "mpc_modes": self.model.modes,
            "mpc_step_s": self.model.step,
            "payload_setpoint_m": self.goal,
            "mpc_reference_m": self.setpoint,
        }
        return out

    def carry_state_from(self, other: ControlLaw) -> None:
        """Keep the force, crane position and integral of the law this one replaces, and
        its filter's state when both filter on the same reduced model."""
        if isinstance(other, MpcLaw):
            self.U, self.b0 = other.U, other.b0
            self.q = other.q if other.setpoint == self.setpoint else 0.0
            self.setpoint = other.setpoint if other.goal == self.goal else self.setpoint
            mine, theirs = self.filter, other.filter
            if mine is not None and theirs is not None and mine.s.shape == theirs.s.shape:
                mine.s, mine._D0 = theirs.s.copy(), theirs._D0  # the same reduced model
                self._filtering, self._home = other._filtering, other._home
                self._sent, self._sent_n = other._sent, other._sent_n
