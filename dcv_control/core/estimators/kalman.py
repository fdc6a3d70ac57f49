"""``observer.estimator: kalman`` — the paper's observer aided by a Kalman filter that
fuses acoustic position fixes and estimates the accelerometer's bias.

Structure (the choice and its measured error: ``docs/sensing.md``)
------------------------------------------------------------------
The paper's observer (:class:`~dcv_control.core.observer.Observer`) integrates the
accelerometer twice: with a bias beta its velocity drifts as beta t and its b_L^ as
beta t^2 / 2. Here the integration belongs to :class:`PayloadFilter`, a Kalman filter on
[b_L, Y, beta] with the accelerometer as its input, on the accelerometer's delayed axis
t_j = t_k - tau. At every step:

1. the filter predicts x_j from x_{j-1} with the samples a_{j-1}, a_j;
2. the paper's observer takes the bias-corrected sample a_j - beta^ (its integrator
   started from the filter's x_{j-1}, so its measured velocity is the filter's Y_j);
3. the fixes (``sim.sensors: position_fix``) whose sample time the filter has reached are
   fused at their sample time (the ring of past states of :mod:`payload_filter`);
4. the observer's measured velocity and position are set to the corrected x_j, so its
   cable, crane and payload velocity estimates follow the corrected velocity through its
   own injection gains, and its exact predictor carries b_L^ from t_j to t_k;
5. the crane's own readings (``sim.sensors: crane_state``, value (b0, X)) taken by t_j
   correct the crane velocity: X^d_j += g (X - X^d_j), g = ``kalman.crane_velocity_gain``,
   the change carried into the prediction and the delay line by the unit X response
   propagated over tau. The observer's crane ODE knows only the crane force and the cable;
   a current's load on the cable pulls the crane too, and a design model with no static
   equilibrium under a held force (a free-floating crane-cable-payload system) lets X^
   wander by metres per second without this correction (``docs/sensing.md``).

The estimate is the observer's at t_k with ``b_L_variance`` = Var b_L(t_k) from the
filter's covariance carried over tau and, with crane readings, ``b0_hat`` = the newest
reading's position carried to t_k at its velocity. Cost per step: the paper's O(N) plus a
3x3 predict; a fix costs O(j - i) vectorised (the steps from its sample to now). A
missing sample is replaced by the last one (held).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import fields
from typing import ClassVar

import numpy as np

from dcv_control.core.estimators.base import Estimator, EstimatorContext
from dcv_control.core.estimators.payload_filter import PayloadFilter, payload_model
from dcv_control.core.measurement import Measurement
from dcv_control.core.observer import Observer
from dcv_control.core.observer_design import propagated_profile
from dcv_control.core.observer_estimate import Estimate, FloatArray, ObserverError
from dcv_control.core.sandwich_state import SandwichState
from dcv_control.core.schema_sensing import KalmanConfig

__all__ = ["CRANE_SENSOR", "FIX_SENSOR", "KalmanEstimator"]

#: The sensor whose measurements the filter fuses (value (b_L,) in m).
FIX_SENSOR = "position_fix"
#: The crane's own drive readings (value (b0, X) in m, m/s): X corrects X^.
CRANE_SENSOR = "crane_state"
_OUTCOMES = ("fused", "gated", "stale", "out_of_order")


class _AidedObserver(Observer):
    """The paper's observer whose accelerometer integrator the filter sets and whose crane
    velocity the crane's own readings correct."""

    _crane_profile: FloatArray | None = None

    def set_integrator(self, Y: float, b_L: float, a_prev: float) -> None:
        """Measured velocity (m/s) and position (m) at t_j, the last sample (m/s^2)."""
        self._Ymeas, self._Bmeas, self._a_prev = float(Y), float(b_L), float(a_prev)

    def correct_crane_velocity(self, X_measured: float, gain: float) -> float:
        """Move the delayed estimate's crane velocity X^d_j by ``gain`` (X_measured - X^d_j)
        and carry the change into the prediction x^p_k and the delay line v (the unit
        X response propagated n_delay steps, built once). Returns the innovation (m/s)."""
        if self._crane_profile is None:
            N = self.N
            unit = SandwichState(X=1.0, Y=0.0, z=np.zeros(N + 1), w=np.zeros(N + 1))
            P, G = propagated_profile(self.system, self.grid, self.coefficients, unit)
            self._crane_profile = np.concatenate([self._flat_buffers(unit), P, G])
        innovation = float(X_measured) - float(self._xd[0])
        buf = self._bufs[self._cur]
        buf += (gain * innovation) * self._crane_profile
        return innovation

    def build_estimate(self) -> Estimate:
        """The estimate at t_k from the current state (after consume)."""
        self._last = self._make_estimate()
        return self._last


class KalmanEstimator(Estimator):
    """The paper's observer with a bias-and-position Kalman filter (module docstring).

    Parameters
    ----------
    context : the design (system, grid, gains, Y(0)); ``context.values`` holds the
        ``kalman.*`` parameters (defaults:
        :class:`~dcv_control.core.schema_sensing.KalmanConfig`).
    """

    name: ClassVar[str] = "kalman"
    sensors: ClassVar[tuple[str, ...]] = (FIX_SENSOR, CRANE_SENSOR)

    @classmethod
    def from_context(cls, context: EstimatorContext) -> KalmanEstimator:
        """Design the observer and the filter for ``context``."""
        return cls(context)

    def __init__(self, context: EstimatorContext) -> None:
        cfg = KalmanConfig()
        values = {f.name: context.values.get(f"kalman.{f.name}", getattr(cfg, f.name))
                  for f in fields(KalmanConfig)}  # fmt: skip
        self.config = KalmanConfig(**{k: float(v) for k, v in values.items()})
        self.observer: _AidedObserver = _AidedObserver(
            context.system,
            context.grid,
            context.gains,
            payload_velocity_at_start=context.payload_velocity_at_start,
            start_time=context.start_time,
        )
        self.gains = context.gains
        obs, co = self.observer, self.observer.coefficients
        self.dt, self.n_delay = obs.dt, obs.n_delay
        A1 = obs._A1
        den = 1.0 + co.W1_1 * A1
        F, G, Q = payload_model(
            (co.eA1 - co.W0_1 * A1) / den, co.W0_1 / den, co.W1_1 / den, self.dt,
            self.config.accel_noise_density, self.config.bias_walk,
        )  # fmt: skip
        window = max(1, round(self.config.history / self.dt))
        self.filter = PayloadFilter(F, G, Q, window, self.n_delay)
        c = self.config
        self._x0 = np.array([obs.payload_position_at_start, obs.payload_velocity_at_start, 0.0])
        self._P0 = np.diag(
            [c.initial_position_std**2, c.initial_velocity_std**2, c.initial_bias_std**2]
        )
        self._a_prev = 0.0
        self._pending: list[Measurement] = []
        self._crane_pending: list[Measurement] = []
        self._crane_last: Measurement | None = None
        #: Fixes received, fused, gated out, refused (stale, out of order); samples held.
        self.counts = {"fixes_received": 0, "missing_samples": 0, "crane_fused": 0} | {
            f"fixes_{o}": 0 for o in _OUTCOMES
        }
        self._last = self._with_variance(obs.estimate, c.initial_position_std**2)

    @staticmethod
    def _with_variance(est: Estimate, variance: float) -> Estimate:
        est.b_L_variance = float(variance)
        return est

    @property
    def estimate(self) -> Estimate:
        """The estimate of the last :meth:`update` (with ``b_L_variance``)."""
        return self._last

    @property
    def bias(self) -> float:
        """The bias estimate beta^ at t_j (m/s^2)."""
        return float(self.filter.x[2]) if self.filter.j >= 0 else 0.0

    def diagnostics(self) -> dict[str, str]:
        """``bias_estimate`` (beta^ in m/s^2, :attr:`bias`), ``bias_std`` (its standard
        deviation, m/s^2) and the counters (``fixes_received``, ``fixes_fused``,
        ``fixes_gated``, ``fixes_stale``, ``fixes_out_of_order``, ``missing_samples``)."""
        f = self.filter
        std = math.sqrt(max(float(f.P[2, 2]), 0.0)) if f.j >= 0 else self.config.initial_bias_std
        out = {"bias_estimate": f"{self.bias:.9g}", "bias_std": f"{std:.9g}"}
        return out | {k: str(v) for k, v in self.counts.items()}

    def update(self, accel: float | None, measurements: Sequence[Measurement] = ()) -> Estimate:
        """Take the sample arriving at t_k and the fixes arriving then; the estimate at t_k."""
        obs = self.observer
        for m in measurements:
            if m.sensor == FIX_SENSOR:
                self.counts["fixes_received"] += 1
                self._pending.append(m)
            elif m.sensor == CRANE_SENSOR:
                self._crane_pending.append(m)
                self._crane_last = m
        ok = accel is not None and math.isfinite(accel)
        if obs.k < self.n_delay:
            obs.consume(accel if ok else None)
            var = float(self._P0[0, 0])
        else:
            if not ok:
                self.counts["missing_samples"] += 1
            a = float(accel) if ok else self._a_prev  # type: ignore[arg-type]
            self._delayed_step(obs.k - self.n_delay, a)
            var = self.filter.position_variance_ahead()
        self._last = self._with_variance(obs.build_estimate(), var)
        last = self._crane_last
        if last is not None:  # the newest reading carried to t_k at its own speed
            self._last.b0_hat = last.value[0] + last.value[1] * (self._last.t - last.sample_time)
        return self._last

    def _delayed_step(self, j: int, a: float) -> None:
        """Steps 1-4 of the module docstring at the delayed index j."""
        obs, f = self.observer, self.filter
        if j == 0:
            f.start(self._x0, self._P0)
            obs.consume(a)
        else:
            x = f.x
            beta = float(x[2])
            obs.set_integrator(float(x[1]), float(x[0]), self._a_prev - beta)
            f.predict(self._a_prev, a)
            obs.consume(a - beta)
        self._a_prev = a
        self._fuse_due(j)
        self._fuse_crane_due(j)
        x = f.x
        obs.set_integrator(float(x[1]), float(x[0]), a - float(x[2]))

    def _fuse_due(self, j: int) -> None:
        """Fuse the pending fixes taken by t_j, in the order they were taken."""
        if not self._pending:
            return
        self._pending.sort(key=lambda m: m.sample_time)
        waiting = []
        for m in self._pending:
            index = round((m.sample_time - self.observer.start_time) / self.dt)
            R = m.variance[0] if m.variance else self.config.fix_std**2
            outcome = self.filter.fuse(index, float(m.value[0]), R, self.config.gate_sigma)
            if outcome == "waiting":
                waiting.append(m)
            else:
                self.counts[f"fixes_{outcome}"] += 1
        self._pending = waiting

    def _fuse_crane_due(self, j: int) -> None:
        """Correct X^d_j with the crane velocity readings taken by t_j (step 5 of the module
        docstring), in the order they were taken."""
        gain = self.config.crane_velocity_gain
        if not self._crane_pending or gain == 0.0:
            return
        waiting = []
        for m in self._crane_pending:
            index = round((m.sample_time - self.observer.start_time) / self.dt)
            if index > j:
                waiting.append(m)
                continue
            self.observer.correct_crane_velocity(float(m.value[1]), gain)
            self.counts["crane_fused"] += 1
        self._crane_pending = waiting

    def consume(self, accel: float | None, measurements: Sequence[Measurement] = ()) -> None:
        """:meth:`update` (the filter's state is the same either way)."""
        self.update(accel, measurements)

    def advance(self, U: float) -> None:
        """The force (N) over [t_k, t_{k+1}): the observer's predictor moves on."""
        if not math.isfinite(U):
            raise ObserverError(f"force U = {U!r} N must be finite")
        self.observer.advance(U)
