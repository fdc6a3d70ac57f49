"""``sim.plant: moordyn`` — the cable in water as a MoorDyn v2 lumped-mass line.

The cable is one MoorDyn line (``moordyn.segments`` segments, MoorDyn's own RK2 step no
longer than ``moordyn.dt``; axial stiffness EA = E pi R_D^2 / 4, internal axial damping
``moordyn.axial_damping``, weight and buoyancy, Morison drag and added mass with the
``hydro.*`` coefficients) between two *coupled* points, the crane at the surface and the
payload at depth L (input file: :func:`~dcv_plant_sim.core.backends.moordyn_model.
input_file_text`, written to a temporary directory). MoorDyn returns the line's force on
each point; the package integrates the two bodies beside it, once per model step dt:

- the crane, laterally: M0 X' = -d0 X + F_top,x + U (held in y and z: the vessel);
- the payload in 3-D: (ML + Ca rho_s V) q' = F_bottom + (rho_s V - ML) g e_z
  + 1/2 rho_s Cd D_c h_c |u_c - q| (u_c - q) + (1 + Ca) rho_s V u_c' - d_L q_h,
  u_c the current at its depth, q_h the horizontal velocity (MoorDyn's point model: an
  isotropic drag area and added mass).

The integrator is velocity Verlet (second order): half a step of velocity with the force
at t_k, the positions to t_{k+1} (MoorDyn moves the coupled points at that half-step
velocity over the step and returns the force at t_{k+1}), then the second half step with
the force at t_{k+1}, the linear damping (d0, d_L) and the drag, linearised about the
half-step velocity, taken implicitly. d0 and d_L are thus external forces of the package's
ODEs. The paper's distributed d_c has no MoorDyn element (MoorDyn-C lines have axial
damping only, and no external node forces): on this plant the cable is damped by its
drag and axial damping alone, and d_c is recorded, not applied.

The current (``current.*``) is MoorDyn's external water kinematics (WaveKin = 1): the
velocity of the profile at each node's depth, and its rate during a ramp.

Refused by name: ``model.payload_sign: paper`` (MoorDyn is physics: the cable pulls the
payload back, the passive sign) and ``disturbance.enabled: true`` (the paper's
Gauss-Markov current with its oscillating drag eq:fxt acts on the linear model; the
MoorDyn plant takes a current as ``current.*`` and computes its own drag).
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import weakref
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import ClassVar

import cmoordyn  # type: ignore[import-not-found]
import numpy as np

from dcv_control.core.config import Scenario
from dcv_plant_sim.core.backends.base import PlantBackend, PlantBackendError, TruthView
from dcv_plant_sim.core.backends.moordyn_model import (
    CableSetup,
    MoorDynSetupError,
    current_velocity,
    initial_lateral_state,
    input_file_text,
)
from dcv_plant_sim.core.backends.moordyn_settle import settled_state
from dcv_plant_sim.core.backends.moordyn_state import set_line_state
from dcv_plant_sim.core.backends.moordyn_truth import MoorDynTruth

__all__ = ["MoorDynPlant"]

#: Simulation time between refreshes of a steady current at the nodes' depths (s).
_CURRENT_REFRESH = 1.0
#: Simulation time between a run's samples of the cable's energy and state norm (s).
_SERIES_INTERVAL = 0.01
#: A line force this many times the still-water tension is a diverged integration (a
#: cable of this kind would part long before).
_DIVERGED = 50.0


@contextmanager
def _quiet(log_path: str) -> Iterator[None]:
    """MoorDyn's C++ library writes its banner to the process's stdout: send file
    descriptors 1 and 2 to ``log_path`` while it runs (the text is kept for errors)."""
    import sys

    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
    try:
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for f in (fd, *saved):
            os.close(f)


def _refuse(scenario: Scenario) -> None:
    if scenario.payload_sign != "passive":
        raise PlantBackendError(
            f"model.payload_sign = {scenario.payload_sign!r} cannot run on sim.plant moordyn: "
            "MoorDyn is physics, its cable pulls the payload back (the passive sign); set "
            "model.payload_sign: passive"
        )
    if scenario.disturbance.enabled:
        raise PlantBackendError(
            "disturbance.enabled = true cannot run on sim.plant moordyn: the paper's "
            "Gauss-Markov current with its oscillating drag (eq:fxt, eq:fL) acts on the "
            "linear model; give the MoorDyn plant a current with current.* and "
            "disturbance.enabled: false"
        )


class MoorDynPlant(PlantBackend):
    """The crane, cable and payload in water, the cable on MoorDyn (module docstring).

    Parameters
    ----------
    model, plant : as :class:`~dcv_plant_sim.core.backends.base.PlantBackend`.
    nodes : explicit positions and velocities (N + 1, 3) of the line's nodes at t = 0
        (the settling run of ``initial.settled`` starts from its trim this way); None:
        from ``initial.*``.

    Raises
    ------
    PlantBackendError
        A refused scenario (payload sign, disturbance), a line or hydro parameter MoorDyn
        cannot run, a failed start.
    """

    name: ClassVar[str] = "moordyn"

    def __init__(
        self,
        model: Scenario,
        plant: Scenario | None = None,
        *,
        nodes: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        super().__init__(model, plant)
        self._nodes0 = nodes
        sc = self.scenario
        _refuse(sc)
        try:
            self.setup = CableSetup.from_scenario(sc)
        except MoorDynSetupError as exc:
            raise PlantBackendError(str(exc)) from None
        ph = sc.physical
        #: MoorDyn's own step (s): whole substeps of the model step.
        self.substeps = max(1, math.ceil(self.dt / sc.moordyn.dt - 1e-9))
        self.dt_moordyn = self.dt / self.substeps
        self._M0, self._d0, self._dL = ph.M0, ph.d0, ph.d_L
        self._rho_s, self._V = ph.rho_s, self.setup.payload_volume
        self._Mp = self.setup.payload_mass
        self._ca_p = sc.hydro.payload_ca
        self._half_cda = 0.5 * ph.rho_s * self.setup.payload_cda
        #: Froude-Krylov and added mass of the payload in an accelerating current (kg)
        self._fk = (1.0 + sc.hydro.payload_ca) * ph.rho_s * self.setup.payload_volume
        self._net = self.setup.payload_net_weight
        self._limit = sc.moordyn.offset_limit
        static = self.setup.payload_net_weight + abs(self.setup.wet_weight) * self.setup.L
        self._force_limit = _DIVERGED * static
        self._has_current = sc.current.speed > 0.0 or (
            sc.current.ramp_time > 0.0 and sc.current.ramp_to > 0.0
        )
        self._ramp = sc.current.ramp_time > 0.0
        self._dir = tempfile.mkdtemp(prefix="dcv_moordyn_")
        self._cleanup = weakref.finalize(self, shutil.rmtree, self._dir, True)
        self._log = os.path.join(self._dir, "moordyn.log")
        self._start()
        n_delay = round(sc.tau / self.dt)
        self._ring = np.zeros(n_delay + 1)
        self._ring_size = n_delay + 1
        self._n_delay = n_delay
        self._noise_std = float(sc.sim.measurement_noise_std)
        self._rng = np.random.default_rng(sc.sim.noise_seed)
        self._noise = self._draw_noise()
        self._ring[0] = self._accel
        self._truth = MoorDynTruth(self)

    # ------------------------------------------------------------------ start
    def _start(self) -> None:

        sc = self.scenario
        path = os.path.join(self._dir, "dcv_crane.dat")
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(input_file_text(sc, self.setup, self.dt_moordyn))
        pos, vel = self._initial_nodes()
        self._b0, self._X = float(pos[0, 0]), float(vel[0, 0])
        self._p = (float(pos[-1, 0]), float(pos[-1, 1]), float(pos[-1, 2]))
        self._q = (float(vel[-1, 0]), float(vel[-1, 1]), float(vel[-1, 2]))
        self._uc = self._ac = (0.0, 0.0, 0.0)
        try:
            with _quiet(self._log):
                self.system = cmoordyn.create(path)
                x0 = [0.0, 0.0, 0.0, 0.0, 0.0, -self.setup.L]  # hanging still
                err = cmoordyn.init(self.system, x0, [0.0] * 6, 0)
                if err:
                    raise RuntimeError(f"moordyn init error code {err}")
                self.line = cmoordyn.get_line(self.system, 1)
                # the external water kinematics: the current's, and the nodes' positions
                # in one call (MoorDynTruth)
                cmoordyn.ext_wave_init(self.system)
        except (RuntimeError, ValueError, TypeError) as exc:
            raise PlantBackendError(
                f"MoorDyn could not start the line (moordyn.segments = "
                f"{self.setup.segments}, moordyn.dt = {self.dt_moordyn:g} s, hydro.*): "
                f"{exc}; {self._log_tail()}"
            ) from None
        try:
            set_line_state(self.system, self.line, self.setup.segments, pos, vel)
        except ValueError as exc:
            raise PlantBackendError(f"initial.*: {exc}") from None
        self._set_current(0.0)
        if self._has_current:
            self._payload_current(0.0)
        # the force at t = 0 for the initial state (a step of 1 ns: MoorDyn evaluates its
        # forces only when it steps)
        eps = 1.0e-9
        F = cmoordyn.step(
            self.system, [self._b0, 0.0, 0.0, *self._p], [self._X, 0.0, 0.0, *self._q], 0.0, eps
        )
        self._F = tuple(float(f) for f in F)
        self._check(self._F, 0.0)
        self._fp = self._payload_force(self._F, self._q)
        self._accel = self._fp[0] / self._Mp

    def _initial_nodes(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities (N + 1, 3) of the nodes at t = 0: the static
        equilibrium in the current with the payload at initial.bL (``initial.settled``),
        else the paper's data on the still-water static shape."""
        sc = self.scenario
        if self._nodes0 is not None:
            return np.array(self._nodes0[0]), np.array(self._nodes0[1])
        if sc.initial.settled:
            state = settled_state(self.model, sc, MoorDynPlant)
            pos, vel = np.array(state["pos"]), np.array(state["vel"])
            pos[:, 0] += sc.initial.bL - pos[-1, 0]
            return pos, vel
        depth = self.setup.node_depths()
        u, ut, X0, Y0 = initial_lateral_state(sc, depth)
        zero = np.zeros_like(depth)
        pos = np.column_stack((u, zero, -depth))
        vel = np.column_stack((ut, zero, zero))
        vel[0, 0], vel[-1, 0] = X0, Y0
        return pos, vel

    def _log_tail(self) -> str:
        try:
            with open(self._log, encoding="utf-8", errors="replace") as fh:
                lines = [ln.strip() for ln in fh if ln.strip()]
        except OSError:
            return "no MoorDyn log"
        return "MoorDyn: " + " | ".join(lines[-3:])

    # ------------------------------------------------------------------ current
    def _set_current(self, t: float) -> None:
        """MoorDyn's water velocity and acceleration at every node's depth at ``t``."""
        if not self._has_current:
            return

        coords = np.asarray(cmoordyn.ext_wave_coords(self.system), dtype=float).reshape(-1, 3)
        vel, acc = current_velocity(self.scenario, -coords[:, 2], t)
        cmoordyn.ext_wave_set(self.system, vel.ravel().tolist(), acc.ravel().tolist(), t)

    def _payload_current(self, t: float) -> None:
        """The current's velocity and acceleration at the payload (``_uc``, ``_ac``)."""
        vel, acc = current_velocity(self.scenario, np.array([-self._p[2]]), t)
        self._uc = (float(vel[0, 0]), float(vel[0, 1]), float(vel[0, 2]))
        self._ac = (float(acc[0, 0]), float(acc[0, 1]), float(acc[0, 2]))

    # ------------------------------------------------------------------ dynamics
    def _payload_force(self, F: Sequence[float], q: Sequence[float]) -> tuple[float, float, float]:
        """Force on the payload (N) for the line force F (on points 1, 2) and velocity q."""
        (ux, uy, uz), (ax, ay, az) = self._uc, self._ac
        rx, ry, rz = ux - q[0], uy - q[1], uz - q[2]
        k = self._half_cda * math.sqrt(rx * rx + ry * ry + rz * rz)
        fk = self._fk
        return (
            F[3] + k * rx + fk * ax - self._dL * q[0],
            F[4] + k * ry + fk * ay - self._dL * q[1],
            F[5] - self._net + k * rz + fk * az,
        )

    def _check(self, F: Sequence[float], t: float) -> None:
        # one sum: a nan or an inf anywhere (or an overflow, as diverged) makes it non-finite
        total = sum(F) + self._b0 + self._X + sum(self._p) + sum(self._q)
        if not math.isfinite(total) or max(map(abs, F)) > self._force_limit:
            raise PlantBackendError(
                f"MoorDyn diverged at t = {t:.6g} s (a non-finite line force or state, or a "
                f"line force above {_DIVERGED:g} times the still-water tension): "
                f"reduce moordyn.dt = {self.dt_moordyn:g} s or moordyn.segments = "
                f"{self.setup.segments}"
            )
        offset = max(abs(self._p[0] - self._b0), abs(self._p[1]))
        if offset > self._limit:
            raise PlantBackendError(
                f"payload out of range at t = {t:.6g} s: lateral offset {offset:.6g} m from "
                f"the crane exceeds moordyn.offset_limit = {self._limit:g} m (current.speed "
                f"= {self.scenario.current.speed:g} m/s)"
            )

    def _advance(self, U: float) -> None:
        dt = self.dt
        h = 0.5 * dt
        t = self.k * dt
        F, (qx, qy, qz), (px, py, pz) = self._F, self._q, self._p
        M0, d0, Mp = self._M0, self._d0, self._Mp
        X_half = self._X + h * (F[0] + U - d0 * self._X) / M0
        fx, fy, fz = self._fp  # the payload's force at t_k (computed at the end of the last step)
        q_half = (qx + h * fx / Mp, qy + h * fy / Mp, qz + h * fz / Mp)
        if self._has_current and (self._ramp or t % _CURRENT_REFRESH < dt):
            self._set_current(t)
        try:
            F_new = cmoordyn.step(
                self.system, [self._b0, 0.0, 0.0, px, py, pz], [X_half, 0.0, 0.0, *q_half], t, dt
            )
        except (RuntimeError, ValueError) as exc:
            raise PlantBackendError(
                f"MoorDyn failed at t = {t:.6g} s ({exc}): reduce moordyn.dt = "
                f"{self.dt_moordyn:g} s"
            ) from None
        self._b0 += dt * X_half
        self._p = (px + dt * q_half[0], py + dt * q_half[1], pz + dt * q_half[2])
        self._X = (X_half + h * (F_new[0] + U) / M0) / (1.0 + h * d0 / M0)
        if self._has_current:
            self._payload_current(t + dt)
        self._q = q = self._payload_velocity(F_new, q_half)
        self._F = F_new
        self._check(F_new, t + dt)
        self._truth.invalidate()
        self._fp = self._payload_force(F_new, q)
        self._accel = self._fp[0] / Mp
        self._ring[(self.k + 1) % self._ring_size] = self._accel
        if self._noise_std > 0.0:
            self._noise = self._draw_noise()

    def _payload_velocity(
        self, F: Sequence[float], q_half: Sequence[float]
    ) -> tuple[float, float, float]:
        """The second half step of the payload: linear damping and drag (linearised about
        the half-step velocity) implicit."""
        h, M = 0.5 * self.dt, self._Mp
        (ux, uy, uz), (ax, ay, az) = self._uc, self._ac
        rx, ry, rz = ux - q_half[0], uy - q_half[1], uz - q_half[2]
        k = self._half_cda * math.sqrt(rx * rx + ry * ry + rz * rz)
        fk, dL = self._fk, self._dL
        return (
            (M * q_half[0] + h * (F[3] + k * ux + fk * ax)) / (M + h * (dL + k)),
            (M * q_half[1] + h * (F[4] + k * uy + fk * ay)) / (M + h * (dL + k)),
            (M * q_half[2] + h * (F[5] - self._net + k * uz + fk * az)) / (M + h * k),
        )

    def _draw_noise(self) -> float:
        if self._noise_std > 0.0:
            return self._noise_std * float(self._rng.standard_normal())
        return 0.0

    # ------------------------------------------------------------------ seam
    @property
    def truth(self) -> TruthView:
        """Crane, payload and the line's nodes at t_k (:class:`MoorDynTruth`)."""
        return self._truth

    def measurement(self) -> float:
        """The payload's lateral acceleration at t_k - tau (whole model steps) + noise;
        0.0 while t_k < tau (m/s^2)."""
        if self.k < self._n_delay:
            return 0.0
        return float(self._ring[(self.k - self._n_delay) % self._ring.size]) + self._noise

    @property
    def series_every(self) -> int:
        """Steps between a run's reads of the line's nodes for the energy and state norm:
        about ``_SERIES_INTERVAL`` s (each read is one MoorDyn call per node)."""
        return max(1, round(_SERIES_INTERVAL / self.dt))

    def tension(self) -> np.ndarray:
        """Tension at the line's nodes, from the crane down (N)."""
        return self._truth.tension()

    @classmethod
    def describe(cls, model: Scenario, plant: Scenario | None = None) -> dict[str, str]:
        """The backend, MoorDyn's version and what the parameters do not say (the step it
        runs, d_c); the parameters themselves (``moordyn.*``, ``hydro.*``, ``current.*``)
        are in the bag's scenario."""
        sc = plant if plant is not None else model
        dt = float(model.grid.dt)
        step = dt / max(1, math.ceil(dt / sc.moordyn.dt - 1e-9))
        return {
            "plant_backend": cls.name,
            "plant_backend.moordyn_version": _moordyn_version(),
            "plant_backend.moordyn_step_s": repr(step),
            "plant_backend.d_c": "not applied: MoorDyn-C lines have no transverse linear damping",
        }

    def reset(self) -> None:
        """Back to the initial data at k = 0: MoorDyn's system closed and started again."""
        self.close()
        super().reset()

    def close(self) -> None:
        """Free MoorDyn's system and remove its temporary directory."""
        system = getattr(self, "system", None)
        if system is not None:
            with _quiet(os.devnull):
                cmoordyn.close(system)
            self.system = None
        self._cleanup()


def _moordyn_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("moordyn")
    except PackageNotFoundError:
        return "unknown"
