"""CDR bytes of the standard ROS 2 messages of the DCV topics, built and decoded without
ROS: Clock, Imu, WrenchStamped, DiagnosticArray, ParameterEvent, and any message through
the rosbags typestore.

Clock, Imu and WrenchStamped are on the control loop's path and packed with
:mod:`struct` directly; so are DiagnosticArray (once per second in every node) and
ParameterEvent. :func:`decode` and :func:`canonical` go through the rosbags typestore
(``Stores.ROS2_JAZZY`` plus the ``dcv_crane_msgs`` types registered from their ``.msg``
text, :mod:`dcv_control.io.msg_types`). The accelerometer has no sample taken before
``t = 0``; its signal reaches the ship at ``t = tau`` and reads 0 before (the observer
takes that as known, ``observer_node``).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

from dcv_control.io import msg_types
from dcv_control.io.cdr import (
    CDR_HEADER,
    CRANE_FRAME,
    PAYLOAD_FRAME,
    Packer,
    Reader,
    SizedPacker,
    WireError,
    pack_header,
    split_stamp,
)

__all__ = [
    "DIAG_ERROR",
    "DIAG_OK",
    "DIAG_STALE",
    "DIAG_WARN",
    "PARAMETER_BOOL",
    "PARAMETER_BOOL_ARRAY",
    "PARAMETER_BYTE_ARRAY",
    "PARAMETER_DOUBLE",
    "PARAMETER_DOUBLE_ARRAY",
    "PARAMETER_INTEGER",
    "PARAMETER_INTEGER_ARRAY",
    "PARAMETER_NOT_SET",
    "PARAMETER_STRING",
    "PARAMETER_STRING_ARRAY",
    "DiagnosticStatus",
    "ImuSample",
    "ParameterInput",
    "ParameterScalar",
    "canonical",
    "clock",
    "decode",
    "decode_clock",
    "decode_imu",
    "decode_parameter_event_node",
    "decode_wrench",
    "decode_wrench_frame",
    "diagnostic_array",
    "imu",
    "parameter_event",
    "typestore",
    "wrench",
]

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
    p = Packer()
    pack_header(p, stamp_ns, frame_id)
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
    p = Packer()
    pack_header(p, stamp_ns, frame_id)
    p.f64s([float(force_x), 0.0, 0.0, 0.0, 0.0, 0.0])
    return bytes(p.buf)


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
    p = Packer()
    pack_header(p, stamp_ns, "")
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


def _pack_parameter(p: SizedPacker, name: str, value: ParameterInput) -> None:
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
    p = SizedPacker()
    p.stamp(stamp_ns)
    p.string(node)
    for group in (new or {}, changed or {}, dict.fromkeys(deleted)):
        p.u32(len(group))
        for name, value in group.items():
            _pack_parameter(p, name, value)
    return p.finish()


def decode_clock(data: bytes | memoryview) -> int:
    """Clock CDR -> simulation time (ns)."""
    return Reader(data, "rosgraph_msgs/msg/Clock").stamp()


def decode_header_stamp(data: bytes | memoryview, msgtype: str) -> int:
    """The ``header.stamp`` (ns) of any message whose first field is a ``std_msgs/Header``."""
    return Reader(data, msgtype).stamp()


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
    r = Reader(data, "rcl_interfaces/msg/ParameterEvent")
    r.stamp()
    return r.string()


def decode_imu(data: bytes | memoryview) -> ImuSample:
    """Imu CDR -> stamp, frame, linear_acceleration.x and its variance."""
    r = Reader(data, "sensor_msgs/msg/Imu")
    stamp = r.stamp()
    frame = r.string()
    v = r.f64s(4 + 9 + 3 + 9 + 3 + 9)
    return ImuSample(stamp, frame, v[25], v[28])


def decode_wrench_frame(data: bytes | memoryview) -> tuple[int, str, float]:
    """WrenchStamped CDR -> ``(stamp_ns, frame_id, force.x)``."""
    r = Reader(data, "geometry_msgs/msg/WrenchStamped")
    stamp = r.stamp()
    frame = r.string()
    return stamp, frame, r.f64s(1)[0]


def decode_wrench(data: bytes | memoryview) -> tuple[int, float]:
    """WrenchStamped CDR -> ``(stamp_ns, force.x)``."""
    r = Reader(data, "geometry_msgs/msg/WrenchStamped")
    stamp = r.stamp()
    r.string()
    return stamp, r.f64s(1)[0]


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
