"""Headline figures of a run shared by ``dcv-sim`` (``RunResult.summary``) and
``dcv-analyze --json``: the state norm, its fitted decay rate and the payload's worst
excursion after a time.

The decay rate is the fit of ``docs/controller.md`` §7: the envelope of
``n(t) = sqrt(||z||^2 / N + ||w||^2 / N + X^2 + Y^2)`` (m/s) as its maximum over windows of
one round trip 2 L / c, and ``-slope`` of the least-squares line through
``log(envelope)`` against the windows' mid times. The fit window is [40 s, t_end] (the
§7 window) when the run is at least 80 s long, otherwise its second half
[t_end / 2, t_end] (for a 20 s run: [10 s, 20 s], two round trips).

Nothing here imports ROS.
"""

from __future__ import annotations

import math

import numpy as np

from dcv_control.core.estimate import FloatArray

__all__ = [
    "DECAY_FIT_START_S",
    "PAYLOAD_CHECK_AFTER_S",
    "decay_fit_window",
    "max_abs_after",
    "state_decay_rate",
    "state_norm",
]

#: Start of the §7 fit window (s), used when the run lasts at least twice as long.
DECAY_FIT_START_S = 40.0
#: The payload must stay within the tolerance from this time on (issue 12) (s).
PAYLOAD_CHECK_AFTER_S = 12.0


def state_norm(X: float, Y: float, z: FloatArray, w: FloatArray) -> float:
    """sqrt(||z||^2 / N + ||w||^2 / N + X^2 + Y^2) (m/s), z and w of shape (N+1,)."""
    n = max(z.shape[0] - 1, 1)
    return math.sqrt((float(z @ z) + float(w @ w)) / n + X * X + Y * Y)


def decay_fit_window(t_end: float) -> tuple[float, float]:
    """The fit window (s) for a run ending at ``t_end`` (see the module docstring)."""
    start = DECAY_FIT_START_S if t_end >= 2.0 * DECAY_FIT_START_S else 0.5 * t_end
    return start, t_end


def state_decay_rate(t: FloatArray, norm: FloatArray, round_trip: float) -> float | None:
    """Fitted decay rate (1/s) of ``norm`` sampled at times ``t`` (shape (K,), s).

    Windows of one round trip ``round_trip`` (s) from the fit window's start; None if fewer
    than two full windows fit or an envelope value is not positive and finite.
    """
    if t.size < 2 or not (round_trip > 0.0):
        return None
    start, end = decay_fit_window(float(t[-1]))
    mids: list[float] = []
    env: list[float] = []
    a = start
    while a + round_trip <= end + 1e-9:
        sel = (t >= a - 1e-9) & (t < a + round_trip - 1e-9)
        if np.any(sel):
            mids.append(a + 0.5 * round_trip)
            env.append(float(np.max(norm[sel])))
        a += round_trip
    e = np.asarray(env)
    if e.size < 2 or not np.all(np.isfinite(e) & (e > 0.0)):
        return None
    return -float(np.polyfit(np.asarray(mids), np.log(e), 1)[0])


def max_abs_after(t: FloatArray, values: FloatArray, after: float) -> float | None:
    """max |values| over t >= ``after`` (None if the run ends before it)."""
    sel = t >= after - 1e-9
    if not np.any(sel):
        return None
    return float(np.max(np.abs(values[sel])))
