"""The design of the delay-compensated observer: injection gains and predictor profiles.

Built once per (system, grid, gains) for :class:`dcv_control.core.observer.Observer`
(the realisation is described there and in ``docs/observer.md``):

- :func:`injection_gains`: h1..h4 and Gamma1 of the delayed observer from its kernels;
- :func:`predictor_profiles`: the unit responses of one delayed step to the injections,
  the inverse of the 2x2 implicit innovation system, and the responses propagated
  n_delay steps ahead (the predictor's profiles) with their C1 Y traces (the delay line's);
- the checks of the observer's arguments (delay on the grid, initial estimate).

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from dcv_control.core.characteristic_scheme import sandwich_step
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.model import Gains, SandwichedSystem
from dcv_control.core.observer_estimate import FloatArray, ObserverError
from dcv_control.core.observer_kernels import ObserverKernels
from dcv_control.core.sandwich_state import SandwichState
from dcv_control.core.step_coefficients import StepCoefficients

__all__ = [
    "TAU_RELATIVE_TOLERANCE",
    "InjectionGains",
    "PredictorProfiles",
    "injection_gains",
    "predictor_profiles",
    "propagated_profile",
]

#: Largest allowed relative mismatch between system.tau and grid.tau.
TAU_RELATIVE_TOLERANCE = 1.0e-9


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


@dataclass(frozen=True)
class PredictorProfiles:
    """The precomputed profiles of one delayed-observer step and of the predictor.

    Rows r = 0..3 are the unit responses to the injections: old half (t_{j-1}) of the eps
    injections (h1, h2, h3), old half of the ytilde injection (Gamma1), new half (t_j) of
    the eps injections with h4_eps, new half of the ytilde injection with h4_y; a state
    row is [X, Y, z_0..z_N, w_0..w_N] (2N + 4 entries).

    Attributes
    ----------
    D : (4, 2N+4) the unit responses of one step (zero state, U = 0).
    Minv : (2, 2) inverse of the implicit innovation system of the new half at
        (z(1), Y): [eps_j, ytilde_j] = Minv @ [r1, r2].
    P : (4, 2N+4) the unit responses propagated n_delay steps ahead (M^{n_delay} D).
    G : (4, n_delay+1) their traces C1 Y after 0..n_delay steps (m/s per unit).
    """

    D: FloatArray
    Minv: FloatArray
    P: FloatArray
    G: FloatArray


def _unit_responses(
    system: SandwichedSystem,
    grid: CharacteristicGrid,
    co: StepCoefficients,
    inj: InjectionGains,
) -> list[SandwichState]:
    """Unit responses of one step (zero state, U = 0): old half (t_{j-1}) and new half
    of the injections h1..h4 and gamma1."""
    N = grid.N
    zero = _zero_state(N)
    zeros = np.zeros(N + 1)

    def step(**kw: Any) -> SandwichState:
        return sandwich_step(zero, 0.0, system, grid, coefficients=co, **kw)

    return [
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


def _innovation_inverse(resp: list[SandwichState], N: int, C1: float) -> FloatArray:
    """New-half responses at z(1) and Y: the 2x2 implicit innovation system, inverted."""
    s_eps, s_y = resp[2], resp[3]
    S_zN = (float(s_eps.z[N]), float(s_y.z[N]))
    S_Y = (s_eps.Y, s_y.Y)
    m11 = 1.0 + S_zN[0]
    m12 = S_zN[1]
    m21 = C1 * S_Y[0]
    m22 = 1.0 + C1 * S_Y[1]
    det = m11 * m22 - m12 * m21
    if not (math.isfinite(det) and abs(det) > 1e-12):
        raise ObserverError(f"innovation system is singular (det = {det!r})")
    inverse: FloatArray = np.array([[m22, -m12], [-m21, m11]]) / det
    return inverse


def predictor_profiles(
    system: SandwichedSystem,
    grid: CharacteristicGrid,
    coefficients: StepCoefficients,
    injections: InjectionGains,
) -> PredictorProfiles:
    """The unit responses of one step, the innovation inverse, and the responses
    propagated n_delay steps ahead with their C1 Y traces (:class:`PredictorProfiles`).

    Raises
    ------
    ObserverError
        If the implicit innovation system is singular.
    """
    N, co = grid.N, coefficients
    C1 = float(system.C1[0, 0])
    resp = _unit_responses(system, grid, co, injections)
    D = np.array([_flat(r) for r in resp])
    Minv = _innovation_inverse(resp, N, C1)
    pairs = [propagated_profile(system, grid, co, st) for st in resp]
    P = np.array([p for p, _ in pairs])  # (4, 2N+4)
    G = np.array([g for _, g in pairs])  # (4, nd+1)
    return PredictorProfiles(D=D, Minv=Minv, P=P, G=G)


def propagated_profile(
    system: SandwichedSystem,
    grid: CharacteristicGrid,
    coefficients: StepCoefficients,
    state: SandwichState,
) -> tuple[FloatArray, FloatArray]:
    """``state`` propagated n_delay steps with U = 0 (flat, 2N + 4) and its trace C1 Y
    after 0..n_delay steps ((n_delay + 1,), m/s per unit): what a change ``state`` of the
    delayed estimate x^d_j adds to the prediction x^p_k and to the delay line v."""
    C1 = float(system.C1[0, 0])
    trace = np.empty(grid.n_delay + 1)
    cur = state
    trace[0] = C1 * cur.Y
    for m in range(1, grid.n_delay + 1):
        cur = sandwich_step(cur, 0.0, system, grid, coefficients=coefficients)
        trace[m] = C1 * cur.Y
    return _flat(cur), trace
