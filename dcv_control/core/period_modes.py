"""Modes of the plant's control-period map: which decay rates a held force can set (issue 12).

Problem
-------
Without disturbance the plant's characteristic step is linear, ``x' = A x + b U`` on
``x = [X, Y, z_0..z_N, w_0..w_N]`` (:func:`dcv_control.core.step_map.one_step_map`,
the package's own step, without its b_L row: the state norm of ``core.metrics`` does not
contain b_L and b_L does not feed back). A force held over a control period of m grid steps
gives the period map

    x_{j+1} = Phi x_j + Gamma U_j,   Phi = A^m,   Gamma = sum_{i<m} A^i b.

For a left eigenvector w of A (w^H A = lambda w^H) the coordinate zeta = w^H x obeys
``zeta_{j+1} = mu zeta_j + (w^H Gamma) U_j`` with mu = lambda^m and
``w^H Gamma = (w^H b) sum_{i<m} lambda^i``, whatever the law. So

* if w^H Gamma = 0 the coordinate decays at exactly -ln|mu| / T (T = m dt), for every law:
  the modal controllability ``|w^H Gamma| / (|w| |Gamma|)`` (the PBH test, mode by mode)
  bounds what any law can do;
* with a force bound |U| <= u_max, ``|zeta_{j+1}| >= |mu| |zeta_j| - |w^H Gamma| u_max``: a
  mode cannot decay at rate rho while ``|zeta| > |w^H Gamma| u_max / (|mu| - e^{-rho T})``,
  and from zeta_0 no law keeps ``|zeta_j|`` below
  ``|mu|^j |zeta_0| - |w^H Gamma| u_max (1 - |mu|^j) / (1 - |mu|)``. With w scaled to unit
  dual norm of the state norm (``metrics.state_norm``: weight 1/N on z and w) |zeta| is a
  lower bound of that norm, so the largest of these over the modes bounds the norm from
  below for every law within the force bound.

The sum ``sum_{i<m} lambda^i`` vanishes when lambda^m = 1, lambda != 1: the held force has
no content at the frequencies k / T. The characteristic grid has an undamped mode at its
Nyquist frequency 1 / (2 dt) (z_j = -w_j = (-1)^j: the velocity z + w vanishes at the
nodes, so the damping c1, c2 does not act), lambda = -1 to within 9e-9 (N = 40), 7e-11
(N = 203), 9e-14 (N = 2028); for an even m it is uncontrollable to that accuracy
(N = 2028, m = 10: controllability 3.7e-15) and does not decay. Derivation and figures:
``docs/positioning.md`` (the decay rate at the 10 ms period).

Cost: one dense eigendecomposition of size 2N + 4 (N = 2028: 4060, minutes); use for
analysis and benchmarks, not in a control loop. Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from dcv_control.core.estimate import FloatArray
from dcv_control.core.model import ModelError, SandwichedSystem
from dcv_control.core.step_map import one_step_map

__all__ = [
    "PeriodModeError",
    "PeriodModes",
    "period_map",
    "period_modes",
]

ComplexArray = np.ndarray
#: Eigenvalues of A below this modulus are the step's algebraic (boundary-condition)
#: directions, not modes; their rate is reported as inf.
ZERO_EIGENVALUE = 1.0e-8


class PeriodModeError(ModelError):
    """An argument of the period-map analysis is out of range."""


def _check(name: str, value: int, lo: int) -> int:
    if int(value) != value or int(value) < lo:
        raise PeriodModeError(f"parameter {name} = {value!r} must be an integer >= {lo}")
    return int(value)


def period_map(
    system: SandwichedSystem, n_cells: int, period_steps: int
) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """The one-step map and the input of a force held over ``period_steps`` steps.

    Parameters
    ----------
    system : sandwiched-system coefficients (n = m = 1).
    n_cells : cells N of the characteristic grid (dt = (1 / q1) / N), >= 2.
    period_steps : m, grid steps per control period, >= 1.

    Returns
    -------
    A : (2N + 4, 2N + 4) one-step map of x = [X, Y, z_0..z_N, w_0..w_N].
    b : (2N + 4,) response of one step to 1 N.
    Gamma : (2N + 4,) sum_{i<m} A^i b, the response of one period to 1 N held (m/s / N).
    dt : the grid step (s).
    """
    N = _check("n_cells", n_cells, 2)
    m = _check("period_steps", period_steps, 1)
    A_full, B_full, dt = one_step_map(system, N)
    n = A_full.shape[0] - 1
    A = np.ascontiguousarray(A_full[:n, :n])
    b = B_full[:n].copy()
    gamma = np.zeros(n)
    v = b.copy()
    for _ in range(m):
        gamma += v
        v = A @ v
    return A, b, gamma, dt


def _dual_weights(N: int) -> FloatArray:
    """diag D of the state norm ||x||^2 = x^T D x (``metrics.state_norm``)."""
    d = np.full(2 * N + 4, 1.0 / N)
    d[:2] = 1.0
    return d


@dataclass(frozen=True)
class PeriodModes:
    """The modes of the period map Phi = A^m (see the module docstring).

    Attributes
    ----------
    N, m : grid cells and grid steps per control period.
    dt, period : grid step and control period T = m dt (s).
    eigenvalues : (2N + 4,) complex, lambda of the one-step map A.
    period_eigenvalues : (2N + 4,) complex, mu = lambda^m (eigenvalues of Phi).
    rates : (2N + 4,) open-loop decay rate -ln|mu| / T (1/s); inf for lambda ~ 0.
    frequencies : (2N + 4,) angle(lambda) / (2 pi dt) (Hz, in (-1/(2dt), 1/(2dt)]).
    controllability : (2N + 4,) |w^H Gamma| / (|w| |Gamma|), in [0, 1].
    step_controllability : (2N + 4,) |w^H b| / (|w| |b|) (the same for a new force every step).
    input_gain : (2N + 4,) |w^H Gamma| (m/s per N) for w of unit dual state norm.
    initial_content : (2N + 4,) |w^H x_0| for that w (m/s), if an initial state was given.
    """

    N: int
    m: int
    dt: float
    period: float
    eigenvalues: ComplexArray = field(repr=False)
    period_eigenvalues: ComplexArray = field(repr=False)
    rates: FloatArray = field(repr=False)
    frequencies: FloatArray = field(repr=False)
    controllability: FloatArray = field(repr=False)
    step_controllability: FloatArray = field(repr=False)
    input_gain: FloatArray = field(repr=False)
    initial_content: FloatArray | None = field(repr=False, default=None)

    @property
    def modes(self) -> np.ndarray:
        """Boolean (2N + 4,): True for the modes (|lambda| > ``ZERO_EIGENVALUE``)."""
        return np.asarray(np.abs(self.eigenvalues) > ZERO_EIGENVALUE)

    def uncontrollable_rate(self, threshold: float = 1.0e-8) -> float:
        """Slowest open-loop rate (1/s) among modes with controllability < ``threshold``.

        No law makes those coordinates decay faster than their own rate (up to the tiny
        input they see), so the state norm cannot decay faster than this rate once they
        dominate; inf if no mode is below the threshold.
        """
        sel = self.modes & (self.controllability < float(threshold))
        return float(np.min(self.rates[sel])) if np.any(sel) else math.inf

    def amplitude_limit(self, rate: float, u_max: float) -> FloatArray:
        """(2N + 4,) the amplitude |zeta| (m/s) above which a mode cannot decay at ``rate``.

        |w^H Gamma| u_max / (|mu| - e^{-rate T}); inf for modes already faster than ``rate``
        in open loop (and for lambda ~ 0).
        """
        if not (math.isfinite(u_max) and u_max > 0.0):
            raise PeriodModeError(f"parameter u_max = {u_max!r} N must be finite and > 0")
        gap = np.abs(self.period_eigenvalues) - math.exp(-float(rate) * self.period)
        out = np.full(self.eigenvalues.shape, math.inf)
        sel = self.modes & (gap > 0.0)
        out[sel] = self.input_gain[sel] * u_max / gap[sel]
        return out

    def norm_lower_bound(self, t: float, u_max: float) -> tuple[float, int]:
        """A lower bound (m/s) on the state norm at time ``t`` (s) for any law with
        |U| <= ``u_max`` (N), from the initial state, and the index of the mode that gives it.

        max over modes of |mu|^j |zeta_0| - |w^H Gamma| u_max sum_{i<j} |mu|^i, j = t / T
        (0 if every term is negative). Needs ``initial_content``.
        """
        if self.initial_content is None:
            raise PeriodModeError("norm_lower_bound needs period_modes(..., initial=x0)")
        if not (math.isfinite(u_max) and u_max > 0.0):
            raise PeriodModeError(f"parameter u_max = {u_max!r} N must be finite and > 0")
        j = float(t) / self.period
        a = np.abs(self.period_eigenvalues)
        one = np.abs(1.0 - a) < 1.0e-14
        geo = np.where(one, j, (1.0 - a**j) / np.where(one, 1.0, 1.0 - a))
        v = a**j * self.initial_content - self.input_gain * u_max * geo
        v = np.where(self.modes, v, 0.0)
        i = int(np.argmax(v))
        return max(float(v[i]), 0.0), i


def period_modes(
    system: SandwichedSystem,
    n_cells: int,
    period_steps: int,
    *,
    initial: FloatArray | None = None,
) -> PeriodModes:
    """Eigenvalues, rates and modal controllability of the period map (PBH, mode by mode).

    Parameters
    ----------
    system : sandwiched-system coefficients (n = m = 1).
    n_cells : cells N of the characteristic grid, >= 2.
    period_steps : m grid steps per control period, >= 1.
    initial : optional (2N + 4,) state [X, Y, z, w] at t = 0 for ``initial_content``.

    Returns
    -------
    PeriodModes. The left eigenvectors are those of A (the same for Phi = A^m, also where
    distinct lambda give close mu); w^H Gamma is computed from Gamma itself.
    """
    A, b, gamma, dt = period_map(system, n_cells, period_steps)
    N, m = int(n_cells), int(period_steps)
    lam, W = scipy.linalg.eig(A, left=True, right=False)
    mu = lam**m
    T = m * dt
    wn = np.linalg.norm(W, axis=0)
    wg = W.conj().T @ gamma
    wb = W.conj().T @ b
    d = _dual_weights(N)
    dual = np.linalg.norm(W / np.sqrt(d)[:, None], axis=0)
    modes = np.abs(lam) > ZERO_EIGENVALUE
    rates = np.full(lam.shape, math.inf)
    rates[modes] = -np.log(np.abs(mu[modes])) / T
    content = None
    if initial is not None:
        x0 = np.asarray(initial, dtype=np.float64)
        if x0.shape != (2 * N + 4,):
            raise PeriodModeError(
                f"parameter initial has shape {x0.shape}, expected ({2 * N + 4},)"
            )
        content = np.abs(W.conj().T @ x0) / dual
    return PeriodModes(
        N=N,
        m=m,
        dt=float(dt),
        period=float(T),
        eigenvalues=lam,
        period_eigenvalues=mu,
        rates=rates,
        frequencies=np.angle(lam) / (2.0 * math.pi * dt),
        controllability=np.abs(wg) / (wn * float(np.linalg.norm(gamma))),
        step_controllability=np.abs(wb) / (wn * float(np.linalg.norm(b))),
        input_gain=np.abs(wg) / dual,
        initial_content=content,
    )
