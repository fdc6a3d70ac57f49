"""The old array layout of the state topics: ``std_msgs/msg/Float64MultiArray`` CDR, and
the readers that take either layout.

Bags recorded before the ``dcv_crane_msgs`` types carry ``Float64MultiArray`` messages
with the array layouts of :mod:`dcv_control.io.topics` on the state topics. The decoders
here take the message type a bag names (:data:`LEGACY_ARRAY_TYPE` or the typed one) and
give the same result for both: :func:`decode_accel_batch` an
:class:`~dcv_control.io.wire_typed.AccelBatch`, :func:`layout_vector` the values in the
array layout the readers index; :func:`from_layout_vector` rewrites an old message as
the typed one.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from dcv_control.io.cdr import CABLE_FRAME, PLANT_FRAME, FloatArray, Packer, Reader, WireError
from dcv_control.io.topics import ACCEL_BATCH_HEADER
from dcv_control.io.wire_typed import (
    ACCEL_BATCH_TYPE,
    STATE_LAYOUTS,
    TRUTH_STATE_TYPE,
    TRUTH_SUMMARY_TYPE,
    AccelBatch,
    accel_batch,
    decode_state,
    decode_truth_summary,
    decode_typed_accel_batch,
    pack_state,
    truth_summary,
)

__all__ = [
    "LEGACY_ARRAY_TYPE",
    "batch_from_vector",
    "decode_accel_batch",
    "decode_float64_array",
    "float64_array",
    "from_layout_vector",
    "layout_vector",
]

#: The type of the same topics in bags recorded before dcv_crane_msgs.
LEGACY_ARRAY_TYPE = "std_msgs/msg/Float64MultiArray"


def float64_array(data: ArrayLike, label: str = "") -> bytes:
    """std_msgs/msg/Float64MultiArray (the state topics of old bags): one dimension ``label``
    of size = stride = len(data)."""
    arr = np.ascontiguousarray(np.asarray(data, dtype="<f8").reshape(-1))
    n = int(arr.size)
    p = Packer()
    p.u32(1)  # layout.dim: one dimension
    p.string(label)
    p.u32(n)  # size
    p.u32(n)  # stride
    p.u32(0)  # data_offset
    p.u32(n)
    p.align(8)  # rmw_fastrtps aligns the float64 sequence even when it is empty
    return bytes(p.buf) + arr.tobytes()


def decode_float64_array(data: bytes | memoryview) -> tuple[str, FloatArray]:
    """Float64MultiArray CDR -> ``(label of the first dimension, data)`` (a read-only view)."""
    r = Reader(data, "std_msgs/msg/Float64MultiArray")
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
    return decode_typed_accel_batch(data)


def _check_type(msgtype: str, expected: str) -> None:
    if msgtype != expected:
        raise WireError(f"message type {msgtype!r}: expected {expected} or {LEGACY_ARRAY_TYPE}")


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
    if STATE_LAYOUTS[msgtype].n_delay:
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
        layout = STATE_LAYOUTS.get(msgtype)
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
        return pack_state(msgtype, frame, "", scalars, arrays)
    except (IndexError, ValueError) as exc:
        if isinstance(exc, WireError):
            raise
        raise WireError(f"{msgtype}: cannot convert an old-layout vector: {exc}") from exc
