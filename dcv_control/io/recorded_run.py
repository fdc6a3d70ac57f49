"""A recorded DCV run read from a bag into arrays (:func:`load_run` -> :class:`Run`):
the truth summary, the forces, the truth and estimate snapshots (paired by step), the
plant's batches of the control loop, a general system's states, each node's last
/diagnostics status and the bag's ``custom_data``. Every time of a :class:`Run` counts
from the run's start (``sim.start_time`` of its custom_data, 0 for a bag without it), so
a run started at 1000 s gives the figures of the same run started at 0.

:func:`load_run` raises :class:`~dcv_control.io.bag_reader.AnalysisError` for a missing,
truncated or corrupt bag or a message of the wrong shape.
"""

from __future__ import annotations

import math
import sys
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.measurement import Measurement
from dcv_control.core.metrics import state_decay_rate
from dcv_control.io import wire
from dcv_control.io.bag_reader import (
    TRUNCATED_KEY,
    AnalysisError,
    Progress,
    bag_metadata,
    iter_messages,
    metadata_topics,
    metadata_types,
)
from dcv_control.io.recording import ACTIVE_DIR
from dcv_control.io.scenario_record import CONTROL_KEY
from dcv_control.io.topics import (
    ACCEL_BATCH,
    DIAGNOSTICS,
    ESTIMATE,
    ESTIMATE_HEADER,
    FORCE,
    GENERAL_ESTIMATE,
    GENERAL_TRUTH_STATE,
    TRUTH,
    TRUTH_STATE,
    TRUTH_STATE_HEADER,
    TRUTH_SUMMARY_LAYOUT,
    truth_index,
)

__all__ = [
    "PROGRESS_MIN_MESSAGES",
    "SAME_STEP_S",
    "GeneralStates",
    "LoopStats",
    "Run",
    "StateSeries",
    "load_run",
]

FloatArray = NDArray[np.float64]

#: Two stamps (s) name the same step when closer than this.
SAME_STEP_S = 1.0e-6
#: Show a progress bar on a terminal for bags with more messages than this.
PROGRESS_MIN_MESSAGES = 20_000

_NH = len(TRUTH_STATE_HEADER)
_NE = len(ESTIMATE_HEADER)
_N_TRUTH = TRUTH_STATE_HEADER.index("N")


@dataclass
class StateSeries:
    """Full-state snapshots: times (n,), scalars (n,), z and w (n, N+1)."""

    t: FloatArray
    X: FloatArray
    Y: FloatArray
    bL: FloatArray
    z: FloatArray
    w: FloatArray


@dataclass
class GeneralStates:
    """A general system's snapshots (``dcv-run --system``): (t, X (n,), Y (m,), z, w) of
    the plant's truth and of the observer's estimates (those recorded)."""

    truth: list[tuple[float, FloatArray, FloatArray, FloatArray, FloatArray]] = field(
        default_factory=list
    )
    estimates: list[tuple[float, FloatArray, FloatArray, FloatArray, FloatArray]] = field(
        default_factory=list
    )

    def add(self, topic: str, msg: Any) -> None:
        """One decoded ``GeneralState`` of ``topic``."""
        row = (
            float(msg.t),
            np.asarray(msg.x, dtype=np.float64),
            np.asarray(msg.y, dtype=np.float64),
            np.asarray(msg.z, dtype=np.float64),
            np.asarray(msg.w, dtype=np.float64),
        )
        (self.truth if topic == GENERAL_TRUTH_STATE.name else self.estimates).append(row)

    def error_final(self) -> tuple[float | None, float | None]:
        """``(t, sup |estimate - truth|)`` over X, Y, z, w at the last time both exist."""
        by_t = {round(e[0] / SAME_STEP_S): e for e in self.estimates}
        for tr in reversed(self.truth):
            est = by_t.get(round(tr[0] / SAME_STEP_S))
            if est is not None:
                err = max(
                    float(np.max(np.abs(a - b))) for a, b in zip(est[1:], tr[1:], strict=True)
                )
                return tr[0], err
        return None, None

    def decay_rate(self, dt: float) -> float | None:
        """:func:`~dcv_control.core.metrics.state_decay_rate` of the truth's norm
        sqrt((|z|^2 + |w|^2)/N + |X|^2 + |Y|^2), windows of one round trip 2 N dt."""
        if len(self.truth) < 2:
            return None
        t = np.array([r[0] for r in self.truth])
        n = max(self.truth[0][3].size - 1, 1)
        norms = np.array(
            [math.sqrt((z @ z + w @ w) / n + X @ X + Y @ Y) for _t, X, Y, z, w in self.truth]
        )
        return state_decay_rate(t, norms, 2.0 * n * dt)


@dataclass
class LoopStats:
    """The control loop seen by the plant (``/dcv/payload/accel_batch``).

    Attributes
    ----------
    applied_t, applied : the force held over each step (stamp of the step, s; N).
    latency_s : the loop latencies measured by the plant (s), one per force that took
        effect.
    deadline_misses : periods whose own force did not take effect in time (cumulative).
    sim_s, wall_s : simulated and plant wall time between the first and the last batch.
    control_period_s : the period (s) between two batches.
    measurements : the other sensors' readings the batches carried, in arrival order.
    """

    applied_t: FloatArray
    applied: FloatArray
    latency_s: FloatArray
    deadline_misses: int
    sim_s: float
    wall_s: float
    control_period_s: float | None
    measurements: tuple[Measurement, ...] = ()


@dataclass
class Run:
    """Everything ``dcv-analyze`` reads from one bag.

    Attributes
    ----------
    path : the bag directory.
    counts : messages per topic (every topic of metadata.yaml, also empty ones).
    summary : /dcv/truth/summary rows (n, 8), columns TRUTH_SUMMARY_LAYOUT.
    force_t, force : /dcv/crane/force header stamps (s) and force.x (N).
    truth : /dcv/truth/state snapshots (None if absent).
    estimate_t, estimate_head : /dcv/observer/state t and [X^, Y^, bL^] (n, 3).
    estimate_variance : Var b_L^ (m^2) of each estimate (NaN: none stated, e.g. the
        paper's observer or a bag recorded before the field).
    matched : observer estimates at the truth-state times (truth-state series of
        the *estimate*, same times as ``matched_truth``), None if none matched.
    matched_truth : the truth snapshots those estimates pair with.
    length_m : the plant's cable length L from ``custom_data['plant.model.L']`` or
        ``['model.L']`` (None: plot x / L).
    control_law : ``custom_data['controller.law']`` (or ``dcv.control``); None if absent.
    warnings : notes for stderr (bag not closed cleanly...).
    loop : the plant's batches (applied forces, latencies, misses); None if absent.
    diagnostics : each node's last /diagnostics status, key -> value (by status name).
    custom : metadata.yaml custom_data (strings).
    salvaged : some data came from a truncated file (see :func:`iter_messages`).
    start_time : the run's first instant (s, ``custom_data['sim.start_time']``, 0 if
        absent); every time above (stamps, the summary's and the snapshots' t, the
        measurements' times) is measured from it.
    """

    path: Path
    counts: dict[str, int]
    summary: FloatArray
    force_t: FloatArray
    force: FloatArray
    truth: StateSeries | None
    estimate_t: FloatArray
    estimate_head: FloatArray
    matched: StateSeries | None = None
    matched_truth: StateSeries | None = None
    length_m: float | None = None
    warnings: list[str] = field(default_factory=list)
    control_law: str | None = None
    loop: LoopStats | None = None
    custom: dict[str, str] = field(default_factory=dict)
    salvaged: bool = False
    general: GeneralStates | None = None
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)
    estimate_variance: FloatArray = field(default_factory=lambda: np.empty(0))
    start_time: float = 0.0

    def column(self, name: str) -> FloatArray:
        """A column of the truth summary by its TRUTH_SUMMARY_LAYOUT name."""
        return self.summary[:, truth_index(name)]


def _stack(rows: list[FloatArray], width: int) -> FloatArray:
    if not rows:
        return np.zeros((0, width))
    return np.vstack(rows)


def _series(rows: list[FloatArray], estimate: bool, what: str, bag: Path) -> StateSeries:
    """Snapshots -> StateSeries.

    Rows are /dcv/truth/state ``[t, X, Y, b0, bL, N, z.., w..]`` or, with ``estimate``,
    /dcv/observer/state ``[t, X, Y, bL, N, n_delay, z.., w.., v..]``.
    """
    if estimate:
        header, n_col, b_col = _NE, ESTIMATE_HEADER.index("N"), ESTIMATE_HEADER.index("bL")
    else:
        header, n_col = _NH, TRUTH_STATE_HEADER.index("N")
        b_col = TRUTH_STATE_HEADER.index("bL")
    n_nodes = {int(r[n_col]) + 1 for r in rows}
    if len(n_nodes) != 1:
        raise AnalysisError(f"bag {str(bag)!r}: {what} changes its grid size N: {sorted(n_nodes)}")
    n1 = n_nodes.pop()
    for r in rows:
        _check_len(r, header + 2 * n1, what, bag)
    arr = np.vstack([r[: header + 2 * n1] for r in rows])
    return StateSeries(
        t=arr[:, 0].copy(),
        X=arr[:, 1].copy(),
        Y=arr[:, 2].copy(),
        bL=arr[:, b_col].copy(),
        z=arr[:, header : header + n1].copy(),
        w=arr[:, header + n1 : header + 2 * n1].copy(),
    )


def _check_len(data: FloatArray, need: int, topic: str, bag: Path) -> None:
    if data.size < need:
        raise AnalysisError(
            f"bag {str(bag)!r}: a {topic} message holds {data.size} values, needs {need}"
        )


def _custom_float(custom: dict[str, Any], name: str) -> float | None:
    """A number of the bag's custom_data (None if absent or not a number)."""
    try:
        return float(custom[name]) if name in custom else None
    except (TypeError, ValueError):
        return None


class _Pairer:
    """Pairs full estimates with the truth snapshots of the same step, in either order."""

    def __init__(self) -> None:
        self.recent_est: deque[FloatArray] = deque(maxlen=16)
        self.recent_truth: deque[FloatArray] = deque(maxlen=16)
        self.pairs: list[tuple[FloatArray, FloatArray]] = []

    def truth(self, data: FloatArray) -> None:
        for est in self.recent_est:
            if abs(est[0] - data[0]) < SAME_STEP_S:
                self.pairs.append((est.copy(), data))
                return
        self.recent_truth.append(data)

    def estimate(self, data: FloatArray) -> None:
        for tr in self.recent_truth:
            if abs(tr[0] - data[0]) < SAME_STEP_S:
                self.pairs.append((data.copy(), tr))
                self.recent_truth.remove(tr)
                return
        self.recent_est.append(data)


def _preamble(bag: Path, info: dict[str, Any]) -> tuple[list[str], dict[str, str], float | None]:
    """Warnings so far (bag not closed cleanly), custom_data as strings, cable length L."""
    warnings: list[str] = []
    if (bag / ACTIVE_DIR).exists():
        warnings.append(
            f"bag {str(bag)!r} was not closed cleanly; the complete chunks of its "
            "unfinished last file are salvaged"
        )
    raw = info.get("custom_data") or {}
    custom = {str(k): str(v) for k, v in raw.items()} if isinstance(raw, dict) else {}
    return warnings, custom, _length_of(custom)


def load_run(
    path: str | Path, *, progress: bool | None = None, stream: TextIO | None = None
) -> Run:
    """Read a bag into a :class:`Run`.

    Parameters
    ----------
    path : bag directory.
    progress
        Draw a progress bar on ``stream``; None: only on a terminal for long bags.
    stream
        Where the progress bar goes (stderr).

    Raises
    ------
    AnalysisError
        If the bag is missing, truncated or corrupt, or a message has the wrong shape.
    """
    bag = Path(path)
    info = bag_metadata(bag)
    stream = stream if stream is not None else sys.stderr
    warnings, custom, length_m = _preamble(bag, info)
    summary_rows: list[FloatArray] = []
    force_t: list[float] = []
    force_v: list[float] = []
    truth_rows: list[FloatArray] = []
    est_t: list[float] = []
    est_head: list[FloatArray] = []
    est_var: list[float] = []
    pairer = _Pairer()
    pairs = pairer.pairs
    batches: list[wire.AccelBatch] = []
    n_summary = len(TRUTH_SUMMARY_LAYOUT)
    general = GeneralStates()
    diagnostics: dict[str, dict[str, str]] = {}

    counts = metadata_topics(info)
    types = metadata_types(info)
    total = sum(counts.values())
    counts = dict.fromkeys(counts, 0)
    show = progress if progress is not None else (total > PROGRESS_MIN_MESSAGES and stream.isatty())
    bar = Progress(total, stream, bool(show), f"reading {bag.name}")
    topic = ""
    try:
        for topic, raw in iter_messages(bag, info, warnings):
            counts[topic] = counts.get(topic, 0) + 1
            bar.update()
            if topic == TRUTH.name:  # one row per step, a period's rows per message
                data = wire.layout_vector(types[topic], raw)
                _check_len(data, n_summary, topic, bag)
                rows = data[: data.size - data.size % n_summary].reshape(-1, n_summary)
                summary_rows.extend(rows)
            elif topic == ACCEL_BATCH.name:
                batches.append(wire.decode_accel_batch(raw, types[topic]))
            elif topic == FORCE.name:
                stamp, fx = wire.decode_wrench(raw)
                force_t.append(stamp / wire.NS_PER_S)
                force_v.append(fx)
            elif topic == TRUTH_STATE.name:
                data = wire.layout_vector(types[topic], raw)
                _check_len(data, _NH, topic, bag)
                _check_len(data, _NH + 2 * (int(data[_N_TRUTH]) + 1), topic, bag)
                truth_rows.append(data)
                pairer.truth(data)
            elif topic == ESTIMATE.name:
                data = wire.layout_vector(types[topic], raw)
                _check_len(data, _NE, topic, bag)
                est_t.append(float(data[0]))
                est_head.append(data[1:4].copy())
                est_var.append(_estimate_variance(types[topic], raw))
                pairer.estimate(data)
            elif topic in (GENERAL_TRUTH_STATE.name, GENERAL_ESTIMATE.name):
                general.add(topic, wire.decode(types[topic], raw))
            elif topic == DIAGNOSTICS.name:
                for st in wire.decode(types[topic], raw).status:
                    diagnostics[st.name] = {kv.key: kv.value for kv in st.values}
        bar.finish()
    except AnalysisError:
        raise
    except wire.WireError as exc:
        raise AnalysisError(f"bag {str(bag)!r}: corrupt {topic} message: {exc}") from exc
    except Exception as exc:  # rosbags ReaderError, struct.error, OSError ...
        raise AnalysisError(
            f"bag {str(bag)!r} cannot be read: {type(exc).__name__}: {exc}"
        ) from exc

    truth = _series(truth_rows, False, TRUTH_STATE.name, bag) if truth_rows else None
    matched, matched_truth = _matched_series(pairs, bag, warnings)
    run = Run(
        path=bag,
        counts=counts,
        summary=_stack(summary_rows, n_summary),
        force_t=np.asarray(force_t, dtype=np.float64),
        force=np.asarray(force_v, dtype=np.float64),
        truth=truth,
        estimate_t=np.asarray(est_t, dtype=np.float64),
        estimate_head=_stack(est_head, 3),
        matched=matched,
        matched_truth=matched_truth,
        length_m=length_m,
        warnings=warnings,
        control_law=_control_law(custom),
        custom=custom,
        salvaged=bool(info.get(TRUNCATED_KEY)) or (bag / ACTIVE_DIR).is_dir(),
        loop=_loop_stats(batches, custom),
        general=general if general.truth or general.estimates else None,
        diagnostics=diagnostics,
        estimate_variance=np.asarray(est_var, dtype=np.float64),
    )
    return _since_start(run, _custom_float(custom, "sim.start_time") or 0.0)


def _since_start(run: Run, start: float) -> Run:
    """``run`` with every time measured from the run's start ``start`` (s); the arrays
    are shifted in place, unchanged for ``start`` = 0."""
    run.start_time = start
    if not start:
        return run
    if run.summary.shape[0]:
        run.summary[:, truth_index("t")] -= start
    run.force_t -= start
    run.estimate_t -= start
    for series in (run.truth, run.matched, run.matched_truth):
        if series is not None:
            series.t = series.t - start
    if run.loop is not None:
        run.loop.measurements = tuple(
            replace(m, sample_time=m.sample_time - start, arrival_time=m.arrival_time - start)
            for m in run.loop.measurements
        )
    return run


def _estimate_variance(msgtype: str, raw: Any) -> float:
    """Var b_L^ (m^2) of an ObserverEstimate (its first field after the arrays); NaN for
    the old array layout or a message recorded before the field."""
    if msgtype == wire.LEGACY_ARRAY_TYPE:
        return math.nan
    trailing = wire.decode_state(msgtype, raw).trailing
    return float(trailing[0]) if trailing else math.nan


def _loop_stats(batches: list[wire.AccelBatch], custom: dict[str, Any]) -> LoopStats | None:
    """The control loop's figures from the plant's batches (None without batches)."""
    if not batches:
        return None
    applied_t: list[float] = []
    applied: list[float] = []
    for b in batches:
        applied_t += [(b.k_force + i) * b.dt for i in range(len(b.forces))]
        applied += list(b.forces)
    lat = np.array([b.latency_s for b in batches], dtype=np.float64)
    walls = np.array([b.wall_s for b in batches], dtype=np.float64)
    last = batches[-1]
    t_end = (last.k_force + len(last.forces)) * last.dt
    t_first = batches[0].k_sample * batches[0].dt
    period = _custom_float(custom, "controller.period")
    if len(batches) > 1:  # the steps between two batches: the period the plant ran
        steps = [len(b.forces) for b in batches[1:-1] if b.forces] or [len(last.forces)]
        period = float(np.median(steps)) * last.dt
    return LoopStats(
        applied_t=np.asarray(applied_t, dtype=np.float64),
        applied=np.asarray(applied, dtype=np.float64),
        latency_s=lat[np.isfinite(lat)],
        deadline_misses=int(last.deadline_misses),
        sim_s=t_end - t_first,
        wall_s=float(walls[-1] - walls[0]) if walls.size > 1 else 0.0,
        control_period_s=period,
        measurements=tuple(m for b in batches for m in b.measurements),
    )


def _matched_series(
    pairs: list[tuple[FloatArray, FloatArray]], bag: Path, warnings: list[str]
) -> tuple[StateSeries | None, StateSeries | None]:
    """The paired (estimate, truth) snapshots as two series (None if none, or the grids
    differ: then a warning)."""
    matched = matched_truth = None
    if pairs:
        est_rows = [e for e, _t in pairs]
        n_nodes = {int(e[ESTIMATE_HEADER.index("N")]) + 1 for e in est_rows}
        n_nodes |= {int(tr[TRUTH_STATE_HEADER.index("N")]) + 1 for _e, tr in pairs}
        if len(n_nodes) == 1:
            matched = _series(est_rows, True, ESTIMATE.name, bag)
            matched_truth = _series([tr for _e, tr in pairs], False, TRUTH_STATE.name, bag)
        else:
            warnings.append("observer and plant grids differ; observer errors of z, w skipped")
    return matched, matched_truth


def _length_of(custom: dict[str, Any]) -> float | None:
    """Cable length L (m) of the plant (the depth axis of the truth plots):
    ``custom_data['plant.model.L']`` of a mismatched plant, else ``['model.L']``; None if
    absent or not a number."""
    key = "plant.model.L" if "plant.model.L" in custom else "model.L"
    try:
        return float(custom[key]) if key in custom else None
    except (TypeError, ValueError):
        return None


def _control_law(custom: dict[str, Any]) -> str | None:
    """The law's name a bag records (``controller.law``, else ``dcv.control``)."""
    for key in ("controller.law", CONTROL_KEY):
        if custom.get(key):
            return str(custom[key])
    return None
