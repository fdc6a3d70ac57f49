"""CDR primitives of the DCV messages: the encapsulation header, stamps, frame ids, and
the append-only encoder and the cursor the builders and the fast decoders share.

Encoding is little-endian plain CDR (encapsulation header ``00 01 00 00``), the
format rmw_fastrtps and rmw_cyclonedds put on the wire and rosbag2 records; alignment
is relative to the end of the 4-byte header, and the padding is zeroed (rclpy leaves it
uninitialised; :func:`dcv_control.io.wire.canonical` zeroes it in any message).

Stamps are integer nanoseconds (``stamp_ns``) of simulation time. No message is stamped
before ``t = 0`` (``rclpy.time.Time.from_msg`` and rclcpp tools refuse ``sec < 0``): the
encoders refuse a negative stamp (:class:`WireError`). The decoders still read
``sec < 0`` with ``0 <= nanosec < 1e9`` from older bags.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CABLE_FRAME",
    "CDR_HEADER",
    "CRANE_FRAME",
    "NS_PER_S",
    "PAYLOAD_FRAME",
    "PLANT_FRAME",
    "RUN_SEPARATOR",
    "FloatArray",
    "Packer",
    "Reader",
    "SizedPacker",
    "WireError",
    "join_stamp",
    "pack_header",
    "seconds_to_ns",
    "split_frame",
    "split_stamp",
    "tagged_frame",
]

FloatArray = NDArray[np.float64]

#: CDR little-endian encapsulation header.
CDR_HEADER = b"\x00\x01\x00\x00"
NS_PER_S = 1_000_000_000

#: Frame ids of topics.py.
PAYLOAD_FRAME = "payload"
CRANE_FRAME = "crane"
CABLE_FRAME = "cable"
PLANT_FRAME = "plant"

#: Separates a frame id from the run id a ``dcv-run`` system carries in it
#: (``payload@3f9c0a7e12b4d5c6``); a frame without it belongs to no particular run.
RUN_SEPARATOR = "@"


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


class Packer:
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


def pack_header(p: Packer, stamp_ns: int, frame_id: str) -> None:
    """Append a std_msgs/Header: the stamp (ns of simulation time) and ``frame_id``."""
    p.stamp(stamp_ns)
    p.string(frame_id)


class SizedPacker(Packer):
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


# --------------------------------------------------------------------------- decoding


class Reader:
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


# --------------------------------------------------------------------------- frames


def tagged_frame(frame_id: str, run_id: str) -> str:
    """``frame_id`` carrying ``run_id`` (``'payload@<run_id>'``; ``frame_id`` if no run id)."""
    return f"{frame_id}{RUN_SEPARATOR}{run_id}" if run_id else frame_id


def split_frame(frame_id: str) -> tuple[str, str]:
    """``'payload@<run_id>'`` -> ``('payload', '<run_id>')``; ``('payload', '')`` untagged."""
    base, _sep, run_id = frame_id.partition(RUN_SEPARATOR)
    return base, run_id
