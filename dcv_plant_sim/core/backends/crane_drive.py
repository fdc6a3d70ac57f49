"""The limited crane drive: force, force rate, speed and stroke enforced in the plant.

:class:`LimitedCraneDrive` turns the commanded force into the applied one at every model
step dt, for every backend alike (the plant seam, :class:`~.base.PlantBackend`):

1. **force**: the applied force is clipped to [-force_max, force_max];
2. **force rate**: it moves from the last applied force by at most force_rate_max dt;
3. **speed** and **stroke**: a governor reduces the force so that the crane's velocity
   after the step, predicted from its ODE, stays within a velocity window, and so that
   the force can still be ramped (at force_rate_max) to the force that holds that velocity
   before the velocity leaves the window. The window is [-v_max, v_max] with
   v_max = (1 - GOVERNOR_MARGIN) speed_max, narrowed near a stroke end to the braking
   curve sqrt(2 a_s d) (d the distance left to the end, a_s = force_max / (2 M0), or
   :data:`STROKE_DECELERATION` without a force limit) and to the velocity that reaches
   the end exactly in one step: the crane slows down into the stroke end and stops there,
   held by the drive; the force that holds it is the applied force (reported).

Forces 1 and 2 are the drive's physics and always win: when the governor would need a
force outside them, the nearest force within them is applied and the speed or stroke may
be exceeded; every step that ends outside a limit is counted (:meth:`diagnostics`).

The prediction: the crane's velocity after a step is X_{k+1} = X_k + delta_k + g U_k, with
g = dt / M0 (the crane's mass; the scheme's own gain differs by the cable's impedance, a
fraction of a percent) and delta_k the free velocity change (drag, cable tension,
disturbance), taken from the step before: delta_{k-1} = X_k - X_{k-1} - g U_{k-1}. Its
error is the change of delta over one step plus (g's error) times the force change; the
margin covers both.

Nothing here imports ROS.
"""

from __future__ import annotations

import math

from dcv_control.core.config import Scenario
from dcv_control.core.crane_limits import CraneLimits
from dcv_plant_sim.core.truth_view import PlantBackendError

__all__ = [
    "GOVERNOR_MARGIN",
    "STROKE_DECELERATION",
    "CraneDrive",
    "LimitedCraneDrive",
    "make_drive",
]

#: The governor aims at (1 - GOVERNOR_MARGIN) of speed_max and of the stroke (relative):
#: room for the one-step prediction error of the crane's velocity.
GOVERNOR_MARGIN = 1.0e-3
#: Braking deceleration a_s near a stroke end without a force limit (m/s^2).
STROKE_DECELERATION = 1.0
#: Relative excess over a limit that counts as a violation (rounding of the truth).
_COUNT_TOLERANCE = 1.0e-9


class CraneDrive:
    """The crane's drive: the commanded force (N) in, the applied force (N) out.

    This drive holds the commanded force over the step (zero-order hold) and refuses a
    non-finite one; :class:`LimitedCraneDrive` adds the ``crane.*`` limits.
    """

    #: Whether the drive reads the crane's position and watches its velocity (the base
    #: class does not: the plant step skips both).
    limited = False

    def __init__(self, dt: float) -> None:
        self.dt = float(dt)
        #: The force applied over the last step (N).
        self.applied = 0.0

    def apply(self, commanded: float, crane_velocity: float, crane_position: float = 0.0) -> float:
        """The force applied over the next step for ``commanded`` (N) at the crane velocity
        ``crane_velocity`` (m/s) and position ``crane_position`` (m)."""
        U = float(commanded)
        if not math.isfinite(U):
            raise PlantBackendError(f"commanded crane force U = {commanded!r} N must be finite")
        self.applied = U
        return U

    def observe(self, crane_velocity: float, crane_position: float) -> None:
        """The crane's velocity (m/s) and position (m) after the step (unused here)."""
        return None

    def diagnostics(self) -> dict[str, int]:
        """The drive's counters (none here)."""
        return {}


def make_drive(scenario: Scenario, dt: float) -> CraneDrive:
    """The drive of the scenario's crane: :class:`LimitedCraneDrive` if any ``crane.*``
    limit is set, else the plain hold (the numbers of the ideal crane, bit for bit)."""
    if not scenario.crane.any:
        return CraneDrive(dt)
    return LimitedCraneDrive(dt, scenario.crane, scenario.physical.M0)


def _clip(value: float, lo: float, hi: float) -> float:
    return lo if value < lo else hi if value > hi else value


class LimitedCraneDrive(CraneDrive):
    """A crane drive with force, force-rate, speed and stroke limits (module docstring).

    Parameters
    ----------
    dt : the model step (s).
    limits : the crane's limits (``crane.*``); 0 = none.
    crane_mass : M0 (kg), the crane's mass (the governor's gain g = dt / M0).
    home : the crane's position b0 at the run's start (m): the stroke's centre; None: the
        position at the first step.
    """

    limited = True

    def __init__(
        self, dt: float, limits: CraneLimits, crane_mass: float, home: float | None = None
    ) -> None:
        super().__init__(dt)
        if not (math.isfinite(crane_mass) and crane_mass > 0.0):
            raise PlantBackendError(f"model.M0 = {crane_mass!r} kg must be > 0 for a crane drive")
        self.limits = limits
        self.home = None if home is None else float(home)
        self.gain = self.dt / float(crane_mass)
        self.force_max = limits.bound("force_max")
        self.rate_step = (
            None if limits.bound("force_rate_max") is None else limits.force_rate_max * self.dt
        )
        self.speed_max = limits.bound("speed_max")
        self.stroke = limits.bound("stroke")
        fmax = self.force_max
        self.stroke_deceleration = (
            STROKE_DECELERATION if fmax is None else 0.5 * fmax * self.gain / self.dt
        )
        self._delta = 0.0
        self._before: tuple[float, float] | None = None
        self.counts = dict.fromkeys(
            ("force_limited", "rate_limited", "governed", "speed_over", "stroke_over"), 0
        )

    # -- the physical window -------------------------------------------------------------
    def _window(self) -> tuple[float, float]:
        lo, hi = -math.inf, math.inf
        if self.force_max is not None:
            lo, hi = -self.force_max, self.force_max
        if self.rate_step is not None:
            lo = max(lo, self.applied - self.rate_step)
            hi = min(hi, self.applied + self.rate_step)
        return lo, hi

    # -- the governor --------------------------------------------------------------------
    def _force_bound(self, X: float, v_hi: float, decel: float) -> float:
        """The largest force (N) that keeps the velocity <= ``v_hi`` after the step and
        leaves time to ramp the force (at force_rate_max) to the force that holds the
        deceleration ``decel`` (m/s^2): relative to a velocity bound that falls at
        ``decel``, the crane's excess acceleration (U - U_ref) / M0 is then zero before the
        velocity meets it."""
        g = self.gain
        ref = -(self._delta + decel * self.dt) / g
        room = v_hi - X
        if room <= 0.0 or self.rate_step is None:
            return ref + room / g
        r = self.rate_step
        return ref + r * (math.sqrt(1.0 + 2.0 * room / (g * r)) - 1.0)

    def _upper(self, X: float, distance: float | None) -> float:
        """The largest force (N) for the crane moving toward + (velocity ``X``, m/s),
        ``distance`` (m) left to the stroke end that way (None: no stroke)."""
        bound = math.inf
        if self.speed_max is not None:
            bound = self._force_bound(X, (1.0 - GOVERNOR_MARGIN) * self.speed_max, 0.0)
        if distance is not None:
            d = max(distance - GOVERNOR_MARGIN * float(self.stroke or 0.0), 0.0)
            a_s = self.stroke_deceleration
            v = min(math.sqrt(2.0 * a_s * d), 2.0 * d / self.dt - X)
            bound = min(bound, self._force_bound(X, v, a_s if v > 0.0 else 0.0))
        return bound

    def _governed(self, U: float, X: float, b0: float) -> float:
        if self.speed_max is None and self.stroke is None:
            return U
        up = down = None
        if self.stroke is not None:
            home = b0 if self.home is None else self.home
            up = home + self.stroke - b0
            down = b0 - (home - self.stroke)
        hi = self._upper(X, up)
        # the same bound for the mirrored crane (velocity -X, force -U)
        self._delta = -self._delta
        lo = -self._upper(-X, down)
        self._delta = -self._delta
        if lo > hi:  # no force keeps both: the one that brakes harder toward the middle
            hi = lo = hi if X > 0.0 else lo
        if U > hi or U < lo:
            self.counts["governed"] += 1
            return _clip(U, lo, hi)
        return U

    # -- the drive -----------------------------------------------------------------------
    def apply(self, commanded: float, crane_velocity: float, crane_position: float = 0.0) -> float:
        """The force applied over the next step (N) for ``commanded`` (N) at the crane's
        velocity ``crane_velocity`` (m/s) and position ``crane_position`` (m)."""
        U = float(commanded)
        if not math.isfinite(U):
            raise PlantBackendError(f"commanded crane force U = {commanded!r} N must be finite")
        X, b0 = float(crane_velocity), float(crane_position)
        if self.home is None:
            self.home = b0
        lo, hi = self._window()
        U = self._governed(U, X, b0)
        if U > hi or U < lo:
            if self.force_max is not None and abs(U) > self.force_max:
                self.counts["force_limited"] += 1
            U = _clip(U, lo, hi)
            if self.rate_step is not None and abs(U - self.applied) >= self.rate_step:
                self.counts["rate_limited"] += 1
        self.applied = U
        self._before = (X, U)
        return U

    def observe(self, crane_velocity: float, crane_position: float) -> None:
        """The crane's velocity (m/s) and position (m) after the step: the free velocity
        change for the next prediction, and the limits checked."""
        X = float(crane_velocity)
        if self._before is not None:
            X0, U0 = self._before
            self._delta = X - X0 - self.gain * U0
        tol = 1.0 + _COUNT_TOLERANCE
        if self.speed_max is not None and abs(X) > self.speed_max * tol:
            self.counts["speed_over"] += 1
        home = crane_position if self.home is None else self.home
        if self.stroke is not None and abs(crane_position - home) > self.stroke * tol:
            self.counts["stroke_over"] += 1

    def diagnostics(self) -> dict[str, int]:
        """Steps the drive limited (``crane_force_limited``, ``crane_rate_limited``,
        ``crane_governed``) and steps that ended outside a limit (``crane_speed_over``,
        ``crane_stroke_over``; 0 in a run within the drive's reach)."""
        return {f"crane_{k}": v for k, v in self.counts.items()}
