"""The figure of the force frontier: least reachable |b_L(T)| against the force bound,
one curve per start time t0 and payload sign (:func:`plot_frontier`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from dcv_control.apps.frontier_lp import NOTES_FRONTIER, frontier_curve
from dcv_control.apps.frontier_response import (
    PAYLOAD_SIGNS,
    FrontierArgumentError,
    check_sign,
    control_schedule,
    free_response,
    pulse_response,
    with_grid,
)
from dcv_control.core.config import Scenario

__all__ = ["plot_frontier"]


def plot_frontier(
    scenario: Scenario,
    path: str | Path,
    *,
    t0_values: Sequence[float] = (0.0, 2.0, 5.0),
    payload_signs: Sequence[str] = PAYLOAD_SIGNS,
    u_range: tuple[float, float] = (1.0e5, 1.0e8),
    n_points: int = 400,
    horizon: float = 20.0,
    period: float = 0.01,
    show_notes: bool = True,
) -> Path:
    """Least reachable |b_L(T)| against u_max (log axis), curves per t0 and sign; PNG.

    Dots mark the package's u_max for b_L(T) = 0, open markers the positioning notes'
    figures (``NOTES_FRONTIER``, if ``show_notes`` and T = 20 s).

    Parameters
    ----------
    scenario : the package scenario (its sign is replaced by each of ``payload_signs``).
    path : output PNG path (parent directories are created).
    t0_values : control start times (s).
    payload_signs : signs to plot.
    u_range : (low, high) force bounds (N), 0 < low < high.
    n_points : points per curve (>= 2).
    horizon, period : T and the control period (s).
    show_notes : overlay the notes' frontier.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    FrontierArgumentError
        If u_range, n_points, a sign or a start time is out of range.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lo, hi = (float(u_range[0]), float(u_range[1]))
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise FrontierArgumentError(f"u_range = {u_range!r} N must satisfy 0 < low < high")
    if n_points < 2:
        raise FrontierArgumentError(f"n_points = {n_points!r} must be >= 2")
    for sign in payload_signs:
        check_sign(sign)
    u = np.geomspace(lo, hi, n_points)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8.0, 5.0))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = {"paper": "-", "passive": "--"}
    for sign in payload_signs:
        sc = with_grid(scenario, payload_sign=sign)
        resp = pulse_response(sc, period=period, horizon=horizon)
        bf = free_response(sc, horizon=horizon)
        for i, t0 in enumerate(t0_values):
            cur = frontier_curve(
                sc, u_max=u, t0=t0, horizon=horizon, period=period, response=resp, b_free=bf
            )
            col = colours[i % len(colours)]
            ax.plot(
                u,
                cur.least_abs_b_L,
                styles.get(sign, "-"),
                color=col,
                label=f"{sign}, t0 = {t0:g} s (zero at {cur.u_max_for_zero:.3g} N)",
            )
            if lo <= cur.u_max_for_zero <= hi:
                ax.plot([cur.u_max_for_zero], [0.0], "o", color=col)
            notes = NOTES_FRONTIER.get(sign, {})
            if show_notes and horizon == 20.0 and float(t0) in notes:
                ax.plot(
                    [notes[float(t0)]],
                    [0.0],
                    "x" if sign == "paper" else "+",
                    color=col,
                    markersize=9,
                    mew=2,
                )
    ax.set_xscale("log")
    ax.set_xlim(lo, hi)
    ax.set_ylim(bottom=-0.15)
    ax.set_xlabel("force bound u_max (N)")
    ax.set_ylabel(f"least reachable |b_L({horizon:g} s)| (m)")
    sched = control_schedule(scenario, period=period, horizon=horizon)
    title = (
        f"Force frontier, package plant N = {sched.N}, dt = {sched.dt * 1e3:.4g} ms, "
        f"ZOH {sched.period * 1e3:.4g} ms"
    )
    if show_notes and horizon == 20.0:
        title += "\n(dots: this model; x / +: positioning notes §4, paper / passive)"
    ax.set_title(title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out
