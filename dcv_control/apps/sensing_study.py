"""The payload position estimate under real sensors: one closed-loop run, its errors.

:func:`run_sensing` runs a scenario offline (the plant backend of ``sim.plant`` with its
sensors, the estimator of ``observer.estimator``, the law of ``controller.law``) and keeps
what the sensing criteria read at every step: the true and estimated payload position,
the estimate's variance, the accelerometer's true and estimated bias, and the fixes.
:func:`sensing_figures` turns that into the figures of ``docs/sensing.md`` (RMS and max
error on a window, bias error, fix counts). ``python -m dcv_control.apps.sensing_study
--params A.yaml --params B.yaml --duration 600`` prints them as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.runner import build_loop
from dcv_control.core.config import Scenario, load_scenario
from dcv_control.core.measurement import Measurement
from dcv_plant_sim.core.backends import make_plant

__all__ = ["SensingSeries", "main", "run_sensing", "sensing_figures", "window_errors"]

FloatArray = NDArray[np.float64]


@dataclass
class SensingSeries:
    """Per-step series of a run (t_k = k dt, k = 0..n - 1) and the fixes that arrived.

    Attributes
    ----------
    t, b_L, b_L_hat, variance : time (s), true and estimated payload position (m), the
        estimate's variance (m^2; NaN for an estimator without one).
    bias, bias_hat : the accelerometer's true bias (m/s^2) and the estimator's (NaN if it
        has none).
    fixes : the position fixes in the order they arrived.
    counts : the estimator's counters (``fixes_received``, ``fixes_gated``, ...).
    """

    t: FloatArray
    b_L: FloatArray
    b_L_hat: FloatArray
    variance: FloatArray
    bias: FloatArray
    bias_hat: FloatArray
    fixes: list[Measurement] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)


def run_sensing(scenario: Scenario, duration: float | None = None) -> SensingSeries:
    """Run ``scenario`` for ``duration`` s (default ``sim.duration``) and keep its series."""
    t_end = scenario.sim.duration if duration is None else float(duration)
    n = round(t_end / scenario.grid.dt)
    plant = make_plant(scenario)
    loop = build_loop(scenario)
    est_obj = loop.observer
    nan = [np.full(n, math.nan) for _ in range(6)]
    s = SensingSeries(nan[0], nan[1], nan[2], nan[3], nan[4], nan[5])
    for k in range(n):
        truth = plant.truth
        accel = plant.measurement()
        arrived = plant.measurements()
        s.fixes.extend(m for m in arrived if m.sensor == "position_fix")
        U = loop.step(accel if math.isfinite(accel) else None, arrived)
        est = loop.estimate
        s.t[k], s.b_L[k], s.bias[k] = truth.t, truth.b_L, plant.accelerometer.total_bias
        if est is not None:
            s.b_L_hat[k], s.variance[k] = est.b_L_hat, est.b_L_variance
        s.bias_hat[k] = float(getattr(est_obj, "bias", math.nan))
        plant.step(U)
    s.counts = dict(getattr(est_obj, "counts", {}))
    return s


def window_errors(s: SensingSeries, t0: float, t1: float = math.inf) -> tuple[float, float]:
    """RMS and max of |b_L_hat - b_L| (m) on [t0, t1]."""
    sel = (s.t >= t0) & (s.t <= t1)
    err = s.b_L_hat[sel] - s.b_L[sel]
    return float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err)))


def sensing_figures(s: SensingSeries, t0: float = 60.0) -> dict[str, float | int]:
    """The figures of a run: ``estimate_error_rms_m``, ``estimate_error_max_m`` on
    [t0, end], the same on [t0, 300] and [300, end] (s), the final bias and its estimate,
    the fix counts."""
    rms, mx = window_errors(s, t0)
    out: dict[str, float | int] = {"estimate_error_rms_m": rms, "estimate_error_max_m": mx}
    if s.t[-1] > 300.0 > t0:
        out["estimate_error_rms_early_m"] = window_errors(s, t0, 300.0)[0]
        out["estimate_error_rms_late_m"] = window_errors(s, 300.0)[0]
    out["bias_m_s2"] = float(s.bias[-1])
    out["bias_estimate_m_s2"] = float(s.bias_hat[-1])
    out["bias_error_m_s2"] = float(s.bias_hat[-1] - s.bias[-1])
    out["b_L_std_final_m"] = float(math.sqrt(s.variance[-1])) if s.variance[-1] >= 0 else math.nan
    return out | {k: int(v) for k, v in s.counts.items()}


def main(argv: list[str] | None = None) -> int:
    """Command line: ``--params`` (repeatable), ``--duration``, ``--window-start``."""
    ap = argparse.ArgumentParser(prog="python -m dcv_control.apps.sensing_study")
    ap.add_argument("--params", action="append", required=True)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--window-start", type=float, default=60.0)
    args = ap.parse_args(argv)
    scenario = load_scenario(args.params)
    figures = sensing_figures(run_sensing(scenario, args.duration), args.window_start)
    print(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
