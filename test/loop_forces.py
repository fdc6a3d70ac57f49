"""A test helper: the force of every control period of a closed loop on its plant."""

from __future__ import annotations

from typing import Any

import numpy as np

from dcv_control.core.loop import ClosedLoop

__all__ = ["period_forces"]


def period_forces(loop: ClosedLoop, plant: Any, seconds: float, dt: float) -> np.ndarray:
    """Run ``loop`` on ``plant`` for ``seconds`` (steps of ``dt``, s) as ``dcv-sim`` does;
    the force computed at the start of each control period (N)."""
    out = []
    for _ in range(round(seconds / dt)):
        start = loop.period_start
        U = loop.command(plant.measurement(), plant.measurements())
        loop.apply(plant.step(U))
        if start:
            out.append(U)
    return np.array(out)
