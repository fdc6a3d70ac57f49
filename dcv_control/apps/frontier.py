"""The force frontier: least reachable |b_L(T)| under a force bound, on the package's plant.

``python -m dcv_control.apps.frontier [PNG]`` prints the least force for b_L(20 s) = 0
and writes the figure (:func:`main`). The problem and its derivation:
:mod:`dcv_control.apps.frontier_lp` (the frontier, its linear-program cross-check and the
curve over the force bound); the plant runs: :mod:`dcv_control.apps.frontier_response`;
the figure: :mod:`dcv_control.apps.frontier_plot`; the frontier with every crane limit
(force, rate, speed, stroke: best |b_L(T)|, the smallest hold band after T, the earliest
time a band can hold): :mod:`dcv_control.apps.frontier_limits`. This module is the
study's one import (its names are those of the four).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from dcv_control.apps.frontier_limits import LimitedFrontier
from dcv_control.apps.frontier_lp import (
    NOTES_FRONTIER,
    FrontierCurve,
    FrontierResult,
    frontier,
    frontier_curve,
)
from dcv_control.apps.frontier_plot import plot_frontier
from dcv_control.apps.frontier_response import (
    PAYLOAD_SIGNS,
    FrontierArgumentError,
    PulseResponse,
    Schedule,
    control_schedule,
    free_response,
    pulse_response,
    simulate_b_L,
    with_grid,
)
from dcv_control.core.config import Scenario, load_scenario

__all__ = [
    "NOTES_FRONTIER",
    "FrontierArgumentError",
    "FrontierCurve",
    "FrontierResult",
    "LimitedFrontier",
    "PulseResponse",
    "Scenario",
    "Schedule",
    "control_schedule",
    "free_response",
    "frontier",
    "frontier_curve",
    "load_scenario",
    "plot_frontier",
    "pulse_response",
    "simulate_b_L",
    "with_grid",
]


# ------------------------------------------------------------------ report
def main(argv: Sequence[str] | None = None) -> None:
    """``python -m dcv_control.apps.frontier [PNG]``: the figure "least reachable
    |b_L(20 s)| against Umax" (default ``docs/figures/frontier.png``) and the least force
    for b_L(20 s) = 0 (t0 = 0, 2, 5, 8 s, both signs) on the scenario's grid."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    base = load_scenario()
    for sign in PAYLOAD_SIGNS:
        sc = with_grid(base, payload_sign=sign)
        resp, bf = pulse_response(sc), free_response(sc)
        cells = []
        for t0 in (0.0, 2.0, 5.0, 8.0):
            r = frontier(sc, u_max=1.0e6, t0=t0, response=resp, b_free=bf)
            cells.append(f"t0 = {t0:g} s: {r.u_max_for_zero:.4e} N")
        print(f"{sign}: b_free = {bf:.6f} m; least Umax for b_L(20 s) = 0: " + ", ".join(cells))
    png = plot_frontier(base, Path(args[0] if args else "docs/figures/frontier.png"))
    print(f"figure: {png}")


if __name__ == "__main__":
    main()
