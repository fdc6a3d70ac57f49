"""Record DCV runs to rosbag2 bag directories (MCAP storage), with or without ROS.

:class:`BagRecorder` writes a bag in the layout of :mod:`dcv_control.io.bag_layout`
(``NAME/metadata.yaml`` and the split files ``NAME_<i>.mcap``); the names of that module
and of :mod:`dcv_control.io.bag_salvage` are importable from here too.

Surviving a kill
----------------
The MCAP writer keeps the open chunk (up to 1 MiB) in memory and writes the
summary and footer only when the file is finished; ``metadata.yaml`` too is written only
then. A bag whose writer never closed has no ``metadata.yaml`` (rosbags'
``AnyReader`` refuses the directory) and an MCAP file without footer (rosbags'
reader and ``mcap``'s seeking reader refuse the file). Hence:

* every ``split_every_ns`` of message time (default 1 s) the recorder closes the
  current file and starts the next. The open file lives in ``NAME/.active/``; a
  closed file is moved into ``NAME/`` and only then listed in ``metadata.yaml``,
  which is rewritten atomically (temporary file + ``os.replace``). After a
  ``SIGKILL`` the bag therefore opens in both readers and lacks at most the last
  ``split_every_ns`` of data (the ``.active`` leftover is ignored).
* SIGINT and SIGTERM (``handle_signals=True``, main thread only) close every
  open recorder, then pass the signal on to the handler that was installed
  before (SIG_DFL: the process dies of the signal as it would have; Python's
  default SIGINT handler: ``KeyboardInterrupt``). A signal arriving inside
  :meth:`BagRecorder.write` is handled when that write has finished. Nothing is
  lost on these signals. ROS nodes that let rclpy own the signals should pass
  ``handle_signals=False`` and call :meth:`BagRecorder.close` on shutdown.
* at interpreter exit (``atexit``) open recorders are closed.

Nothing here imports rclpy.
"""

from __future__ import annotations

import atexit
import os
import shutil
import signal
import threading
import weakref
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any

from dcv_control.io.bag_layout import (
    ACTIVE_DIR,
    MCAP_LIBRARY,
    ROSBAG2_VERSION,
    FileInfo,
    McapFile,
    RecordingError,
    TopicDef,
    bag_metadata,
    check_output_path,
    metadata_text,
    offered_qos,
    read_counts,
    topic_def,
)
from dcv_control.io.bag_salvage import Salvage, salvage_mcap
from dcv_control.io.cdr import NS_PER_S
from dcv_control.io.topics import ALL_TOPICS, NamespaceError, TopicSpec, system_topic_name
from dcv_control.io.wire_std import typestore

__all__ = [
    "ACTIVE_DIR",
    "DEFAULT_SPLIT_NS",
    "MCAP_LIBRARY",
    "ROSBAG2_VERSION",
    "BagRecorder",
    "RecordingError",
    "Salvage",
    "check_output_path",
    "offered_qos",
    "read_counts",
    "salvage_mcap",
]

#: Default split period (ns of message time): a kill loses at most this much.
DEFAULT_SPLIT_NS = NS_PER_S


_OPEN: weakref.WeakSet[BagRecorder] = weakref.WeakSet()
_PREVIOUS_HANDLERS: dict[int, Any] = {}
_HANDLED_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_install_lock = threading.Lock()


def _chain(signum: int, frame: FrameType | None) -> None:
    """Pass a signal on to the handler that was installed before ours."""
    previous = _PREVIOUS_HANDLERS.get(signum, signal.SIG_DFL)
    if callable(previous):
        previous(signum, frame)
    elif previous == signal.SIG_IGN:
        return
    else:  # SIG_DFL, or a handler installed outside Python (None)
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)


def _on_signal(signum: int, frame: FrameType | None) -> None:
    deferred = False
    for rec in list(_OPEN):
        deferred |= rec._close_on_signal(signum, frame)
    if not deferred:
        _chain(signum, frame)


def _install_signal_handlers() -> None:
    with _install_lock:
        if _PREVIOUS_HANDLERS or threading.current_thread() is not threading.main_thread():
            return
        for sig in _HANDLED_SIGNALS:
            _PREVIOUS_HANDLERS[sig] = signal.getsignal(sig)
            signal.signal(sig, _on_signal)


@atexit.register
def _close_all_at_exit() -> None:
    for rec in list(_OPEN):
        try:
            rec.close()
        except Exception:  # pragma: no cover - best effort at exit
            pass


class BagRecorder:
    """Write CDR messages of the DCV topics to a new rosbag2 bag directory (MCAP).

    Parameters
    ----------
    path
        Bag directory to create; refused if it exists (nothing is overwritten).
    topics
        Topics the bag holds; every one is listed in ``metadata.yaml``, also when
        it receives no message.
    split_every_ns
        Close the current MCAP file and start the next one every this many ns of
        message time (``None``: one file). This bounds what a ``SIGKILL`` loses.
    handle_signals
        Close the bag on SIGINT/SIGTERM, then pass the signal on (see module doc).
    custom_data
        String pairs stored in ``metadata.yaml`` ``custom_data`` (scenario, git hash...).
    namespace
        ROS namespace of the recorded system: the bag names its topics as the system's
        nodes resolve them (:func:`~dcv_control.io.topics.system_topic_name`, e.g.
        ``/ship1/dcv/crane/force``); :meth:`write` and :attr:`counts` keep the
        root-namespace names (``TopicSpec.name``).

    Raises
    ------
    RecordingError
        If ``path`` exists, a topic is given twice, ``split_every_ns`` is not positive or
        ``namespace`` is not a ROS namespace.

    Examples
    --------
    >>> from dcv_control.io import wire
    >>> from dcv_control.io.topics import CLOCK
    >>> with BagRecorder("/tmp/run1") as bag:  # doctest: +SKIP
    ...     bag.write(CLOCK, 1_000_000, wire.clock(1_000_000))
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        topics: Iterable[TopicSpec] = ALL_TOPICS,
        *,
        split_every_ns: int | None = DEFAULT_SPLIT_NS,
        handle_signals: bool = True,
        custom_data: Mapping[str, str] | None = None,
        namespace: str = "/",
    ) -> None:
        self.path = Path(path)
        if split_every_ns is not None and split_every_ns <= 0:
            raise RecordingError(f"bag {str(self.path)!r}: split_every_ns must be > 0")
        self._split_ns = split_every_ns
        ts = typestore()
        self._topics: dict[str, TopicDef] = {}
        for spec in topics:
            if spec.name in self._topics:
                raise RecordingError(f"bag {str(self.path)!r}: topic {spec.name} given twice")
            try:
                msgdef, _ = ts.generate_msgdef(spec.msgtype, ros_version=2)
                rihs01 = ts.hash_rihs01(spec.msgtype)
            except Exception as exc:
                raise RecordingError(
                    f"bag {str(self.path)!r}: topic {spec.name} has unknown type {spec.msgtype}"
                ) from exc
            try:
                name = system_topic_name(spec, namespace)
            except NamespaceError as exc:
                raise RecordingError(f"bag {str(self.path)!r}: {exc}") from exc
            self._topics[spec.name] = topic_def(spec, msgdef, rihs01, name)
        self._custom = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._counts: dict[str, int] = dict.fromkeys(self._topics, 0)
        self._files: list[FileInfo] = []
        self._writer: McapFile | None = None
        self._segment: int | None = None
        self._current: FileInfo | None = None
        self._closed = False
        self._busy = threading.Lock()
        self._busy_thread: int | None = None
        self._deferred_signal: tuple[int, FrameType | None] | None = None

        if self.path.exists():
            raise RecordingError(f"bag {str(self.path)!r} already exists; not overwriting it")
        try:
            self.path.mkdir(parents=True)
        except OSError as exc:
            raise RecordingError(f"bag {str(self.path)!r}: cannot create: {exc}") from exc
        self._write_metadata()
        _OPEN.add(self)
        if handle_signals:
            _install_signal_handlers()

    # ------------------------------------------------------------------ public API

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic name (a copy)."""
        return dict(self._counts)

    def update_custom_data(self, values: Mapping[str, str]) -> None:
        """Add or replace ``custom_data`` entries; ``metadata.yaml`` is rewritten at once.

        Parameters
        ----------
        values
            String pairs, e.g. ``{"complete": "true", "t_end_s": "20.0"}``.

        Raises
        ------
        RecordingError
            If the bag is closed.
        """
        self._enter()
        try:
            if self._closed:
                raise RecordingError(f"bag {str(self.path)!r} is closed")
            self._custom.update({str(k): str(v) for k, v in values.items()})
            self._write_metadata()
        finally:
            self._leave()

    @property
    def closed(self) -> bool:
        """True once :meth:`close` ran."""
        return self._closed

    @property
    def files(self) -> list[Path]:
        """The finished MCAP files, in order."""
        return [self.path / f.name for f in self._files]

    def write(self, spec: TopicSpec, timestamp_ns: int, cdr_bytes: bytes | memoryview) -> None:
        """Append one message.

        Parameters
        ----------
        spec
            The topic (one of ``topics``).
        timestamp_ns
            Log time of the message (ns, >= 0), e.g. the simulation time t_k.
        cdr_bytes
            Serialised message (``rclpy.serialization.serialize_message`` or
            :mod:`dcv_control.io.wire`).

        Raises
        ------
        RecordingError
            If the bag is closed, the topic is not recorded or the timestamp is negative.
        """
        topic = self._topics.get(spec.name)
        if topic is None or topic.spec.msgtype != spec.msgtype:
            raise RecordingError(
                f"bag {str(self.path)!r}: topic {spec.name} ({spec.msgtype}) is not recorded"
            )
        ts = int(timestamp_ns)
        if ts < 0:
            raise RecordingError(
                f"bag {str(self.path)!r}: timestamp {ts} ns of {spec.name} is negative"
            )
        self._enter()
        try:
            if self._closed:
                raise RecordingError(f"bag {str(self.path)!r} is closed")
            segment = 0 if self._split_ns is None else ts // self._split_ns
            if self._writer is None:
                self._open_file(ts, segment)
            elif self._segment is not None and segment > self._segment:
                self._finish_file()
                self._open_file(ts, segment)
            cur, writer = self._current, self._writer
            assert cur is not None and writer is not None
            writer.write(spec.name, ts, cdr_bytes)
            cur.count += 1
            cur.start_ns = min(cur.start_ns, ts)
            cur.end_ns = max(cur.end_ns, ts)
            self._counts[spec.name] += 1
        finally:
            self._leave()

    def close(self) -> None:
        """Finish the open file and write ``metadata.yaml``; idempotent."""
        if self._closed:
            return
        self._enter()
        try:
            self._close_locked()
        finally:
            self._leave()

    def __enter__(self) -> BagRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"BagRecorder({str(self.path)!r}, {state}, {sum(self._counts.values())} messages)"

    # ------------------------------------------------------------------ internals

    def _close_locked(self) -> None:
        if self._closed:
            return
        self._closed = True
        _OPEN.discard(self)
        if self._writer is not None:
            self._finish_file()
        active = self.path / ACTIVE_DIR
        if active.is_dir():
            shutil.rmtree(active, ignore_errors=True)
        self._write_metadata()

    def _enter(self) -> None:
        self._busy.acquire()
        self._busy_thread = threading.get_ident()

    def _leave(self) -> None:
        self._busy_thread = None
        self._busy.release()
        deferred, self._deferred_signal = self._deferred_signal, None
        if deferred is not None:
            self.close()
            _chain(*deferred)

    def _close_on_signal(self, signum: int, frame: FrameType | None) -> bool:
        """Close from a signal handler; True if deferred to the write/close under way.

        The handler runs in the main thread between two bytecodes. If this thread
        is inside :meth:`write` or :meth:`close` (or the owner is not known yet),
        closing now would corrupt the file: the signal is kept and handled when
        that call returns. A write in another thread is waited for (up to 10 s).
        """
        if self._closed:
            return False
        if not self._busy.acquire(blocking=False):
            owner = self._busy_thread
            if owner is None or owner == threading.get_ident():
                self._deferred_signal = (signum, frame)
                return True
            if not self._busy.acquire(timeout=10.0):
                return False
        try:
            self._busy_thread = threading.get_ident()
            self._close_locked()
        finally:
            self._busy_thread = None
            self._busy.release()
        return False

    def _file_name(self, index: int) -> str:
        return f"{self.path.name}_{index}"

    def _open_file(self, ts: int, segment: int) -> None:
        name = self._file_name(len(self._files))
        self._writer = McapFile(self.path / ACTIVE_DIR / f"{name}.mcap", self._topics)
        self._segment = segment
        self._current = FileInfo(f"{name}.mcap", ts, ts, 0)

    def _finish_file(self) -> None:
        writer, self._writer = self._writer, None
        cur, self._current = self._current, None
        assert writer is not None and cur is not None
        writer.close()
        os.replace(writer.path, self.path / cur.name)
        cur.render()
        self._files.append(cur)
        self._write_metadata()

    def _metadata(self) -> dict[str, Any]:
        return bag_metadata(self._files, self._topics.values(), self._listed_counts(), self._custom)

    def _listed_counts(self) -> dict[str, int]:
        counts = dict(self._counts)
        if self._writer is not None:  # not yet listed: the open file's messages
            for name, count in self._writer.counts.items():
                counts[name] -= count
        return counts

    def _write_metadata(self) -> None:
        target = self.path / "metadata.yaml"
        tmp = self.path / "metadata.yaml.tmp"
        text = metadata_text(
            self._files, self._topics.values(), self._listed_counts(), self._custom
        )
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
