"""``dcv-analyze BAG --animate OUT.mp4|OUT.gif``: the cable over time, headless.

One frame per ``1/fps`` s of video, showing simulation time ``speed/fps`` s apart: the
cable of ``/dcv/truth/cable`` (blue) and ``/dcv/estimate/cable`` (orange, where the bag
has it), each the newest message at the frame's time, the payload and crane on them, the
target zone (``|b_L| <= 2.5 m``, green) on the seabed, and beside it the crane and
payload positions and the crane force of ``/dcv/truth/summary`` with a cursor at the
frame's time; the time stamp in the title. Lateral positions are drawn in true metres
(the markers' ``viz.lateral_scale``, recorded in the bag, divided out): the axes stretch
them instead, fitted to the crane, the payload and the target zone over the run (a cable
swinging wider in between leaves the axes). Matplotlib's Agg backend draws (no display
needed); imageio writes MP4 through imageio-ffmpeg's bundled ffmpeg, GIF through Pillow.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import yaml
from numpy.typing import NDArray

from dcv_control.core.schema import SCHEMA
from dcv_control.io import markers, topics, wire

__all__ = [
    "AnimationError",
    "CableFrames",
    "CableMovie",
    "add_arguments",
    "animate",
    "from_args",
    "load_frames",
]

FloatArray = NDArray[np.float64]
#: The video's size (pixels; multiples of 16, as H.264 wants) and the figure's dpi.
WIDTH_PX, HEIGHT_PX, DPI = 960, 544, 80
TRUTH_COLOUR = markers.COLOURS["truth"][:3]
ESTIMATE_COLOUR = markers.COLOURS["estimate"][:3]
TARGET_COLOUR = markers.TARGET_COLOUR[:3]
FORMATS = (".mp4", ".gif")


class AnimationError(ValueError):
    """The bag has no cable to draw, or the output or an option is bad."""


@dataclass
class CableFrames:
    """The cables of a bag: stamps (s) and lateral positions (m, true scale) per message
    (one row per line point, depth ``depth`` m down), the truth summary's ``t`` (s),
    crane ``b0``, payload ``bL`` (m) and force ``U`` (N), the cable length (m)."""

    truth_t: FloatArray
    truth_u: list[FloatArray]
    est_t: FloatArray
    est_u: list[FloatArray]
    depth: FloatArray
    est_depth: FloatArray
    t: FloatArray
    b0: FloatArray
    bL: FloatArray
    U: FloatArray
    length: float
    tolerance: float = markers.TOLERANCE_M

    @property
    def duration(self) -> float:
        """The last time (s) of the cables or the summary."""
        ends = [a[-1] for a in (self.truth_t, self.t) if a.size]
        return float(max(ends)) if ends else 0.0


def _custom_data(bag: Path) -> dict[str, str]:
    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise AnimationError(f"bag {str(bag)!r}: cannot read metadata.yaml: {exc}") from exc
    raw = (info or {}).get("rosbag2_bagfile_information", {}).get("custom_data") or {}
    return {str(k): str(v) for k, v in raw.items()}


def _line(data: bytes, scale: float) -> tuple[FloatArray, FloatArray]:
    """The cable line of a MarkerArray: lateral (m, true scale) and depth (m, down)."""
    _stamp, ms = markers.decode_marker_array(data)
    for m in ms:
        if m.id == markers.ID_CABLE and m.type == markers.LINE_STRIP:
            return m.points[:, 0] / scale, -m.points[:, 2]
    raise AnimationError("a cable MarkerArray has no cable line (marker id 0)")


def load_frames(bag: str | Path) -> CableFrames:
    """Read the cables and the truth summary of ``bag``.

    Raises
    ------
    AnimationError
        If the bag cannot be read or holds no ``/dcv/truth/cable``.
    """
    from rosbags.rosbag2 import Reader

    path = Path(bag)
    custom = _custom_data(path)
    scale = float(custom.get("viz.lateral_scale", SCHEMA["viz.lateral_scale"].default))
    length = float(custom.get("plant.model.L", custom.get("model.L", "nan")))
    cables: dict[str, list[tuple[float, FloatArray, FloatArray]]] = {"truth": [], "est": []}
    rows: list[FloatArray] = []
    names = {topics.TRUTH_CABLE.name: "truth", topics.ESTIMATE_CABLE.name: "est"}
    try:
        with Reader(path) as reader:
            conns = [
                c
                for c in reader.connections
                if topics.canonical_topic(c.topic)[0] in (*names, topics.TRUTH.name)
            ]
            for conn, stamp, data in reader.messages(connections=conns):
                name = topics.canonical_topic(conn.topic)[0]
                if name == topics.TRUTH.name:
                    rows.append(wire.decode_truth_summary(data).reshape(-1, 8))
                else:
                    u, depth = _line(data, scale)
                    cables[names[name]].append((stamp / wire.NS_PER_S, u, depth))
    except (OSError, wire.WireError) as exc:
        raise AnimationError(f"bag {str(path)!r}: {exc}") from exc
    except Exception as exc:  # rosbags raises its own errors on unreadable bags
        raise AnimationError(f"bag {str(path)!r}: cannot read: {exc}") from exc
    if not cables["truth"]:
        raise AnimationError(
            f"bag {str(path)!r} has no {topics.TRUTH_CABLE.name}: record it with viz.rate > 0"
        )
    summary = np.concatenate(rows) if rows else np.zeros((0, 8))
    tr, es = cables["truth"], cables["est"]
    if not math.isfinite(length):
        length = float(tr[0][2][-1])
    return CableFrames(
        np.array([c[0] for c in tr]), [c[1] for c in tr],
        np.array([c[0] for c in es]), [c[1] for c in es],
        tr[0][2], es[0][2] if es else tr[0][2],
        summary[:, 0], summary[:, 3], summary[:, 4], summary[:, 7], length,
    )  # fmt: skip


def _newest(stamps: FloatArray, t: float) -> int:
    """Index of the newest stamp <= t (the first one before the first stamp)."""
    return max(0, int(np.searchsorted(stamps, t + 1e-9, side="right")) - 1)


class CableMovie:
    """The figure of :func:`animate`; :meth:`draw` renders the frame at a time."""

    def __init__(self, frames: CableFrames) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.patches import Rectangle

        self.frames = f = frames
        self.fig = Figure(figsize=(WIDTH_PX / DPI, HEIGHT_PX / DPI), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)  # Agg: no display needed
        grid = self.fig.add_gridspec(2, 2, width_ratios=(1.0, 1.3))
        self.ax_cable = ax = self.fig.add_subplot(grid[:, 0])
        ends = np.array([(u[0], u[-1]) for u in f.truth_u])
        span = max(float(np.max(np.abs(ends))), 2.0 * f.tolerance)
        ax.set_xlim(-1.4 * span, 1.4 * span)
        ax.set_ylim(1.08 * f.length, -0.04 * f.length)
        ax.set_xlabel("lateral displacement (m)")
        ax.set_ylabel("depth (m)")
        zone = Rectangle((-f.tolerance, f.length * 1.01), 2 * f.tolerance, 0.05 * f.length,
                         color=TARGET_COLOUR, label="target zone")  # fmt: skip
        ax.add_patch(zone)
        (self.truth_line,) = ax.plot([], [], color=TRUTH_COLOUR, lw=3.0, label="truth")
        (self.est_line,) = ax.plot([], [], color=ESTIMATE_COLOUR, lw=2.5, label="estimate")
        (self.truth_ends,) = ax.plot([], [], "s", color=TRUTH_COLOUR, ms=9)
        (self.est_ends,) = ax.plot([], [], "o", color=ESTIMATE_COLOUR, ms=7)
        ax.legend(loc="upper right", fontsize=8)
        self.ax_pos = self.fig.add_subplot(grid[0, 1])
        self.ax_pos.plot(f.t, f.b0, color="0.3", lw=1.0, label="crane b0")
        self.ax_pos.plot(f.t, f.bL, color=TRUTH_COLOUR, lw=1.0, label="payload b_L")
        self.ax_pos.axhspan(-f.tolerance, f.tolerance, color=TARGET_COLOUR, alpha=0.3)
        self.ax_pos.set_ylabel("position (m)")
        self.ax_pos.legend(loc="upper right", fontsize=8)
        self.ax_force = self.fig.add_subplot(grid[1, 1], sharex=self.ax_pos)
        self.ax_force.plot(f.t, f.U / 1e6, color="0.2", lw=1.0)
        self.ax_force.set_ylabel("crane force (MN)")
        self.ax_force.set_xlabel("t (s)")
        self.cursors = [a.axvline(0.0, color="red", lw=1.0) for a in (self.ax_pos, self.ax_force)]
        self.title = self.fig.suptitle("")
        self.fig.tight_layout()
        #: what changes from frame to frame: drawn over a saved background (blitting), so
        #: a frame costs these artists, not the whole figure
        self.moving = [self.truth_line, self.est_line, self.truth_ends, self.est_ends,
                       *self.cursors, self.title]  # fmt: skip
        for a in self.moving:
            a.set_animated(True)
        self.canvas.draw()
        self.background = self.canvas.copy_from_bbox(self.fig.bbox)

    def draw(self, t: float) -> NDArray[np.uint8]:
        """The frame at simulation time ``t`` (s) as an RGB array (HEIGHT_PX, WIDTH_PX, 3)."""
        f = self.frames
        i = _newest(f.truth_t, t)
        u, d = f.truth_u[i], f.depth
        self.truth_line.set_data(u, d)
        self.truth_ends.set_data([u[0], u[-1]], [d[0], d[-1]])
        if f.est_u:
            j = _newest(f.est_t, t)
            ue, de = f.est_u[j], f.est_depth
            self.est_line.set_data(ue, de)
            self.est_ends.set_data([ue[0], ue[-1]], [de[0], de[-1]])
        for c in self.cursors:
            c.set_xdata([t, t])
        self.title.set_text(f"t = {t:6.2f} s   payload b_L = {u[-1]:+.2f} m")
        self.canvas.restore_region(self.background)
        for a in self.moving:
            self.fig.draw_artist(a)
        rgba = np.asarray(self.canvas.buffer_rgba())
        return np.ascontiguousarray(rgba[:, :, :3])

    def pixel(self, x: float, depth: float) -> tuple[int, int]:
        """(row, column) of the point (lateral ``x`` m, ``depth`` m) of the cable axes."""
        px, py = self.ax_cable.transData.transform((x, depth))
        return round(HEIGHT_PX - float(py)), round(float(px))


def frame_times(duration: float, speed: float, fps: float) -> FloatArray:
    """Simulation times (s) of the frames: 0, speed/fps, ... up to ``duration``."""
    n = math.floor(duration * fps / speed + 1e-9) + 1
    times: FloatArray = np.arange(n, dtype=np.float64) * (speed / fps)
    return times


def _checked(out: Path, speed: float, fps: float) -> None:
    if out.suffix.lower() not in FORMATS:
        raise AnimationError(f"--animate {str(out)!r}: the file must end in .mp4 or .gif")
    if not (math.isfinite(speed) and speed > 0.0):
        raise AnimationError(f"--speed = {speed!r} must be > 0")
    if not (math.isfinite(fps) and 1.0 <= fps <= 120.0):
        raise AnimationError(f"--fps = {fps!r} must be in [1, 120]")
    if not out.parent.is_dir():
        raise AnimationError(f"--animate {str(out)!r}: folder {str(out.parent)!r} does not exist")


def animate(
    bag: str | Path,
    out: str | Path,
    *,
    speed: float = 1.0,
    fps: float = 10.0,
    progress: Callable[[int, int], None] | None = None,
) -> int:
    """Render the bag's cables to ``out`` (``.mp4`` or ``.gif``); returns the frame count.

    Parameters
    ----------
    speed : simulation seconds per second of video (> 0).
    fps : frames per second of video, in [1, 120].
    progress : called with (frames done, frames in all) after each frame.

    Raises
    ------
    AnimationError
        If an option is bad, the bag has no cable or the video cannot be written.
    """
    import imageio.v2 as imageio

    path = Path(out)
    _checked(path, speed, fps)
    frames = load_frames(bag)
    movie = CableMovie(frames)
    times = frame_times(frames.duration, speed, fps)
    opts: dict[str, Any] = {"fps": fps}
    if path.suffix.lower() == ".mp4":
        opts |= {"codec": "libx264", "quality": 7, "macro_block_size": 16}
    else:
        opts = {"duration": 1000.0 / fps, "loop": 0}
    try:
        writer: Any
        with imageio.get_writer(path, **opts) as writer:
            for n, t in enumerate(times, start=1):
                writer.append_data(movie.draw(float(t)))
                if progress is not None:
                    progress(n, times.size)
    except (OSError, RuntimeError, ValueError) as exc:
        raise AnimationError(f"--animate {str(path)!r}: cannot write: {exc}") from exc
    return int(times.size)


def progress_printer(stream: TextIO | None = None) -> Callable[[int, int], None]:
    """A progress callback writing ``frame n/N`` to ``stream`` (stderr), in place on a
    terminal, every 10 % otherwise."""
    out = stream if stream is not None else sys.stderr
    tty = out.isatty()

    def show(done: int, total: int) -> None:
        if tty:
            out.write(f"\rdcv-analyze: animation frame {done}/{total}")
            if done == total:
                out.write("\n")
        elif done == total or done % max(1, total // 10) == 0:
            out.write(f"dcv-analyze: animation frame {done}/{total}\n")
        out.flush()

    return show


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--animate OUT``, ``--speed S``, ``--fps F`` of ``dcv-analyze``."""
    parser.add_argument(
        "--animate", metavar="OUT", help="write the cable over time to OUT (.mp4 or .gif)"
    )
    parser.add_argument(
        "--speed", type=float, default=1.0, help="--animate: simulation s per video s (1)"
    )
    parser.add_argument(
        "--fps", type=float, default=10.0, help="--animate: video frames per second (10)"
    )


def from_args(args: argparse.Namespace, err: TextIO) -> None:
    """``dcv-analyze --animate``: render if asked, progress and result on ``err``.

    Raises
    ------
    AnimationError
        As :func:`animate`.
    """
    if args.animate:
        n = animate(args.bag, args.animate, speed=args.speed, fps=args.fps,
                    progress=progress_printer(err))  # fmt: skip
        err.write(f"dcv-analyze: wrote {n} frames to {args.animate}\n")
