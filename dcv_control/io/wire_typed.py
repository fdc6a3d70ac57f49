"""CDR bytes of the ``dcv_crane_msgs`` messages of the state topics, built and decoded
without ROS: ``AccelBatch``, ``ObserverEstimate``, ``ObserverPhysical``, ``TruthState``,
``TruthSummary`` (``msg_docs/topics.md``).

Packed with :mod:`struct` and numpy directly (they are on the control loop's path); a
state message is a header, for the estimate a run id, float64 fields and float64[]
fields (:class:`StateLayout`). Bags recorded before these types carry the old array
layout instead: :mod:`dcv_control.io.wire_legacy`.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from dcv_control.core.measurement import Measurement
from dcv_control.io import msg_types
from dcv_control.io.cdr import (
    CABLE_FRAME,
    PAYLOAD_FRAME,
    PLANT_FRAME,
    FloatArray,
    Packer,
    Reader,
    WireError,
    pack_header,
    seconds_to_ns,
)
from dcv_control.io.topics import TRUTH_SUMMARY_LAYOUT

__all__ = [
    "ACCEL_BATCH_TYPE",
    "ESTIMATE_PHYSICAL_TYPE",
    "ESTIMATE_TYPE",
    "STATE_LAYOUTS",
    "TRUTH_STATE_TYPE",
    "TRUTH_SUMMARY_TYPE",
    "TRUTH_TENSION_TYPE",
    "AccelBatch",
    "StateLayout",
    "StateMessage",
    "accel_batch",
    "decode_state",
    "decode_truth_summary",
    "decode_typed_accel_batch",
    "estimate",
    "estimate_physical",
    "pack_state",
    "truth_state",
    "truth_summary",
    "truth_tension",
]

#: Message types of the state topics (dcv_crane_msgs).
ACCEL_BATCH_TYPE = msg_types.msg_type("AccelBatch")
ESTIMATE_TYPE = msg_types.msg_type("ObserverEstimate")
ESTIMATE_PHYSICAL_TYPE = msg_types.msg_type("ObserverPhysical")
TRUTH_STATE_TYPE = msg_types.msg_type("TruthState")
TRUTH_TENSION_TYPE = msg_types.msg_type("TruthTension")
TRUTH_SUMMARY_TYPE = msg_types.msg_type("TruthSummary")


@dataclass(frozen=True)
class AccelBatch:
    """One control period as the plant reports it (``/dcv/payload/accel_batch``).

    ``samples[i]`` arrives at step ``k_sample + i``; ``forces[i]`` was held over step
    ``k_force + i``. ``deadline_misses`` is cumulative, ``latency_s`` NaN if no new force
    took effect, ``wall_s`` the plant's wall clock at publication, ``stamp_ns`` its
    simulation time then (the header stamp), ``run_id`` the ``dcv-run`` system's id
    (``""`` outside one; always ``""`` in a batch of the old array layout).
    """

    k_sample: int
    samples: tuple[float, ...]
    k_force: int
    forces: tuple[float, ...]
    dt: float
    deadline_misses: int = 0
    latency_s: float = math.nan
    wall_s: float = 0.0
    stamp_ns: int = 0
    run_id: str = ""
    #: the other sensors' readings that arrived during the period (the sensor seam)
    measurements: tuple[Measurement, ...] = ()


def _pack_measurements(p: Packer, measurements: Sequence[Measurement]) -> None:
    """``Measurement[] measurements``: per reading its sensor, values, variances (NaN where
    none is stated: never an empty array) and the two times."""
    p.u32(len(measurements))
    for m in measurements:
        p.string(m.sensor)
        p.seq_f64(m.value)
        p.seq_f64(m.variance or (math.nan,) * len(m.value))
        p.align(8)
        p.buf += struct.pack("<dd", m.sample_time, m.arrival_time)


def _read_measurements(r: Reader) -> tuple[Measurement, ...]:
    """The readings after the scalars; none in a batch recorded before the sensor seam
    (the message ends there)."""
    if len(r.data) - r.pos < 4:
        return ()
    out = []
    for _ in range(r.u32()):
        sensor, value, variance = r.string(), r.seq_f64().tolist(), r.seq_f64().tolist()
        r.align(8)
        sample, arrival = struct.unpack_from("<dd", r.data, r.take(16))
        stated = () if all(math.isnan(v) for v in variance) else tuple(variance)
        try:
            out.append(Measurement(sensor, sample, arrival, tuple(value), stated))
        except ValueError as exc:
            raise WireError(f"accel batch: {exc}") from None
    return tuple(out)


def accel_batch(batch: AccelBatch) -> bytes:
    """``dcv_crane_msgs/msg/AccelBatch`` CDR of ``batch`` (frame ``'payload'``)."""
    if batch.deadline_misses < 0:
        raise WireError(f"accel batch: deadline_misses = {batch.deadline_misses} is < 0")
    p = Packer()
    pack_header(p, batch.stamp_ns, PAYLOAD_FRAME)
    p.string(batch.run_id)
    p.align(8)
    p.buf += struct.pack("<q", batch.k_sample)
    p.seq_f64(batch.samples)
    p.align(8)
    p.buf += struct.pack("<q", batch.k_force)
    p.seq_f64(batch.forces)
    p.align(8)
    p.buf += struct.pack("<dQdd", batch.dt, batch.deadline_misses, batch.latency_s, batch.wall_s)
    _pack_measurements(p, batch.measurements)
    return bytes(p.buf)


def decode_typed_accel_batch(data: bytes | memoryview) -> AccelBatch:
    """``dcv_crane_msgs/msg/AccelBatch`` CDR -> :class:`AccelBatch` (the typed message only;
    either layout: :func:`dcv_control.io.wire_legacy.decode_accel_batch`)."""
    r = Reader(data, ACCEL_BATCH_TYPE)
    stamp = r.stamp()
    r.string()
    run_id = r.string()
    k_sample = r.i64()
    samples = tuple(r.seq_f64().tolist())
    k_force = r.i64()
    forces = tuple(r.seq_f64().tolist())
    r.align(8)
    dt, misses, latency, wall = struct.unpack_from("<dQdd", r.data, r.take(32))
    measurements = _read_measurements(r)
    return AccelBatch(
        k_sample,
        samples,
        k_force,
        forces,
        dt,
        int(misses),
        latency,
        wall,
        stamp,
        run_id,
        measurements,
    )


@dataclass(frozen=True)
class StateLayout:
    """Fields of a typed state message after its header: run id, float64s, float64[]s;
    the counts of the old array layout (``N`` from the first array, ``n_delay`` from the
    last one when ``n_delay``)."""

    run_id: bool
    scalars: int
    arrays: int
    n_delay: bool
    #: float64 fields after the arrays (appended later: NaN when a message has none)
    trailing: int = 0


STATE_LAYOUTS = {
    ESTIMATE_TYPE: StateLayout(run_id=True, scalars=4, arrays=3, n_delay=True, trailing=2),
    ESTIMATE_PHYSICAL_TYPE: StateLayout(run_id=False, scalars=4, arrays=3, n_delay=True),
    TRUTH_STATE_TYPE: StateLayout(run_id=False, scalars=5, arrays=2, n_delay=False),
    TRUTH_TENSION_TYPE: StateLayout(run_id=False, scalars=1, arrays=2, n_delay=False),
}


@dataclass(frozen=True)
class StateMessage:
    """A decoded ``ObserverEstimate``, ``ObserverPhysical`` or ``TruthState``.

    ``scalars`` are the float64 fields in .msg order (``t`` first), ``arrays`` the
    float64[] fields in .msg order (read-only views of the bytes).
    """

    stamp_ns: int
    frame_id: str
    run_id: str
    scalars: tuple[float, ...]
    arrays: tuple[FloatArray, ...]
    #: the float64 fields after the arrays (NaN for those a message recorded before
    #: they were appended does not carry)
    trailing: tuple[float, ...] = ()


def pack_state(
    msgtype: str,
    frame_id: str,
    run_id: str,
    scalars: Sequence[float],
    arrays: Sequence[ArrayLike],
    trailing: Sequence[float] = (),
) -> bytes:
    """A state message ``msgtype`` (:data:`STATE_LAYOUTS`): header stamped ``scalars[0]``
    (``t``, s), the run id if the type has one, the float64 fields, the float64[] fields,
    the float64 fields after them (``trailing``, NaN for those not given)."""
    layout = STATE_LAYOUTS[msgtype]
    p = Packer()
    pack_header(p, seconds_to_ns(float(scalars[0])), frame_id)
    if layout.run_id:
        p.string(run_id)
    p.f64s([float(x) for x in scalars])
    for arr in arrays:
        p.seq_f64(arr)
    if layout.trailing:
        tail = [float(x) for x in trailing][: layout.trailing]
        p.f64s(tail + [math.nan] * (layout.trailing - len(tail)))
    return bytes(p.buf)


def decode_state(msgtype: str, data: bytes | memoryview) -> StateMessage:
    """An ``ObserverEstimate``, ``ObserverPhysical`` or ``TruthState`` CDR -> its fields."""
    layout = STATE_LAYOUTS.get(msgtype)
    if layout is None:
        raise WireError(f"message type {msgtype!r} is not a dcv_crane_msgs state message")
    r = Reader(data, msgtype)
    stamp = r.stamp()
    frame = r.string()
    run_id = r.string() if layout.run_id else ""
    scalars = r.f64s(layout.scalars)
    arrays = tuple(r.seq_f64() for _ in range(layout.arrays))
    trailing: tuple[float, ...] = ()
    if layout.trailing:
        end = r.pos
        r.align(8)
        # fields appended later are absent from a message recorded before them: NaN
        rest = len(r.data) - r.pos
        present = 0 if len(r.data) <= end else layout.trailing
        if 0 < rest < 8 * layout.trailing and rest % 8 == 0:
            present = rest // 8  # whole fields only: a cut one reads as truncated
        trailing = tuple(r.f64s(present)) + (math.nan,) * (layout.trailing - present)
    return StateMessage(stamp, frame, run_id, scalars, arrays, trailing)


def truth_summary(values: ArrayLike, stamp_ns: int | None = None) -> bytes:
    """/dcv/truth/summary (``dcv_crane_msgs/msg/TruthSummary``) from rows of the values of
    TRUTH_SUMMARY_LAYOUT (in that order), one row per step (a period's rows in one
    message); stamped ``stamp_ns``, by default the last row's ``t``."""
    width = len(TRUTH_SUMMARY_LAYOUT)
    arr = np.ascontiguousarray(np.asarray(values, dtype="<f8").reshape(-1))
    if arr.size == 0 or arr.size % width:
        raise WireError(
            f"truth summary needs rows of {width} values "
            f"({', '.join(n for n, _u in TRUTH_SUMMARY_LAYOUT)}), got {arr.size}"
        )
    p = Packer()
    stamp = seconds_to_ns(float(arr[-width])) if stamp_ns is None else stamp_ns
    pack_header(p, stamp, PLANT_FRAME)
    p.u32(arr.size // width)
    p.align(8)
    p.buf += arr.tobytes()
    return bytes(p.buf)


def decode_truth_summary(data: bytes | memoryview) -> FloatArray:
    """``TruthSummary`` CDR -> its rows, shape (steps, 8) in TRUTH_SUMMARY_LAYOUT order."""
    width = len(TRUTH_SUMMARY_LAYOUT)
    r = Reader(data, TRUTH_SUMMARY_TYPE)
    r.stamp()
    r.string()
    n = r.u32()
    r.align(8)
    start = r.take(8 * width * n)
    return np.frombuffer(data, dtype="<f8", count=width * n, offset=start).reshape(n, width)


def truth_state(
    t: float,
    X: float,
    Y: float,
    b0: float,
    bL: float,
    z: ArrayLike,
    w: ArrayLike,
) -> bytes:
    """/dcv/truth/state (``TruthState``) at ``t`` (s): velocities X, Y (m/s),
    displacements b0, bL (m), Riemann variables z, w (m/s, N+1 nodes each)."""
    z_arr = np.asarray(z, dtype=np.float64).reshape(-1)
    w_arr = np.asarray(w, dtype=np.float64).reshape(-1)
    if z_arr.size != w_arr.size or z_arr.size < 2:
        raise WireError(f"truth state: z has {z_arr.size} nodes, w has {w_arr.size}")
    return pack_state(TRUTH_STATE_TYPE, PLANT_FRAME, "", (t, X, Y, b0, bL), (z_arr, w_arr))


def truth_tension(t: float, depth: ArrayLike, tension: ArrayLike) -> bytes:
    """/dcv/truth/tension (``TruthTension``) at ``t`` (s): the nodes' still-water depth
    below the crane (m) and their tension (N)."""
    d = np.asarray(depth, dtype=np.float64).reshape(-1)
    T = np.asarray(tension, dtype=np.float64).reshape(-1)
    if d.size != T.size or d.size < 2:
        raise WireError(f"truth tension: depth has {d.size} nodes, tension has {T.size}")
    return pack_state(TRUTH_TENSION_TYPE, PLANT_FRAME, "", (t,), (d, T))


def estimate(
    t: float,
    X: float,
    Y: float,
    bL: float,
    z: ArrayLike,
    w: ArrayLike,
    v: ArrayLike,
    *,
    run_id: str = "",
    bL_variance: float = math.nan,
    b0: float = math.nan,
) -> bytes:
    """/dcv/observer/state (``ObserverEstimate``) at ``t`` (s): X^, Y^ (m/s), b_L^ (m),
    z^, w^ (m/s, N+1 nodes each), delay line v^ (m/s, n_delay+1 cells); ``run_id`` of the
    ``dcv-run`` system; ``bL_variance`` Var b_L^ (m^2, NaN: the estimator states none);
    ``b0`` the crane position (m, NaN: none)."""
    z_arr = np.asarray(z, dtype=np.float64).reshape(-1)
    w_arr = np.asarray(w, dtype=np.float64).reshape(-1)
    v_arr = np.asarray(v, dtype=np.float64).reshape(-1)
    if z_arr.size != w_arr.size or z_arr.size < 2 or v_arr.size < 1:
        raise WireError(f"estimate: z has {z_arr.size} nodes, w {w_arr.size}, v {v_arr.size}")
    return pack_state(
        ESTIMATE_TYPE, CABLE_FRAME, run_id, (t, X, Y, bL), (z_arr, w_arr, v_arr), (bL_variance, b0)
    )


def estimate_physical(
    t: float,
    X: float,
    Y: float,
    bL: float,
    u_t: ArrayLike,
    u_x: ArrayLike,
    v: ArrayLike,
) -> bytes:
    """/dcv/observer/physical (``ObserverPhysical``) at ``t`` (s): X^, Y^ (m/s), b_L^ (m),
    cable velocity u_t^ (m/s) and slope u_x^ (-) at N+1 nodes, delay line v^ (m/s)."""
    arrays = [np.asarray(a, dtype=np.float64).reshape(-1) for a in (u_t, u_x, v)]
    if arrays[0].size != arrays[1].size or arrays[0].size < 2 or arrays[2].size < 1:
        raise WireError(
            f"physical estimate: u_t has {arrays[0].size} nodes, u_x {arrays[1].size}, "
            f"v {arrays[2].size}"
        )
    return pack_state(ESTIMATE_PHYSICAL_TYPE, CABLE_FRAME, "", (t, X, Y, bL), arrays)
