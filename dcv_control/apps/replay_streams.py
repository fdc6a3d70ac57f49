"""The recorded streams a replay runs on: a bag's accelerometer samples and applied
forces, one per step of the recorded grid (:func:`read_streams`), and its ``custom_data``
(:func:`read_custom_data`), read with :mod:`dcv_control.io.bag_reader`."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.replay_params import ReplayError
from dcv_control.core.config import (
    Scenario,
)
from dcv_control.io import topics, wire
from dcv_control.io.bag_reader import AnalysisError, bag_metadata, iter_messages, metadata_types

__all__ = ["RecordedStreams", "read_custom_data", "read_streams", "step_of"]

FloatArray = NDArray[np.float64]


@dataclass
class RecordedStreams:
    """The measurement and force streams of a bag, one entry per step k = 0..K-1.

    Attributes
    ----------
    accel : a_k, ``linear_acceleration.x`` of the Imu stamped t_k - tau (m/s^2).
    force : U_k, ``force.x`` of the wrench stamped t_k (N); NaN where the bag has none.
    estimate_steps : steps at which the bag holds an ``/dcv/observer/state`` message.
    custom : the bag's ``custom_data``.
    warnings : notes (streams of different lengths, unclean bag...).
    """

    accel: FloatArray
    force: FloatArray
    estimate_steps: set[int]
    custom: dict[str, Any]
    warnings: list[str] = field(default_factory=list)


def _checked_metadata(bag: Path) -> dict[str, Any]:
    """The bag's metadata, checked like ``dcv-analyze`` does (ReplayError if bad)."""
    try:
        return bag_metadata(bag)
    except AnalysisError as exc:
        raise ReplayError(str(exc)) from None


def read_custom_data(bag: str | os.PathLike[str]) -> dict[str, Any]:
    """``custom_data`` of a bag's ``metadata.yaml`` (checked like ``dcv-analyze`` does)."""
    info = _checked_metadata(Path(bag))
    custom = info.get("custom_data") or {}
    return dict(custom) if isinstance(custom, dict) else {}


def step_of(ns: int, dt_ns: float) -> int:
    return round(ns / dt_ns)


def _contiguous(steps: dict[int, float], what: str, bag: Path) -> int:
    """Number of steps 0..K-1 present without a gap."""
    k = 0
    while k in steps:
        k += 1
    extra = [s for s in steps if s >= k]
    if extra:
        raise ReplayError(
            f"bag {str(bag)!r}: {what} has a gap: step {k} is missing, "
            f"{len(extra)} later samples follow"
        )
    return k


def _add_batch(
    batch: wire.AccelBatch, accel: dict[int, float], applied: dict[int, float], bag: Path
) -> None:
    """The samples and applied forces of one batch into the per-step maps."""
    for i, a in enumerate(batch.samples):
        k = batch.k_sample + i
        if k in accel:
            raise ReplayError(
                f"bag {str(bag)!r}: {topics.ACCEL_BATCH.name} has two samples at step {k}"
            )
        accel[k] = a
    for i, u in enumerate(batch.forces):
        applied[batch.k_force + i] = u


def read_streams(bag: str | os.PathLike[str], scenario: Scenario) -> RecordedStreams:
    """Read the accelerometer and force streams of ``bag`` onto the grid of ``scenario``.

    Steps come from the header stamps: k = round((stamp + tau - t_0) / dt) for the Imu,
    k = round((stamp - t_0) / dt) for the wrench (tau, dt of the grid, t_0 its
    ``sim.start_time``, as the runner stamps them);
    a ``/dcv/payload/accel_batch`` gives its steps explicitly. The force stream is the
    force applied over each step (the batches' forces) if the bag has batches, else the
    recorded ``/dcv/crane/force`` (one per step in bags made before the control period).

    Raises
    ------
    ReplayError
        If the bag cannot be read, lacks either stream, or a stream has duplicate or
        missing steps.
    """
    path = Path(bag)
    custom = read_custom_data(path)
    grid = scenario.grid
    dt_ns = grid.dt * wire.NS_PER_S
    start_ns = wire.seconds_to_ns(scenario.sim.start_time)
    tau_ns = wire.seconds_to_ns(grid.tau) - start_ns  # stamps count from the run's start
    accel: dict[int, float] = {}
    force: dict[int, float] = {}
    applied: dict[int, float] = {}
    est_steps: set[int] = set()
    warnings: list[str] = []
    wanted = {topics.ACCEL.name, topics.ACCEL_BATCH.name, topics.FORCE.name, topics.ESTIMATE.name}
    topic = ""
    info = _checked_metadata(path)
    types = metadata_types(info)
    try:
        for topic, raw in iter_messages(path, info, warnings, wanted):
            if topic == topics.ACCEL.name:
                sample = wire.decode_imu(raw)
                k = step_of(sample.stamp_ns + tau_ns, dt_ns)
                if k in accel:
                    raise ReplayError(f"bag {str(path)!r}: {topic} has two samples at step {k}")
                accel[k] = sample.accel_x
            elif topic == topics.ACCEL_BATCH.name:
                _add_batch(wire.decode_accel_batch(raw, types[topic]), accel, applied, path)
            elif topic == topics.FORCE.name:
                stamp, fx = wire.decode_wrench(raw)
                k = step_of(stamp - start_ns, dt_ns)
                if k in force:
                    raise ReplayError(f"bag {str(path)!r}: {topic} has two forces at step {k}")
                force[k] = fx
            else:
                data = wire.layout_vector(types[topic], raw)
                if data.size:
                    est_steps.add(round((float(data[0]) - scenario.sim.start_time) / grid.dt))
    except ReplayError:
        raise
    except wire.WireError as exc:
        raise ReplayError(f"bag {str(path)!r}: corrupt {topic} message: {exc}") from exc
    except Exception as exc:  # rosbags ReaderError, OSError ...
        raise ReplayError(f"bag {str(path)!r} cannot be read: {type(exc).__name__}: {exc}") from exc
    if applied:
        force = applied
    if not accel:
        raise ReplayError(
            f"bag {str(path)!r} has no {topics.ACCEL.name} messages: nothing to replay"
        )
    if not force:
        raise ReplayError(
            f"bag {str(path)!r} has no {topics.FORCE.name} messages: replay needs the "
            "recorded force stream (to advance the observer and to compare with)"
        )
    n_delay = grid.n_delay
    if accel and min(accel) == n_delay and not any(k < n_delay for k in accel):
        accel.update(dict.fromkeys(range(n_delay), 0.0))  # Imu: nothing taken before t = 0
    K = _contiguous(accel, topics.ACCEL.name, path)
    if K == 0:
        raise ReplayError(f"bag {str(path)!r}: {topics.ACCEL.name} does not start at step 0")
    missing = [k for k in range(K) if k not in force]
    if missing:
        shown = ", ".join(str(k) for k in missing[:5]) + (", ..." if len(missing) > 5 else "")
        warnings.append(
            f"{topics.FORCE.name} lacks {len(missing)} of {K} steps ({shown}): there the "
            "observer is advanced with the replayed force and the step is not compared"
        )
    later = sum(1 for k in force if not 0 <= k < K)
    if later:
        warnings.append(
            f"{later} {topics.FORCE.name} messages after the last accelerometer step are ignored"
        )
    return RecordedStreams(
        accel=np.array([accel[k] for k in range(K)], dtype=np.float64),
        force=np.array([force.get(k, math.nan) for k in range(K)], dtype=np.float64),
        estimate_steps={k for k in est_steps if 0 <= k < K},
        custom=custom,
        warnings=warnings,
    )
