"""The frontier with every crane limit: what any input could reach, by linear programs.

The plant is linear and time-invariant (disturbance off): over slots of ``slot`` seconds
with a force U_j held over slot j, every output sampled at the slot boundaries t_i is

    y(t_i) = y_free(t_i) + sum_{j < i} h_y(t_{i-j}) U_j,

with y_free the run from the scenario's initial data under U = 0 and h_y the run from rest
under 1 N over the first slot (two plant runs; y = b_L, the crane velocity X and position
b0). The crane's limits are linear constraints on U: |U_j| <= force_max,
|U_j - U_{j-1}| <= force_rate_max slot (U_{-1} = 0: the force starts from 0; a held force
changes at the slot boundaries, a step where the drive ramps), |X(t_i)| <= speed_max,
|b0(t_i) - b0(0)| <= stroke for i >= 1 (the initial state is given; limits of 0 are
dropped). Over the horizon, with full
knowledge of the initial state (a bound on every law):

- :meth:`LimitedFrontier.best_at`: the least |b_L(T)|;
- :meth:`LimitedFrontier.hold_band_after`: the least band B with |b_L(t)| <= B on
  [T, horizon];
- :meth:`LimitedFrontier.earliest_hold`: the earliest T (on the slot grid) from which a
  band B can hold up to the horizon (bisection: a band that holds from T holds later).

Constraints are checked at the slot boundaries only; the horizon must outlast the
evaluation (past it the input is free), so the figures are optimistic by both. The
scenario's model is the plant (an added mass included when the model has it).

``python -m dcv_control.apps.frontier_limits [--params F ...] [--T 20] [--bands 2.5,0.5]
[--horizon 60] [--slot 0.25]`` prints the three for the scenario's ``crane.*`` limits.
Nothing here imports ROS.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.frontier_response import (
    FrontierArgumentError,
    _open_loop_plant,
    check_positive,
)
from dcv_control.core.config import Scenario, load_scenario
from dcv_control.core.crane_limits import CraneLimits

__all__ = ["LimitedFrontier", "first_holding", "frontier_arguments", "main"]

FloatArray = NDArray[np.float64]
_OUTPUTS = ("b_L", "X", "b0")
_MN = 1.0e6  # the LP's force unit


def _sampled(
    scenario: Scenario, forces: FloatArray, every: int, *, from_rest: bool
) -> dict[str, FloatArray]:
    """b_L, X, b0 at every ``every``-th node of a plant run under per-step ``forces``."""
    plant = _open_loop_plant(scenario, from_rest=from_rest)
    n = forces.size // every
    out = {y: np.empty(n + 1) for y in _OUTPUTS}
    for y in _OUTPUTS:
        out[y][0] = float(getattr(plant, y))
    for i in range(n):
        for u in forces[i * every : (i + 1) * every].tolist():
            plant.step(u)
        for y in _OUTPUTS:
            out[y][i + 1] = float(getattr(plant, y))
    return out


@dataclass
class LimitedFrontier:
    """The responses of one scenario on one slot grid, and the three linear programs.

    Parameters
    ----------
    scenario : the scenario (its model is the plant; its ``crane.*`` the limits unless
        ``limits`` is given).
    slot : the input's slot (s), a whole number of the grid's steps (rounded).
    horizon : the horizon (s).
    limits : the crane's limits (default: the scenario's).
    """

    scenario: Scenario
    slot: float = 0.25
    horizon: float = 60.0
    limits: CraneLimits | None = None

    def __post_init__(self) -> None:
        check_positive("slot", self.slot, "s")
        check_positive("horizon", self.horizon, "s")
        sc = replace(self.scenario, crane=CraneLimits())
        dt = float(sc.grid.dt)
        every = max(1, round(self.slot / dt))
        self.slot = every * dt
        n = round(self.horizon / self.slot)
        if n < 2:
            raise FrontierArgumentError(f"horizon = {self.horizon} s must hold two slots")
        self.limits = self.limits or self.scenario.crane
        self.t = np.arange(n + 1) * self.slot
        self.free = _sampled(sc, np.zeros(n * every), every, from_rest=False)
        pulse = np.zeros(n * every)
        pulse[:every] = _MN
        unit = _sampled(sc, pulse, every, from_rest=True)
        idx = np.arange(n + 1)[:, None] - np.arange(n)[None, :]
        self.G = {y: np.where(idx >= 1, unit[y][np.clip(idx, 0, n)], 0.0) for y in _OUTPUTS}
        self.n = n

    def _rows(
        self, base: dict[str, FloatArray], U_ref: FloatArray
    ) -> tuple[list[FloatArray], list[FloatArray]]:
        """The limits' rows (A_ub, b_ub over [U (MN), t]) beside the objective's, for the
        outputs y = base_y + G_y (U - U_ref)."""
        lim, n = self.limits, self.n
        assert lim is not None
        A: list[FloatArray] = []
        b: list[FloatArray] = []
        pad = np.zeros((n + 1, 1))
        for y, name in (("X", "speed_max"), ("b0", "stroke")):
            bound = lim.bound(name)
            if bound is None:
                continue
            ref = float(base["b0"][0]) if y == "b0" else 0.0
            G = np.hstack([self.G[y], pad])[1:]  # from t_1: the initial state is given
            free = (base[y] - self.G[y] @ U_ref)[1:] - ref
            A += [G, -G]
            b += [bound - free, bound + free]
        rate = lim.bound("force_rate_max")
        if rate is not None:
            D = np.eye(n) - np.eye(n, k=-1)
            D = np.hstack([D, np.zeros((n, 1))])
            step = np.full(n, rate * self.slot / _MN)
            A += [D, -D]
            b += [step, step]
        return A, b

    def program(
        self,
        band_rows: NDArray[np.intp],
        band: float | None,
        *,
        base: dict[str, FloatArray] | None = None,
        U_ref: FloatArray | None = None,
        box: float | None = None,
    ) -> tuple[float, FloatArray] | None:
        """The linear program: min t (or feasibility of the fixed ``band``) with
        |b_L(t_i)| <= t on the rows ``band_rows`` (indices of t_i) and every limit.

        The outputs are y = base_y + G_y (U - U_ref): the free response and U_ref = 0 by
        default; another run ``base`` under the input ``U_ref`` (MN per slot) linearises
        about that run (:mod:`dcv_control.apps.frontier_plant`), with the trust region
        |U - U_ref| <= ``box`` (MN). Returns (t (m), U (MN per slot)), or None if the
        program is infeasible."""
        from scipy.optimize import linprog

        n = self.n
        base = self.free if base is None else base
        U_ref = np.zeros(n) if U_ref is None else np.asarray(U_ref, dtype=float)
        A, b = self._rows(base, U_ref)
        G = self.G["b_L"][band_rows]
        free = (base["b_L"] - self.G["b_L"] @ U_ref)[band_rows]
        col = -np.ones((G.shape[0], 1)) if band is None else np.zeros((G.shape[0], 1))
        level = 0.0 if band is None else band
        A += [np.hstack([G, col]), np.hstack([-G, col])]
        b += [level - free, level + free]
        fmax = self.limits.bound("force_max") if self.limits is not None else None
        ub = np.full(n, np.inf if fmax is None else fmax / _MN)
        lo, hi = -ub, ub.copy()
        if box is not None:
            lo, hi = np.maximum(lo, U_ref - box), np.minimum(hi, U_ref + box)
        bounds = [(None if not np.isfinite(a) else a, None if not np.isfinite(c) else c)
                  for a, c in zip(lo, hi, strict=True)] + [(0.0, None)]  # fmt: skip
        c = np.zeros(n + 1)
        c[-1] = 1.0 if band is None else 0.0
        res = linprog(c, A_ub=np.vstack(A), b_ub=np.concatenate(b), bounds=bounds, method="highs")
        if res.status != 0:
            return None
        return (float(res.x[-1]) if band is None else level), np.asarray(res.x[:n])

    def _solve(self, band_rows: NDArray[np.intp], band: float | None) -> float | None:
        """The optimum t of :meth:`program` about the free response, None if infeasible."""
        out = self.program(band_rows, band)
        return None if out is None else out[0]

    def best_at(self, T: float) -> float | None:
        """The least |b_L(T)| (m) within the limits (T on the slot grid, rounded)."""
        return self._solve(np.array([self._index(T)]), None)

    def hold_band_after(self, T: float) -> float | None:
        """The least band B (m) with |b_L(t)| <= B at every t_i in [T, horizon]."""
        return self._solve(np.arange(self._index(T), self.n + 1), None)

    def earliest_hold(self, band: float) -> float | None:
        """The earliest T (s) from which |b_L| <= ``band`` (m) can hold up to the horizon,
        None if not even at the horizon's end."""
        check_positive("band", band, "m")

        def holds(i: int) -> bool:
            return self._solve(np.arange(i, self.n + 1), band) is not None

        i = first_holding(holds, self.n)
        return None if i is None else float(self.t[i])

    def _index(self, T: float) -> int:
        i = round(T / self.slot)
        if not 0 <= i <= self.n:
            raise FrontierArgumentError(f"T = {T} s must lie in [0, horizon = {self.horizon} s]")
        return i


def first_holding(holds: Callable[[int], bool], n: int) -> int | None:
    """The least i in [0, n] with ``holds(i)``, by bisection (a band that holds from t_i
    holds from every later slot); None if not even ``holds(n)``."""
    lo, hi = 0, n
    if not holds(hi):
        return None
    while lo < hi:
        mid = (lo + hi) // 2
        if holds(mid):
            hi = mid
        else:
            lo = mid + 1
    return lo


def frontier_arguments(description: str) -> argparse.ArgumentParser:
    """The frontier commands' arguments: --params (repeated), --T, --bands, --horizon,
    --slot."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--params", action="append", default=[])
    ap.add_argument("--T", type=float, default=20.0)
    ap.add_argument("--bands", default="2.5,0.5")
    ap.add_argument("--horizon", type=float, default=60.0)
    ap.add_argument("--slot", type=float, default=0.25)
    return ap


def main(argv: Sequence[str] | None = None) -> None:
    """The command of the module docstring."""
    a = frontier_arguments("the frontier with every crane limit").parse_args(argv)
    sc = load_scenario(a.params or None)
    f = LimitedFrontier(sc, slot=a.slot, horizon=a.horizon)
    lim = f.limits
    print(f"limits: {lim}; sign {sc.payload_sign}; slot {f.slot:.4g} s, horizon {a.horizon:g} s")

    def m(v: float | None) -> str:
        return "infeasible" if v is None else f"{v:.3f} m"

    print(f"best |b_L({a.T:g} s)|: {m(f.best_at(a.T))}")
    print(f"smallest hold band on [{a.T:g}, {a.horizon:g}] s: {m(f.hold_band_after(a.T))}")
    for b in (float(x) for x in a.bands.split(",")):
        t = f.earliest_hold(b)
        print(f"earliest hold of {b:g} m: {'never' if t is None else f'{t:.2f} s'}")


if __name__ == "__main__":
    main()
