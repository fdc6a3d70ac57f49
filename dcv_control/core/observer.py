"""Causal delay-compensated state observer (Wang & Krstic, Section 3; DCV form, Section 6).

Realisation (derivation in ``docs/observer.md``)
------------------------------------------------
Read literally, ``eq:observer1``-``eq:observer8`` with ``H5`` from ``eq:H5g5a`` is not a
causal initial-value problem: ``h5`` cancels the time derivative of v^ at the sensor end and
the innovation at time t is fixed only by y_out(t + tau) (see :func:`literal_sensor_end_map`
for the explicit discretisation: undamped at x = 2, unstable overall). This module realises
the same error dynamics causally, in two parts:

1. **Delayed observer** (the paper's observer with tau = 0, run on the delayed time axis).
   At real step k the accelerometer sample a_k = Y'(t_k - tau) arrives; with
   j = k - n_delay the delayed observer steps from t_{j-1} to t_j with the recorded force
   U_{j-1}. Its output injections are (n = m = 1, tau = 0, derived in the docs)::

       eps      = (ytilde' - Abar1 ytilde) / (C1 B1)   (= ztilde(1, t) exactly)
       h1       = +q1 K1(1) eps        (X^ ODE; the paper's eq:Tran1 has the opposite sign)
       h2(x)    = -q1 phi(x, 1) eps    (z^ source)
       h3(x)    = -q1 psi(x, 1) eps    (w^ source)
       h4       = q eps + ytilde       (w^(1) boundary; makes wtilde(1) = 0)
       Gamma1   = L1                   (Y^ ODE, times ytilde)

   with ``ytilde = C1 (Y_meas - Y^)`` and ``ytilde' = C1 (a - Y^')``, ``Y^'`` taken from the
   observer's own ODE, which reduces to ``eps = (a - A1 Y_meas) / B1 - z^(1)`` (no
   numerical differentiation). The injections enter :func:`sandwich_step_into` (the plant's
   own discretisation) trapezoidally, as pairs (value at t_{j-1}, value at t_j); the t_j
   half is implicit in (eps_j, ytilde_j) and is solved in closed form (a 2x2 system), so
   with the exact model eps_j = ztilde_j(1), ytilde_j = C1 Ytilde_j and wtilde_j(1) = 0 hold
   exactly at every node time.

2. **Exact predictor** over [t - tau, t]: with M the one-step map of the model and
   Delta_j the injection increment of the delayed step,
   ``x^p_k = M^{n_delay} x^d_{k - n_delay} + sum of M^i B0 U`` is kept incrementally::

       update(a_k):  x^p_k     += M^{n_delay} Delta_j     (4 precomputed profiles)
       advance(U_k): x^p_{k+1}  = M x^p_k + G U_k        (one model step)

   so that a step costs O(N). Nominally the predicted error is
   ``x~^p_k = M^{n_delay} x~^d_{k - n_delay}``: it decays with the eigenvalues of the
   delayed observer's error system (those of Abar0 = A0 - L0 C0 and
   Abar1 = A1 - L1 C1 = A1 - e^{tau A1} L1 C1 e^{-tau A1}), delayed by tau.

The delay state v^(x, t), x in [1, 2], is the payload-velocity history
``v^(1 + l / n_delay, t_k) = C1 Y^(t_{k - l} | data at t_k)``: the model prediction from the
delayed observer's state, updated at every step with the same profiles (so v^(2) is the
delayed estimate C1 Y^d and v^(1) = C1 Y^p). The payload displacement is
``b_L^ = b_L(0) + int_0^{t - tau} Y_meas + int_{t - tau}^{t} v^ / C1``.

Timing convention (one loop iteration at node time t_k = k dt)
--------------------------------------------------------------
::

    a_k = plant.measurement()   # payload acceleration at t_k - tau (0.0 while t_k < tau)
    est = obs.update(a_k)       # estimate of the state at t_k
    U_k = controller(est)
    obs.advance(U_k)            # force held over [t_k, t_{k+1}); observer now at t_{k+1}
    plant.step(U_k)

``update`` must be called exactly once before each ``advance``. Samples passed for
k < n_delay carry no information (the sensor has not delivered yet) and are ignored.

Velocity measurement: the observer integrates the accelerometer with the quadrature that the
characteristic-grid scheme implies for the payload ODE (exact for the model)::

    Y_meas_j = Y_meas_{j-1} + (W0 a_{j-1} + W1 a_j) / (1 + W1 A1)

starting from ``payload_velocity_at_start`` (the paper's "known initial value"). If that
value is wrong by b, the measured velocity carries the constant bias b; the error then
converges (with the same rates) to a constant offset proportional to b instead of zero and
the displacement estimate drifts linearly (measured numbers: ``docs/observer.md``).

The parts: the estimate types (:mod:`~dcv_control.core.observer_estimate`), the design
built once (:mod:`~dcv_control.core.observer_design`: injection gains, predictor profiles)
and the literal form (:mod:`~dcv_control.core.observer_literal`); this module runs the
observer and the predictor and keeps every name importable from here.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from dcv_control.core import characteristic_kernel, paper_design_cache
from dcv_control.core.estimators.base import Estimator, EstimatorContext
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.measurement import Measurement
from dcv_control.core.model import (
    PAPER_PAYLOAD_VELOCITY_AT_START,
    Gains,
    SandwichedSystem,
    design_matrices,
)
from dcv_control.core.observer_design import (
    TAU_RELATIVE_TOLERANCE,
    InjectionGains,
    _check_arguments,
    _check_initial,
    _zero_state,
    injection_gains,
    predictor_profiles,
)
from dcv_control.core.observer_estimate import (
    ESTIMATE_SCALARS,
    DelayedEstimate,
    Estimate,
    FloatArray,
    ObserverError,
)
from dcv_control.core.observer_kernels import ObserverKernels
from dcv_control.core.observer_literal import literal_sensor_end_map
from dcv_control.core.row_stepper import RowStepper
from dcv_control.core.sandwich_state import SandwichState
from dcv_control.core.step_coefficients import StepCoefficients

__all__ = [
    "ESTIMATE_SCALARS",
    "TAU_RELATIVE_TOLERANCE",
    "DelayedEstimate",
    "Estimate",
    "FloatArray",
    "InjectionGains",
    "Observer",
    "ObserverError",
    "injection_gains",
    "literal_sensor_end_map",
]


class Observer(Estimator):
    """Causal delay-compensated observer (see the module docstring for the realisation):
    estimator ``paper`` of the estimator seam, the default.

    Parameters
    ----------
    system : sandwiched-system coefficients (n = m = 1, q1 = q2), tau = grid.tau.
    grid : the characteristic grid shared with the plant (q1 dt = 1/N).
    gains : observer gains L0, L1 (F0, F1 unused); checked with
        :func:`dcv_control.core.model.design_matrices` (Abar0, Abar1 Hurwitz).
    payload_velocity_at_start : Y(0) (m/s), the initial value of the velocity integrated
        from the accelerometer (paper: -2 m/s). Independent of the initial estimate.
    payload_position_at_start : b_L(0) (m), start of the displacement estimate.
    initial : initial estimate (X^, Y^, z^, w^) at the run's start (default: zero).
    kernels : precomputed kernels for (system, L0, grid.N) (default: solved, cached).
    start_time : the run's first instant t_0 (s, ``sim.start_time``): the estimate at step
        k is stamped t_0 + k dt; nothing else depends on it.

    Raises
    ------
    ObserverError
        Wrong shapes, non-finite values, tau inconsistent with the grid.
    dcv_control.core.model.GainError
        If L0 or L1 makes Abar0 or Abar1 non-Hurwitz.
    """

    name: ClassVar[str] = "paper"

    @classmethod
    def from_context(cls, context: EstimatorContext) -> Observer:
        """The observer of ``context``'s system, grid and gains (L0, L1)."""
        return cls(
            context.system,
            context.grid,
            context.gains,
            payload_velocity_at_start=context.payload_velocity_at_start,
            start_time=context.start_time,
        )

    def __init__(
        self,
        system: SandwichedSystem,
        grid: CharacteristicGrid,
        gains: Gains,
        *,
        payload_velocity_at_start: float = PAPER_PAYLOAD_VELOCITY_AT_START,
        payload_position_at_start: float = 0.0,
        initial: SandwichState | None = None,
        kernels: ObserverKernels | None = None,
        start_time: float = 0.0,
    ) -> None:
        _check_arguments(system, grid, payload_velocity_at_start, payload_position_at_start)
        self.design = design_matrices(system, gains)
        self.coefficients = StepCoefficients.from_system(system, grid)
        self.system = system
        self.grid = grid
        self.gains = gains
        self.N = grid.N
        self.n_delay = grid.n_delay
        self.dt = grid.dt
        self.start_time = float(start_time)
        if kernels is None:
            kernels = paper_design_cache.observer_kernels(system, gains.L0, grid.N)
        if kernels.N != grid.N:
            raise ObserverError(f"kernels.N = {kernels.N} must equal grid.N = {grid.N}")
        self.kernels = kernels
        self.injections = injection_gains(system, gains, kernels)
        self.wave_speed = float(system.q1 * system.length)
        self._A1 = float(system.A1[0, 0])
        self._B1 = float(system.B1[0, 0])
        self._C1 = float(system.C1[0, 0])
        self.payload_velocity_at_start = float(payload_velocity_at_start)
        self.payload_position_at_start = float(payload_position_at_start)
        if initial is None:
            initial = _zero_state(grid.N)
        _check_initial(initial, grid.N)
        prof = predictor_profiles(system, grid, self.coefficients, self.injections)
        self._D, self._Minv, self._P, self._G = prof.D, prof.Minv, prof.P, prof.G
        self._init_buffers(initial)
        self._init_state()

    def _init_buffers(self, initial: SandwichState) -> None:
        """Two buffers [x^d | x^p | v] (rows x = [X, Y, z, w], M = 2N+4 each, then the delay
        line v, s = k - nd .. k); advance() steps both rows of the current buffer into the
        other one (x^d one step ahead, for the next update) and shifts v."""
        N, nd = self.N, self.n_delay
        M = 2 * N + 4
        self._M = M
        self._bufs = (np.empty(2 * M + nd + 1), np.empty(2 * M + nd + 1))
        self._rows = (self._bufs[0][: 2 * M].reshape(2, M), self._bufs[1][: 2 * M].reshape(2, M))
        self._cur = 0
        self._rows[0][0] = self._flat_buffers(initial)
        self._rows[0][1] = self._rows[0][0]
        self._bufs[0][2 * M :] = self._C1 * float(initial.Y)
        # True once advance() has stepped x^d: row 0 of the current buffer is then
        # M x^d_j + G U_j (its innovation not yet added) and x^d_j is row 0 of the other one
        self._xd_pending = False
        self._stepper = RowStepper(self.coefficients, self._rows[0], self._rows[1], head=2)
        # injection profiles of x^d, x^p and v in one (4, 2M + nd + 1) matrix; the update
        # buf += c @ E is one pass (compiled, characteristic_kernel.add_combination)
        self._E = np.concatenate([self._D, self._P, self._G], axis=1)
        self._v_weights = np.full(nd + 1, self.dt / self._C1)
        self._v_weights[[0, -1]] *= 0.5
        self._D_zN = (float(self._D[0, N + 2]), float(self._D[1, N + 2]))
        self._D_Y = (float(self._D[0, 1]), float(self._D[1, 1]))
        self._Mi = tuple(float(m) for m in self._Minv.reshape(-1))

    def _init_state(self) -> None:
        """Step counters, innovations, the measured velocity and position, the force line."""
        self._c = np.zeros(4)
        self.k = 0
        self.j = -1  # delayed index of self._xd once the first sample has arrived
        self._eps_prev = 0.0
        self._ytil_prev = 0.0
        self._Ymeas = self.payload_velocity_at_start
        self._a_prev = 0.0
        self._Bmeas = self.payload_position_at_start
        self._U = np.zeros(self.n_delay + 1)
        self._updated = False
        self.missing_samples = 0
        self._last: Estimate | None = self._make_estimate()  # None: after consume()

    # ------------------------------------------------------------------ helpers
    def _flat_buffers(self, s: SandwichState) -> FloatArray:
        buf = np.empty(2 * self.N + 4)
        buf[0] = s.X
        buf[1] = s.Y
        buf[2 : self.N + 3] = s.z
        buf[self.N + 3 :] = s.w
        return buf

    def _state_view(self, buf: FloatArray) -> SandwichState:
        N = self.N
        return SandwichState(X=float(buf[0]), Y=float(buf[1]), z=buf[2 : N + 3], w=buf[N + 3 :])

    @property
    def _xd(self) -> FloatArray:
        """x^d_j = [X, Y, z, w] (a view)."""
        row: FloatArray = self._rows[1 - self._cur if self._xd_pending else self._cur][0]
        return row

    @property
    def _xp(self) -> FloatArray:
        """x^p_k = [X, Y, z, w] (a view)."""
        row: FloatArray = self._rows[self._cur][1]
        return row

    @property
    def _v(self) -> FloatArray:
        """Delay line v at s = k - nd .. k (a view)."""
        return self._bufs[self._cur][2 * self._M :]

    def _b_L_hat(self, v: FloatArray) -> float:
        nd = self.n_delay
        if self.k >= nd:  # the whole line: trapezoid weights dt / C1 (1/2, 1, ..., 1, 1/2)
            return self._Bmeas + float(np.dot(self._v_weights, v))
        j0 = max(self.k - nd, 0)
        seg = v[j0 - (self.k - nd) :]
        integral = 0.0
        if seg.size > 1:
            integral = (
                self.dt
                * (float(np.add.reduce(seg)) - 0.5 * (seg.item(0) + seg.item(-1)))
                / self._C1
            )
        return self._Bmeas + integral

    def _make_estimate(self) -> Estimate:
        N = self.N
        M = self._M
        buf = self._bufs[self._cur]
        zw = buf[M + 2 : 2 * M].copy()  # z^p, w^p in one copy
        v = buf[2 * M :]
        return Estimate(
            t=self.start_time + self.k * self.dt,
            X=buf.item(M),
            Y=buf.item(M + 1),
            b_L_hat=self._b_L_hat(v),
            z=zw[: N + 1],
            w=zw[N + 1 :],
            v=v[::-1].copy(),
            wave_speed=self.wave_speed,
        )

    # ------------------------------------------------------------------ public API
    @property
    def t(self) -> float:
        """Current node time t_k = t_0 + k dt (s)."""
        return self.start_time + self.k * self.dt

    @property
    def estimate(self) -> Estimate:
        """The estimate returned by the last :meth:`update` (or the initial one); after
        :meth:`consume`, the estimate at t_k built on first access before :meth:`advance`.

        Raises
        ------
        ObserverError
            If the last step was :meth:`consume` and :meth:`advance` has been called since.
        """
        if self._last is None:
            if not self._updated:
                raise ObserverError("consume() keeps no estimate past advance(); use update()")
            self._last = self._make_estimate()
        return self._last

    @property
    def delayed_estimate(self) -> DelayedEstimate:
        """The tau-delayed observer's state x^d at t_j (j = k - n_delay after an update)."""
        return DelayedEstimate(
            j=self.j,
            t=self.start_time + self.j * self.dt,
            state=self._state_view(self._xd.copy()),
            epsilon=self._eps_prev,
            y_tilde=self._ytil_prev,
            Y_meas=self._Ymeas,
        )

    def update(self, accel: float | None, measurements: Sequence[Measurement] = ()) -> Estimate:
        """Consume the accelerometer sample arriving at t_k; return the estimate at t_k.

        Parameters
        ----------
        accel : payload acceleration Y'(t_k - tau) (m/s^2 in the model's convention);
            ``None`` for a missing sample (counted in :attr:`missing_samples`): the delayed
            observer then uses a virtual sample, B1 z(1) + f_L estimated as
            B1 (z^(1) + eps_{j-1}) (last innovation held) and the velocity advanced with the
            model's Y-scheme, so the innovations change by O(dt) and the w^(1) injection
            stays consistent (dropping the innovation instead would leave a one-cell spike
            q ztilde(1) + C1 Ytilde in wtilde(1) that lives for two travel times). Each
            missing sample adds a velocity bias of order W1 B1 (ztilde_j(1) - ztilde_{j-1}(1)).
            Ignored while t_k < tau.
        measurements : other sensors' measurements; the paper's observer reads none.

        Raises
        ------
        ObserverError
            If called twice without :meth:`advance`, or ``accel`` is not finite.
        """
        self.consume(accel)
        self._last = self._make_estimate()
        return self._last

    def consume(self, accel: float | None, measurements: Sequence[Measurement] = ()) -> None:
        """:meth:`update` without building the :class:`Estimate` (two O(N) copies): the same
        state, bit for bit, for a step whose estimate nobody reads (a node publishes one
        per control period). :attr:`estimate` still gives it until :meth:`advance`.

        Raises
        ------
        ObserverError
            As :meth:`update`.
        """
        if self._updated:
            raise ObserverError("update() called twice at t_k; call advance(U) in between")
        missing = accel is None
        if not missing:
            a = float(accel)  # type: ignore[arg-type]
            if not math.isfinite(a):
                raise ObserverError(f"accel = {accel!r} m/s^2 must be finite (or None)")
        nd = self.n_delay
        if self.k >= nd:
            j = self.k - nd
            if missing:
                self.missing_samples += 1
            self._delayed_update(j, None if missing else a)
        self._updated = True
        self._last = None

    def _delayed_update(self, j: int, a: float | None) -> None:
        co = self.coefficients
        N = self.N
        A1, B1, C1 = self._A1, self._B1, self._C1
        if j == 0:
            # first sample: x^d_0 is the initial estimate; only record its innovation
            if a is None:
                # no innovation yet to hold: the model's acceleration at the estimate
                a = A1 * self._Ymeas + B1 * float(self._xd[N + 2])
                eps = 0.0
                ytil = C1 * (self._Ymeas - float(self._xd[1]))
            else:
                eps = (a - A1 * self._Ymeas) / B1 - float(self._xd[N + 2])
                ytil = C1 * (self._Ymeas - float(self._xd[1]))
            self._a_prev = a
            self._eps_prev, self._ytil_prev = eps, ytil
            self.j = 0
            return
        # x^d was stepped to t_j by advance() (row 0 of the current buffer)
        cur = self._cur
        xdn = self._rows[cur][0]
        c0, c1 = self._eps_prev, self._ytil_prev
        base_zN = xdn.item(N + 2) + c0 * self._D_zN[0] + c1 * self._D_zN[1]
        base_Y = xdn.item(1) + c0 * self._D_Y[0] + c1 * self._D_Y[1]
        Y_prev = self._Ymeas
        if a is None:
            # virtual sample: B1 z(1) + f_L estimated by B1 (z^(1) + eps_{j-1}) (the last
            # innovation held), the velocity advanced with the plant's own Y-scheme
            g_hat = B1 * (base_zN + self._eps_prev)
            Ym = co.eA1 * Y_prev + co.W0_1 * (self._a_prev - A1 * Y_prev) + co.W1_1 * g_hat
            a = A1 * Ym + g_hat
        else:
            Ym = ((co.eA1 - co.W0_1 * A1) * Y_prev + co.W0_1 * self._a_prev + co.W1_1 * a) / (
                1.0 + co.W1_1 * A1
            )
        r1 = (a - A1 * Ym) / B1 - base_zN
        r2 = C1 * (Ym - base_Y)
        m00, m01, m10, m11 = self._Mi
        eps = m00 * r1 + m01 * r2
        ytil = m10 * r1 + m11 * r2
        c = self._c
        c[0] = c0
        c[1] = c1
        c[2] = eps
        c[3] = ytil
        # x^d += c @ D, x^p += c @ P, v += c @ G in one product
        buf = self._bufs[cur]
        if characteristic_kernel.AVAILABLE:
            characteristic_kernel.add_combination(buf, self._E, c)
        else:
            np.add(buf, c @ self._E, out=buf)
        self._xd_pending = False
        self._Bmeas += 0.5 * self.dt * (Y_prev + Ym)
        self._Ymeas = Ym
        self._a_prev = a
        self._eps_prev, self._ytil_prev = eps, ytil
        self.j = j

    def advance(self, U: float) -> None:
        """Apply the force U_k (N) held over [t_k, t_{k+1}) and move the prediction to t_{k+1}.

        Raises
        ------
        ObserverError
            If :meth:`update` was not called at t_k, or U is not finite.
        """
        if not self._updated:
            raise ObserverError("advance(U) called without update() at t_k")
        Uf = float(U)
        if not math.isfinite(Uf):
            raise ObserverError(f"force U = {U!r} N must be finite")
        nd = self.n_delay
        k = self.k
        Us = self._U
        Us[k % (nd + 1)] = Uf
        cur = self._cur
        nxt = 1 - cur
        rs = self._stepper
        src = self._rows[cur]
        dst = self._rows[nxt]
        Xp, Yp = rs.step(cur, 1, src.item(1, 0), src.item(1, 1), Uf)
        dst[1, 0] = Xp
        dst[1, 1] = Yp
        if k >= nd:
            # x^d_j -> M x^d_j + G U_j for the next update (j = k - nd, U_j = U[k + 1])
            Xd, Yd = rs.step(cur, 0, src.item(0, 0), src.item(0, 1), Us.item((k + 1) % (nd + 1)))
            dst[0, 0] = Xd
            dst[0, 1] = Yd
            self._xd_pending = True
        else:
            dst[0] = src[0]
        M2 = 2 * self._M
        v_src = self._bufs[cur]
        v_dst = self._bufs[nxt]
        v_dst[M2:-1] = v_src[M2 + 1 :]
        v_dst[-1] = self._C1 * Yp
        self._cur = nxt
        self.k = k + 1
        self._updated = False

    def with_gains(self, gains: Gains, *, kernels: ObserverKernels | None = None) -> Observer:
        """A new observer with ``gains`` (L0, L1) that continues from this one's state.

        Everything that depends on the gains (kernels, injections, propagated profiles) is
        built anew; the state is taken over with :meth:`continue_from`. Call between two
        steps (after :meth:`advance`, before :meth:`update`).

        Raises
        ------
        dcv_control.core.model.GainError
            If L0 or L1 makes Abar0 or Abar1 non-Hurwitz.
        """
        new = Observer(
            self.system,
            self.grid,
            gains,
            payload_velocity_at_start=self.payload_velocity_at_start,
            payload_position_at_start=self.payload_position_at_start,
            kernels=kernels,
            start_time=self.start_time,
        )
        new.continue_from(self)
        return new

    def continue_from(self, other: Estimator) -> None:
        """Take over ``other``'s state (same grid; the gains may differ): the delayed and
        predicted estimates, delay line, force history, measured velocity/displacement,
        last innovations and step counters. O(N); no kernel work.

        Raises
        ------
        ObserverError
            If the grids differ, or ``other`` is between :meth:`update` and :meth:`advance`.
        """
        if not isinstance(other, Observer):
            raise ObserverError(f"continue_from(): {other.name!r} is not the paper's observer")
        if (other.N, other.n_delay, other.dt) != (self.N, self.n_delay, self.dt):
            raise ObserverError("continue_from(): the observers have different grids")
        if other._updated:
            raise ObserverError("continue_from() called between update() and advance()")
        for mine, theirs in zip(self._bufs, other._bufs, strict=True):
            np.copyto(mine, theirs)
        self._cur = other._cur
        self._xd_pending = other._xd_pending
        self._U = other._U.copy()
        self.k, self.j = other.k, other.j
        self._eps_prev, self._ytil_prev = other._eps_prev, other._ytil_prev
        self._Ymeas, self._a_prev, self._Bmeas = other._Ymeas, other._a_prev, other._Bmeas
        self.payload_velocity_at_start = other.payload_velocity_at_start
        self.payload_position_at_start = other.payload_position_at_start
        self.missing_samples = other.missing_samples
        self._updated = False
        self._last = other._last
