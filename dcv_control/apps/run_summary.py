"""The numbers of a recorded run (:class:`~dcv_control.io.recorded_run.Run`): the
summary dict of ``dcv-analyze --json`` (:func:`summarize`), its metrics (decay rates,
observer errors, completeness, node faults, the plant's own values, the control loop),
and the time series resampled on the force's time base (``--csv``).

Functions raise :class:`~dcv_control.io.bag_reader.AnalysisError` when a run lacks the
data they need.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.estimate_figures import estimate_figures_of_run
from dcv_control.core.metrics import (
    PAYLOAD_CHECK_AFTER_S,
    max_abs_after,
    state_decay_rate,
    state_norm,
)
from dcv_control.core.model import PAYLOAD_TOLERANCE_M
from dcv_control.core.schema import PLANT_SCHEMA
from dcv_control.io.bag_reader import AnalysisError
from dcv_control.io.recorded_run import SAME_STEP_S, LoopStats, Run
from dcv_control.io.scenario_record import ScenarioRecordError, parse_value
from dcv_control.io.topics import FAULT_COUNTERS, TRUTH

__all__ = [
    "CRANE_KEYS",
    "CSV_COLUMNS",
    "LOOP_KEYS",
    "completeness",
    "crane_figures",
    "energy_decay_rate",
    "estimate_error_of",
    "node_faults_of",
    "observer_error_final",
    "observer_scalar_errors",
    "plant_params_of",
    "resample_on_force",
    "state_decay_rate_of",
    "summarize",
    "write_csv",
]

FloatArray = NDArray[np.float64]

#: The summary keys of the control loop (None for a bag without plant batches).
LOOP_KEYS = (
    "control_period_s",
    "real_time_factor",
    "loop_latency_p50_s",
    "loop_latency_p99_s",
    "deadline_misses",
)
CSV_COLUMNS = (
    "t_s",
    "crane_velocity_mps",
    "payload_velocity_mps",
    "payload_displacement_m",
    "cable_energy_J",
    "force_N",
    "crane_position_m",
    "applied_force_N",
)
#: The summary keys of the crane drive's figures (:func:`crane_figures`).
CRANE_KEYS = (
    "applied_force_max_abs_N",
    "applied_force_rate_max_abs_Nps",
    "crane_speed_max_abs_mps",
    "crane_stroke_max_abs_m",
)


def state_decay_rate_of(run: Run) -> float | None:
    """The fitted decay rate of the truth state norm (:mod:`dcv_control.core.metrics`):
    windows of one round trip 2 N dt (N cells of the truth, dt the summary's step)."""
    tr = run.truth
    t = run.column("t")
    if tr is None and run.general is not None and t.size > 1:
        return run.general.decay_rate(float(np.median(np.diff(t))))
    if tr is None or tr.t.size < 2 or t.size < 2:
        return None
    dt = float(np.median(np.diff(t)))
    n_cells = tr.z.shape[1] - 1
    norms = np.array([state_norm(tr.X[i], tr.Y[i], tr.z[i], tr.w[i]) for i in range(tr.t.size)])
    return state_decay_rate(tr.t, norms, 2.0 * n_cells * dt)


def energy_decay_rate(t: FloatArray, energy: FloatArray) -> float | None:
    """lambda of the least-squares fit log E = log E0 - lambda t over the run's second half.

    Samples with E <= 0 are left out; None if fewer than two remain.
    """
    if t.size < 2:
        return None
    half = t[0] + 0.5 * (t[-1] - t[0])  # to 1e-9 s, as the windows of core.metrics
    keep = (t >= half - 1e-9) & (energy > 0.0) & np.isfinite(energy)
    if np.count_nonzero(keep) < 2:
        return None
    slope, _intercept = np.polyfit(t[keep], np.log(energy[keep]), 1)
    return float(-slope)


def _f(x: float | np.floating[Any] | None) -> float | None:
    if x is None:
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def observer_error_final(run: Run) -> tuple[float | None, float | None]:
    """``(t, max |estimate - truth|)`` over X, Y, z, w at the last time both exist."""
    if run.matched is None or run.matched_truth is None:
        return run.general.error_final() if run.general is not None else (None, None)
    e, tr = run.matched, run.matched_truth
    i = -1
    err = max(
        abs(e.X[i] - tr.X[i]),
        abs(e.Y[i] - tr.Y[i]),
        float(np.max(np.abs(e.z[i] - tr.z[i]))),
        float(np.max(np.abs(e.w[i] - tr.w[i]))),
    )
    return float(tr.t[i]), float(err)


def completeness(run: Run, t_end: float, dt: float | None) -> tuple[bool | None, float | None, str]:
    """``(complete, duration requested (s), reason if incomplete)`` of a run.

    The requested duration is ``custom_data['duration_requested_s']`` (written by
    ``dcv-sim`` and ``dcv-run``), else the scenario's ``sim.duration``. A run is
    incomplete if its recorder marked it so (``custom_data['complete'] == 'false'``),
    if data came from a truncated file, or if its last truth sample is more than half a
    step before the requested end. None: nothing says what was requested (a bag not
    written by this package).
    """
    custom = run.custom
    requested: float | None = None
    for key in ("duration_requested_s", "sim.duration"):
        try:
            requested = float(custom[key])
            break
        except (KeyError, ValueError):
            continue
    reasons = []
    if run.salvaged:
        reasons.append("part of the data was salvaged from a truncated file")
    if custom.get("complete", "").lower() == "false":
        reasons.append("its recorder marked it incomplete")
    half = 0.5 * (dt or 0.0) + 1e-9
    if requested is not None and t_end + half < requested:
        reasons.append(f"it ends at t = {t_end:.6g} s of the {requested:.6g} s requested")
    if reasons:
        return False, requested, "; ".join(reasons)
    if requested is None and "complete" not in custom:
        return None, None, ""
    return True, requested, ""


def summarize(run: Run) -> dict[str, Any]:
    """The numbers of a run (the ``--json`` object).

    Keys: ``bag``, ``complete``, ``incomplete_reason``, ``t_end_s``,
    ``duration_requested_s``, ``steps``, ``dt_s``, ``payload_displacement_final_m``,
    ``payload_tolerance_m``, ``payload_within_tolerance`` (None for an incomplete run: it
    is never scored), ``crane_velocity_final_mps``,
    ``payload_velocity_final_mps``, ``cable_energy_initial_J``, ``cable_energy_final_J``,
    ``energy_decay_rate_per_s``, ``force_max_abs_N``, ``force_final_abs_N``,
    ``observer_error_linf_final``, ``observer_error_time_s``, ``control_law`` (the law the
    bag records), ``payload_displacement_max_abs_after_12s_m`` (max |b_L| for t >= 12 s),
    ``state_decay_rate_per_s`` (the §7 fit of the truth state norm,
    :mod:`dcv_control.core.metrics`: window [40 s, t_end] if t_end >= 80 s, else
    [t_end/2, t_end]), ``plant_params`` (a mismatched plant's own values, ``plant.*`` of
    the bag's custom_data, :func:`plant_params_of`; empty: the plant ran the model's),
    ``topics``; from the
    plant's batches: ``control_period_s``, ``real_time_factor`` (simulated over the
    plant's wall time between the first and the last batch: the loop without start-up),
    ``loop_latency_p50_s``, ``loop_latency_p99_s``, ``deadline_misses``; from
    /diagnostics: ``node_faults`` (:func:`node_faults_of`); from the truth summary the
    crane's figures :data:`CRANE_KEYS` (:func:`crane_figures`); of the estimate:
    ``estimate_error_rms_m``, ``estimate_error_max_m``, the drift ratio, the bias
    estimate and its error, the fixes received, fused and gated out
    (:data:`~dcv_control.apps.estimate_figures.ESTIMATE_KEYS`,
    :func:`~dcv_control.apps.estimate_figures.estimate_figures_of_run`).
    Unavailable values are None (JSON null; an offline bag has no wall time or latency).

    Raises
    ------
    AnalysisError
        If the bag holds no /dcv/truth/summary message.
    """
    if run.summary.shape[0] == 0:
        raise AnalysisError(f"bag {str(run.path)!r} holds no {TRUTH.name} message")
    t = run.column("t")
    energy = run.column("cable_energy")
    b_l = run.column("payload_displacement")
    if run.force.size:
        force = run.force
    else:  # no force topic (e.g. open loop without controller): the plant's record of U
        force = run.column("force")
    t_err, err = observer_error_final(run)
    final_b = _f(b_l[-1])
    dt = _f(np.median(np.diff(t))) if t.size > 1 else None
    complete, requested, why = completeness(run, float(t[-1]), dt)
    within = None if final_b is None else bool(abs(final_b) <= PAYLOAD_TOLERANCE_M)
    return {
        "bag": str(run.path),
        "complete": complete,
        "incomplete_reason": why,
        "t_end_s": _f(t[-1]),
        "duration_requested_s": requested,
        "steps": int(t.size),
        "dt_s": dt,
        "payload_displacement_final_m": final_b,
        "payload_tolerance_m": PAYLOAD_TOLERANCE_M,
        "payload_within_tolerance": None if complete is False else within,
        "crane_velocity_final_mps": _f(run.column("crane_velocity")[-1]),
        "payload_velocity_final_mps": _f(run.column("payload_velocity")[-1]),
        "cable_energy_initial_J": _f(energy[0]),
        "cable_energy_final_J": _f(energy[-1]),
        "energy_decay_rate_per_s": _f(energy_decay_rate(t, energy)),
        "force_max_abs_N": _f(np.max(np.abs(force))) if force.size else None,
        "force_final_abs_N": _f(abs(force[-1])) if force.size else None,
        "observer_error_linf_final": _f(err),
        "observer_error_time_s": _f(t_err),
        "control_law": run.control_law,
        "payload_displacement_max_abs_after_12s_m": _f(
            max_abs_after(t, b_l, PAYLOAD_CHECK_AFTER_S)
        ),
        "state_decay_rate_per_s": _f(state_decay_rate_of(run)),
        "plant_params": plant_params_of(run),
        **_loop_summary(run.loop),
        **crane_figures(run),
        "node_faults": node_faults_of(run),
        **estimate_figures_of_run(run),
        "topics": dict(run.counts),
    }


#: Start of the window of the estimate error (s): the fixes have had time to converge.
ESTIMATE_ERROR_FROM_S = 60.0


def estimate_error_of(run: Run) -> dict[str, float | int | None]:
    """``estimate_error_rms_m`` and ``estimate_error_max_m``: RMS and max of
    |b_L^ - b_L| (m) over the recorded estimates at t >= 60 s (b_L of the truth summary at
    the estimate's step; None for a run shorter than 60 s or without estimates);
    ``position_fixes_received``: the position fixes the plant's batches carried."""
    t = run.column("t")
    sel = run.estimate_t >= ESTIMATE_ERROR_FROM_S - 0.5 * SAME_STEP_S
    rms = mx = None
    if t.size > 1 and bool(np.any(sel)):
        truth = np.interp(run.estimate_t[sel], t, run.column("payload_displacement"))
        err = run.estimate_head[sel, 2] - truth
        rms, mx = _f(np.sqrt(np.mean(err**2))), _f(np.max(np.abs(err)))
    fixes = sum(m.sensor == "position_fix" for m in run.loop.measurements) if run.loop else 0
    return {
        "estimate_error_rms_m": rms,
        "estimate_error_max_m": mx,
        "position_fixes_received": int(fixes),
    }


def crane_figures(run: Run) -> dict[str, float | None]:
    """What the crane did, from the truth summary (the applied force, not the command):
    ``applied_force_max_abs_N``, ``applied_force_rate_max_abs_Nps`` (largest change of the
    applied force between consecutive truth rows over their time step),
    ``crane_speed_max_abs_mps`` and ``crane_stroke_max_abs_m`` (max |b0 - b0(start)|):
    the figures the ``crane.*`` limits bound."""
    t = run.column("t")
    force = run.column("force")
    b0 = run.column("crane_displacement")
    rate = None
    if t.size > 1:
        dt = np.diff(t)
        ok = dt > 0.0
        rate = _f(np.max(np.abs(np.diff(force)[ok]) / dt[ok])) if np.any(ok) else None
    return {
        "applied_force_max_abs_N": _f(np.max(np.abs(force))) if force.size else None,
        "applied_force_rate_max_abs_Nps": rate,
        "crane_speed_max_abs_mps": _f(np.max(np.abs(run.column("crane_velocity"))))
        if t.size
        else None,
        "crane_stroke_max_abs_m": _f(np.max(np.abs(b0 - b0[0]))) if b0.size else None,
    }


def node_faults_of(run: Run) -> dict[str, dict[str, int]]:
    """The nonzero fault counters (:data:`~dcv_control.io.topics.FAULT_COUNTERS`) of each
    node's last /diagnostics report, e.g. ``{"dcv/observer": {"missing": 10,
    "force_holds": 10}}`` for a lost batch; ``{}``: no node reported a fault (or the bag
    has no diagnostics). A node reports once per simulated second, so faults of the last
    second of a run may be missing."""
    out: dict[str, dict[str, int]] = {}
    for node, names in FAULT_COUNTERS.items():
        values = run.diagnostics.get(node, {})
        counts = {n: values.get(n, "0") for n in names}
        nonzero = {n: int(v) for n, v in counts.items() if v.isdigit() and int(v)}
        if nonzero:
            out[node] = nonzero
    return out


def plant_params_of(run: Run) -> dict[str, Any]:
    """The plant's own values a bag records (``plant.model.ML`` -> 480000.0; model
    mismatch, ``--plant-params``), typed by the schema (a malformed one stays text)."""
    out: dict[str, Any] = {}
    for key, text in sorted(run.custom.items()):
        if key in PLANT_SCHEMA:
            try:
                out[key] = parse_value(key, text, PLANT_SCHEMA[key].default, "custom_data")
            except ScenarioRecordError:
                out[key] = text
    return out


def _loop_summary(loop: LoopStats | None) -> dict[str, Any]:
    if loop is None:
        return dict.fromkeys(LOOP_KEYS)
    lat = loop.latency_s
    p50, p99 = np.percentile(lat, [50.0, 99.0]) if lat.size else (None, None)
    return {
        "control_period_s": _f(loop.control_period_s),
        "real_time_factor": _f(loop.sim_s / loop.wall_s) if loop.wall_s > 0.0 else None,
        "loop_latency_p50_s": _f(p50),
        "loop_latency_p99_s": _f(p99),
        "deadline_misses": loop.deadline_misses,
    }


def resample_on_force(run: Run) -> FloatArray:
    """Rows ``CSV_COLUMNS`` on the force's time base.

    For every /dcv/crane/force message (time = its header stamp t_k), the truth
    columns are those of the last /dcv/truth/summary sample with
    ``t <= t_k + SAME_STEP_S``: the truth at the same step when both are logged
    every step, a zero-order hold otherwise; NaN before the first truth sample.
    Without force messages the truth summary's own time base and ``force``
    column are used. ``crane_position_m`` is the truth's b0 and ``applied_force_N`` the
    force the crane drive applied (``force_N`` is the commanded force of the force topic).
    """
    if run.summary.shape[0] == 0:
        raise AnalysisError(f"bag {str(run.path)!r} holds no {TRUTH.name} message")
    t_truth = run.column("t")
    cols = [
        run.column("crane_velocity"),
        run.column("payload_velocity"),
        run.column("payload_displacement"),
        run.column("cable_energy"),
    ]
    tail = [run.column("crane_displacement"), run.column("force")]
    if run.force.size == 0:
        return np.column_stack([t_truth, *cols, run.column("force"), *tail])
    order = np.argsort(t_truth, kind="stable")
    t_sorted = t_truth[order]
    idx = np.searchsorted(t_sorted, run.force_t + SAME_STEP_S, side="right") - 1
    valid = idx >= 0
    out = np.full((run.force_t.size, len(CSV_COLUMNS)), np.nan)
    out[:, 0] = run.force_t
    out[:, 5] = run.force
    src = order[np.clip(idx, 0, None)]
    for j, c in enumerate(cols, start=1):
        out[valid, j] = c[src[valid]]
    for j, c in enumerate(tail, start=6):
        out[valid, j] = c[src[valid]]
    return out


def write_csv(run: Run, path: str | Path) -> int:
    """Write :func:`resample_on_force` to ``path``; returns the number of rows."""
    rows = resample_on_force(run)
    try:
        np.savetxt(
            path, rows, delimiter=",", header=",".join(CSV_COLUMNS), comments="", fmt="%.17g"
        )
    except OSError as exc:
        raise AnalysisError(f"cannot write CSV {str(path)!r}: {exc}") from exc
    return int(rows.shape[0])


def observer_scalar_errors(run: Run) -> tuple[FloatArray, FloatArray]:
    """Times and ``[X^ - X, Y^ - Y, bL^ - bL]`` where an estimate and a truth summary meet."""
    if run.estimate_t.size == 0 or run.summary.shape[0] == 0:
        return np.zeros(0), np.zeros((0, 3))
    t_truth = run.column("t")
    order = np.argsort(t_truth, kind="stable")
    ts = t_truth[order]
    idx = np.clip(np.searchsorted(ts, run.estimate_t), 0, ts.size - 1)
    prev = np.clip(idx - 1, 0, ts.size - 1)
    nearest = np.where(
        np.abs(ts[prev] - run.estimate_t) < np.abs(ts[idx] - run.estimate_t), prev, idx
    )
    ok = np.abs(ts[nearest] - run.estimate_t) < SAME_STEP_S
    rows = order[nearest[ok]]
    truth = np.column_stack(
        [
            run.column("crane_velocity")[rows],
            run.column("payload_velocity")[rows],
            run.column("payload_displacement")[rows],
        ]
    )
    return run.estimate_t[ok], run.estimate_head[ok] - truth
