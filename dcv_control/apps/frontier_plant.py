"""The frontier on the plant itself: the best input found for a plant that is not linear.

:class:`~dcv_control.apps.frontier_limits.LimitedFrontier` bounds a linear model: its
figures hold for no other plant. MoorDyn's cable in water has quadratic drag and a tension
that varies along it; the design model's linear drag (``model.drag_speed``) damps the free
swing more than still water does and a fast crane less. :class:`PlantFrontier` finds
inputs on the plant backend itself (``sim.plant``, the scenario's own plant: its current,
its settled start, its crane drive) by sequential linear programming:

* at the iterate U_k (a force per slot) the plant is run open loop, giving b_L - target,
  the crane velocity X and position b0 at the slot boundaries;
* about that run the outputs are y(U) ~ y_plant(U_k) + G_y (U - U_k), with G_y the design
  model's pulse responses (the linear frontier's), and the linear frontier's program
  (:meth:`~dcv_control.apps.frontier_limits.LimitedFrontier.program`) gives the next input
  within the limits and the trust region |U - U_k| <= delta;
* that input is run on the plant; it is kept if its figure is lower, else delta halves.
  The iteration stops when the program predicts no gain, delta is below
  :data:`MIN_TRUST_MN` or :data:`MAX_RUNS` plant runs are spent.

Every figure is that of an input actually run on the plant, whose drive enforced the
limits: it is attained, an upper bound on the plant's best, not a lower bound (a lower
figure may exist; a figure of the linear frontier is a lower bound only on its model). At
convergence the plant's own residual and the model's slopes agree to first order about
the optimum when G_y is close to the plant's sensitivity (test/test_frontier_plant.py
checks, on a linear plant, that one iteration lands on the linear frontier).

``python -m dcv_control.apps.frontier_plant --params F [--T 20] [--bands 2.5,0.5]
[--horizon 60] [--slot 0.25]`` prints the figures (``dcv-suite`` puts them beside the
linear frontier's). Nothing here imports ROS.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.frontier_limits import (
    _MN,
    LimitedFrontier,
    first_holding,
    frontier_arguments,
)
from dcv_control.apps.frontier_response import check_positive
from dcv_control.core.config import Scenario, load_scenario

__all__ = ["MAX_RUNS", "MIN_TRUST_MN", "PlantFrontier", "PlantSolution", "design_scenario", "main"]

FloatArray = NDArray[np.float64]

#: Plant runs one figure may spend.
MAX_RUNS = 12
#: The trust region's smallest half-width (MN per slot) before the iteration stops.
MIN_TRUST_MN = 0.02
#: A step is kept when it lowers the figure by more than this (m).
GAIN_TOLERANCE_M = 1.0e-3


def design_scenario(scenario: Scenario) -> Scenario:
    """The design model of ``scenario`` as a linear plant from rest at 0 (the paper's
    disturbance and the current off): the source of the pulse responses G_y."""
    from dcv_control.core.schema_plant import CurrentConfig

    ini = replace(scenario.initial, settled=False, z_amplitude=0.0, w_amplitude=0.0, b0=0.0, bL=0.0)
    return replace(
        scenario,
        sim=replace(scenario.sim, plant="linear"),
        initial=ini,
        disturbance=replace(scenario.disturbance, enabled=False),
        current=CurrentConfig(),
    )


@dataclass
class PlantSolution:
    """One figure on the plant: its value, the input that attains it and the work done.

    Attributes
    ----------
    value : the figure (m): |b_L(T) - target| or max |b_L - target| on the rows.
    forces : the input (N per slot), run on the plant.
    runs : plant runs spent.
    iterations : programs solved.
    """

    value: float
    forces: FloatArray
    runs: int
    iterations: int


@dataclass
class PlantFrontier:
    """The plant's frontier figures by sequential linear programming (module docstring).

    Parameters
    ----------
    scenario : the scenario whose plant (``sim.plant``, its current and initial state) is
        run; its ``crane.*`` are the limits; its design model gives the slopes.
    slot : the input's slot (s).
    horizon : the horizon (s); the plant is run to it for every trial input.
    """

    scenario: Scenario
    slot: float = 0.25
    horizon: float = 60.0
    model: LimitedFrontier = field(init=False)
    target: float = field(init=False)
    runs: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        check_positive("slot", self.slot, "s")
        check_positive("horizon", self.horizon, "s")
        self.model = LimitedFrontier(
            design_scenario(self.scenario), slot=self.slot, horizon=self.horizon
        )
        self.model.limits = self.scenario.crane
        self.slot, self.t = self.model.slot, self.model.t
        self.target = float(self.scenario.controller.get("controller.payload_setpoint", 0.0))
        self._zero: dict[str, FloatArray] | None = None

    # ------------------------------------------------------------------ plant runs
    def run(self, forces_mn: FloatArray) -> dict[str, FloatArray]:
        """b_L - target, X, b0 at the slot boundaries of the plant run under ``forces_mn``
        (MN per slot, held over each slot)."""
        from dcv_plant_sim.core.backends import make_plant

        sc = self.scenario
        every = round(self.slot / float(sc.grid.dt))
        plant = make_plant(sc)
        n = self.model.n
        out = {y: np.empty(n + 1) for y in ("b_L", "X", "b0")}
        try:
            for i in range(n + 1):
                truth = plant.truth
                out["b_L"][i] = truth.b_L - self.target
                out["X"][i], out["b0"][i] = truth.X, truth.b0
                if i < n:
                    U = float(forces_mn[i]) * _MN
                    for _ in range(every):
                        plant.step(U)
        finally:
            close = getattr(plant, "close", None)
            if close is not None:
                close()
        self.runs += 1
        return out

    # ------------------------------------------------------------------ the iteration
    def solve(
        self, band_rows: NDArray[np.intp], *, start: FloatArray | None = None, enough: float = 0.0
    ) -> PlantSolution:
        """min over inputs of max |b_L(t_i) - target| on ``band_rows`` (indices of t_i),
        on the plant; with ``enough`` > 0 (m) it stops once the figure is at most that, or
        when the first program, its trust region wider than the force range, predicts a
        figure above it (a band then deemed out of reach: the figure stays attained)."""
        n = self.model.n
        U = np.zeros(n) if start is None else np.asarray(start, dtype=float)
        if start is None and self._zero is not None:
            run = self._zero
        else:
            run = self.run(U)
            if start is None:
                self._zero = run
        value = float(np.max(np.abs(run["b_L"][band_rows])))
        fmax = self.scenario.crane.bound("force_max")
        delta = full = 2.0 * (fmax / _MN if fmax is not None else 10.0)
        runs = iterations = 0
        while runs < MAX_RUNS and delta >= MIN_TRUST_MN and value > enough:
            step = self.model.program(band_rows, None, base=run, U_ref=U, box=delta)
            iterations += 1
            if step is None or step[0] >= value - GAIN_TOLERANCE_M:
                break  # no gain the slopes can see
            if enough > 0.0 and step[0] > enough and delta >= full:
                break  # not even the unbounded step reaches the band: deemed out of reach
            trial = self.run(step[1])
            runs += 1
            figure = float(np.max(np.abs(trial["b_L"][band_rows])))
            if figure < value - GAIN_TOLERANCE_M:
                U, run, value = step[1], trial, figure
            else:
                delta *= 0.5
        return PlantSolution(value, U * _MN, runs, iterations)

    def best_at(self, T: float) -> PlantSolution:
        """The least |b_L(T) - target| found on the plant."""
        return self.solve(np.array([self.model._index(T)]))

    def hold_band_after(self, T: float, *, start: FloatArray | None = None) -> PlantSolution:
        """The least band found with |b_L - target| <= band at every t_i in [T, horizon]."""
        return self.solve(np.arange(self.model._index(T), self.model.n + 1), start=start)

    def earliest_hold(self, band: float) -> float | None:
        """The earliest T (s, slot grid) from which an input found on the plant holds
        |b_L - target| <= ``band`` up to the horizon; None if none is found even for the
        last slot. Bisection on T, each trial warm-started from the last input that held."""
        check_positive("band", band, "m")
        n = self.model.n
        held: FloatArray | None = None

        def holds(i: int) -> bool:
            nonlocal held
            start = None if held is None else held / _MN
            sol = self.solve(np.arange(i, n + 1), start=start, enough=band)
            if sol.value <= band:
                held = sol.forces
                return True
            return False

        i = first_holding(holds, n)
        return None if i is None else float(self.t[i])


def main(argv: Sequence[str] | None = None) -> None:
    """The command of the module docstring."""
    a = frontier_arguments("the frontier on the scenario's plant").parse_args(argv)
    sc = load_scenario(a.params or None)
    f = PlantFrontier(sc, slot=a.slot, horizon=a.horizon)
    print(f"plant {sc.sim.plant}, limits {sc.crane}; slot {f.slot:.4g} s, horizon {a.horizon:g} s")
    best = f.best_at(a.T)
    print(f"best |b_L({a.T:g} s) - target|: {best.value:.3f} m ({best.runs} runs)")
    band = f.hold_band_after(a.T)
    print(f"smallest hold band on [{a.T:g}, {a.horizon:g}] s: plant {band.value:.3f} m")
    for b in (float(x) for x in a.bands.split(",")):
        t = f.earliest_hold(b)
        print(f"earliest hold of {b:g} m: plant {'never' if t is None else f'{t:.2f} s'}")
    print(f"plant runs: {f.runs}")
    if not math.isfinite(best.value):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
