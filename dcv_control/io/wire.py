"""CDR bytes of every DCV topic, built and decoded without ROS.

The offline runner writes bags through these builders; the ROS nodes publish the
same bytes (``Publisher.publish`` of serialised bytes) and hand the recorder the
bytes they receive. ``test/test_wire.py`` checks that rclpy's serialisation and
these builders agree byte for byte except in CDR alignment padding, which rclpy
leaves uninitialised (garbage that changes from call to call) and these builders
zero, as rosbags does; :func:`canonical` zeroes the padding of any message.

Encoding is little-endian plain CDR (encapsulation header ``00 01 00 00``), the
format rmw_fastrtps and rmw_cyclonedds put on the wire and rosbag2 records. The
hot messages (Clock, Imu, WrenchStamped and the ``dcv_crane_msgs`` types) are
packed with :mod:`struct` and numpy directly; DiagnosticArray and ParameterEvent
go through the rosbags typestore (``Stores.ROS2_JAZZY`` plus the ``dcv_crane_msgs``
types registered from their ``.msg`` text, :mod:`dcv_control.io.msg_types`).

Stamps are integer nanoseconds (``stamp_ns``) of simulation time. No message is stamped
before ``t = 0`` (``rclpy.time.Time.from_msg`` and rclcpp tools refuse ``sec < 0``): the
encoders refuse a negative stamp (:class:`WireError`). The accelerometer has no sample
taken before ``t = 0``; its signal reaches the ship at ``t = tau`` and reads 0 before
(the observer takes that as known, ``observer_node``). The decoders still read
``sec < 0`` with ``0 <= nanosec < 1e9`` from older bags.

Typed messages and the old array layout
---------------------------------------
The state topics are ``dcv_crane_msgs`` messages (``AccelBatch``, ``ObserverEstimate``,
``ObserverPhysical``, ``TruthState``, ``TruthSummary``; ``msg_docs/topics.md``). Bags
recorded before them carry ``std_msgs/msg/Float64MultiArray`` with the array layouts of
:mod:`dcv_control.io.topics`; the decoders take the message type a bag names
(:data:`LEGACY_ARRAY_TYPE` or the typed one) and give the same result for both:
:func:`decode_accel_batch` an :class:`AccelBatch`, :func:`layout_vector` the values in
the array layout the readers index.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dcv_control.io import msg_types
from dcv_control.io.topics import ACCEL_BATCH_HEADER, TRUTH_SUMMARY_LAYOUT

FloatArray = NDArray[np.float64]

#: CDR little-endian encapsulation header.
CDR_HEADER = b"\x00\x01\x00\x00"
NS_PER_S = 1_000_000_000

#: Frame ids of topics.py.
PAYLOAD_FRAME = "payload"
CRANE_FRAME = "crane"
CABLE_FRAME = "cable"
PLANT_FRAME = "plant"

#: Message types of the state topics (dcv_crane_msgs).
ACCEL_BATCH_TYPE = msg_types.msg_type("AccelBatch")
ESTIMATE_TYPE = msg_types.msg_type("ObserverEstimate")
ESTIMATE_PHYSICAL_TYPE = msg_types.msg_type("ObserverPhysical")
TRUTH_STATE_TYPE = msg_types.msg_type("TruthState")
TRUTH_SUMMARY_TYPE = msg_types.msg_type("TruthSummary")
#: The type of the same topics in bags recorded before dcv_crane_msgs.
LEGACY_ARRAY_TYPE = "std_msgs/msg/Float64MultiArray"

#: Separates a frame id from the run id a ``dcv-run`` system carries in it
#: (``payload@3f9c0a7e12b4d5c6``); a frame without it belongs to no particular run.
RUN_SEPARATOR = "@"

#: DiagnosticStatus levels.
DIAG_OK, DIAG_WARN, DIAG_ERROR, DIAG_STALE = 0, 1, 2, 3

#: rcl_interfaces/msg/ParameterType values.
PARAMETER_NOT_SET = 0
PARAMETER_BOOL = 1
PARAMETER_INTEGER = 2
PARAMETER_DOUBLE = 3
PARAMETER_STRING = 4
PARAMETER_BYTE_ARRAY = 5
PARAMETER_BOOL_ARRAY = 6
PARAMETER_INTEGER_ARRAY = 7
PARAMETER_DOUBLE_ARRAY = 8
PARAMETER_STRING_ARRAY = 9


class WireError(ValueError):
    """CDR bytes do not hold the message they should, or a builder got a bad value."""


# --------------------------------------------------------------------------- time


def seconds_to_ns(t: float) -> int:
    """Seconds (float) to integer nanoseconds, rounded to the nearest ns."""
    if not math.isfinite(t):
        raise WireError(f"time {t!r} s is not finite")
    return round(t * NS_PER_S)


def split_stamp(stamp_ns: int) -> tuple[int, int]:
    """Integer ns >= 0 -> ``(sec, nanosec)`` of builtin_interfaces/Time.

    Raises
    ------
    WireError
        If the stamp is before ``t = 0`` or does not fit (int32 sec).
    """
    if stamp_ns < 0:
        raise WireError(
            f"stamp {stamp_ns} ns is before t = 0: no message is stamped before the run starts"
        )
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    if not sec < 2**31:
        raise WireError(f"stamp {stamp_ns} ns does not fit builtin_interfaces/Time (int32 sec)")
    return sec, nanosec


def join_stamp(sec: int, nanosec: int) -> int:
    """``(sec, nanosec)`` -> integer ns."""
    return sec * NS_PER_S + nanosec


# --------------------------------------------------------------------------- packing


class _Packer:
    """Append-only CDR encoder (alignment relative to the end of the 4-byte header)."""

    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray(CDR_HEADER)

    def align(self, n: int) -> None:
        pad = (-(len(self.buf) - 4)) % n
        if pad:
            self.buf += b"\x00" * pad

    def u32(self, v: int) -> None:
        self.align(4)
        self.buf += struct.pack("<I", v)

    def stamp(self, stamp_ns: int) -> None:
        self.align(4)
        self.buf += struct.pack("<iI", *split_stamp(stamp_ns))

    def string(self, s: str) -> None:
        raw = s.encode()
        self.u32(len(raw) + 1)
        self.buf += raw + b"\x00"

    def f64s(self, values: Sequence[float]) -> None:
        self.align(8)
        self.buf += struct.pack(f"<{len(values)}d", *values)

    def seq_f64(self, values: ArrayLike) -> None:
        """``float64[]``: the length, then the values 8-aligned (aligned also when empty,
        as rmw_fastrtps does)."""
        arr = np.ascontiguousarray(np.asarray(values, dtype="<f8").reshape(-1))
        self.u32(int(arr.size))
        self.align(8)
        self.buf += arr.tobytes()


def _header(p: _Packer, stamp_ns: int, frame_id: str) -> None:
    p.stamp(stamp_ns)
    p.string(frame_id)


def clock(stamp_ns: int) -> bytes:
    """rosgraph_msgs/msg/Clock for simulation time ``stamp_ns``."""
    return CDR_HEADER + struct.pack("<iI", *split_stamp(stamp_ns))


def _cov(first: float) -> list[float]:
    return [float(first)] + [0.0] * 8


def imu(
    stamp_ns: int,
    accel_x: float,
    *,
    accel_variance: float = 0.0,
    frame_id: str = PAYLOAD_FRAME,
) -> bytes:
    """sensor_msgs/msg/Imu of the delayed payload accelerometer (topics.ACCEL).

    Parameters
    ----------
    stamp_ns
        When the sample was taken, ``t_k - tau`` (ns).
    accel_x
        ``b_L''(t_k - tau)`` in m/s^2, written to ``linear_acceleration.x``.
    accel_variance
        Noise variance (m^2/s^4), written to ``linear_acceleration_covariance[0]``.
    frame_id
        Header frame (``'payload'``).

    Returns
    -------
    bytes
        CDR bytes; orientation is the identity quaternion and
        ``orientation_covariance[0] = angular_velocity_covariance[0] = -1`` (unused).
    """
    p = _Packer()
    _header(p, stamp_ns, frame_id)
    p.f64s(
        [
            *(0.0, 0.0, 0.0, 1.0),  # orientation (x, y, z, w)
            *_cov(-1.0),
            *(0.0, 0.0, 0.0),  # angular_velocity
            *_cov(-1.0),
            *(float(accel_x), 0.0, 0.0),
            *_cov(accel_variance),
        ]
    )
    return bytes(p.buf)


def wrench(stamp_ns: int, force_x: float, *, frame_id: str = CRANE_FRAME) -> bytes:
    """geometry_msgs/msg/WrenchStamped of the crane force U (N) in ``wrench.force.x``."""
    p = _Packer()
    _header(p, stamp_ns, frame_id)
    p.f64s([float(force_x), 0.0, 0.0, 0.0, 0.0, 0.0])
    return bytes(p.buf)


def float64_array(data: ArrayLike, label: str = "") -> bytes:
    """std_msgs/msg/Float64MultiArray (the state topics of old bags): one dimension ``label``
    of size = stride = len(data)."""
    arr = np.ascontiguousarray(np.asarray(data, dtype="<f8").reshape(-1))
    n = int(arr.size)
    p = _Packer()
    p.u32(1)  # layout.dim: one dimension
    p.string(label)
    p.u32(n)  # size
    p.u32(n)  # stride
    p.u32(0)  # data_offset
    p.u32(n)
    p.align(8)  # rmw_fastrtps aligns the float64 sequence even when it is empty
    return bytes(p.buf) + arr.tobytes()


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


def accel_batch(batch: AccelBatch) -> bytes:
    """``dcv_crane_msgs/msg/AccelBatch`` CDR of ``batch`` (frame ``'payload'``)."""
    if batch.deadline_misses < 0:
        raise WireError(f"accel batch: deadline_misses = {batch.deadline_misses} is < 0")
    p = _Packer()
    _header(p, batch.stamp_ns, PAYLOAD_FRAME)
    p.string(batch.run_id)
    p.align(8)
    p.buf += struct.pack("<q", batch.k_sample)
    p.seq_f64(batch.samples)
    p.align(8)
    p.buf += struct.pack("<q", batch.k_force)
    p.seq_f64(batch.forces)
    p.align(8)
    p.buf += struct.pack("<dQdd", batch.dt, batch.deadline_misses, batch.latency_s, batch.wall_s)
    return bytes(p.buf)


def batch_from_vector(v: FloatArray, what: str = "accel batch") -> AccelBatch:
    """The :class:`AccelBatch` of an old-layout /dcv/payload/accel_batch data vector
    (``topics.ACCEL_BATCH_LAYOUT``; WireError if the lengths do not add up or an index is
    not a whole number)."""
    nh = len(ACCEL_BATCH_HEADER)
    if v.size < nh:
        raise WireError(f"{what}: {v.size} values, the header alone has {nh}")
    head = v[:nh].tolist()
    ints = [head[0], head[1], head[2], head[3], head[5]]
    if not all(math.isfinite(x) and x == int(x) for x in ints) or head[1] < 0 or head[3] < 0:
        raise WireError(f"{what}: header {head[:6]} has a non-integer index or count")
    ns, nf = int(head[1]), int(head[3])
    if v.size != nh + ns + nf:
        raise WireError(f"{what}: {v.size} values, expected {nh} + {ns} + {nf}")
    return AccelBatch(
        k_sample=int(head[0]),
        samples=tuple(v[nh : nh + ns].tolist()),
        k_force=int(head[2]),
        forces=tuple(v[nh + ns :].tolist()),
        dt=float(head[4]),
        deadline_misses=int(head[5]),
        latency_s=float(head[6]),
        wall_s=float(head[7]),
    )


def decode_accel_batch(data: bytes | memoryview, msgtype: str = ACCEL_BATCH_TYPE) -> AccelBatch:
    """/dcv/payload/accel_batch CDR -> :class:`AccelBatch`.

    Parameters
    ----------
    data
        The CDR bytes.
    msgtype
        The type the bag or the publisher names: ``dcv_crane_msgs/msg/AccelBatch`` or the
        old layout's :data:`LEGACY_ARRAY_TYPE`.
    """
    if msgtype == LEGACY_ARRAY_TYPE:
        _label, v = decode_float64_array(data)
        return batch_from_vector(v)
    _check_type(msgtype, ACCEL_BATCH_TYPE)
    r = _Reader(data, ACCEL_BATCH_TYPE)
    stamp = r.stamp()
    r.string()
    run_id = r.string()
    k_sample = r.i64()
    samples = tuple(r.seq_f64().tolist())
    k_force = r.i64()
    forces = tuple(r.seq_f64().tolist())
    r.align(8)
    dt, misses, latency, wall = struct.unpack_from("<dQdd", r.data, r.take(32))
    return AccelBatch(
        k_sample, samples, k_force, forces, dt, int(misses), latency, wall, stamp, run_id
    )


def _check_type(msgtype: str, expected: str) -> None:
    if msgtype != expected:
        raise WireError(f"message type {msgtype!r}: expected {expected} or {LEGACY_ARRAY_TYPE}")


@dataclass(frozen=True)
class _StateLayout:
    """Fields of a typed state message after its header: run id, float64s, float64[]s;
    the counts of the old array layout (``N`` from the first array, ``n_delay`` from the
    last one when ``n_delay``)."""

    run_id: bool
    scalars: int
    arrays: int
    n_delay: bool


_STATE_LAYOUTS = {
    ESTIMATE_TYPE: _StateLayout(run_id=True, scalars=4, arrays=3, n_delay=True),
    ESTIMATE_PHYSICAL_TYPE: _StateLayout(run_id=False, scalars=4, arrays=3, n_delay=True),
    TRUTH_STATE_TYPE: _StateLayout(run_id=False, scalars=5, arrays=2, n_delay=False),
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


def _state(
    msgtype: str,
    frame_id: str,
    run_id: str,
    scalars: Sequence[float],
    arrays: Sequence[ArrayLike],
) -> bytes:
    layout = _STATE_LAYOUTS[msgtype]
    p = _Packer()
    _header(p, seconds_to_ns(float(scalars[0])), frame_id)
    if layout.run_id:
        p.string(run_id)
    p.f64s([float(x) for x in scalars])
    for arr in arrays:
        p.seq_f64(arr)
    return bytes(p.buf)


def decode_state(msgtype: str, data: bytes | memoryview) -> StateMessage:
    """An ``ObserverEstimate``, ``ObserverPhysical`` or ``TruthState`` CDR -> its fields."""
    layout = _STATE_LAYOUTS.get(msgtype)
    if layout is None:
        raise WireError(f"message type {msgtype!r} is not a dcv_crane_msgs state message")
    r = _Reader(data, msgtype)
    stamp = r.stamp()
    frame = r.string()
    run_id = r.string() if layout.run_id else ""
    scalars = r.f64s(layout.scalars)
    arrays = tuple(r.seq_f64() for _ in range(layout.arrays))
    return StateMessage(stamp, frame, run_id, scalars, arrays)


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
    p = _Packer()
    stamp = seconds_to_ns(float(arr[-width])) if stamp_ns is None else stamp_ns
    _header(p, stamp, PLANT_FRAME)
    p.u32(arr.size // width)
    p.align(8)
    p.buf += arr.tobytes()
    return bytes(p.buf)


def decode_truth_summary(data: bytes | memoryview) -> FloatArray:
    """``TruthSummary`` CDR -> its rows, shape (steps, 8) in TRUTH_SUMMARY_LAYOUT order."""
    width = len(TRUTH_SUMMARY_LAYOUT)
    r = _Reader(data, TRUTH_SUMMARY_TYPE)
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
    return _state(TRUTH_STATE_TYPE, PLANT_FRAME, "", (t, X, Y, b0, bL), (z_arr, w_arr))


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
) -> bytes:
    """/dcv/observer/state (``ObserverEstimate``) at ``t`` (s): X^, Y^ (m/s), b_L^ (m),
    z^, w^ (m/s, N+1 nodes each), delay line v^ (m/s, n_delay+1 cells); ``run_id`` of the
    ``dcv-run`` system."""
    z_arr = np.asarray(z, dtype=np.float64).reshape(-1)
    w_arr = np.asarray(w, dtype=np.float64).reshape(-1)
    v_arr = np.asarray(v, dtype=np.float64).reshape(-1)
    if z_arr.size != w_arr.size or z_arr.size < 2 or v_arr.size < 1:
        raise WireError(f"estimate: z has {z_arr.size} nodes, w {w_arr.size}, v {v_arr.size}")
    return _state(ESTIMATE_TYPE, CABLE_FRAME, run_id, (t, X, Y, bL), (z_arr, w_arr, v_arr))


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
    return _state(ESTIMATE_PHYSICAL_TYPE, CABLE_FRAME, "", (t, X, Y, bL), arrays)


def layout_vector(msgtype: str, data: bytes | memoryview) -> FloatArray:
    """The values of a state topic in its array layout (:mod:`dcv_control.io.topics`).

    ``ObserverEstimate`` -> ``[t, X, Y, bL, N, n_delay, z.., w.., v..]``, ``ObserverPhysical``
    -> ``[t, X, Y, bL, N, n_delay, u_t.., u_x.., v..]``, ``TruthState`` -> ``[t, X, Y, b0,
    bL, N, z.., w..]``, ``TruthSummary`` -> its rows, flattened; a message of the old
    layout (:data:`LEGACY_ARRAY_TYPE`) -> its data as it is. What the readers index.
    """
    if msgtype == LEGACY_ARRAY_TYPE:
        return decode_float64_array(data)[1]
    if msgtype == TRUTH_SUMMARY_TYPE:
        return decode_truth_summary(data).reshape(-1)
    msg = decode_state(msgtype, data)
    counts = [msg.arrays[0].size - 1]
    if _STATE_LAYOUTS[msgtype].n_delay:
        counts.append(msg.arrays[-1].size - 1)
    return np.concatenate([np.asarray(msg.scalars + tuple(counts), dtype=np.float64), *msg.arrays])


def from_layout_vector(msgtype: str, v: FloatArray, stamp_ns: int = 0) -> bytes:
    """The typed message ``msgtype`` of a vector in its array layout (the inverse of
    :func:`layout_vector`): what a message of an old bag becomes when it is rewritten.
    ``stamp_ns`` stamps an ``AccelBatch`` (the old layout has no stamp)."""
    try:
        if msgtype == ACCEL_BATCH_TYPE:
            return accel_batch(replace(batch_from_vector(v), stamp_ns=stamp_ns))
        if msgtype == TRUTH_SUMMARY_TYPE:
            return truth_summary(v)
        layout = _STATE_LAYOUTS.get(msgtype)
        if layout is None:
            raise WireError(f"message type {msgtype!r} has no array layout")
        n1 = int(v[layout.scalars]) + 1
        head = layout.scalars + (2 if layout.n_delay else 1)
        if v.size < head + 2 * n1 + (1 if layout.n_delay else 0):
            raise WireError(f"{msgtype}: {v.size} values do not hold N + 1 = {n1} nodes")
        arrays = [v[head : head + n1], v[head + n1 : head + 2 * n1]]
        if layout.n_delay:
            arrays.append(v[head + 2 * n1 :])
        scalars = [float(x) for x in v[: layout.scalars]]
        frame = PLANT_FRAME if msgtype == TRUTH_STATE_TYPE else CABLE_FRAME
        return _state(msgtype, frame, "", scalars, arrays)
    except (IndexError, ValueError) as exc:
        if isinstance(exc, WireError):
            raise
        raise WireError(f"{msgtype}: cannot convert an old-layout vector: {exc}") from exc


# --------------------------------------------------------------------------- typestore


@cache
def typestore() -> Any:
    """The rosbags typestore of ROS 2 Jazzy plus the ``dcv_crane_msgs`` types (cached)."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    msg_types.register(ts)
    return ts


def _time(stamp_ns: int) -> Any:
    sec, nanosec = split_stamp(stamp_ns)
    return typestore().types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


@dataclass(frozen=True)
class DiagnosticStatus:
    """One entry of /diagnostics: a node's level, message and counters."""

    name: str
    level: int = DIAG_OK
    message: str = ""
    hardware_id: str = ""
    values: Mapping[str, str] | None = None


def diagnostic_array(stamp_ns: int, statuses: Sequence[DiagnosticStatus]) -> bytes:
    """diagnostic_msgs/msg/DiagnosticArray with one DiagnosticStatus per node.

    Packed directly (about 20 us for 26 values; rclpy's conversion of the same message
    took 0.5 ms, once per second in every node, on the control loop's path).
    """
    p = _Packer()
    _header(p, stamp_ns, "")
    p.u32(len(statuses))
    for st in statuses:
        if not 0 <= st.level <= 3:
            raise WireError(f"diagnostic level {st.level} of {st.name!r} is not 0..3")
        p.buf.append(st.level)  # byte: no alignment
        p.string(st.name)
        p.string(st.message)
        p.string(st.hardware_id)
        values = st.values or {}
        p.u32(len(values))
        for key, value in values.items():
            p.string(str(key))
            p.string(str(value))
    return bytes(p.buf)


ParameterScalar = bool | int | float | str
ParameterInput = ParameterScalar | Sequence[Any] | None


class _SizedPacker(_Packer):
    """CDR encoder that also tracks rmw_fastrtps' serialised-size estimate.

    rmw_fastrtps sizes its buffer with ``get_serialized_size``, which aligns an
    *empty* sequence of 8-byte primitives to 8 although nothing is written; the
    serialised message is that long, the tail left uninitialised. This packer
    writes the same content and pads the tail with zeros to the same length.
    """

    __slots__ = ("est",)

    def __init__(self) -> None:
        super().__init__()
        self.est = 4

    def align(self, n: int) -> None:
        super().align(n)
        self.est += (-(self.est - 4)) % n

    def raw(self, data: bytes) -> None:
        self.buf += data
        self.est += len(data)

    def u32(self, v: int) -> None:
        self.align(4)
        self.raw(struct.pack("<I", v))

    def stamp(self, stamp_ns: int) -> None:
        self.align(4)
        self.raw(struct.pack("<iI", *split_stamp(stamp_ns)))

    def string(self, s: str) -> None:
        data = s.encode()
        self.u32(len(data) + 1)
        self.raw(data + b"\x00")

    def seq8(self, fmt: str, values: Sequence[Any]) -> None:
        """Sequence of 8-byte primitives (``q`` int64, ``d`` float64)."""
        self.u32(len(values))
        if values:
            self.align(8)
            self.raw(struct.pack(f"<{len(values)}{fmt}", *values))
        else:
            self.est += (-(self.est - 4)) % 8

    def finish(self) -> bytes:
        return bytes(self.buf) + b"\x00" * max(self.est - len(self.buf), 0)


def _parameter_kind(name: str, value: ParameterInput) -> tuple[int, list[Any]]:
    """ParameterType and the value as a list (scalars as a one-element list)."""
    if value is None:
        return PARAMETER_NOT_SET, []
    if isinstance(value, bool):
        return PARAMETER_BOOL, [value]
    if isinstance(value, int):
        return PARAMETER_INTEGER, [value]
    if isinstance(value, float):
        return PARAMETER_DOUBLE, [value]
    if isinstance(value, str):
        return PARAMETER_STRING, [value]
    if isinstance(value, (bytes, bytearray)):
        return PARAMETER_BYTE_ARRAY, list(value)
    items = list(value)
    if items and all(isinstance(x, bool) for x in items):
        return PARAMETER_BOOL_ARRAY, items
    if items and all(isinstance(x, int) and not isinstance(x, bool) for x in items):
        return PARAMETER_INTEGER_ARRAY, items
    if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in items):
        return PARAMETER_DOUBLE_ARRAY, [float(x) for x in items]
    if all(isinstance(x, str) for x in items):
        return PARAMETER_STRING_ARRAY, items
    raise WireError(f"parameter {name!r}: unsupported value {value!r}")


def _pack_parameter(p: _SizedPacker, name: str, value: ParameterInput) -> None:
    kind, items = _parameter_kind(name, value)
    p.string(name)
    p.raw(bytes([kind, 1 if kind == PARAMETER_BOOL and items[0] else 0]))  # type, bool_value
    p.align(8)
    p.raw(struct.pack("<q", items[0] if kind == PARAMETER_INTEGER else 0))
    p.raw(struct.pack("<d", items[0] if kind == PARAMETER_DOUBLE else 0.0))
    p.string(items[0] if kind == PARAMETER_STRING else "")
    byte_items = items if kind == PARAMETER_BYTE_ARRAY else []
    p.u32(len(byte_items))
    p.raw(bytes(byte_items))
    bool_items = items if kind == PARAMETER_BOOL_ARRAY else []
    p.u32(len(bool_items))
    p.raw(bytes(1 if x else 0 for x in bool_items))
    p.seq8("q", items if kind == PARAMETER_INTEGER_ARRAY else [])
    p.seq8("d", items if kind == PARAMETER_DOUBLE_ARRAY else [])
    string_items = items if kind == PARAMETER_STRING_ARRAY else []
    p.u32(len(string_items))
    for x in string_items:
        p.string(x)


def parameter_event(
    stamp_ns: int,
    node: str,
    *,
    new: Mapping[str, ParameterInput] | None = None,
    changed: Mapping[str, ParameterInput] | None = None,
    deleted: Sequence[str] = (),
) -> bytes:
    """rcl_interfaces/msg/ParameterEvent: declarations (``new``), changes, deletions of ``node``.

    Values map to ParameterValue types: bool, int (int64), float (double), str,
    bytes, and lists of bool, int, float or str. The length equals rclpy's,
    including the zero tail rmw_fastrtps adds for empty int64/double arrays
    (which rosbags' ``deserialize_cdr`` refuses as a size mismatch; :func:`decode`
    accepts it).
    """
    p = _SizedPacker()
    p.stamp(stamp_ns)
    p.string(node)
    for group in (new or {}, changed or {}, dict.fromkeys(deleted)):
        p.u32(len(group))
        for name, value in group.items():
            _pack_parameter(p, name, value)
    return p.finish()


# --------------------------------------------------------------------------- decoding


class _Reader:
    """Minimal CDR cursor used by the fast decoders."""

    __slots__ = ("data", "pos", "what")

    def __init__(self, data: bytes | memoryview, what: str) -> None:
        self.data = data
        self.what = what
        if len(data) < 4 or bytes(data[:2]) != b"\x00\x01":
            raise WireError(f"{what}: not little-endian CDR (header {bytes(data[:4])!r})")
        self.pos = 4

    def align(self, n: int) -> None:
        self.pos += (-(self.pos - 4)) % n

    def take(self, n: int) -> int:
        start = self.pos
        self.pos += n
        if self.pos > len(self.data):
            raise WireError(
                f"{self.what}: truncated at byte {start} ({len(self.data)} bytes, {n} more needed)"
            )
        return start

    def u32(self) -> int:
        self.align(4)
        (v,) = struct.unpack_from("<I", self.data, self.take(4))
        return int(v)

    def stamp(self) -> int:
        self.align(4)
        sec, nanosec = struct.unpack_from("<iI", self.data, self.take(8))
        return join_stamp(int(sec), int(nanosec))

    def string(self) -> str:
        n = self.u32()
        start = self.take(n)
        return bytes(self.data[start : start + max(n - 1, 0)]).decode()

    def f64s(self, n: int) -> tuple[float, ...]:
        self.align(8)
        return struct.unpack_from(f"<{n}d", self.data, self.take(8 * n))

    def i64(self) -> int:
        self.align(8)
        (v,) = struct.unpack_from("<q", self.data, self.take(8))
        return int(v)

    def seq_f64(self) -> FloatArray:
        """``float64[]`` as a read-only view of the bytes."""
        n = self.u32()
        if n == 0:
            return np.zeros(0)
        self.align(8)
        return np.frombuffer(self.data, dtype="<f8", count=n, offset=self.take(8 * n))


def decode_clock(data: bytes | memoryview) -> int:
    """Clock CDR -> simulation time (ns)."""
    return _Reader(data, "rosgraph_msgs/msg/Clock").stamp()


@dataclass(frozen=True)
class ImuSample:
    """Decoded accelerometer message."""

    stamp_ns: int
    frame_id: str
    accel_x: float
    accel_variance: float


def decode_parameter_event_node(data: bytes | memoryview) -> str:
    """The fully qualified node name of an rcl_interfaces/msg/ParameterEvent
    (e.g. ``/ship1/controller``)."""
    r = _Reader(data, "rcl_interfaces/msg/ParameterEvent")
    r.stamp()
    return r.string()


def decode_imu(data: bytes | memoryview) -> ImuSample:
    """Imu CDR -> stamp, frame, linear_acceleration.x and its variance."""
    r = _Reader(data, "sensor_msgs/msg/Imu")
    stamp = r.stamp()
    frame = r.string()
    v = r.f64s(4 + 9 + 3 + 9 + 3 + 9)
    return ImuSample(stamp, frame, v[25], v[28])


def tagged_frame(frame_id: str, run_id: str) -> str:
    """``frame_id`` carrying ``run_id`` (``'payload@<run_id>'``; ``frame_id`` if no run id)."""
    return f"{frame_id}{RUN_SEPARATOR}{run_id}" if run_id else frame_id


def split_frame(frame_id: str) -> tuple[str, str]:
    """``'payload@<run_id>'`` -> ``('payload', '<run_id>')``; ``('payload', '')`` untagged."""
    base, _sep, run_id = frame_id.partition(RUN_SEPARATOR)
    return base, run_id


def decode_wrench_frame(data: bytes | memoryview) -> tuple[int, str, float]:
    """WrenchStamped CDR -> ``(stamp_ns, frame_id, force.x)``."""
    r = _Reader(data, "geometry_msgs/msg/WrenchStamped")
    stamp = r.stamp()
    frame = r.string()
    return stamp, frame, r.f64s(1)[0]


def decode_wrench(data: bytes | memoryview) -> tuple[int, float]:
    """WrenchStamped CDR -> ``(stamp_ns, force.x)``."""
    r = _Reader(data, "geometry_msgs/msg/WrenchStamped")
    stamp = r.stamp()
    r.string()
    return stamp, r.f64s(1)[0]


def decode_float64_array(data: bytes | memoryview) -> tuple[str, FloatArray]:
    """Float64MultiArray CDR -> ``(label of the first dimension, data)`` (a read-only view)."""
    r = _Reader(data, "std_msgs/msg/Float64MultiArray")
    ndim = r.u32()
    label = ""
    for i in range(ndim):
        lab = r.string()
        r.u32()
        r.u32()
        if i == 0:
            label = lab
    r.u32()  # data_offset
    n = r.u32()
    if n:
        r.align(8)
    start = min(r.pos, len(data)) if n == 0 else r.take(8 * n)
    return label, np.frombuffer(data, dtype="<f8", count=n, offset=start)


def canonical(msgtype: str, data: bytes | memoryview) -> bytes:
    """Re-serialise ``data`` with zero alignment padding (rosbags' and these builders' bytes).

    rclpy (rmw_fastrtps) leaves its alignment padding bytes uninitialised, so its
    bytes equal these builders' everywhere except in the padding; ``canonical``
    of rclpy's bytes equals the builders' bytes exactly.
    """
    ts = typestore()
    return bytes(ts.serialize_cdr(decode(msgtype, data), msgtype))


def decode(msgtype: str, data: bytes | memoryview) -> Any:
    """Any message -> the rosbags typestore object (for inspection and tests)."""
    ts = typestore()
    raw = bytes(data)
    if len(raw) < 4 or raw[:2] != b"\x00\x01":
        raise WireError(f"{msgtype}: not little-endian CDR (header {raw[:4]!r})")
    try:
        msgdef = ts.get_msgdef(msgtype)
        # like Typestore.deserialize_cdr, minus its check that at most 3 bytes are
        # left over: rmw_fastrtps' messages may end in a longer uninitialised tail
        message, _pos = msgdef.deserialize_cdr_le(raw[4:], 0, msgdef.cls, ts)
    except Exception as exc:  # rosbags raises several types on bad bytes
        raise WireError(f"{msgtype}: cannot deserialise {len(raw)} bytes: {exc}") from exc
    return message
