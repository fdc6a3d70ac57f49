"""Seeded random general systems that satisfy Assumptions 1-4 (property tests, benchmarks).

Draws are O(1) in every coefficient (q1 = q2 = 1, couplings |c| <= 0.15, |q| >= 0.5,
eigenvalues of A0, A1 in [-1, 0.5]) so that the kernels stay moderate; a draw is kept when
:func:`dcv_control.core.general.system.check_system` accepts it with its invariant zeros
at Re s <= -``ZERO_MARGIN`` and its PBH tests far from rank loss. Nothing here imports ROS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcv_control.core.general.gains import place_gains
from dcv_control.core.general.system import FloatArray, GeneralSystem, check_system
from dcv_control.core.model import AssumptionError, Gains, ModelError

__all__ = ["MAX_TRIES", "ZERO_MARGIN", "Draw", "draw_system"]

#: Invariant zeros of a draw lie at Re s <= -ZERO_MARGIN.
ZERO_MARGIN = 0.1
#: Draws tried before giving up.
MAX_TRIES = 5000


@dataclass(frozen=True)
class Draw:
    """A drawn system, its gains and the attempt at which it was accepted."""

    system: GeneralSystem
    gains: Gains
    attempt: int


def _state_matrix(rng: np.random.Generator, k: int) -> FloatArray:
    eig = rng.uniform(-1.0, 0.5, size=k)
    basis = rng.normal(size=(k, k)) + 2.0 * np.eye(k)  # well conditioned on average
    return np.asarray(basis @ np.diag(eig) @ np.linalg.inv(basis), dtype=np.float64)


def _candidate(rng: np.random.Generator, n: int, m: int) -> GeneralSystem:
    c1, c2 = rng.uniform(-0.15, 0.15, size=2)
    bound = float(np.exp(c1 + c2))
    p = rng.uniform(-0.9, 0.9)
    q = rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 0.9) * min(1.0, bound / max(abs(p), 1e-3))
    return GeneralSystem(
        A0=_state_matrix(rng, n),
        E0=rng.normal(scale=0.5, size=(n, 1)),
        B0=rng.normal(size=(n, 1)),
        C0=rng.normal(size=(1, n)),
        A1=_state_matrix(rng, m),
        B1=rng.normal(size=(m, 1)),
        C1=rng.normal(size=(1, m)),
        p=float(p),
        q=float(q),
        q1=1.0,
        q2=1.0,
        c1=float(c1),
        c2=float(c2),
        tau=float(rng.uniform(0.0, 0.3)),
        name=f"random-n{n}-m{m}",
    )


def draw_system(seed: int, n: int, m: int) -> Draw:
    """A random system with X in R^n, Y in R^m satisfying Assumptions 1-4, and its gains
    (observer poles -1, -1.3, ..., controller poles -0.8, -1.1, ...).

    Raises
    ------
    ModelError
        If n or m is not in 1..6, or no draw of ``MAX_TRIES`` is accepted.
    """
    for name, k in (("n", n), ("m", m)):
        if not 1 <= k <= 6:
            raise ModelError(f"{name} = {k} must lie in [1, 6]")
    rng = np.random.default_rng(seed)
    for attempt in range(MAX_TRIES):
        cand = _candidate(rng, n, m)
        try:
            rep = check_system(cand)
        except AssumptionError:
            continue
        zeros = np.concatenate([rep.zeros0, rep.zeros1])
        if zeros.size and float(np.max(zeros.real)) > -ZERO_MARGIN:
            continue
        if abs((cand.C0 @ cand.B0)[0, 0]) < 0.2 or abs((cand.C1 @ cand.B1)[0, 0]) < 0.2:
            continue  # keep relative degree 1 with margin (the observer's eps recovery)
        obs = ([-1.0 - 0.3 * k for k in range(n)], [-1.0 - 0.3 * k for k in range(m)])
        ctl = ([-0.8 - 0.3 * k for k in range(n)], [-0.8 - 0.3 * k for k in range(m)])
        try:
            gains = place_gains(cand, obs, ctl)
        except ModelError:
            continue
        big = max(float(np.max(np.abs(g))) for g in (gains.L0, gains.L1, gains.F0, gains.F1))
        if big > 20.0:
            continue
        return Draw(system=cand, gains=gains, attempt=attempt)
    raise ModelError(f"no system with n = {n}, m = {m} accepted in {MAX_TRIES} draws")
