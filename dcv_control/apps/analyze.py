"""``dcv-analyze BAG``: offline analysis of a recorded DCV run (no ROS needed).

Reads a rosbag2 bag directory (MCAP, as :mod:`dcv_control.io.recording` writes it)
and reports the figures of Section 6 of Wang & Krstic:

* a summary table (default), or ``--json``: one JSON object (see :func:`summarize`);
* ``--csv FILE``: ``t_s, crane_velocity_mps, payload_velocity_mps,
  payload_displacement_m, cable_energy_J, force_N`` on the force's time base
  (see :func:`resample_on_force`);
* ``--plots DIR``: PNG figures like the paper's (see :func:`write_plots`);
* ``--compare BAG2``: a second run, drawn on the same axes and reported alongside.

Layers: :func:`load_run` / :func:`summarize` / :func:`resample_on_force` raise
:class:`AnalysisError`; :func:`command` maps it to exit code 2 and a one-line
message; :func:`main` is the console entry point.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import yaml
from numpy.typing import NDArray

from dcv_control.core.metrics import (
    PAYLOAD_CHECK_AFTER_S,
    max_abs_after,
    state_decay_rate,
    state_norm,
)
from dcv_control.core.model import PAYLOAD_TOLERANCE_M
from dcv_control.core.schema import PLANT_SCHEMA
from dcv_control.io import wire
from dcv_control.io.recording import ACTIVE_DIR, Salvage, salvage_mcap
from dcv_control.io.scenario_record import CONTROL_KEY, ScenarioRecordError, parse_value
from dcv_control.io.topics import (
    ACCEL_BATCH,
    ALL_TOPICS,
    DIAGNOSTICS,
    ESTIMATE,
    ESTIMATE_HEADER,
    FAULT_COUNTERS,
    FORCE,
    GENERAL_ESTIMATE,
    GENERAL_TRUTH_STATE,
    TRUTH,
    TRUTH_STATE,
    TRUTH_STATE_HEADER,
    TRUTH_SUMMARY_LAYOUT,
    canonical_topic,
    truth_index,
)

FloatArray = NDArray[np.float64]

#: The summary keys of the control loop (None for a bag without plant batches).
LOOP_KEYS = (
    "control_period_s",
    "real_time_factor",
    "loop_latency_p50_s",
    "loop_latency_p99_s",
    "deadline_misses",
)
#: Two stamps (s) name the same step when closer than this.
SAME_STEP_S = 1.0e-6
#: Show a progress bar on a terminal for bags with more messages than this.
PROGRESS_MIN_MESSAGES = 20_000
MCAP_MAGIC = b"\x89MCAP0\r\n"
#: Key of :func:`_bag_metadata`'s result holding the recorded system's namespace.
NAMESPACE_KEY = "dcv_namespace"
#: Key of :func:`_bag_metadata`'s result listing the files without an MCAP footer.
TRUNCATED_KEY = "dcv_truncated_files"
#: Exit code of ``dcv-analyze`` for a run that is incomplete (ended before its duration,
#: marked incomplete by its recorder, or salvaged from a truncated file).
EXIT_INCOMPLETE = 3
CSV_COLUMNS = (
    "t_s",
    "crane_velocity_mps",
    "payload_velocity_mps",
    "payload_displacement_m",
    "cable_energy_J",
    "force_N",
)

_NH = len(TRUTH_STATE_HEADER)
_NE = len(ESTIMATE_HEADER)
_N_TRUTH = TRUTH_STATE_HEADER.index("N")


class AnalysisError(ValueError):
    """A bag is missing, truncated, corrupt, or lacks the data an analysis needs."""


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
    """

    applied_t: FloatArray
    applied: FloatArray
    latency_s: FloatArray
    deadline_misses: int
    sim_s: float
    wall_s: float
    control_period_s: float | None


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

    def column(self, name: str) -> FloatArray:
        """A column of the truth summary by its TRUTH_SUMMARY_LAYOUT name."""
        return self.summary[:, truth_index(name)]


# --------------------------------------------------------------------------- progress


class Progress:
    """A one-line progress bar on a text stream (no-op when disabled)."""

    def __init__(self, total: int, stream: TextIO, enabled: bool, label: str) -> None:
        self.total = max(total, 1)
        self.stream = stream
        self.enabled = enabled
        self.label = label
        self.done = 0
        self._shown = -1

    def update(self, n: int = 1) -> None:
        """Count ``n`` more messages; redraw when the percentage changes."""
        self.done += n
        if not self.enabled:
            return
        pct = min(100, 100 * self.done // self.total)
        if pct != self._shown:
            self._shown = pct
            bar = "#" * (pct // 4) + "." * (25 - pct // 4)
            self.stream.write(f"\r{self.label} [{bar}] {pct:3d}% {self.done}/{self.total}")
            self.stream.flush()

    def finish(self) -> None:
        """End the line."""
        if self.enabled and self._shown >= 0:
            self.stream.write("\n")
            self.stream.flush()


# --------------------------------------------------------------------------- loading


def _bag_metadata(bag: Path) -> dict[str, Any]:
    """Check the directory and its files before rosbags opens them; return metadata."""
    if not bag.exists():
        raise AnalysisError(f"bag {str(bag)!r} does not exist")
    if not bag.is_dir():
        raise AnalysisError(
            f"bag {str(bag)!r} is not a rosbag2 bag directory (give the directory "
            "holding metadata.yaml)"
        )
    meta_path = bag / "metadata.yaml"
    if not meta_path.is_file():
        hint = (
            " (the recorder did not finish a single file before it stopped)"
            if (bag / ACTIVE_DIR).exists()
            else ""
        )
        raise AnalysisError(f"bag {str(bag)!r} has no metadata.yaml{hint}")
    try:
        doc = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
        info = doc["rosbag2_bagfile_information"]
        files = [str(x) for x in info["relative_file_paths"]]
        storage = info["storage_identifier"]
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise AnalysisError(
            f"bag {str(bag)!r}: metadata.yaml is not valid rosbag2 metadata: {exc}"
        ) from None
    if storage != "mcap":
        raise AnalysisError(f"bag {str(bag)!r}: storage {storage!r} is not mcap")
    truncated: list[str] = []
    for name in files:
        f = bag / Path(name).name
        if not f.is_file():
            raise AnalysisError(
                f"bag {str(bag)!r}: file {f.name} listed in metadata.yaml is missing"
            )
        size = f.stat().st_size
        with f.open("rb") as fh:
            head = fh.read(8)
            fh.seek(max(size - 8, 0))
            tail = fh.read(8)
        if head != MCAP_MAGIC:
            raise AnalysisError(f"bag {str(bag)!r}: file {f.name} is not an MCAP file")
        if size < 16 or tail != MCAP_MAGIC:
            truncated.append(f.name)
    out = dict(info)
    out[TRUNCATED_KEY] = truncated
    out[NAMESPACE_KEY] = _bag_namespace(bag, info)
    return out


def _bag_namespace(bag: Path, info: dict[str, Any]) -> str:
    """The one ROS namespace of the system the bag recorded (``/`` for none).

    Raises
    ------
    AnalysisError
        If the bag holds the topics of systems in two namespaces.
    """
    names = [
        str(e["topic_metadata"]["name"])
        for e in info.get("topics_with_message_count") or []
        if isinstance(e, dict) and isinstance(e.get("topic_metadata"), dict)
    ]
    found = {ns for n in names if (ns := canonical_topic(n)[1]) is not None}
    if len(found) > 1:
        raise AnalysisError(
            f"bag {str(bag)!r} holds the topics of systems in {len(found)} namespaces "
            f"({', '.join(sorted(found))}): record one system per bag"
        )
    return found.pop() if found else "/"


def _canonical(topic: str, namespace: str) -> str:
    """A bag's topic name -> ``TopicSpec.name`` if it is of the bag's system's namespace
    (or global), else unchanged (not one of ours: ignored by the readers)."""
    name, ns = canonical_topic(topic)
    return name if ns is None or ns == namespace else topic


def iter_messages(
    bag: Path, info: dict[str, Any], warnings: list[str], wanted: set[str] | None = None
) -> Iterator[tuple[str, bytes]]:
    """``(topic, cdr_bytes)`` of a bag in file order, salvaging what can be salvaged.

    Topics are named in the root namespace (``TopicSpec.name``) whatever namespace the
    recorded system ran in (``info[NAMESPACE_KEY]``).

    A bag whose listed files all end in an MCAP footer is read with rosbags' reader. If a
    listed file is truncated (no footer), every listed file is read as a stream instead
    and the complete chunks of the truncated one are kept (:func:`salvage_mcap`). The
    unfinished file of a killed recorder (``.active/``) is salvaged the same way. Each
    salvaged file adds a warning naming the time range it gave.

    Parameters
    ----------
    bag
        Bag directory (checked by :func:`_bag_metadata`, which gives ``info``).
    info
        Its metadata (with the truncated file names under ``TRUNCATED_KEY``).
    warnings
        Receives one line per salvaged file.
    wanted
        Topics to yield (None: all).
    """
    from rosbags.rosbag2 import Reader

    truncated = list(info.get(TRUNCATED_KEY, []))
    files = [bag / Path(str(n)).name for n in info["relative_file_paths"]]
    ns = str(info.get(NAMESPACE_KEY, "/"))
    if not truncated:
        with Reader(bag) as reader:
            names = {c.id: _canonical(c.topic, ns) for c in reader.connections}
            conns = [c for c in reader.connections if wanted is None or names[c.id] in wanted]
            for conn, _ts, raw in reader.messages(connections=conns):
                yield names[conn.id], raw
    else:
        for f in files:
            yield from _salvaged(f, f.name in truncated, warnings, wanted, ns)
    # the open file: .active/NAME_k.mcap (.active/NAME_k/NAME_k.mcap before session 5)
    stage = bag / ACTIVE_DIR
    active = sorted([*stage.glob("*.mcap"), *stage.glob("*/*.mcap")]) if stage.is_dir() else []
    for f in active:
        yield from _salvaged(f, True, warnings, wanted, ns)


def _salvaged(
    f: Path, truncated: bool, warnings: list[str], wanted: set[str] | None, ns: str
) -> Iterator[tuple[str, bytes]]:
    report = Salvage(f.name)
    for bag_topic, _ts, raw in salvage_mcap(f, report):
        topic = _canonical(bag_topic, ns)
        if wanted is None or topic in wanted:
            yield topic, raw
    if truncated or report.stopped_by:
        warnings.append(
            f"file {f.name} is truncated ({f.stat().st_size} bytes, no MCAP footer); "
            f"recovered {report.count} messages from its complete chunks, {report.time_range()}"
        )


def _metadata_topics(info: dict[str, Any]) -> dict[str, int]:
    """Topic -> message count as ``metadata.yaml`` lists them (empty if it lists none)."""
    out: dict[str, int] = {}
    ns = str(info.get(NAMESPACE_KEY, "/"))
    for entry in info.get("topics_with_message_count") or []:
        try:
            name = _canonical(str(entry["topic_metadata"]["name"]), ns)
            out[name] = int(entry["message_count"])
        except (KeyError, TypeError, ValueError):
            continue
    return out


def metadata_types(info: dict[str, Any]) -> dict[str, str]:
    """Topic (``TopicSpec.name``, namespace removed) -> message type as ``metadata.yaml``
    lists them, the current type of :mod:`dcv_control.io.topics` for a topic it does not
    list. A bag of the old layout
    names ``std_msgs/msg/Float64MultiArray`` for the state topics; the decoders of
    :mod:`dcv_control.io.wire` take either."""
    out = {t.name: t.msgtype for t in ALL_TOPICS}
    ns = str(info.get(NAMESPACE_KEY, "/"))
    for entry in info.get("topics_with_message_count") or []:
        try:
            name = _canonical(str(entry["topic_metadata"]["name"]), ns)
            out[name] = str(entry["topic_metadata"]["type"])
        except (KeyError, TypeError):
            continue
    return out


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
    info = _bag_metadata(bag)
    stream = stream if stream is not None else sys.stderr
    warnings, custom, length_m = _preamble(bag, info)
    summary_rows: list[FloatArray] = []
    force_t: list[float] = []
    force_v: list[float] = []
    truth_rows: list[FloatArray] = []
    est_t: list[float] = []
    est_head: list[FloatArray] = []
    pairer = _Pairer()
    pairs = pairer.pairs
    batches: list[wire.AccelBatch] = []
    n_summary = len(TRUTH_SUMMARY_LAYOUT)
    general = GeneralStates()
    diagnostics: dict[str, dict[str, str]] = {}

    counts = _metadata_topics(info)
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
    return Run(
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
    )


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


# --------------------------------------------------------------------------- metrics


def energy_decay_rate(t: FloatArray, energy: FloatArray) -> float | None:
    """lambda of the least-squares fit log E = log E0 - lambda t over the run's second half.

    Samples with E <= 0 are left out; None if fewer than two remain.
    """
    if t.size < 2:
        return None
    half = t[0] + 0.5 * (t[-1] - t[0])
    keep = (t >= half) & (energy > 0.0) & np.isfinite(energy)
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
    /diagnostics: ``node_faults`` (:func:`node_faults_of`).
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
        "node_faults": node_faults_of(run),
        "topics": dict(run.counts),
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
    column are used.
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
    if run.force.size == 0:
        return np.column_stack([t_truth, *cols, run.column("force")])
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


# --------------------------------------------------------------------------- plots


def _runs_label(run: Run) -> str:
    return run.path.name


def _heatmap(
    ax: Any, fig: Any, series: StateSeries, values: FloatArray, title: str, length_m: float | None
) -> None:
    top = length_m if length_m is not None else 1.0
    t0, t1 = float(series.t[0]), float(series.t[-1])
    if t1 <= t0:
        t1 = t0 + 1e-9
    vmax = float(np.nanmax(np.abs(values))) or 1.0
    im = ax.imshow(
        values.T,
        origin="lower",
        aspect="auto",
        extent=(t0, t1, 0.0, top),
        cmap="RdBu_r",
        vmin=-vmax,
        vmax=vmax,
        interpolation="nearest",
    )
    ax.set_xlabel("t (s)")
    ax.set_ylabel("depth x (m)" if length_m is not None else "x / L")
    ax.set_title(title)
    fig.colorbar(im, ax=ax, label="m/s")


class _Figures:
    """Writes the figures of one or two runs into a directory (one method per figure)."""

    def __init__(self, out: Path, runs: list[Run]) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        self.plt = plt
        self.out = out
        self.runs = runs
        self.written: list[Path] = []

    def save(self, fig: Any, name: str) -> None:
        path = self.out / name
        fig.tight_layout()
        try:
            fig.savefig(path, dpi=110)
        except OSError as exc:
            raise AnalysisError(f"cannot write figure {str(path)!r}: {exc}") from exc
        finally:
            self.plt.close(fig)
        self.written.append(path)

    def line(self, title: str, ylabel: str, series: str) -> Any:
        fig, ax = self.plt.subplots(figsize=(7, 4))
        for r in self.runs:
            ax.plot(r.column("t"), r.column(series), label=_runs_label(r), lw=1.2)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        return fig, ax

    def energy(self) -> None:
        fig, ax = self.line(
            "Cable transverse oscillation energy",
            "rho/2 ||u_t||^2 + T0/2 ||u_x||^2 (J)",
            "cable_energy",
        )
        ax.legend()
        self.save(fig, "cable_energy.png")

    def displacement(self) -> None:
        fig, ax = self.line("Payload displacement b_L(t)", "b_L (m)", "payload_displacement")
        tol = PAYLOAD_TOLERANCE_M
        ax.axhspan(-tol, tol, color="tab:green", alpha=0.12, label=f"+-{tol:g} m tolerance")
        for y in (-tol, tol):
            ax.axhline(y, color="tab:green", ls="--", lw=0.8)
        ax.legend()
        self.save(fig, "payload_displacement.png")

    def force(self) -> None:
        fig, ax = self.plt.subplots(figsize=(7, 4))
        for r in self.runs:
            if r.force.size:
                ax.plot(r.force_t, r.force, label=_runs_label(r), lw=1.0)
            else:
                ax.plot(r.column("t"), r.column("force"), label=_runs_label(r), lw=1.0)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("U (N)")
        ax.set_title("Control force U(t) at the crane")
        ax.grid(alpha=0.3)
        ax.legend()
        self.save(fig, "control_force.png")

    def velocities(self) -> None:
        fig, axes = self.plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for r in self.runs:
            axes[0].plot(r.column("t"), r.column("crane_velocity"), label=_runs_label(r), lw=1.0)
            axes[1].plot(r.column("t"), r.column("payload_velocity"), label=_runs_label(r), lw=1.0)
        axes[0].set_ylabel("X = b0' (m/s)")
        axes[0].set_title("Crane velocity X(t) and payload velocity Y(t)")
        axes[1].set_ylabel("Y = b_L' (m/s)")
        axes[1].set_xlabel("t (s)")
        for a in axes:
            a.grid(alpha=0.3)
            a.legend()
        self.save(fig, "crane_payload_velocity.png")

    def heatmaps(self, run: Run, other: Run | None) -> None:
        for hr, name in ((run, "z_w_heatmap.png"), (other, "z_w_heatmap_compare.png")):
            if hr is None or hr.truth is None or hr.truth.t.size < 1:
                continue
            fig, axes = self.plt.subplots(1, 2, figsize=(11, 4))
            label = _runs_label(hr)
            _heatmap(axes[0], fig, hr.truth, hr.truth.z, f"z(x,t) {label}", hr.length_m)
            _heatmap(axes[1], fig, hr.truth, hr.truth.w, f"w(x,t) {label}", hr.length_m)
            self.save(fig, name)

    def observer_errors(self, with_est: list[Run]) -> None:
        fig, axes = self.plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for r in with_est:
            tx, ex = observer_scalar_errors(r)
            axes[0].plot(tx, ex[:, 0], label=f"X^ - X {_runs_label(r)}", lw=1.0)
            axes[0].plot(tx, ex[:, 1], label=f"Y^ - Y {_runs_label(r)}", lw=1.0)
            if r.matched is not None and r.matched_truth is not None:
                zt = np.max(np.abs(r.matched.z - r.matched_truth.z), axis=1)
                wt = np.max(np.abs(r.matched.w - r.matched_truth.w), axis=1)
                t = r.matched.t
                axes[1].semilogy(t, np.maximum(zt, 1e-300), label=f"||z~|| {_runs_label(r)}")
                axes[1].semilogy(t, np.maximum(wt, 1e-300), label=f"||w~|| {_runs_label(r)}")
        axes[0].set_ylabel("error (m/s)")
        axes[0].set_title("Observer errors")
        axes[1].set_ylabel("max over x (m/s)")
        axes[1].set_xlabel("t (s)")
        for a in axes:
            a.grid(alpha=0.3)
            if a.get_legend_handles_labels()[0]:
                a.legend(fontsize=8)
        self.save(fig, "observer_errors.png")

    def observer_error_heatmap(self, run: Run) -> None:
        m, mt = run.matched, run.matched_truth
        if m is None or mt is None:
            return
        fig, axes = self.plt.subplots(1, 2, figsize=(11, 4))
        _heatmap(axes[0], fig, m, m.z - mt.z, "observer error z^ - z", run.length_m)
        _heatmap(axes[1], fig, m, m.w - mt.w, "observer error w^ - w", run.length_m)
        self.save(fig, "observer_error_heatmap.png")


def write_plots(run: Run, directory: str | Path, *, other: Run | None = None) -> list[Path]:
    """PNG figures of Section 6; with ``other``, both runs on the same axes.

    Files: ``cable_energy.png``, ``payload_displacement.png`` (with the +-2.5 m
    band), ``control_force.png``, ``crane_payload_velocity.png`` (X and Y),
    ``z_w_heatmap.png`` (z and w over t and x, from /dcv/truth/state; also
    ``z_w_heatmap_compare.png`` for ``other``), and when estimates exist
    ``observer_errors.png`` (X, Y, ||z~||inf, ||w~||inf) and
    ``observer_error_heatmap.png`` (z~, w~ at the truth-state times).

    Raises
    ------
    AnalysisError
        If the directory cannot be created or a run has no truth summary.
    """
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AnalysisError(f"cannot create plot directory {str(out)!r}: {exc}") from exc
    runs = [r for r in (run, other) if r is not None]
    for r in runs:
        if r.summary.shape[0] == 0:
            raise AnalysisError(f"bag {str(r.path)!r} holds no {TRUTH.name} message")
    figs = _Figures(out, runs)
    figs.energy()
    figs.displacement()
    figs.force()
    figs.velocities()
    figs.heatmaps(run, other)
    with_est = [r for r in runs if r.estimate_t.size]
    if with_est:
        figs.observer_errors(with_est)
        figs.observer_error_heatmap(run)
    return figs.written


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


# --------------------------------------------------------------------------- report


_TABLE = (
    ("control_law", "control law", ""),
    ("plant_params", "plant's own parameters (mismatch)", ""),
    ("complete", "complete run", ""),
    ("t_end_s", "end time", "s"),
    ("duration_requested_s", "duration requested", "s"),
    ("steps", "truth samples", ""),
    ("payload_displacement_final_m", "payload displacement b_L(t_end)", "m"),
    ("payload_within_tolerance", "within +-2.5 m tolerance", ""),
    ("crane_velocity_final_mps", "crane velocity X(t_end)", "m/s"),
    ("payload_velocity_final_mps", "payload velocity Y(t_end)", "m/s"),
    ("cable_energy_initial_J", "cable energy E(0)", "J"),
    ("cable_energy_final_J", "cable energy E(t_end)", "J"),
    ("energy_decay_rate_per_s", "energy decay rate lambda (2nd half)", "1/s"),
    ("payload_displacement_max_abs_after_12s_m", "max |b_L| for t >= 12 s", "m"),
    ("state_decay_rate_per_s", "state norm decay rate (fit)", "1/s"),
    ("force_max_abs_N", "max |U|", "N"),
    ("force_final_abs_N", "|U(t_end)|", "N"),
    ("observer_error_linf_final", "observer error max|.| (last)", ""),
)


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, (int, str)):
        return str(v)
    if isinstance(v, dict):
        return ", ".join(f"{k.split('.', 1)[1]} = {_fmt(x)}" for k, x in v.items()) or "-"
    return f"{v:.6g}"


def _cell(summary: dict[str, Any], key: str) -> str:
    if key == "payload_within_tolerance" and summary.get("complete") is False:
        return "incomplete"
    return _fmt(summary.get(key))


def format_table(summaries: Sequence[dict[str, Any]]) -> str:
    """The terminal table of one or more summaries (one column per run)."""
    names = [Path(s["bag"]).name for s in summaries]
    rows = [("", "", *names)]
    for key, label, unit in _TABLE:
        rows.append((label, unit, *(_cell(s, key) for s in summaries)))
    rows.append(("", "", *("" for _ in summaries)))
    topics = sorted({k for s in summaries for k in s["topics"]})
    for topic in topics:
        rows.append((f"messages {topic}", "", *(str(s["topics"].get(topic, 0)) for s in summaries)))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for r in rows:
        cells = [r[0].ljust(widths[0]), r[1].ljust(widths[1])]
        cells += [c.rjust(w) for c, w in zip(r[2:], widths[2:], strict=True)]
        lines.append("  ".join(cells).rstrip())
    return "\n".join(lines)


# --------------------------------------------------------------------------- CLI


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``dcv-analyze``."""
    p = argparse.ArgumentParser(
        prog="dcv-analyze",
        description="Summarise, export and plot a recorded DCV run (rosbag2 MCAP bag).",
    )
    p.add_argument("bag", help="bag directory (holding metadata.yaml)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--csv", metavar="FILE", help="write the resampled time series to FILE")
    p.add_argument("--plots", metavar="DIR", help="write PNG figures to DIR")
    p.add_argument("--compare", metavar="BAG2", help="second run: reported and drawn alongside")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="always show the progress bar on stderr",
    )
    bar.add_argument(
        "--no-progress", dest="progress", action="store_false", help="never show the progress bar"
    )
    return p


def command(
    argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None
) -> int:
    """Run ``dcv-analyze``; returns an exit code (message on ``err``).

    0: read and summarised; 2: a bad bag or output; 3 (:data:`EXIT_INCOMPLETE`): the run
    (the first bag) is incomplete, so its verdict is not a pass (see :func:`completeness`).
    """
    out = out if out is not None else sys.stdout
    err = err if err is not None else sys.stderr
    args = build_parser().parse_args(argv)
    try:
        run = load_run(args.bag, progress=args.progress, stream=err)
        other = load_run(args.compare, progress=args.progress, stream=err) if args.compare else None
        for r in (run, other):
            for w in r.warnings if r else []:
                err.write(f"dcv-analyze: warning: {w}\n")
        summary = summarize(run)
        other_summary = summarize(other) if other is not None else None
        if args.csv:
            n = write_csv(run, args.csv)
            err.write(f"dcv-analyze: wrote {n} rows to {args.csv}\n")
        if args.plots:
            files = write_plots(run, args.plots, other=other)
            err.write(f"dcv-analyze: wrote {len(files)} figures to {args.plots}\n")
    except AnalysisError as exc:
        err.write(f"dcv-analyze: error: {exc}\n")
        return 2
    if args.json:
        doc = dict(summary)
        if other_summary is not None:
            doc["compare"] = other_summary
        out.write(json.dumps(doc, indent=2) + "\n")
    else:
        out.write(format_table([s for s in (summary, other_summary) if s is not None]) + "\n")
    if summary["complete"] is False:
        err.write(
            f"dcv-analyze: incomplete run: {summary['incomplete_reason']}; not scored "
            f"(exit {EXIT_INCOMPLETE})\n"
        )
        return EXIT_INCOMPLETE
    return 0


def main(argv: Sequence[str] | None = None) -> None:
    """Console entry point ``dcv-analyze``."""
    sys.exit(command(argv))


if __name__ == "__main__":  # pragma: no cover
    main()
