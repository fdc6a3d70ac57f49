"""The cable as shapes: ``visualization_msgs/MarkerArray`` and ``tf2_msgs/TFMessage`` CDR.

Pure builders (arrays in, CDR bytes out) and their decoders, no ROS import: the offline
runner writes these bytes to its bags, plant_sim and the observer publish them, the live
view (:mod:`dcv_control.apps.live`) streams them, ``dcv-analyze --animate`` reads them
back. ``docs/visualisation.md`` describes the scene.

The scene (frame ``world``, metres)
-----------------------------------
x is the lateral direction of the model's displacement u, z points up, the sea surface
is z = 0: the crane sits at ``(s b0, 0, 0)``, cable node j at ``(s u(x_j), 0, -x_j)``, the
payload at ``(s b_L, 0, -L)``, the target zone (``|b_L| <= 2.5 m``) is a box on the seabed
below it. Only lateral positions are multiplied by the lateral scale ``s``
(``viz.lateral_scale``): a 1000 m cable swinging 5 m is a straight line at true scale.
The shapes of crane and payload have symbolic sizes (fractions of L), not their true
ones. Every MarkerArray also holds a text marker stating the scale.

The cable's shape
-----------------
The line runs through the grid nodes, thinned to at most 256 points by a whole stride of
nodes, first and last node kept (:func:`line_nodes`; all N + 1 nodes of a grid of at
most 255 cells). Its lateral shape comes from
the Riemann variables: the slope u_x = (w - z)/(2c), integrated by the trapezoid rule
along the cable (:func:`cable_shape`). The truth knows both ends: the integral starts at
u(0) = b0 and its closure error at x = L is spread linearly so that u(L) = b_L. The
closure error is mostly a constant the initial data carry: the paper's z(x, 0), w(x, 0)
have a slope whose integral, 4 L/(pi c) = 2.6 m with Table 1, is not the initial u = 0.
The observer has no crane displacement: its integral is anchored at the payload, u(L) =
b_L^, and its top end is the crane position it implies.

An estimator with a variance gives a 2-sigma band: two more lines at u +- 2 sigma
(``sigma`` of :func:`cable_markers`; the observer has none yet).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dcv_control.core.config import Scenario
from dcv_control.core.model import PAYLOAD_TOLERANCE_M
from dcv_control.io.wire import CDR_HEADER, WireError, split_stamp

__all__ = [
    "ARROW",
    "CUBE",
    "CYLINDER",
    "DELETE",
    "LINE_STRIP",
    "MARKER_ARRAY_TYPE",
    "MAX_LINE_POINTS",
    "SPHERE",
    "TEXT",
    "TF_TYPE",
    "TOLERANCE_M",
    "WORLD_FRAME",
    "CableScene",
    "CableView",
    "Marker",
    "cable_markers",
    "cable_shape",
    "decode_marker_array",
    "decode_transforms",
    "estimate_cable",
    "line_nodes",
    "marker_array",
    "tf_of_truth_cable",
    "transforms",
    "truth_cable",
    "truth_tf",
]

MARKER_ARRAY_TYPE = "visualization_msgs/msg/MarkerArray"
TF_TYPE = "tf2_msgs/msg/TFMessage"
WORLD_FRAME = "world"
#: The payload's target zone: |b_L| within this (m) at the end of the run.
TOLERANCE_M = PAYLOAD_TOLERANCE_M

# visualization_msgs/Marker types and actions
ARROW, CUBE, SPHERE, CYLINDER, LINE_STRIP, TEXT = 0, 1, 2, 3, 4, 9
ADD, DELETE = 0, 2

FloatArray = NDArray[np.float64]
RGBA = tuple[float, float, float, float]

#: Marker ids within a namespace (stable: each message replaces the last one's shapes).
ID_CABLE, ID_PAYLOAD, ID_CRANE, ID_TARGET, ID_CURRENT, ID_LABEL, ID_BAND_LO, ID_BAND_HI = range(8)
#: Colours of the two namespaces: cable, payload and crane.
COLOURS: dict[str, RGBA] = {"truth": (0.15, 0.45, 1.0, 1.0), "estimate": (1.0, 0.55, 0.0, 1.0)}
TARGET_COLOUR: RGBA = (0.1, 0.8, 0.2, 0.5)
CURRENT_COLOUR: RGBA = (0.0, 0.8, 0.9, 1.0)
#: Points of a cable line at most (thinned by whole strides of nodes, :func:`line_nodes`):
#: a LINE_STRIP of every node of a 2000-cell grid would double a bag's size and draw
#: nothing a 256-point line does not.
MAX_LINE_POINTS = 256
#: The current arrow: metres of arrow per m/s of surface current, drawn at this depth / L.
CURRENT_ARROW_M_PER_MPS = 50.0
CURRENT_DEPTH_FRACTION = 0.15


class MarkerError(WireError):
    """A builder got arrays of the wrong shape or a bad scale."""


@dataclass(frozen=True)
class Marker:
    """One ``visualization_msgs/Marker`` (the fields the scene uses).

    ``position`` (m, frame ``world``), ``size`` (the Marker's ``scale``, m), ``colour``
    (RGBA in [0, 1]), ``points`` ((n, 3), m; LINE_STRIP and ARROW), ``text``.
    """

    ns: str
    id: int
    type: int
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    size: tuple[float, float, float] = (1.0, 1.0, 1.0)
    colour: RGBA = (1.0, 1.0, 1.0, 1.0)
    points: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    text: str = ""
    action: int = ADD


@dataclass(frozen=True)
class CableView:
    """How the scene is drawn: ``lateral_scale`` s (-, > 0), cable length L (m), the
    payload's target zone half-width (m)."""

    lateral_scale: float
    length: float
    tolerance: float = TOLERANCE_M

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lateral_scale) and self.lateral_scale > 0.0):
            raise MarkerError(f"viz.lateral_scale = {self.lateral_scale!r} must be > 0")
        if not (math.isfinite(self.length) and self.length > 0.0):
            raise MarkerError(f"cable length = {self.length!r} m must be > 0")


def cable_shape(
    z: ArrayLike,
    w: ArrayLike,
    wave_speed: float,
    length: float,
    *,
    top: float | None = None,
    bottom: float | None = None,
) -> FloatArray:
    """u(x_j) (m) on the N + 1 nodes x_j = j L / N from the Riemann variables (m/s).

    u_x = (w - z)/(2c) integrated by the trapezoid rule: from u(0) = ``top``; with
    ``bottom`` too, the closure error at x = L is spread linearly so that u(L) =
    ``bottom``; with ``bottom`` alone, anchored at u(L) = ``bottom``.

    Raises
    ------
    MarkerError
        If z and w differ in shape or have fewer than 2 nodes, or neither end is given.
    """
    zz = np.asarray(z, dtype=np.float64).reshape(-1)
    ww = np.asarray(w, dtype=np.float64).reshape(-1)
    if zz.shape != ww.shape or zz.size < 2:
        raise MarkerError(f"z ({zz.size}) and w ({ww.size}) must be the same N + 1 >= 2 nodes")
    slope = (ww - zz) / (2.0 * wave_speed)
    dx = length / (zz.size - 1)
    rise = np.concatenate(([0.0], np.cumsum(0.5 * dx * (slope[1:] + slope[:-1]))))
    if top is not None:
        u: FloatArray = top + rise
        if bottom is not None:
            u += (bottom - u[-1]) * np.linspace(0.0, 1.0, u.size)
        return u
    if bottom is None:
        raise MarkerError("cable_shape needs top (u(0)) or bottom (u(L))")
    anchored: FloatArray = bottom - rise[-1] + rise
    return anchored


def line_nodes(n_nodes: int) -> NDArray[np.intp]:
    """The nodes a line is drawn through: every ``ceil((n - 1)/(MAX_LINE_POINTS - 1))``-th
    of the ``n_nodes`` and the last, so at most :data:`MAX_LINE_POINTS` points, all of
    them when ``n_nodes <= MAX_LINE_POINTS``."""
    stride = max(1, -(-(n_nodes - 1) // (MAX_LINE_POINTS - 1)))
    idx = np.arange(0, n_nodes, stride)
    return idx if idx[-1] == n_nodes - 1 else np.append(idx, n_nodes - 1)


def _line(view: CableView, u: FloatArray) -> FloatArray:
    idx = line_nodes(u.size)
    pts = np.zeros((idx.size, 3))
    pts[:, 0] = view.lateral_scale * u[idx]
    pts[:, 2] = -view.length / (u.size - 1) * idx
    return pts


def cable_markers(
    view: CableView,
    kind: str,
    u: ArrayLike,
    *,
    current: float = math.nan,
    sigma: ArrayLike | None = None,
) -> list[Marker]:
    """The shapes of one cable: line, payload, crane; for ``kind = 'truth'`` also the
    target zone, the scale label and the current arrow (``current``: surface current in
    m/s; NaN = no current, the arrow is deleted); ``sigma`` (m, per node): the 2-sigma band.

    Raises
    ------
    MarkerError
        If ``kind`` is not 'truth' or 'estimate', or sigma's shape is not u's.
    """
    if kind not in COLOURS:
        raise MarkerError(f"kind = {kind!r} must be one of {sorted(COLOURS)}")
    uu = np.asarray(u, dtype=np.float64).reshape(-1)
    s, L, colour = view.lateral_scale, view.length, COLOURS[kind]
    line_width = 0.004 * L
    out = [
        Marker(kind, ID_CABLE, LINE_STRIP, size=(line_width, 0, 0), colour=colour,
               points=_line(view, uu)),
        Marker(kind, ID_PAYLOAD, SPHERE, (s * uu[-1], 0.0, -L), (0.02 * L,) * 3, colour),
        Marker(kind, ID_CRANE, CUBE, (s * uu[0], 0.0, 0.01 * L), (0.08 * L, 0.03 * L, 0.02 * L),
               colour),
    ]  # fmt: skip
    if sigma is not None:
        sg = np.asarray(sigma, dtype=np.float64).reshape(-1)
        if sg.shape != uu.shape:
            raise MarkerError(f"sigma has {sg.size} nodes, u has {uu.size}")
        faint = (*colour[:3], 0.4)
        for mid, sign in ((ID_BAND_LO, -2.0), (ID_BAND_HI, 2.0)):
            pts = _line(view, uu + sign * sg)
            out.append(Marker(kind, mid, LINE_STRIP, size=(0.5 * line_width, 0, 0),
                              colour=faint, points=pts))  # fmt: skip
    if kind == "truth":
        out += _truth_extras(view, current)
    return out


def _truth_extras(view: CableView, current: float) -> list[Marker]:
    s, L = view.lateral_scale, view.length
    zone = (2.0 * view.tolerance * s, 0.05 * L, 0.005 * L)
    label = f"lateral displacement x{s:g} (viz.lateral_scale); target zone +-{view.tolerance:g} m"
    out = [
        Marker("truth", ID_TARGET, CUBE, (0.0, 0.0, -1.02 * L), zone, TARGET_COLOUR),
        Marker("truth", ID_LABEL, TEXT, (0.0, 0.0, 0.08 * L), (0, 0, 0.025 * L),
               (1.0, 1.0, 1.0, 1.0), text=label),
    ]  # fmt: skip
    if math.isfinite(current):
        depth = -CURRENT_DEPTH_FRACTION * L
        x0 = -0.3 * L
        pts = np.array([[x0, 0.0, depth], [x0 + CURRENT_ARROW_M_PER_MPS * current, 0.0, depth]])
        size = (0.006 * L, 0.015 * L, 0.02 * L)
        out.append(Marker("truth", ID_CURRENT, ARROW, size=size, colour=CURRENT_COLOUR,
                          points=pts, text=f"current {current:.3g} m/s"))  # fmt: skip
    else:
        out.append(Marker("truth", ID_CURRENT, ARROW, action=DELETE))
    return out


# --------------------------------------------------------------------------- encoding


class _Packer:
    """Little-endian CDR writer (alignment relative to the end of the 4-byte header)."""

    __slots__ = ("buf",)

    def __init__(self) -> None:
        self.buf = bytearray(CDR_HEADER)

    def align(self, n: int) -> None:
        self.buf += b"\x00" * ((-(len(self.buf) - 4)) % n)

    def pack(self, align: int, fmt: str, *values: float | int) -> None:
        self.align(align)
        self.buf += struct.pack("<" + fmt, *values)

    def string(self, s: str) -> None:
        raw = s.encode()
        self.pack(4, "I", len(raw) + 1)
        self.buf += raw + b"\x00"

    def header(self, stamp_ns: int, frame_id: str) -> None:
        self.pack(4, "iI", *split_stamp(stamp_ns))
        self.string(frame_id)


def _pack_marker(p: _Packer, stamp_ns: int, m: Marker) -> None:
    p.header(stamp_ns, WORLD_FRAME)
    p.string(m.ns)
    p.pack(4, "iii", m.id, m.type, m.action)
    p.pack(8, "7d", *m.position, 0.0, 0.0, 0.0, 1.0)  # pose: position, identity orientation
    p.pack(8, "3d", *m.size)
    p.pack(4, "4f", *m.colour)
    p.pack(4, "iI?", 0, 0, False)  # lifetime 0 (forever; replaced by id), frame_locked
    pts = np.ascontiguousarray(m.points, dtype="<f8")
    p.pack(4, "I", len(pts))
    if len(pts):
        p.align(8)
        p.buf += pts.tobytes()
    p.pack(4, "I", 0)  # colors
    p.string("")  # texture_resource
    p.header(0, "")  # texture: sensor_msgs/CompressedImage
    p.string("")
    p.pack(4, "I", 0)
    p.pack(4, "I", 0)  # uv_coordinates
    p.string(m.text)
    p.string("")  # mesh_resource
    p.string("")  # mesh_file: filename, data
    p.pack(4, "I", 0)
    p.pack(1, "?", False)  # mesh_use_embedded_materials


def marker_array(stamp_ns: int, markers: Sequence[Marker]) -> bytes:
    """``visualization_msgs/MarkerArray`` CDR of ``markers``, each stamped ``stamp_ns``
    (simulation time, ns >= 0) in frame ``world``."""
    p = _Packer()
    p.pack(4, "I", len(markers))
    for m in markers:
        _pack_marker(p, stamp_ns, m)
    return bytes(p.buf)


def transforms(stamp_ns: int, frames: Sequence[tuple[str, tuple[float, float, float]]]) -> bytes:
    """``tf2_msgs/TFMessage`` CDR: each ``(child_frame_id, translation in m)`` a child of
    ``world`` with the identity rotation, stamped ``stamp_ns``."""
    p = _Packer()
    p.pack(4, "I", len(frames))
    for child, xyz in frames:
        p.header(stamp_ns, WORLD_FRAME)
        p.string(child)
        p.pack(8, "7d", *xyz, 0.0, 0.0, 0.0, 1.0)
    return bytes(p.buf)


# --------------------------------------------------------------------------- decoding


class _Reader:
    __slots__ = ("data", "pos")

    def __init__(self, data: bytes | memoryview, what: str) -> None:
        if len(data) < 4 or bytes(data[:2]) != b"\x00\x01":
            raise WireError(f"{what}: not little-endian CDR (header {bytes(data[:4])!r})")
        self.data, self.pos = data, 4

    def unpack(self, align: int, fmt: str) -> tuple[float | int, ...]:
        self.pos += (-(self.pos - 4)) % align
        start, self.pos = self.pos, self.pos + struct.calcsize("<" + fmt)
        if self.pos > len(self.data):
            raise WireError(f"marker CDR truncated at byte {start} of {len(self.data)}")
        return struct.unpack_from("<" + fmt, self.data, start)

    def count(self, item_size: int) -> int:
        n = int(self.unpack(4, "I")[0])
        if n * item_size > len(self.data) - self.pos:
            raise WireError(f"marker CDR: a sequence of {n} items overruns the message")
        return n

    def string(self) -> str:
        n = self.count(1)
        start, self.pos = self.pos, self.pos + n
        return bytes(self.data[start : start + max(n - 1, 0)]).decode()

    def skip(self, item_size: int, align: int = 1) -> None:
        """Skip a sequence of items of ``item_size`` bytes (aligned to ``align``)."""
        n = self.count(item_size)
        if n:
            self.pos += (-(self.pos - 4)) % align
        self.pos += n * item_size


def _read_marker(r: _Reader) -> tuple[int, Marker]:
    sec, nsec = r.unpack(4, "iI")
    r.string()
    ns = r.string()
    mid, mtype, action = (int(v) for v in r.unpack(4, "iii"))
    pose = r.unpack(8, "7d")
    size = r.unpack(8, "3d")
    colour = r.unpack(4, "4f")
    r.unpack(4, "iI?")
    n = r.count(24)
    pts = np.zeros((0, 3))
    if n:
        r.pos += (-(r.pos - 4)) % 8
        pts = np.frombuffer(r.data, "<f8", 3 * n, r.pos).reshape(n, 3).copy()
        r.pos += 24 * n
    r.skip(16, 4)  # colors
    r.string()
    r.unpack(4, "iI")
    r.string()
    r.string()
    r.skip(1)
    r.skip(8, 4)  # uv_coordinates
    text = r.string()
    r.string()
    r.string()
    r.skip(1)
    r.unpack(1, "?")
    stamp = int(sec) * 1_000_000_000 + int(nsec)
    marker = Marker(ns, mid, mtype, tuple(float(v) for v in pose[:3]),  # type: ignore[arg-type]
                    tuple(float(v) for v in size), tuple(float(v) for v in colour),  # type: ignore[arg-type]
                    pts, text, action)  # fmt: skip
    return stamp, marker


def decode_marker_array(data: bytes | memoryview) -> tuple[int, list[Marker]]:
    """MarkerArray CDR -> (the first marker's stamp in ns, or 0 if empty; the markers).

    Raises
    ------
    WireError
        If the bytes are not a MarkerArray (truncated, not CDR).
    """
    r = _Reader(data, MARKER_ARRAY_TYPE)
    out: list[Marker] = []
    stamps: list[int] = []
    for _ in range(r.count(1)):
        stamp, marker = _read_marker(r)
        stamps.append(stamp)
        out.append(marker)
    return (stamps[0] if stamps else 0), out


def decode_transforms(data: bytes | memoryview) -> dict[str, tuple[float, float, float]]:
    """TFMessage CDR -> child frame -> translation (m)."""
    r = _Reader(data, TF_TYPE)
    out: dict[str, tuple[float, float, float]] = {}
    for _ in range(r.count(1)):
        r.unpack(4, "iI")
        r.string()
        child = r.string()
        x, y, z = r.unpack(8, "7d")[:3]
        out[child] = (float(x), float(y), float(z))
    return out


# --------------------------------------------------------------------------- the scene


def truth_cable(
    view: CableView,
    stamp_ns: int,
    z: ArrayLike,
    w: ArrayLike,
    wave_speed: float,
    b0: float,
    b_L: float,
    current: float = math.nan,
) -> bytes:
    """``/dcv/truth/cable``: the plant's cable (u(0) = b0, u(L) = b_L; z, w in m/s), the
    target zone, the label and the current arrow (surface current in m/s, NaN = none)."""
    u = cable_shape(z, w, wave_speed, view.length, top=b0, bottom=b_L)
    return marker_array(stamp_ns, cable_markers(view, "truth", u, current=current))


def estimate_cable(
    view: CableView,
    stamp_ns: int,
    z: ArrayLike,
    w: ArrayLike,
    wave_speed: float,
    b_L_hat: float,
    sigma: ArrayLike | None = None,
) -> bytes:
    """``/dcv/estimate/cable``: the observer's cable, anchored at u(L) = b_L^ (m);
    ``sigma`` (m per node): its 2-sigma band."""
    u = cable_shape(z, w, wave_speed, view.length, bottom=b_L_hat)
    return marker_array(stamp_ns, cable_markers(view, "estimate", u, sigma=sigma))


def truth_tf(view: CableView, stamp_ns: int, b0: float, b_L: float) -> bytes:
    """``/tf``: frames ``crane`` (at the surface) and ``payload`` (at depth L) in ``world``,
    lateral positions scaled as the markers."""
    s = view.lateral_scale
    return transforms(
        stamp_ns, [("crane", (s * b0, 0.0, 0.0)), ("payload", (s * b_L, 0.0, -view.length))]
    )


def tf_of_truth_cable(data: bytes | memoryview) -> bytes:
    """``/tf`` of a ``/dcv/truth/cable`` message: the frames of :func:`truth_tf` at its
    crane and payload shapes (what ``dcv-run``'s recorder adds to the bag: the ROS nodes
    have no ``tf2_msgs`` here).

    Raises
    ------
    MarkerError
        If the message has no truth crane or payload shape.
    """
    stamp, found = decode_marker_array(data)
    where = {m.id: m.position for m in found if m.ns == "truth" and m.action == ADD}
    if ID_CRANE not in where or ID_PAYLOAD not in where:
        raise MarkerError("a truth cable message without its crane and payload shapes")
    crane, payload = where[ID_CRANE], where[ID_PAYLOAD]
    return transforms(stamp, [("crane", (crane[0], 0.0, 0.0)), ("payload", payload)])


@dataclass(frozen=True)
class CableScene:
    """When and how a run draws its cables: every ``every`` model steps (0 = never; whole
    control periods, ``viz.rate``), the truth on the plant's cable (its length and wave
    speed: a mismatched plant's own), the estimate on the model's."""

    every: int
    truth_view: CableView
    truth_wave_speed: float
    model_view: CableView
    model_wave_speed: float

    @classmethod
    def of(cls, scenario: Scenario, plant: Scenario | None = None) -> CableScene:
        """The scene of a run of ``scenario`` (the model) on ``plant`` (default: the model)."""
        own = plant or scenario
        viz = scenario.viz
        every = 0
        if viz.rate > 0.0:
            m = scenario.period_steps
            every = m * max(1, round(1.0 / (viz.rate * m * scenario.grid.dt)))
        return cls(
            every,
            CableView(viz.lateral_scale, own.physical.L),
            own.constants.wave_speed,
            CableView(viz.lateral_scale, scenario.physical.L),
            scenario.constants.wave_speed,
        )

    def due(self, k: int) -> bool:
        """Whether step k is drawn."""
        return self.every > 0 and k % self.every == 0

    def truth(
        self, stamp_ns: int, z: ArrayLike, w: ArrayLike, b0: float, b_L: float, current: float
    ) -> tuple[bytes, bytes]:
        """``/dcv/truth/cable`` and ``/tf`` CDR of the plant's state (m/s, m, m/s)."""
        v = self.truth_view
        markers = truth_cable(v, stamp_ns, z, w, self.truth_wave_speed, b0, b_L, current)
        return markers, truth_tf(v, stamp_ns, b0, b_L)

    def estimate(self, stamp_ns: int, z: ArrayLike, w: ArrayLike, b_L_hat: float) -> bytes:
        """``/dcv/estimate/cable`` CDR of an estimate (z^, w^ in m/s, b_L^ in m)."""
        return estimate_cable(self.model_view, stamp_ns, z, w, self.model_wave_speed, b_L_hat)
