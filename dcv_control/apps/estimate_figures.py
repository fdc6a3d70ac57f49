"""The figures of a fusing estimator (``observer.estimator: kalman``, ``docs/sensing.md``):
the payload position estimate against the truth, the accelerometer bias estimate against
the true bias, and what happened to the position fixes.

The same numbers for a bag (``dcv-analyze``, :func:`estimate_figures_of_run`) and for an
offline run without one (``dcv-sweep``, :class:`~dcv_control.apps.runner.RunResult`):
:func:`estimate_figures` takes the estimate's series and the last ``/diagnostics``
values. Times are relative to the run's start (its first truth sample), so a run that
starts at t0 > 0 is scored on the same windows.

Keys (None where the run has no such data):

- ``estimate_error_rms_m``, ``estimate_error_max_m``: RMS and max of |b_L^ - b_L| (m)
  over the recorded estimates on [60 s, end];
- ``estimate_error_rms_early_m`` on [60, 300] s, ``estimate_error_rms_late_m`` on
  [300 s, end], ``estimate_drift_ratio`` = late / early (issue 24's no-drift figure;
  None for a run that ends before 360 s);
- ``estimate_within_2sigma_fraction``: the share of those estimates with
  |b_L^ - b_L| <= 2 sqrt(Var b_L^) (None without a variance);
- ``bias_estimate_m_s2``, ``bias_std_m_s2`` (the estimator's), ``bias_true_m_s2`` (the
  plant's accelerometer: constant plus random walk), ``bias_error_m_s2`` = estimate - true,
  ``bias_error_relative`` = error / |true|: the last values reported;
- ``position_fixes_received`` (the fixes the plant's batches carried), and the
  estimator's outcomes ``position_fixes_fused``, ``position_fixes_gated``,
  ``position_fixes_stale``, ``position_fixes_out_of_order``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dcv_control.io.recorded_run import Run

__all__ = [
    "DRIFT_SPLIT_S",
    "ESTIMATE_FROM_S",
    "ESTIMATE_KEYS",
    "ESTIMATE_TABLE",
    "estimate_figures",
    "estimate_figures_of_run",
    "last_diagnostics",
]

FloatArray = NDArray[np.float64]

#: Start of the scored window (s after the run's start): the fixes have had time to
#: converge the estimate.
ESTIMATE_FROM_S = 60.0
#: The split of the no-drift figure (s after the start): [60, 300] against [300, end].
DRIFT_SPLIT_S = 300.0
#: The late window must hold at least this much (s) for a drift ratio.
_DRIFT_MIN_LATE_S = 60.0
#: /diagnostics keys -> figure keys (the estimator's counters).
_FIX_COUNTS = {
    "fixes_fused": "position_fixes_fused",
    "fixes_gated": "position_fixes_gated",
    "fixes_stale": "position_fixes_stale",
    "fixes_out_of_order": "position_fixes_out_of_order",
}
#: Same-time tolerance (s): half the smallest step of any grid.
_EPS_S = 1.0e-9

#: (key, label, unit) of the table rows of ``dcv-analyze`` (shown where a run has them).
ESTIMATE_TABLE: tuple[tuple[str, str, str], ...] = (
    ("estimate_error_rms_m", "estimate error RMS |b_L^ - b_L|, [60 s, end]", "m"),
    ("estimate_error_max_m", "estimate error max, [60 s, end]", "m"),
    ("estimate_error_rms_early_m", "estimate error RMS, [60, 300] s", "m"),
    ("estimate_error_rms_late_m", "estimate error RMS, [300 s, end]", "m"),
    ("estimate_drift_ratio", "drift ratio RMS late / early", ""),
    ("estimate_within_2sigma_fraction", "estimates within 2 sigma", ""),
    ("bias_estimate_m_s2", "accelerometer bias estimate (last)", "m/s^2"),
    ("bias_std_m_s2", "its standard deviation", "m/s^2"),
    ("bias_true_m_s2", "accelerometer bias, true (last)", "m/s^2"),
    ("bias_error_m_s2", "bias estimate error", "m/s^2"),
    ("bias_error_relative", "bias estimate error / |bias|", ""),
    ("position_fixes_received", "position fixes received", ""),
    ("position_fixes_fused", "position fixes fused", ""),
    ("position_fixes_gated", "position fixes gated out", ""),
    ("position_fixes_stale", "position fixes refused: stale", ""),
    ("position_fixes_out_of_order", "position fixes refused: out of order", ""),
)
#: Every key :func:`estimate_figures` returns, in the table's order.
ESTIMATE_KEYS: tuple[str, ...] = tuple(k for k, _label, _unit in ESTIMATE_TABLE)


def _f(x: Any) -> float | None:
    """A finite float, else None."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _rms(err: FloatArray) -> float | None:
    return _f(np.sqrt(np.mean(err**2))) if err.size else None


def last_diagnostics(diagnostics: Mapping[str, Mapping[str, str]]) -> dict[str, str]:
    """The values of every node's last /diagnostics status in one mapping (the status
    names in sorted order, a later one's key winning): the estimator's (``dcv/observer``
    or ``dcv/offline_runner``) and the plant's (``dcv/plant_sim``) side by side."""
    out: dict[str, str] = {}
    for name in sorted(diagnostics):
        out |= dict(diagnostics[name])
    return out


def _error_figures(t: FloatArray, err: FloatArray, var: FloatArray) -> dict[str, float | None]:
    """The window figures of the error ``err`` (m) at times ``t`` (s after the start)."""
    sel = t >= ESTIMATE_FROM_S - _EPS_S
    early = sel & (t <= DRIFT_SPLIT_S + _EPS_S)
    late = t >= DRIFT_SPLIT_S - _EPS_S
    rms_early, rms_late, ratio = _rms(err[early]), None, None
    if t.size and t[-1] >= DRIFT_SPLIT_S + _DRIFT_MIN_LATE_S - _EPS_S:
        rms_late = _rms(err[late])
        if rms_early is not None and rms_late is not None and rms_early > 0.0:
            ratio = rms_late / rms_early
    within = None
    ok = sel & np.isfinite(var) & (var >= 0.0)
    if bool(np.any(ok)):
        within = _f(np.mean(np.abs(err[ok]) <= 2.0 * np.sqrt(var[ok])))
    return {
        "estimate_error_rms_m": _rms(err[sel]),
        "estimate_error_max_m": _f(np.max(np.abs(err[sel]))) if bool(np.any(sel)) else None,
        "estimate_error_rms_early_m": rms_early,
        "estimate_error_rms_late_m": rms_late,
        "estimate_drift_ratio": ratio,
        "estimate_within_2sigma_fraction": within,
    }


def estimate_figures(
    t: ArrayLike,
    b_L_hat: ArrayLike,
    b_L: ArrayLike,
    variance: ArrayLike,
    diagnostics: Mapping[str, str],
    fixes_received: int | None,
) -> dict[str, float | int | None]:
    """The figures of the module docstring.

    Parameters
    ----------
    t : times of the estimates (s after the run's start), increasing.
    b_L_hat, b_L : the estimate and the truth at those times (m).
    variance : Var b_L^ (m^2; NaN: none stated).
    diagnostics : the last /diagnostics values (:func:`last_diagnostics`): the
        estimator's ``bias_estimate``, ``bias_std``, ``fixes_*``, the plant's
        ``accelerometer_bias``.
    fixes_received : the fixes the plant delivered (None: unknown).
    """
    tt = np.asarray(t, dtype=np.float64)
    err = np.asarray(b_L_hat, dtype=np.float64) - np.asarray(b_L, dtype=np.float64)
    var = np.asarray(variance, dtype=np.float64)
    if var.shape != err.shape:
        var = np.full(err.shape, math.nan)
    out: dict[str, float | int | None] = dict(_error_figures(tt, err, var))
    est, true = _f(diagnostics.get("bias_estimate")), _f(diagnostics.get("accelerometer_bias"))
    error = est - true if est is not None and true is not None else None
    out |= {
        "bias_estimate_m_s2": est,
        "bias_std_m_s2": _f(diagnostics.get("bias_std")),
        "bias_true_m_s2": true,
        "bias_error_m_s2": error,
        "bias_error_relative": error / abs(true) if error is not None and true else None,
        "position_fixes_received": fixes_received,
    }
    for key, name in _FIX_COUNTS.items():
        value = diagnostics.get(key)
        out[name] = int(value) if value is not None and value.isdigit() else None
    return out


def estimate_figures_of_run(run: Run) -> dict[str, float | int | None]:
    """:func:`estimate_figures` of a bag: the recorded estimates (/dcv/observer/state)
    against b_L of the truth summary at their times, the last /diagnostics reports, the
    fixes the plant's batches carried."""
    t = run.column("t")
    n = run.estimate_t.size
    if t.size > 1 and n:
        truth = np.interp(run.estimate_t, t, run.column("payload_displacement"))
        est = run.estimate_head[:, 2]
        times = run.estimate_t - float(t[0])
    else:
        truth = est = times = np.empty(0)
    var = run.estimate_variance if run.estimate_variance.size == n else np.full(n, math.nan)
    fixes = sum(m.sensor == "position_fix" for m in run.loop.measurements) if run.loop else 0
    diag = last_diagnostics(run.diagnostics)
    return estimate_figures(times, est, truth, var if n else np.empty(0), diag, int(fixes))
