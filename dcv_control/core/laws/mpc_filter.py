"""The ``mpc`` law's own filter: its modal state and a current's load from the estimate.

Why: in a current the paper's observer (whose design model has no load, and whose
injection gains grow as exp(c1 L / c) with the design's drag, ``docs/sensing.md``)
rebuilds the cable's deflection badly, while its crane velocity X^ (with ``crane_state``
fused), payload velocity Y^ and position b_L^ (with fixes fused) stay accurate, Y^ the
least: it carries the accelerometer's bias integrated until the filter has learnt it.
With ``mpc.load_walk`` > 0 the law reads only those and runs a Kalman filter on its own
reduced model (:mod:`~dcv_control.core.laws.mpc_model`) augmented with the load d (N per
metre of cable, a random walk of density ``mpc.load_walk``), its rate g (d' = g, a walk
of density ``mpc.load_rate_walk``: a current that strengthens steadily is followed
without lag) and a force f on the crane besides the law's (N, a walk of density
``mpc.force_walk``: what holds the crane against the cable's pull at the first call):

    s = [xi, d, g, f],   s+ = F s + G U + noise,   y = [X^, Y^, e_b^, D] = H s + noise,

F, G the modal map over the law's outer period T (``mpc.solve_every`` control periods)
from the coarse step dt_d: [[Ar, Br, Bd], [0, 1, 0], [0, 0, 1]] = exp(Lambda dt_d), so the
period map is the exponential over T of Lambda extended by d' = g (f acts as U does; the
matrix logarithm is real: the kept modes are the slow ones, away from the negative real
axis). U is the mean force the law sent over the period. D is the cable's deflection
b_L - b0 since the first call: b_L^ less the crane position (the estimate's ``b0_hat``
from the crane's readings, else the law's integral of X^). Without it a steady
deflection and the load that holds it are not observable at rest (any pair in static
balance fits X, Y and e_b), and the filter settles on a wrong pair. Process noise: the
force's (``mpc.filter_force_std``, N, white over a period) through G and the walks;
measurement noise: ``mpc.filter_velocity_std`` on X^, ``mpc.filter_payload_velocity_std``
on Y^, ``mpc.filter_position_std`` on e_b^ and D; when the estimate states a larger
variance of b_L^ (the ``kalman`` estimator's ``b_L_variance``: before its first fixes), the
payload's three measurements are widened to it (Y^ in the same ratio), so an estimator's
start is not read as a load. The covariance is carried from step to step, starting from
the steady state of the nominal noise (the discrete Riccati equation, solved once), with
``mpc.filter_load_known`` the load's row and column zeroed (d is the change since the
first call: zero then, and known; with the steady state's variance the filter reads an
estimator's early drift, its accelerometer bias not yet learnt, as a load), the load
rate's variance widened by ``mpc.filter_rate_std`` squared (at the first call a current
may already be changing) and, with ``mpc.filter_cable_std`` s > 0, the modal state's
widened by P S P^T: S the covariance of the coarse state's velocities X, Y and the nodes'
Riemann variables z, w (m/s), std s, the nodes correlated along the cable as
exp(-((x - x') / (CABLE_PRIOR_LENGTH L))^2), and of e_b by the estimate's stated variance
of b_L^ then; for a first call at which the motion is unknown (the paper's initial data:
the estimators start from rest, the cable and payload do not). Without it the filter
trusts the estimate's projection it starts from, and a swing the estimate has not rebuilt
is learnt only through the model's slow modes. These three are priors of the first
call, the covariance's own state and no clock: a law that rests for K periods before its
set point moves meets the move with the covariance it has learnt since, so with any of
them on its forces from the move on are not those of the law that moves at once
(``test/test_time_shift.py`` shows that identity with all three off, the defaults).

With ``mpc.filter_rate_hold``, while the law's reference moves to a new set point
(``hold_rate``), g is a considered state: its gain is zero, so a transfer's own drag,
which the linearised model does not have and the filter reads as a load, is not also
extrapolated as a current that strengthens. Like the priors above it is off by default:
the held g carries the roundoff of the covariance learnt before the move, so the
rest-then-move identity is not exact with it on. A step costs O(r^3) with r + 3 states,
once per outer period.

The model is linear, so the filter tracks changes from the operating point the law starts
at: a load present at the first call (a settled payload in a current, the cable already
deflected) is part of that point, and d is the change since. Nothing here imports ROS.
"""

from __future__ import annotations

import math

import numpy as np

from dcv_control.core.estimate import FloatArray
from dcv_control.core.laws.base import LawError
from dcv_control.core.laws.mpc_model import ReducedModel

__all__ = ["CABLE_PRIOR_LENGTH", "LoadFilter", "cable_prior", "period_map"]

#: The correlation length of the cable prior (a fraction of the cable): a smooth swing.
CABLE_PRIOR_LENGTH = 0.25


def period_map(
    model: ReducedModel, period: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(A_T, B_T, Bd_T, Bg_T): the modal map over ``period`` (s) with the responses to a
    unit force (1 N) and a unit load (1 N/m) held over it and to a load growing from 0 at
    1 N/m/s, from the coarse step (module docstring).

    Raises
    ------
    LawError
        If the coarse map has no real logarithm (a kept mode on the negative real axis).
    """
    import scipy.linalg  # a design-time import: the node modules load without scipy

    r = model.modes
    M = np.eye(r + 2)
    M[:r, :] = model.coarse
    log = scipy.linalg.logm(M)
    if np.max(np.abs(np.imag(log))) > 1e-8 * max(1.0, float(np.max(np.abs(log)))):
        raise LawError("mpc: the reduced model's coarse map has no real logarithm")
    gen = np.zeros((r + 3, r + 3))
    gen[: r + 2, : r + 2] = np.real(log) / model.coarse_dt
    gen[r + 1, r + 2] = 1.0  # d' = g
    E = scipy.linalg.expm(gen * period)
    return E[:r, :r], E[:r, r], E[:r, r + 1], E[:r, r + 2]


def cable_prior(model: ReducedModel, std: float) -> FloatArray:
    """(r, r) the modal covariance P S P^T of a motion of ``std`` (m/s) on the crane's and
    payload's velocities X, Y and the coarse nodes' z and w, correlated along the cable
    (module docstring)."""
    n1 = model.n_cells + 1
    x = np.linspace(0.0, 1.0, n1)
    corr = std**2 * np.exp(-np.square((x[:, None] - x[None, :]) / CABLE_PRIOR_LENGTH))
    S = np.zeros((2 * n1 + 3, 2 * n1 + 3))
    S[0, 0] = S[1, 1] = std**2
    S[2 : 2 + n1, 2 : 2 + n1] = corr
    S[2 + n1 : 2 + 2 * n1, 2 + n1 : 2 + 2 * n1] = corr
    return np.asarray(model.P @ S @ model.P.T, dtype=np.float64)


class LoadFilter:
    """The steady-state Kalman filter of the module docstring.

    Parameters
    ----------
    model : the law's reduced model.
    period : the filter's step T (s), the law's outer period.
    walks : the random-walk densities of the load d (N/m/sqrt(s)), its rate g
        (N/m/s/sqrt(s)) and of f (N/sqrt(s)); d's > 0.
    force_std : the force error's std over a period (N).
    stds : the measurement stds of X^ (m/s), Y^ (m/s) and e_b^ (m).
    rate_std : the std of the load's rate g at the start (N/m/s), added to the steady
        state's: at the first call the law does not know whether the current is changing.
    cable_std : the std of X, Y and the cable's z and w at the start (m/s), added to the
        steady state's as :func:`cable_prior`: at the first call the motion may be unknown.
    load_known : start with d known (its row and column of the covariance zero): d is the
        change of the load since the first call.
    """

    def __init__(self, model: ReducedModel, period: float, walks: tuple[float, float, float],
                 force_std: float, stds: tuple[float, float, float],
                 rate_std: float = 0.0, cable_std: float = 0.0,
                 load_known: bool = False) -> None:  # fmt: skip
        import scipy.linalg

        r = model.modes
        A, B, Bd, Bg = period_map(model, period)
        F = np.eye(r + 3)
        F[:r, :r], F[:r, r], F[:r, r + 1], F[:r, r + 2] = A, Bd, Bg, B
        F[r, r + 1] = period
        self.F, self.G = F, np.concatenate([B, [0.0, 0.0, 0.0]])
        H = np.zeros((4, r + 3))
        H[0, :r], H[1, :r], H[2, :r], H[3, :r] = model.c_X[:r], model.c_Y, model.c_e[:r], model.c_D
        self.H = H
        Q = force_std**2 * np.outer(self.G, self.G)
        Q[r, r] += walks[0] ** 2 * period
        Q[r + 1, r + 1] += walks[1] ** 2 * period
        Q[r + 2, r + 2] += walks[2] ** 2 * period
        Q += 1e-12 * np.eye(r + 3) * max(float(np.trace(Q)), 1e-30)
        R = np.diag(np.square([*stds, stds[2]]))
        try:
            P = scipy.linalg.solve_discrete_are(F.T, H.T, Q, R)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise LawError(f"mpc: the load filter has no steady-state gain ({exc})") from exc
        S = H @ P @ H.T + R
        #: The steady-state gain, and the covariance after a correction with it: the start.
        self.K = P @ H.T @ np.linalg.inv(S)
        self._P0 = P - self.K @ S @ self.K.T
        if load_known:  # d is the change since the first call: zero then
            self._P0[r, :] = self._P0[:, r] = 0.0
        self._P0[r + 1, r + 1] += rate_std**2
        if cable_std > 0.0:
            self._P0[:r, :r] += cable_prior(model, cable_std)
        #: xi's response to e_b, for the start's prior on e_b (with cable_std > 0 only)
        self._e_column = model.P[:, -1].copy() if cable_std > 0.0 else None
        self.Q, self.R = Q, R
        self.P = self._P0.copy()
        self.s = np.zeros(r + 3)
        self._D0 = 0.0

    def start(self, xi: FloatArray, relative: float, variance: float = math.nan) -> None:
        """Start from the modal state ``xi``, no load and no other force (the steady-state
        covariance, d's zero with ``load_known``, g's widened by ``rate_std`` and xi's by
        ``cable_std``); ``relative`` is b_L^ - b0 (m) then, the origin of the deflection D.
        With ``cable_std`` > 0, the estimate's stated Var b_L^ ``variance`` (m^2) widens
        e_b's too."""
        self.s = np.concatenate([xi, [0.0, 0.0, 0.0]])
        self.P = self._P0.copy()
        e = self._e_column
        if e is not None and math.isfinite(variance) and variance > 0.0:
            r = e.size
            self.P[:r, :r] += variance * np.outer(e, e)
        self._D0 = float(self.H[3] @ self.s) - float(relative)

    def shift(self, dxi: FloatArray) -> None:
        """Move the modal state by ``dxi`` (a new set point moves e_b) without moving the
        deflection it is measured against."""
        self.s[: dxi.size] += dxi
        self._D0 += float(self.H[3, : dxi.size] @ dxi)

    def step(
        self,
        U: float,
        y: FloatArray,
        relative: float,
        variance: float = math.nan,
        hold_rate: bool = False,
    ) -> FloatArray:
        """Predict over one period with the mean force ``U`` (N), correct with
        y = [X^, Y^, e_b^] and ``relative`` = b_L^ - b0 (m); the filtered s = [xi, d, g, f].
        ``variance``: the estimate's own Var b_L^ (m^2), when it states one. ``hold_rate``:
        correct every state but the load's rate g (its gain row zero, the covariance
        updated for that gain in Joseph form): g is a considered state, kept as predicted
        while its uncertainty still weighs on the others."""
        F, H = self.F, self.H
        pred = F @ self.s + self.G * U
        P = F @ self.P @ F.T + self.Q
        R = self.R.copy()
        floor = R[2, 2]
        if math.isfinite(variance) and variance > floor:  # a payload estimate less sure
            R[1, 1] *= variance / floor
            R[2, 2] = R[3, 3] = variance
        S = H @ P @ H.T + R
        K = np.linalg.solve(S, H @ P).T  # P H^T S^-1 (S, P symmetric)
        meas = np.append(y, relative + self._D0)
        if hold_rate:
            K[self.s.size - 2, :] = 0.0  # s = [xi, d, g, f]: g's row
            J = np.eye(self.s.size) - K @ H
            self.P = J @ P @ J.T + K @ R @ K.T
        else:
            self.P = P - K @ S @ K.T
        self.s = pred + K @ (meas - H @ pred)
        return self.s
