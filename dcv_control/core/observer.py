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

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.core import characteristic_kernel, design_cache
from dcv_control.core.discretisation import (
    RowStepper,
    SandwichState,
    StepCoefficients,
    sandwich_step,
)
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import (
    PAPER_PAYLOAD_VELOCITY_AT_START,
    Gains,
    ModelError,
    SandwichedSystem,
    design_matrices,
)
from dcv_control.core.observer_kernels import ObserverKernels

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

FloatArray = NDArray[np.float64]

#: The paper's initial payload velocity Y(0) = (z(1,0) + w(1,0)) / 2 = -2 m/s (Section 6.3.1).
#: Largest allowed relative mismatch between system.tau and grid.tau.
TAU_RELATIVE_TOLERANCE = 1.0e-9
#: Number of fixed header entries of :meth:`Estimate.as_array`.
#: Scalars before z in :meth:`Estimate.as_array` (t, X, Y, b_L^).
ESTIMATE_SCALARS = 4


class ObserverError(ModelError):
    """An observer argument (system/grid pair, initial estimate, sample, call order) is invalid."""


@dataclass(slots=True)
class Estimate:
    """Observer estimate of the current-time state at t_k (a snapshot: treat as read-only).

    Attributes
    ----------
    t : time t_k (s).
    X : crane velocity estimate (m/s).
    Y : payload velocity estimate (m/s).
    b_L_hat : payload displacement estimate (m).
    z, w : (N+1,) Riemann variables on the nodes x_i = i / N (m/s).
    v : (n_delay+1,) delay line v^(1 + l / n_delay) = C1 Y^(t_k - l dt), l = 0..n_delay (m/s).
    wave_speed : c = sqrt(T0 / rho) (m/s), for the physical fields.

    Array layout of :meth:`as_array` (std_msgs/Float64MultiArray)::

        [t, X, Y, b_L_hat, z_0 .. z_N, w_0 .. w_N, v_0 .. v_nd]

    length 4 + 2 (N + 1) + n_delay + 1.
    """

    t: float
    X: float
    Y: float
    b_L_hat: float
    z: FloatArray
    w: FloatArray
    v: FloatArray
    wave_speed: float

    @property
    def u_t(self) -> FloatArray:
        """Cable velocity u_t = (z + w) / 2 on the nodes (m/s), shape (N+1,)."""
        return np.asarray(0.5 * (self.z + self.w), dtype=np.float64)

    @property
    def u_x(self) -> FloatArray:
        """Cable slope u_x = (w - z) / (2 c) on the nodes (dimensionless), shape (N+1,)."""
        return np.asarray((self.w - self.z) / (2.0 * self.wave_speed), dtype=np.float64)

    def as_array(self) -> FloatArray:
        """Flat float64 array ``[t, X, Y, b_L_hat, z_0..z_N, w_0..w_N, v_0..v_nd]``."""
        head = np.array([self.t, self.X, self.Y, self.b_L_hat])
        return np.concatenate([head, self.z, self.w, self.v])

    @classmethod
    def from_array(cls, data: FloatArray, *, N: int, wave_speed: float) -> Estimate:
        """Inverse of :meth:`as_array`.

        Parameters
        ----------
        data : flat array of length 4 + 2 (N + 1) + n_delay + 1 (n_delay >= 0).
        N : number of cells.
        wave_speed : c (m/s), > 0.

        Raises
        ------
        ObserverError
            If the length does not fit N or wave_speed is not positive.
        """
        arr = np.asarray(data, dtype=np.float64).reshape(-1)
        if not (math.isfinite(wave_speed) and wave_speed > 0.0):
            raise ObserverError(f"wave_speed = {wave_speed!r} m/s must be positive")
        nv = arr.size - ESTIMATE_SCALARS - 2 * (N + 1)
        if N < 1 or nv < 1:
            raise ObserverError(
                f"estimate array of length {arr.size} is too short for N = {N} "
                f"(needs at least {ESTIMATE_SCALARS + 2 * (N + 1) + 1})"
            )
        o = ESTIMATE_SCALARS
        return cls(
            t=float(arr[0]),
            X=float(arr[1]),
            Y=float(arr[2]),
            b_L_hat=float(arr[3]),
            z=arr[o : o + N + 1].copy(),
            w=arr[o + N + 1 : o + 2 * (N + 1)].copy(),
            v=arr[o + 2 * (N + 1) :].copy(),
            wave_speed=float(wave_speed),
        )


@dataclass(frozen=True)
class DelayedEstimate:
    """State of the tau-delayed observer (estimate of the state at t_j = t_k - tau).

    Attributes
    ----------
    j : delayed step index (-1 before the first sample).
    t : t_j (s).
    state : copy of (X^, Y^, z^, w^) at t_j.
    epsilon : innovation eps_j (= ztilde_j(1) nominally), m/s.
    y_tilde : innovation C1 (Y_meas_j - Y^_j), m/s.
    Y_meas : payload velocity integrated from the accelerometer, at t_j (m/s).
    """

    j: int
    t: float
    state: SandwichState
    epsilon: float
    y_tilde: float
    Y_meas: float


@dataclass(frozen=True)
class InjectionGains:
    """The scalar-case injection gains of the delayed observer.

    Attributes
    ----------
    h1 : q1 K1(1) (X^ rate per unit eps).
    h2 : (N+1,) -q1 phi(x, 1) (z^ source per unit eps).
    h3 : (N+1,) -q1 psi(x, 1) (w^ source per unit eps).
    h4_eps, h4_y : q and 1 (w^(1) offset per unit eps and per unit ytilde).
    gamma1 : L1 (Y^ rate per unit ytilde).
    """

    h1: float
    h2: FloatArray
    h3: FloatArray
    h4_eps: float
    h4_y: float
    gamma1: float


def injection_gains(
    system: SandwichedSystem, gains: Gains, kernels: ObserverKernels
) -> InjectionGains:
    """Injection gains for n = m = 1 from the kernels (signs derived in docs/observer.md)."""
    q1 = system.q1
    return InjectionGains(
        h1=float(q1 * kernels.K1_at_1[0]),
        h2=-q1 * kernels.phi_at_y1,
        h3=-q1 * kernels.psi_at_y1,
        h4_eps=float(system.q),
        h4_y=1.0,
        gamma1=float(gains.L1[0, 0]),
    )


def _zero_state(N: int) -> SandwichState:
    return SandwichState(X=0.0, Y=0.0, z=np.zeros(N + 1), w=np.zeros(N + 1))


def _flat(s: SandwichState) -> FloatArray:
    return np.concatenate([[s.X, s.Y], s.z, s.w])


def _check_arguments(
    system: SandwichedSystem, grid: CharacteristicGrid, velocity: float, position: float
) -> None:
    """The delay on the grid, and finite start values (ObserverError naming them)."""
    if abs(system.tau - grid.tau) > TAU_RELATIVE_TOLERANCE * max(grid.tau, 1e-300):
        raise ObserverError(
            f"system.tau = {system.tau!r} s must equal the grid's effective delay "
            f"grid.tau = {grid.tau!r} s (n_delay = {grid.n_delay} steps)"
        )
    if grid.n_delay < 1:
        raise ObserverError(f"grid.n_delay = {grid.n_delay} must be at least 1 step")
    for name, value in (
        ("payload_velocity_at_start", velocity),
        ("payload_position_at_start", position),
    ):
        if not math.isfinite(float(value)):
            raise ObserverError(f"{name} = {value!r} must be finite")


def _check_initial(initial: SandwichState, N: int) -> None:
    """Shapes (N+1,) and finite values of an initial estimate."""
    for name, arr in (("initial.z", initial.z), ("initial.w", initial.w)):
        a = np.asarray(arr)
        if a.shape != (N + 1,):
            raise ObserverError(f"{name} has shape {a.shape}, expected ({N + 1},)")
        if not np.all(np.isfinite(a)):
            raise ObserverError(f"{name} must be finite")
    if not (math.isfinite(initial.X) and math.isfinite(initial.Y)):
        raise ObserverError("initial.X and initial.Y must be finite")


class Observer:
    """Causal delay-compensated observer (see the module docstring for the realisation).

    Parameters
    ----------
    system : sandwiched-system coefficients (n = m = 1, q1 = q2), tau = grid.tau.
    grid : the characteristic grid shared with the plant (q1 dt = 1/N).
    gains : observer gains L0, L1 (F0, F1 unused); checked with
        :func:`dcv_control.core.model.design_matrices` (Abar0, Abar1 Hurwitz).
    payload_velocity_at_start : Y(0) (m/s), the initial value of the velocity integrated
        from the accelerometer (paper: -2 m/s). Independent of the initial estimate.
    payload_position_at_start : b_L(0) (m), start of the displacement estimate.
    initial : initial estimate (X^, Y^, z^, w^) at t = 0 (default: zero).
    kernels : precomputed kernels for (system, L0, grid.N) (default: solved, cached).

    Raises
    ------
    ObserverError
        Wrong shapes, non-finite values, tau inconsistent with the grid.
    dcv_control.core.model.GainError
        If L0 or L1 makes Abar0 or Abar1 non-Hurwitz.
    """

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
        if kernels is None:
            kernels = design_cache.observer_kernels(system, gains.L0, grid.N)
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
        resp = self._unit_responses()
        self._innovation_solve(resp)
        self._propagate_profiles(resp)
        self._init_buffers(initial)
        self._init_state()

    def _unit_responses(self) -> list[SandwichState]:
        """Unit responses of one step (zero state, U = 0): old half (t_{j-1}) and new half
        of the injections h1..h4 and gamma1; sets ``_D`` (4, 2N+4): [X, Y, z, w]."""
        N, inj, co = self.N, self.injections, self.coefficients
        zero = _zero_state(N)
        zeros = np.zeros(N + 1)

        def step(**kw: Any) -> SandwichState:
            return sandwich_step(zero, 0.0, self.system, self.grid, coefficients=co, **kw)

        resp = [
            step(z_source=(inj.h2, zeros), w_source=(inj.h3, zeros), X_input=(inj.h1, 0.0)),
            step(Y_input=(inj.gamma1, 0.0)),
            step(
                z_source=(zeros, inj.h2),
                w_source=(zeros, inj.h3),
                X_input=(0.0, inj.h1),
                w1_injection=inj.h4_eps,
            ),
            step(Y_input=(0.0, inj.gamma1), w1_injection=inj.h4_y),
        ]
        self._D = np.array([_flat(r) for r in resp])
        return resp

    def _innovation_solve(self, resp: list[SandwichState]) -> None:
        """New-half responses at z(1) and Y: the 2x2 implicit innovation system, inverted."""
        N = self.N
        s_eps, s_y = resp[2], resp[3]
        self._S_zN = (float(s_eps.z[N]), float(s_y.z[N]))
        self._S_Y = (s_eps.Y, s_y.Y)
        m11 = 1.0 + self._S_zN[0]
        m12 = self._S_zN[1]
        m21 = self._C1 * self._S_Y[0]
        m22 = 1.0 + self._C1 * self._S_Y[1]
        det = m11 * m22 - m12 * m21
        if not (math.isfinite(det) and abs(det) > 1e-12):
            raise ObserverError(f"innovation system is singular (det = {det!r})")
        self._Minv = np.array([[m22, -m12], [-m21, m11]]) / det

    def _propagate_profiles(self, resp: list[SandwichState]) -> None:
        """The unit responses propagated n_delay steps ahead (``_P``) and their C1 Y traces
        (``_G``)."""
        nd, co = self.n_delay, self.coefficients
        self._G = np.empty((4, nd + 1))
        prof = []
        for r, st in enumerate(resp):
            cur = st
            self._G[r, 0] = self._C1 * cur.Y
            for m in range(1, nd + 1):
                cur = sandwich_step(cur, 0.0, self.system, self.grid, coefficients=co)
                self._G[r, m] = self._C1 * cur.Y
            prof.append(_flat(cur))
        self._P = np.array(prof)  # (4, 2N+4)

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
            t=self.k * self.dt,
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
        """Current node time t_k (s)."""
        return self.k * self.dt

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
            t=self.j * self.dt,
            state=self._state_view(self._xd.copy()),
            epsilon=self._eps_prev,
            y_tilde=self._ytil_prev,
            Y_meas=self._Ymeas,
        )

    def update(self, accel: float | None) -> Estimate:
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

        Raises
        ------
        ObserverError
            If called twice without :meth:`advance`, or ``accel`` is not finite.
        """
        self.consume(accel)
        self._last = self._make_estimate()
        return self._last

    def consume(self, accel: float | None) -> None:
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
        )
        new.continue_from(self)
        return new

    def continue_from(self, other: Observer) -> None:
        """Take over ``other``'s state (same grid; the gains may differ): the delayed and
        predicted estimates, delay line, force history, measured velocity/displacement,
        last innovations and step counters. O(N); no kernel work.

        Raises
        ------
        ObserverError
            If the grids differ, or ``other`` is between :meth:`update` and :meth:`advance`.
        """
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


# ---------------------------------------------------------------------------- literal form


def literal_sensor_end_map(
    system: SandwichedSystem, grid: CharacteristicGrid, gains: Gains
) -> FloatArray:
    """One-step error map of the paper's observer read literally (the (Y, v) block).

    The experiment of ``docs/observer.md``: ``eq:errorY``, ``eq:errorv1``, ``eq:errorv2``
    with ``Gamma1 = e^{tau A1} L1`` and ``h5 = e^{-tau A1 (x-2)} (A1 ytilde - ytilde')``
    (``eq:H5g5a``), ``ytilde = vtilde(2)``, ztilde(1) = 0, discretised explicitly on the
    delay grid x_l = 1 + l / n_delay (exact shift, dt = tau / n_delay) with
    ``ytilde'(t_k) ~ (vtilde_nd^k - vtilde_nd^{k-1}) / dt`` (the only explicit choice: the
    equation at x = 2 does not determine v_t(2)). State
    ``[Ytilde, vtilde_0 .. vtilde_nd, vtilde_nd^{k-1}]``; returns the (n_delay + 3)^2 matrix.
    The isolated sensor-end pair ``v_nd^{k+1} = v_{nd-1}^k + (1 - dt A1) v_nd^k - v_nd^{k-1}``
    has |lambda| = 1; coupled with the rest of the line the map is unstable (paper data:
    spectral radius 1.0322 per step).
    """
    nd = grid.n_delay
    dt = grid.dt
    tau = grid.tau
    a1 = float(system.A1[0, 0])
    c1 = float(system.C1[0, 0])
    g1 = math.exp(tau * a1) * float(gains.L1[0, 0])
    n = nd + 3
    iY, iv0, ivn, iprev = 0, 1, 1 + nd, nd + 2
    M = np.zeros((n, n))
    # Ytilde^{k+1} = Ytilde + dt (A1 Ytilde - Gamma1 v_nd)
    M[iY, iY] = 1.0 + dt * a1
    M[iY, ivn] = -dt * g1
    # v_0^{k+1} = C1 Ytilde^{k+1}
    M[iv0, :] = c1 * M[iY, :]
    # v_l^{k+1} = v_{l-1}^k - dt h5_l, h5_l = e^{-tau A1 (x_l - 2)} (A1 v_nd - (v_nd - v_prev)/dt)
    for ll in range(1, nd + 1):
        xl = 1.0 + ll / nd
        e = math.exp(-tau * a1 * (xl - 2.0))
        M[iv0 + ll, iv0 + ll - 1] += 1.0
        M[iv0 + ll, ivn] += -dt * e * a1 + e
        M[iv0 + ll, iprev] += -e
    M[iprev, ivn] = 1.0
    return M
