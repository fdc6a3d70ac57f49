"""``controller.law: positioning`` — a saturated LQR that places the payload (issue 12).

Design (derivation and measurements: ``docs/positioning.md``)
-------------------------------------------------------------
The package's characteristic-grid step (:func:`~dcv_control.core.discretisation.sandwich_step_into`,
the scheme the plant itself runs) is linear in the state ``s = [X, Y, z_0..z_n, w_0..w_n]``
and the force U. On a *coarse* characteristic grid of ``n = positioning.n_design`` cells
(dt_d = (L/c) / n) the one-step map is built column by column from that step and
augmented with the payload position by the plant's trapezoid,
``b_L' = b_L + dt_d/2 (Y + Y')``, giving ``x' = A x + B U`` with ``x = [X, Y, z, w, e_b]``,
``e_b = b_L - b_set`` (shapes (2n + 5, 2n + 5) and (2n + 5,)). The law minimises::

    J = sum_k dt_d [ q_cable E_cable + q_kinetic (M0 X^2 + ML Y^2)/2 + q_b e_b^2 + r U^2 ]

with ``E_cable = (rho/4) int_0^L (z^2 + w^2) dx`` (J, the plant's cable energy, trapezoid),
by the discrete algebraic Riccati equation (scipy), ``U = -K x``. The nodal parts of K on
z and w are a measure (weight per node); they are transferred to the estimate's grid
(N cells) by :func:`transfer_weights`, which preserves the weight of every sub-interval.
The force at t_k is two dot products of length N + 1::

    U_k = sat( -(k_X X^ + k_Y Y^ + k_b (b_L^ - b_set) + k_z . z^ + k_w . w^) )

``sat`` clips at the law's force bound: ``controller.saturation`` if > 0, else
``positioning.u_max`` (default 6.7e6 N, the paper law's own full-state force peak; the
paper law's saturation default, 0 = off, is unchanged). The law holds no integrator
(b_L is a plant state estimated by the observer's ``b_L_hat``), so the clip is the whole
anti-windup: the law is linear again as soon as the raw force is inside the band (its
only memory is the absorber's hand-back latch, below).

Absorber (the tail). The coarse LQR cannot absorb fine-scale waves (its slowest mode
slows as its grid gets finer), so after the payload is placed the law blends to an
impedance-matched crane: with p = -1, C0 = 2 the crane end emits z(0) = 2 X - w(0), so
the force that, held over the control period of m grid steps, brings X(t_{k+m}) to
w(0, t_{k+m}) / 2 (w(0, t_{k+j}) ~ w_j^, the exact shift) reflects nothing at the period's
end (:meth:`PositioningLaw.absorber_force`, the crane's exponential update composed over
m steps and solved for U; O(m)). Content faster than the period (above 1 / (2 m dt)) cannot
be followed by a held force and is still reflected. The force is
``(1 - s) U_LQR + s U_abs`` with s = 0 until the payload has *settled*: the hold gains
fully on and abs(b_L^ - b_set) <= ``positioning.absorb_band`` (default 1 mm) with
abs(Y^) <= absorb_band per second; from that step (a latch: the law's own state) s rises
by a C1 ramp over ``positioning.absorb_ramp`` (5 s) to ``positioning.absorb_gain``
(default 1; 0 = LQR only). At s = 1 the position is not regulated (nominally the payload
drifts by millimetres; the state decays at the payload's own rate |A1| ~ 0.49 1/s), so
the absorber hands back to the LQR for good (the weight ramps down over ``absorb_ramp``
from its value at that step) as soon as abs(b_L^ - b_set) > ``positioning.absorb_release``
(0.25 m) or its force exceeds the bound (a disturbance, model mismatch).

No clock. Both hand-overs are switched by the state (the estimate and the set point) and
timed by the law's own calls since the switch (one control period each): the force does
not depend on when the run began, nor on the estimate's ``t``.

Hold gains. The placing gains (small r) limit-cycle at the force bound when the plant's
wave speed or travel time differs from the model's (ML +-20 %, L +-10 %). A second design
with ``positioning.r_hold`` (default 1e-8) in place of r is stable there; from the first
step at which the payload is near its set point, abs(b_L^ - b_set) <=
``positioning.hold_band`` (default 0.1 m) with abs(Y^) <= hold_band per second (a latch),
the LQR part blends to it over ``absorb_ramp`` (the same C1 ramp):
U_LQR = (1 - h) U_place + h U_hold. Before that the force is the placing gains' bit for
bit. ``r_hold == r``: no second design.

The coarse gains depend only on numbers and are kept in the design cache
(:mod:`dcv_control.core.design_cache`, kind ``positioning-gains``); each DARE (placing,
hold) solves two DAREs of size 2n + 5 once; the result is cached.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from dcv_control.core.estimate import EstimateLike, FloatArray
from dcv_control.core.laws.base import ControlLaw, LawContext, LawError
from dcv_control.core.laws.setpoint import (
    SETPOINT_PARAMETERS,
    SetpointSchedule,
    payload_position,
)
from dcv_control.core.model import SandwichedSystem
from dcv_control.core.parameters import ParameterSpec, ParameterValue
from dcv_control.core.step_map import one_step_map

__all__ = [
    "DEFAULT_U_MAX",
    "PositioningDesign",
    "PositioningLaw",
    "PositioningWeights",
    "coarse_gains",
    "design_positioning",
    "payload_position",
    "transfer_weights",
]

#: Force bound of the law when ``controller.saturation`` is 0 (N): the paper law's own
#: full-state force peak (issue 12).
DEFAULT_U_MAX = 6.7e6
#: Absorber blend (see :meth:`PositioningLaw.force`): final weight, start (s), ramp (s).
DEFAULT_ABSORB_GAIN = 1.0
DEFAULT_ABSORB_RAMP = 5.0
#: The absorber starts once the payload is this near its set point (m; and this slow, m/s).
DEFAULT_ABSORB_BAND = 1.0e-3
#: The absorber hands the crane back to the LQR once abs(b_L^ - b_set) exceeds this (m).
DEFAULT_ABSORB_RELEASE = 0.25
#: Hand-over from the placing gains to the hold gains (weight r_hold on U^2) once the payload
#: is this near its set point (m; and this slow, m/s).
DEFAULT_HOLD_BAND = 0.1
DEFAULT_R_HOLD = 1.0e-8
_CTL = ("controller",)
_N_DESIGN_RANGE = (16, 400)


@dataclass(frozen=True)
class PositioningWeights:
    """Weights of the LQR cost (see the module docstring).

    Attributes
    ----------
    q_b : weight on (b_L - b_set)^2 (J/(m^2 s)), > 0.
    r : weight on U^2 (J/(N^2 s)), > 0.
    q_cable : multiplier of the cable energy (1/s), >= 0.
    q_kinetic : multiplier of the crane + payload kinetic energy (1/s), >= 0.
    n_design : cells of the coarse design grid, in [16, 400] (DARE cost ~ n^3).
    """

    q_b: float = 9.8e5
    r: float = 1.0e-10
    q_cable: float = 1.0
    q_kinetic: float = 0.0
    n_design: int = 100

    def __post_init__(self) -> None:
        for name, lo, strict in (("q_b", 0.0, True), ("r", 0.0, True),
                                 ("q_cable", 0.0, False), ("q_kinetic", 0.0, False)):  # fmt: skip
            v = float(getattr(self, name))
            if not (math.isfinite(v) and (v > lo if strict else v >= lo)):
                bound = "> 0" if strict else ">= 0"
                raise LawError(f"parameter positioning.{name} = {v!r} must be finite and {bound}")
        lo_n, hi_n = _N_DESIGN_RANGE
        if not lo_n <= int(self.n_design) <= hi_n:
            raise LawError(
                f"parameter positioning.n_design = {self.n_design} must lie in [{lo_n}, {hi_n}]"
            )


@dataclass(frozen=True)
class PositioningDesign:
    """The gains on the estimate's grid and the design's figures.

    Attributes
    ----------
    k_X, k_Y : gains on the crane / payload velocity (N s/m).
    k_b : gain on b_L - b_set (N/m).
    k_z, k_w : (N+1,) nodal weights on z^, w^ of the estimate's grid (N s/m).
    coarse_K : (2 n_design + 5,) the coarse gain row [k_X, k_Y, k_z, k_w, k_b].
    spectral_radius : max |eig(A - B K)| of the coarse closed loop (< 1: stable).
    spectral_rate : -ln(spectral_radius) / dt_d (1/s).
    dt_design : the coarse step dt_d (s).
    design_time_s : wall time of the coarse design, or of the cache read (s).
    """

    k_X: float
    k_Y: float
    k_b: float
    k_z: FloatArray = field(repr=False)
    k_w: FloatArray = field(repr=False)
    coarse_K: FloatArray = field(repr=False)
    spectral_radius: float
    spectral_rate: float
    dt_design: float
    design_time_s: float


def _physical_weights(system: SandwichedSystem) -> tuple[float, float, float, float]:
    """(rho (kg/m), L (m), M0 (kg), ML (kg)) recovered from the DCV's coefficients:
    M0 = 1/B0, Z = E0/B0, rho = Z/c with c = q1 L, ML = Z/|B1|."""
    B0, E0, B1 = float(system.B0[0, 0]), float(system.E0[0, 0]), float(system.B1[0, 0])
    L = float(system.length)
    if not (B0 > 0.0 and E0 > 0.0 and B1 != 0.0 and L > 0.0):
        raise LawError(
            "the positioning design needs the DCV's system (B0 > 0, E0 > 0, B1 != 0, "
            f"length > 0); got B0 = {B0}, E0 = {E0}, B1 = {B1}, length = {L}"
        )
    impedance = E0 / B0
    return impedance / (system.q1 * L), L, 1.0 / B0, impedance / abs(B1)


def transfer_weights(coarse: FloatArray, n_fine: int) -> FloatArray:
    """Nodal weights of a coarse grid on a fine grid, preserving interval integrals.

    Interior coarse node i (spacing h) spreads its weight uniformly over its dual cell
    [x_i - h/2, x_i + h/2]; each end node keeps a point weight at x = 0 (x = 1) beyond the
    half cell it shares with its neighbour's density. Each fine node receives the
    integral of that density over its own dual cell plus the point parts at the ends.

    Parameters
    ----------
    coarse : (n + 1,) nodal weights.
    n_fine : cells of the target grid.

    Returns
    -------
    (n_fine + 1,) nodal weights; their sum equals ``coarse.sum()``.
    """
    nc = coarse.size - 1
    h = 1.0 / nc
    dens = coarse / h
    end0 = float(coarse[0]) - 0.5 * h * float(dens[1])
    end1 = float(coarse[-1]) - 0.5 * h * float(dens[-2])
    d = dens.copy()
    d[0], d[-1] = dens[1], dens[-2]
    edges = np.concatenate([[0.0], (np.arange(nc) + 0.5) * h, [1.0]])
    F = np.concatenate([[0.0], np.cumsum(d * np.diff(edges))])
    fe = np.clip((np.arange(n_fine + 2) - 0.5) / n_fine, 0.0, 1.0)
    fine = np.diff(np.interp(fe, edges, F))
    fine[0] += end0
    fine[-1] += end1
    return np.asarray(fine, dtype=np.float64)


def _solve_coarse(system: SandwichedSystem, wts: PositioningWeights) -> dict[str, FloatArray]:
    """The DARE on the coarse model: {"K": (2n+5,), "figures": [radius, dt_d, solve s]}."""
    import scipy.linalg

    t0 = time.perf_counter()
    rho, L, M0, ML = _physical_weights(system)
    nd = int(wts.n_design)
    A, B, dt = one_step_map(system, nd)
    n1 = nd + 1
    tw = np.full(n1, 1.0 / nd)
    tw[0] = tw[-1] = 0.5 / nd
    q = np.zeros(A.shape[0])
    q[2 : 2 + n1] = q[2 + n1 : 2 + 2 * n1] = wts.q_cable * 0.25 * rho * L * tw
    q[0], q[1], q[-1] = wts.q_kinetic * 0.5 * M0, wts.q_kinetic * 0.5 * ML, wts.q_b
    try:
        P = scipy.linalg.solve_discrete_are(A, B[:, None], np.diag(q) * dt, [[wts.r * dt]])
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise LawError(f"the positioning Riccati equation has no solution ({exc})") from exc
    PB = P @ B
    K = (PB @ A) / (wts.r * dt + float(B @ PB))
    if not np.all(np.isfinite(K)):
        raise LawError("the positioning Riccati solution is not finite; change q_b or r")
    radius = float(np.max(np.abs(np.linalg.eigvals(A - np.outer(B, K)))))
    return {"K": K, "figures": np.array([radius, dt, time.perf_counter() - t0])}


def _key_parts(system: SandwichedSystem, wts: PositioningWeights) -> tuple[object, ...]:
    s = system
    coefficients = (s.A0, s.E0, s.B0, s.C0, s.p, s.q1, s.q2, s.c1, s.c2, s.q, s.A1, s.B1, s.C1)
    return (*coefficients, s.length, s.payload_sign, wts.q_b, wts.r, wts.q_cable,
            wts.q_kinetic, int(wts.n_design))  # fmt: skip


def coarse_gains(
    system: SandwichedSystem, weights: PositioningWeights, *, use_cache: bool = True
) -> tuple[FloatArray, float, float, float]:
    """The coarse gain row K and (spectral radius, dt_d (s), solve time (s)).

    Cached on disk (:func:`dcv_control.core.design_cache.cached_arrays`, kind
    ``positioning-gains``) unless ``use_cache`` is False.
    """
    from dcv_control.core import design_cache

    if use_cache:
        got = design_cache.cached_arrays(
            "positioning-gains", _key_parts(system, weights), lambda: _solve_coarse(system, weights)
        )
    else:
        got = _solve_coarse(system, weights)
    radius, dt, solve = (float(v) for v in got["figures"])
    return np.asarray(got["K"], dtype=np.float64), radius, dt, solve


def design_positioning(
    system: SandwichedSystem, n_fine: int, weights: PositioningWeights, *, use_cache: bool = True
) -> PositioningDesign:
    """Design the gains for an estimate grid of ``n_fine`` cells (see the module docstring).

    Raises
    ------
    LawError
        If the system is not the DCV's scalar system or the Riccati equation fails.
    """
    t0 = time.perf_counter()
    if system.n != 1 or system.m != 1:
        raise LawError(f"the positioning design needs n = m = 1 (got {system.n}, {system.m})")
    K, radius, dt, _ = coarse_gains(system, weights, use_cache=use_cache)
    n1 = int(weights.n_design) + 1
    return PositioningDesign(
        k_X=float(K[0]),
        k_Y=float(K[1]),
        k_b=float(K[-1]),
        k_z=transfer_weights(K[2 : 2 + n1], n_fine),
        k_w=transfer_weights(K[2 + n1 : 2 + 2 * n1], n_fine),
        coarse_K=K,
        spectral_radius=radius,
        spectral_rate=-math.log(radius) / dt if 0.0 < radius < 1.0 else 0.0,
        dt_design=dt,
        design_time_s=time.perf_counter() - t0,
    )


def _smooth_step(elapsed: float, ramp: float) -> float:
    """The C1 ramp 3 u^2 - 2 u^3 of u = elapsed / ramp clipped to [0, 1] (a step if
    ramp <= 0)."""
    if ramp <= 0.0:
        return 1.0 if elapsed >= 0.0 else 0.0
    u = min(1.0, max(0.0, elapsed / ramp))
    return u * u * (3.0 - 2.0 * u)


def _spec(name: str, default: ParameterValue, unit: str, text: str,
          bounds: tuple[float, float]) -> ParameterSpec:  # fmt: skip
    return ParameterSpec(name, default, unit, text, bounds=bounds, scope="controller", tunable=_CTL)


class PositioningLaw(ControlLaw):
    """Saturated LQR state feedback on the estimate (see the module docstring)."""

    name: ClassVar[str] = "positioning"
    parameters: ClassVar[tuple[ParameterSpec, ...]] = (
        *SETPOINT_PARAMETERS,
        _spec("positioning.q_b", PositioningWeights.q_b, "J/(m^2 s)",
              "positioning LQR: weight on (b_L - b_set)^2", (1e-12, math.inf)),
        _spec("positioning.r", PositioningWeights.r, "J/(N^2 s)",
              "positioning LQR: weight on U^2", (1e-30, math.inf)),
        _spec("positioning.q_cable", PositioningWeights.q_cable, "1/s",
              "positioning LQR: multiplier of the cable energy", (0.0, math.inf)),
        _spec("positioning.q_kinetic", PositioningWeights.q_kinetic, "1/s",
              "positioning LQR: multiplier of the crane + payload kinetic energy",
              (0.0, math.inf)),
        _spec("positioning.n_design", PositioningWeights.n_design, "-",
              "positioning LQR: cells of the coarse design grid", _N_DESIGN_RANGE),
        _spec("positioning.u_max", DEFAULT_U_MAX, "N",
              "force bound of the positioning law when controller.saturation is 0",
              (1.0, 1e12)),
        _spec("positioning.absorb_gain", DEFAULT_ABSORB_GAIN, "-",
              "positioning: final weight of the crane absorber (0 = LQR only, 1 = absorber "
              "only)", (0.0, 1.0)),
        _spec("positioning.absorb_band", DEFAULT_ABSORB_BAND, "m",
              "positioning: the blend to the absorber starts once the hold gains are on and "
              "abs(b_L^ - b_set) <= value with abs(Y^) <= value per second", (1e-9, 100.0)),
        _spec("positioning.absorb_ramp", DEFAULT_ABSORB_RAMP, "s",
              "positioning: duration of the smooth blend to the absorber (and back)",
              (0.0, 1e9)),
        _spec("positioning.hold_band", DEFAULT_HOLD_BAND, "m",
              "positioning: the smooth blend (over absorb_ramp) from the placing LQR gains "
              "to the hold gains starts at the first step with abs(b_L^ - b_set) <= value "
              "and abs(Y^) <= value per second", (1e-9, 100.0)),
        _spec("positioning.r_hold", DEFAULT_R_HOLD, "J/(N^2 s)",
              "positioning: weight on U^2 of the hold gains (same q_b, q_cable, q_kinetic; "
              "equal to positioning.r: no hand-over)", (1e-30, math.inf)),
        _spec("positioning.absorb_release", DEFAULT_ABSORB_RELEASE, "m",
              "positioning: the absorber hands back to the LQR (for good) once the payload "
              "estimate is this far from the set point or its force exceeds the bound",
              (1e-6, 100.0)),
    )  # fmt: skip

    def __init__(self, context: LawContext) -> None:
        super().__init__(context)
        u_max = context.value("positioning.u_max")
        if not (math.isfinite(u_max) and u_max > 0.0):
            raise LawError(f"parameter positioning.u_max = {u_max!r} must be > 0 N")
        if self.saturation is None:
            self.saturation = u_max
        self.schedule = SetpointSchedule(context)
        #: The set point (m) of this call (:class:`SetpointSchedule`).
        self.setpoint = self.schedule.value(0)
        self.weights = self.weights_of(context)
        self.design = design_positioning(context.system, context.grid.N, self.weights)
        d = self.design
        self._kX, self._kY, self._kb = d.k_X, d.k_Y, d.k_b
        self._kz = np.ascontiguousarray(d.k_z)
        self._kw = np.ascontiguousarray(d.k_w)
        self._n = context.grid.N + 1
        self.hold_band = context.value("positioning.hold_band")
        if not (math.isfinite(self.hold_band) and self.hold_band > 0.0):
            raise LawError(f"parameter positioning.hold_band = {self.hold_band!r} must be > 0 m")
        #: The call (``steps``) at which the hold blend started; None before.
        self.hold_at: int | None = None
        #: Whether the payload has been outside ``hold_band`` since the set point was set.
        self.armed = False
        self.hold_weights = replace(self.weights, r=context.value("positioning.r_hold"))
        self.hold_design: PositioningDesign | None = None
        if self.hold_weights.r != self.weights.r:
            self.hold_design = design_positioning(context.system, context.grid.N, self.hold_weights)
        self.last_unclipped = 0.0
        self._setup_absorber(context)

    def _setup_absorber(self, context: LawContext) -> None:
        from dcv_control.core.discretisation import StepCoefficients

        self.absorb_gain = context.value("positioning.absorb_gain")
        self.absorb_band = context.value("positioning.absorb_band")
        self.absorb_ramp = context.value("positioning.absorb_ramp")
        self.absorb_release = context.value("positioning.absorb_release")
        for name, v, hi in (("absorb_gain", self.absorb_gain, 1.0),
                            ("absorb_band", self.absorb_band, 100.0),
                            ("absorb_ramp", self.absorb_ramp, math.inf),
                            ("absorb_release", self.absorb_release, 100.0)):  # fmt: skip
            if not (math.isfinite(v) and 0.0 <= v <= hi):
                raise LawError(f"parameter positioning.{name} = {v!r} must lie in [0, {hi}]")
        for name, v in (("absorb_release", self.absorb_release), ("absorb_band", self.absorb_band)):
            if not v > 0.0:
                raise LawError(f"parameter positioning.{name} = {v!r} must be > 0 m")
        #: The call (``steps``) at which the absorber blend started; None before.
        self.absorb_at: int | None = None
        #: (call, weight) at the hand-back to the LQR; None while the absorber may act.
        self.released: tuple[int, float] | None = None
        co = StepCoefficients.from_system(context.system, context.grid)
        self._period = float(context.period)  # one call of force per control period
        m = int(context.period_steps)
        # the crane's step X_{j+1} = e X_j + a0 w(0, t_j) + a1 w(0, t_{j+1}) + b U, with
        # w(0, t_{k+j}) ~ w_j (exact shift), composed over the m steps the force is held
        e, a0, a1 = co.eA0, co.W0_0 * co.E0, co.W1_0 * co.E0
        pw = e ** np.arange(m, -1, -1, dtype=np.float64)  # e^m .. e^0
        c = np.zeros(m + 1)
        c[:m] += a0 * pw[1:]
        c[1:] += a1 * pw[1:]
        self._abs_m = m
        self._abs_eX = float(pw[0])
        self._abs_c = c
        self._abs_ginv = 1.0 / ((co.W0_0 + co.W1_0) * co.B0 * float(np.sum(pw[1:])))

    def _elapsed(self, since: int) -> float:
        """Time (s) from the call ``since`` to this one: the law's calls, one period each."""
        return (self.steps - since) * self._period

    def absorb_weight(self) -> float:
        """The absorber's weight at this call: 0 before the payload settled, then a smooth
        (C1) ramp to ``absorb_gain`` over ``absorb_ramp``; after a hand-back with weight s_r
        (:attr:`released`), s_r times the mirrored ramp down to 0."""
        if self.released is not None:
            k_r, s_r = self.released
            return s_r * (1.0 - _smooth_step(self._elapsed(k_r), self.absorb_ramp))
        a = self.absorb_gain
        if a <= 0.0 or self.absorb_at is None:
            return 0.0
        return a * _smooth_step(self._elapsed(self.absorb_at), self.absorb_ramp)

    def hold_weight(self) -> float:
        """The hold gains' weight at this call: 0 before the payload first came within
        ``hold_band``, then the C1 ramp to 1 over ``absorb_ramp`` (0 throughout without a
        hold design)."""
        if self.hold_design is None or self.hold_at is None:
            return 0.0
        return _smooth_step(self._elapsed(self.hold_at), self.absorb_ramp)

    def _switch(self, error: float, speed: float) -> None:
        """The state-based latches: the hold blend once abs(error) and abs(speed) are
        within ``hold_band`` after they have been outside it (:attr:`armed`: a payload that
        rests at its set point is not placed), the absorber once the hold is on and both
        are within ``absorb_band`` (m, m/s)."""
        near = abs(error) <= self.hold_band and abs(speed) <= self.hold_band
        if not near:
            self.armed = True
        if self.hold_at is None and near and self.armed:
            self.hold_at = self.steps
        held = self.hold_design is None or self.hold_weight() >= 1.0
        if (
            self.absorb_at is None
            and self.absorb_gain > 0.0
            and held
            and abs(error) <= self.absorb_band
            and abs(speed) <= self.absorb_band
        ):
            self.absorb_at = self.steps

    def _lqr(self, est: EstimateLike, b_hat: float, kX: float, kY: float, kb: float,
             kz: FloatArray, kw: FloatArray) -> float:  # fmt: skip
        """-(k_X X^ + k_Y Y^ + k_b (b_L^ - b_set) + k_z . z^ + k_w . w^) (N)."""
        return -(
            kX * est.X
            + kY * est.Y
            + kb * (b_hat - self.setpoint)
            + float(kz @ est.z)
            + float(kw @ est.w)
        )

    def absorber_force(self, est: EstimateLike) -> float:
        """The force (N) that, held over the control period of m grid steps, makes the
        crane end reflect nothing at its end: X(t_{k+m}) = w(0, t_{k+m}) / 2 (so
        z(0) = 2 X - w(0) = 0), with w(0, t_{k+j}) ~ w_j^ (the exact shift); O(m)."""
        m = self._abs_m
        w = est.w
        return (0.5 * float(w[m]) - self._abs_eX * est.X - float(self._abs_c @ w[: m + 1])) * (
            self._abs_ginv
        )

    @staticmethod
    def weights_of(context: LawContext) -> PositioningWeights:
        """The LQR weights of ``context`` (LawError naming a bad one; ``r_hold`` is checked
        like ``r``)."""
        n = context.value("positioning.n_design")
        if n != int(n):
            raise LawError(f"parameter positioning.n_design = {n!r} must be an integer")
        r_hold = context.value("positioning.r_hold")
        if not (math.isfinite(r_hold) and r_hold > 0.0):
            raise LawError(f"parameter positioning.r_hold = {r_hold!r} must be finite and > 0")
        return PositioningWeights(
            q_b=context.value("positioning.q_b"),
            r=context.value("positioning.r"),
            q_cable=context.value("positioning.q_cable"),
            q_kinetic=context.value("positioning.q_kinetic"),
            n_design=int(n),
        )

    def _force(self, est: EstimateLike) -> float:
        """U_k (N): the linear feedback, before the template's clip."""
        b_hat = payload_position(est)
        setpoint = self.schedule.value(self.steps)
        if setpoint != self.setpoint:  # a new task: the latches open again
            self.reset_latches()
            self.setpoint = setpoint
        self._switch(b_hat - self.setpoint, float(est.Y))
        h = self.hold_weight()
        raw = 0.0
        if h < 1.0:
            fast = self._lqr(est, b_hat, self._kX, self._kY, self._kb, self._kz, self._kw)
            raw = (1.0 - h) * fast
        if h > 0.0 and self.hold_design is not None:
            d = self.hold_design
            raw += h * self._lqr(est, b_hat, d.k_X, d.k_Y, d.k_b, d.k_z, d.k_w)
        sigma = self.absorb_weight()
        if sigma > 0.0:
            u_abs = self.absorber_force(est)
            if self.released is None and (
                abs(b_hat - self.setpoint) > self.absorb_release
                or not abs(u_abs) <= float(self.saturation or math.inf)
            ):
                self.released = (self.steps, sigma)  # the ramp down starts at this weight
            raw = (1.0 - sigma) * raw + sigma * u_abs
        self.last_unclipped = raw
        return raw

    def reset_latches(self) -> None:
        """Open the latches (hold, absorber, hand-back): a new task."""
        self.hold_at = self.absorb_at = self.released = None
        self.armed = False

    def reset(self) -> None:
        """Zero the counters and open the latches."""
        super().reset()
        self.reset_latches()

    def carry_state_from(self, other: ControlLaw) -> None:
        """Keep the latches of the law this one replaces, at the same age in calls."""
        if isinstance(other, PositioningLaw) and other.setpoint == self.setpoint:
            shift = self.steps - other.steps
            self.armed = other.armed
            self.hold_at = None if other.hold_at is None else other.hold_at + shift
            self.absorb_at = None if other.absorb_at is None else other.absorb_at + shift
            if other.released is not None:
                self.released = (other.released[0] + shift, other.released[1])

    def diagnostics(self) -> dict[str, ParameterValue]:
        d = self.design
        return {
            **super().diagnostics(),
            "saturation_N": float(self.saturation or 0.0),
            "payload_setpoint_m": self.setpoint,
            "k_X": d.k_X,
            "k_Y": d.k_Y,
            "k_b": d.k_b,
            "spectral_radius": d.spectral_radius,
            "spectral_rate_per_s": d.spectral_rate,
            "design_time_s": d.design_time_s,
            "absorb_gain": self.absorb_gain,
            "absorb_band_m": self.absorb_band,
            "absorb_started_at_step": -1 if self.absorb_at is None else self.absorb_at,
            "absorb_released_at_step": self.released[0] if self.released else -1,
            "hold_band_m": self.hold_band,
            "hold_started_at_step": -1 if self.hold_at is None else self.hold_at,
            "hold_spectral_rate_per_s": (
                self.hold_design.spectral_rate if self.hold_design else d.spectral_rate
            ),
        }

    @classmethod
    def screen(cls, context: LawContext) -> None:
        """The weights and the set point of a live change (cheap, LawError naming them)."""
        cls.weights_of(context)
        sp = context.value("controller.payload_setpoint")
        if not abs(sp) <= 100.0:
            raise LawError(
                f"parameter controller.payload_setpoint = {sp!r} m must lie in [-100, 100]"
            )
