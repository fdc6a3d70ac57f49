"""Numerical DCV plant: crane - cable - payload (Wang & Krstic, Section 6), ROS-free.

Physical model (``eq:5.1``-``eq:5.5``)::

    M0 b0''  = -d0 b0' + T0 u_x(0,t) + U(t),           u(0,t) = b0(t)
    rho u_tt = T0 u_xx - d_c u_t + f(x,t),              x in [0, L]
    ML bL''  = -d_L bL' +/- T0 u_x(L,t) + f_L(t),       u(L,t) = bL(t)

(``+`` as printed, ``payload_sign = "paper"``; ``-`` for the passive hanging cable; in a
current of ``current.*`` the Morison drag linearised about it adds a load and a damping to
f, d_c, f_L and d_L: :mod:`dcv_plant_sim.core.current_load`), simulated
in Riemann form (``eq:t11``-``eq:5.6b``): z = u_t - c u_x, w = u_t + c u_x, X = b0',
Y = bL', on the normalised depth x / L in [0, 1] with the characteristic-grid scheme of
:mod:`dcv_control.core.discretisation` (second order; exact transport).

Kept along the run (node times t_k = k dt):

- X, Y (m/s), b0, b_L (m) by the trapezoid rule on X, Y (second order);
- u(x, t) (m) from u(x, 0) = linear between b0(0) and b_L(0) (zero for the paper's data)
  and u_t = (z + w) / 2 by the trapezoid rule in time at every node (second order);
- the payload acceleration Y'(t_k) = A1 Y + B1 z(1) + f_L-input (the exact right-hand side of
  ``eq:5.4b`` at the node time, f_L in the chosen scale convention);
- the accelerometer: :meth:`Plant.measurement` returns Y'(t_k - tau) with tau = n_delay dt,
  from a ring buffer of whole steps, and 0.0 for t_k < tau (the paper: "y_out(t) = 0,
  t in [0, tau) because the sensing signal has not been received"); optional Gaussian noise
  (``sim.measurement_noise_std``, seeded by ``sim.noise_seed``) is drawn once per step and
  added to the delayed value (not to the zeros before tau).

Energy: cable (rho/8)(||w+z||^2 + ||w-z||^2) = (rho/4)(||z||^2 + ||w||^2) over the physical
length (trapezoid in x), total = cable + M0 X^2/2 + ML Y^2/2. Without disturbance::

    dE/dt = -d_c ||u_t||^2 - d0 X^2 - d_L Y^2 + U X + P_L,
    P_L = 2 T0 u_x(L) Y for the paper sign, 0 for the passive sign,

so E is a Lyapunov function for the passive sign only.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import Scenario
from dcv_control.core.discretisation import RowStepper, SandwichState, StepCoefficients
from dcv_control.core.model import ModelError
from dcv_plant_sim.core.current import has_current
from dcv_plant_sim.core.current_load import CurrentLoad
from dcv_plant_sim.core.disturbances import OceanDisturbance

FloatArray = NDArray[np.float64]

#: Largest allowed boundary-condition mismatch of an explicit initial state (relative).
INITIAL_BC_TOLERANCE = 1.0e-9


class PlantError(ModelError):
    """A plant argument (initial state, force, step count) is invalid."""


@dataclass(frozen=True)
class PlantOutputs:
    """Scalar snapshot of the plant at node time t_k.

    Attributes
    ----------
    t : time (s).  k : step index.
    X : crane velocity b0' (m/s).  Y : payload velocity bL' (m/s).
    b0, b_L : crane and payload displacements (m).
    payload_acceleration : Y'(t_k) (m/s^2 in the per_mass convention).
    measurement : delayed (and possibly noisy) accelerometer reading at t_k.
    current : surface current P(t_k) (m/s), nan without disturbance.
    cable_energy : (rho/4)(||z||^2 + ||w||^2) over [0, L] (J).
    total_energy : cable + M0 X^2/2 + ML Y^2/2 (J).
    force : the force U (N) held over the last step (0 before the first step).
    """

    t: float
    k: int
    X: float
    Y: float
    b0: float
    b_L: float
    payload_acceleration: float
    measurement: float
    current: float
    cable_energy: float
    total_energy: float
    force: float


@dataclass(frozen=True)
class PlantFullState:
    """Full plant state at t_k (copies). Arrays (N+1,) on nodes x_j = j L / N (m)."""

    t: float
    k: int
    X: float
    Y: float
    b0: float
    b_L: float
    z: FloatArray
    w: FloatArray
    u: FloatArray
    depth: FloatArray


def paper_initial_state(scenario: Scenario) -> SandwichState:
    """z(x,0) = z_amp sin(pi x), w(x,0) = w_amp cos(pi x) on normalised x; X(0), Y(0) from the BCs.

    X(0) = (z(0) - p w(0)) / C0 and Y(0) = (w(1) - q z(1)) / C1, so that
    ``eq:x4`` and ``eq:x5`` hold at t = 0 (paper: X(0) = 2, Y(0) = -2).
    """
    system = scenario.system
    grid = scenario.grid
    x = np.linspace(0.0, 1.0, grid.N + 1)
    z = scenario.initial.z_amplitude * np.sin(np.pi * x)
    w = scenario.initial.w_amplitude * np.cos(np.pi * x)
    z[0] = 0.0  # sin(0) exactly; sin(pi) is 1.2e-16, set it to the exact value too
    z[-1] = 0.0
    X0 = (z[0] - system.p * w[0]) / float(system.C0[0, 0])
    Y0 = (w[-1] - system.q * z[-1]) / float(system.C1[0, 0])
    return SandwichState(X=float(X0), Y=float(Y0), z=z, w=w)


class Plant:
    """The DCV plant on the characteristic grid.

    Parameters
    ----------
    scenario : physical parameters, payload sign, delay, grid, disturbance, initial data, sim.
    disturbance_enabled : override of ``scenario.disturbance.enabled`` (None: keep it).
    disturbance_scale : override of ``scenario.disturbance.scale`` (None: keep it).
    initial_state : explicit initial (X, Y, z, w); must satisfy ``eq:x4``, ``eq:x5`` to
        ``INITIAL_BC_TOLERANCE``. Default: :func:`paper_initial_state`.
    track_displacement : integrate the displacement field u(x,t) (one extra O(N) update
        per step); b0 and b_L are always integrated.

    Raises
    ------
    PlantError
        If the initial state has wrong shapes or violates the boundary conditions.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        disturbance_enabled: bool | None = None,
        disturbance_scale: str | None = None,
        initial_state: SandwichState | None = None,
        track_displacement: bool = True,
    ) -> None:
        dist_cfg = scenario.disturbance
        if disturbance_enabled is not None:
            dist_cfg = replace(dist_cfg, enabled=bool(disturbance_enabled))
        if disturbance_scale is not None:
            dist_cfg = replace(dist_cfg, scale=disturbance_scale)
        self.scenario = replace(scenario, disturbance=dist_cfg)
        #: The current's linearised drag (``current.*``), None in still water.
        self.load = CurrentLoad(scenario, scenario.grid.N) if has_current(scenario) else None
        self.system = scenario.system
        if self.load is not None:  # the drag's reference damping joins d_c, d_L
            self.system = replace(scenario, physical=self.load.damped(scenario.physical)).system
        self.grid = scenario.grid
        self.phys = scenario.physical
        self.constants = scenario.constants
        self.coefficients = StepCoefficients.from_system(self.system, self.grid)
        N = self.grid.N
        self.n_nodes = N + 1
        self.dt = self.grid.dt
        self.n_delay = self.grid.n_delay
        self.depth = np.linspace(0.0, self.phys.L, N + 1)
        self.track_displacement = track_displacement

        state = initial_state if initial_state is not None else paper_initial_state(scenario)
        self._check_initial(state)
        # two state buffers [z | w] (the step writes one from the other); the state's z, w
        # are views of the current buffer
        self._zw = (np.empty((1, 2 * (N + 1))), np.empty((1, 2 * (N + 1))))
        self._zw_views = tuple((b[0, : N + 1], b[0, N + 1 :]) for b in self._zw)
        self._par = 0  # index of the buffer holding the state at t_k
        z0, w0 = self._zw_views[0]
        z0[:] = np.asarray(state.z, dtype=np.float64)
        w0[:] = np.asarray(state.w, dtype=np.float64)
        self._state = SandwichState(X=float(state.X), Y=float(state.Y), z=z0, w=w0)
        self._stepper = RowStepper(self.coefficients, *self._zw)
        #: The run's first instant (s, ``sim.start_time``): ``t`` = start_time + k dt; the
        #: physics (the disturbance's time) counts from the run's start.
        self.start_time = float(scenario.sim.start_time)
        self.t = self.start_time
        self.k = 0
        self.b0 = float(scenario.initial.b0)
        self.b_L = float(scenario.initial.bL)
        x = np.linspace(0.0, 1.0, N + 1)
        self._u0 = self.b0 + (self.b_L - self.b0) * x
        # u(x, t_k) = u(x, 0) + dt/4 (2 A_k - sigma_0 - sigma_k) with A_k = sum_{j<=k} sigma_j
        # (the trapezoid rule on u_t = sigma/2): the step adds sigma_{k+1} to A in its pass
        self._sigma0 = z0 + w0
        self._sigma_sum = self._sigma0.copy()
        self._accumulate = self._sigma_sum if track_displacement else None
        self.last_force = 0.0

        self._half_dt = 0.5 * self.dt
        self._quarter_dt = 0.5 * self._half_dt  # 0.5 * (0.5 * dt), as u is updated
        self.disturbance = OceanDisturbance(dist_cfg, self.phys, N, self.dt)
        self._dist_on = self.disturbance.enabled
        # cable sources pre-weighted by dt/2 (sources_prescaled) at t_k and t_{k+1}: two rows,
        # the one at t_{k+1} evaluated at each step from the current P(t_{k+1})
        self._src = np.zeros((2, N + 1))
        self._src_now = 0  # the row holding f(t_k)
        self._fL_now = 0.0
        if self._dist_on:
            P = self.disturbance.current.value
            self.disturbance.cable_source_into(0.0, P, self._src[0], self._half_dt)
            self._fL_now = self.disturbance.payload_input(P)
        if self.load is not None:
            self._load_rows = np.zeros((2, N + 1))
            self._ut = np.zeros(N + 1)
            self._fL_now += self.load.payload_input(0.0, float(state.Y))
            if not self.load.varying and self.load.steady:  # one constant source
                self.load.cable_source_into(0.0, self._ut, self._load_rows[0], self._half_dt)
                self._load_rows[1] = self._load_rows[0]

        self._A1 = float(self.system.A1[0, 0])
        self._B1 = float(self.system.B1[0, 0])
        self._accel = self._payload_rhs()
        self._ring = np.zeros(self.n_delay + 1)
        self._ring_len = self.n_delay + 1
        self._ring[0] = self._accel
        self._noise_std = float(scenario.sim.measurement_noise_std)
        self._noise_rng = np.random.default_rng(scenario.sim.noise_seed)
        self._noise = self._draw_noise()

    # ------------------------------------------------------------------ set-up helpers
    def _check_initial(self, state: SandwichState) -> None:
        n = self.n_nodes
        for name, arr in (("initial_state.z", state.z), ("initial_state.w", state.w)):
            a = np.asarray(arr)
            if a.shape != (n,):
                raise PlantError(f"{name} has shape {a.shape}, expected ({n},)")
            if not np.all(np.isfinite(a)):
                raise PlantError(f"{name} must be finite")
        s = self.system
        z0 = s.p * state.w[0] + float(s.C0[0, 0]) * state.X
        w1 = s.q * state.z[-1] + float(s.C1[0, 0]) * state.Y
        scale = 1.0 + float(np.max(np.abs(state.z))) + float(np.max(np.abs(state.w)))
        if abs(state.z[0] - z0) > INITIAL_BC_TOLERANCE * scale:
            raise PlantError(
                f"initial_state.z[0] = {state.z[0]!r} must equal p w(0) + C0 X = {z0!r} (eq:x4)"
            )
        if abs(state.w[-1] - w1) > INITIAL_BC_TOLERANCE * scale:
            raise PlantError(
                f"initial_state.w[-1] = {state.w[-1]!r} must equal q z(1) + C1 Y = {w1!r} (eq:x5)"
            )

    def _payload_rhs(self) -> float:
        return self._A1 * self._state.Y + self._B1 * float(self._state.z[-1]) + self._fL_now

    def _draw_noise(self) -> float:
        if self._noise_std > 0.0:
            return self._noise_std * float(self._noise_rng.standard_normal())
        return 0.0

    # ------------------------------------------------------------------ stepping
    def step(self, U: float) -> None:
        """Advance one step t_k -> t_k + dt with the force U (N) held over the step."""
        Uf = float(U)
        if not math.isfinite(Uf):
            raise PlantError(f"force U = {U!r} N must be finite")
        st = self._state
        d = self._par
        k1 = self.k + 1
        t_next = k1 * self.dt
        fL_now = self._fL_now
        if self.load is not None:
            X_new, Y_new = self._step_loaded(Uf, t_next)
        elif self._dist_on:
            dist = self.disturbance
            P = dist.current.advance()
            i = self._src_now
            s_now, s_next = self._src[i], self._src[1 - i]
            dist.cable_source_into(t_next, P, s_next, self._half_dt)
            fL_next = dist.payload_input(P)
            self._src_now = 1 - i
            self._fL_now = fL_next
            X_new, Y_new = self._stepper.step(
                d, 0, st.X, st.Y, Uf, fL_now, fL_next, s_now, s_next, self._accumulate
            )
        else:
            X_new, Y_new = self._stepper.step(d, 0, st.X, st.Y, Uf, accumulate=self._accumulate)
        half = self._half_dt
        self.b0 += half * (st.X + X_new)
        self.b_L += half * (st.Y + Y_new)
        d = 1 - d
        self._par = d
        z, st.w = self._zw_views[d]
        st.z = z
        st.X = X_new
        st.Y = Y_new
        self.k = k1
        self.t = self.start_time + t_next
        self.last_force = Uf
        self._accel = accel = self._A1 * Y_new + self._B1 * z.item(-1) + self._fL_now
        self._ring[k1 % self._ring_len] = accel
        if self._noise_std > 0.0:
            self._noise = self._draw_noise()

    def _step_loaded(self, U: float, t_next: float) -> tuple[float, float]:
        """The step's scheme call with the current's load (and the disturbance, if on):
        sources at t_k and t_{k+1} from the state at t_k (``current_load``); sets the Y'
        input at t_{k+1} for the new payload velocity."""
        st, load, half = self._state, self.load, self._half_dt
        assert load is not None
        rows = self._load_rows
        if load.varying or not load.steady:
            ut = self._ut
            np.add(st.z, st.w, out=ut)
            ut *= 0.5
            load.cable_source_into(self.t, ut, rows[0], half)
            load.cable_source_into(t_next, ut, rows[1], half)
        s_now, s_next = rows[0], rows[1]
        dist_fL_next = 0.0
        if self._dist_on:
            dist = self.disturbance
            P = dist.current.advance()
            i = self._src_now
            d_now, d_next = self._src[i], self._src[1 - i]
            dist.cable_source_into(t_next, P, d_next, half)
            dist_fL_next = dist.payload_input(P)
            self._src_now = 1 - i
            s_now, s_next = s_now + d_now, s_next + d_next
        fL_next = dist_fL_next + load.payload_input(t_next, st.Y)
        X_new, Y_new = self._stepper.step(
            self._par, 0, st.X, st.Y, U, self._fL_now, fL_next, s_now, s_next, self._accumulate
        )
        self._fL_now = dist_fL_next + load.payload_input(t_next, Y_new)
        return X_new, Y_new

    def run(self, n_steps: int, U: float = 0.0) -> None:
        """``n_steps`` steps with a constant force U (N)."""
        if n_steps < 0:
            raise PlantError(f"n_steps = {n_steps} must be >= 0")
        for _ in range(n_steps):
            self.step(U)

    # ------------------------------------------------------------------ outputs
    @property
    def X(self) -> float:
        """Crane velocity b0'(t_k) (m/s)."""
        return self._state.X

    @property
    def Y(self) -> float:
        """Payload velocity bL'(t_k) (m/s)."""
        return self._state.Y

    @property
    def z(self) -> FloatArray:
        """z(x_j, t_k) (m/s), a view: copy it to keep it."""
        return self._state.z

    @property
    def w(self) -> FloatArray:
        """w(x_j, t_k) (m/s), a view: copy it to keep it."""
        return self._state.w

    @property
    def u(self) -> FloatArray:
        """Displacement field u(x_j, t_k) (m): u(x,0) plus the trapezoid integral of u_t.

        Raises
        ------
        PlantError
            If the plant was built with ``track_displacement=False``.
        """
        if not self.track_displacement:
            raise PlantError("u(x,t) is not tracked: build the Plant with track_displacement=True")
        sigma_k: FloatArray = self._state.z + self._state.w
        u: FloatArray = self._u0 + self._quarter_dt * (
            2.0 * self._sigma_sum - self._sigma0 - sigma_k
        )
        return u

    @property
    def payload_acceleration(self) -> float:
        """Y'(t_k) = A1 Y + B1 z(1) + f_L-input: the exact right-hand side at the node time."""
        return self._accel

    @property
    def current(self) -> float:
        """Surface current P(t_k) (m/s); nan when the disturbance is off."""
        return self.disturbance.current.value if self._dist_on else math.nan

    def measurement(self) -> float:
        """Accelerometer: Y'(t_k - tau) (+ noise), tau = n_delay dt; 0.0 while t_k < tau."""
        if self.k < self.n_delay:
            return 0.0
        return float(self._ring[(self.k - self.n_delay) % (self.n_delay + 1)]) + self._noise

    def _trapz(self, values: FloatArray) -> float:
        """Trapezoid integral over the physical length of nodal values."""
        dxp = self.phys.L / (self.n_nodes - 1)
        return dxp * (float(np.sum(values)) - 0.5 * float(values[0] + values[-1]))

    def cable_energy(self) -> float:
        """(rho/8)(||w+z||^2 + ||w-z||^2) = (rho/4) int_0^L (z^2 + w^2) dx (J), trapezoid."""
        z, w = self._state.z, self._state.w
        zw = self._zw[self._par][0]  # [z | w], contiguous: one dot product
        dxp = self.phys.L / (self.n_nodes - 1)
        ends = z.item(0) ** 2 + w.item(0) ** 2 + z.item(-1) ** 2 + w.item(-1) ** 2
        s = float(np.dot(zw, zw)) - 0.5 * ends
        return 0.25 * self.phys.rho * dxp * s

    def total_energy(self) -> float:
        """Cable + M0 X^2/2 + ML Y^2/2 (J); a Lyapunov function for the passive sign."""
        X, Y = self._state.X, self._state.Y
        return self.cable_energy() + 0.5 * self.phys.M0 * X * X + 0.5 * self.phys.ML * Y * Y

    def energy_rate(self, U: float) -> float:
        """dE/dt without disturbance and current at t_k for force U (W).

        ``-d_c ||u_t||^2 - d0 X^2 - d_L Y^2 + U X + P_L`` with ||u_t||^2 by the trapezoid
        rule and P_L = 2 T0 u_x(L) Y (paper sign) or 0 (passive sign),
        u_x(L) = (w(1) - z(1)) / (2 c).
        """
        ph = self.phys
        sig = self._state.z + self._state.w
        ut2 = self._trapz(0.25 * sig * sig)
        X, Y = self._state.X, self._state.Y
        rate = -ph.d_c * ut2 - ph.d0 * X * X - ph.d_L * Y * Y + float(U) * X
        if self.system.payload_sign == "paper":
            c = self.constants.wave_speed
            ux_L = (float(self._state.w[-1]) - float(self._state.z[-1])) / (2.0 * c)
            rate += 2.0 * self.constants.T0 * ux_L * Y
        return rate

    def outputs(self) -> PlantOutputs:
        """Scalar snapshot at t_k."""
        return PlantOutputs(
            t=self.t,
            k=self.k,
            X=self._state.X,
            Y=self._state.Y,
            b0=self.b0,
            b_L=self.b_L,
            payload_acceleration=self._accel,
            measurement=self.measurement(),
            current=self.current,
            cable_energy=self.cable_energy(),
            total_energy=self.total_energy(),
            force=self.last_force,
        )

    def full_state(self) -> PlantFullState:
        """Full state at t_k (copies of z, w, u)."""
        return PlantFullState(
            t=self.t,
            k=self.k,
            X=self._state.X,
            Y=self._state.Y,
            b0=self.b0,
            b_L=self.b_L,
            z=self._state.z.copy(),
            w=self._state.w.copy(),
            u=self.u if self.track_displacement else np.full(self.n_nodes, np.nan),
            depth=self.depth.copy(),
        )

    def sandwich_state(self) -> SandwichState:
        """The (X, Y, z, w) state at t_k as a :class:`SandwichState` (copies)."""
        return self._state.copy()
