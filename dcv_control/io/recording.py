"""Record DCV runs to rosbag2 bag directories (MCAP storage), with or without ROS.

A bag is a directory ``NAME/`` holding ``metadata.yaml`` and the MCAP files
``NAME_0.mcap``, ``NAME_1.mcap``, ... (a rosbag2 *split* bag, as
``ros2 bag record --max-bag-duration`` makes). Every file is written with the ``mcap``
library in the layout of rosbag2's MCAP storage: ros2msg schemas embedded (the message
definitions rosbags' typestore generates), ``cdr`` serialisation, the offered QoS of each
:class:`~dcv_control.io.topics.TopicSpec` in the channel metadata and in ``metadata.yaml``;
rosbags, ``mcap`` and mcap-ros2-support read them.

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
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any, Literal

import yaml

from dcv_control.io.topics import ALL_TOPICS, NamespaceError, TopicSpec, system_topic_name
from dcv_control.io.wire import NS_PER_S, typestore

#: Default split period (ns of message time): a kill loses at most this much.
DEFAULT_SPLIT_NS = NS_PER_S
#: Directory inside the bag that holds the file being written.
ACTIVE_DIR = ".active"
ROSBAG2_VERSION: Literal[9] = 9
#: The ``library`` field of every MCAP file's header.
MCAP_LIBRARY = "dcv_crane"
#: libyaml's dumper where PyYAML has it (4x faster than the pure-Python one).
_YAML_DUMPER: Any = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
#: Placeholder of a per-file list in the rendered metadata (a plain YAML scalar).
_LIST_MARK = "DCV_SPLICED_LIST_"


class RecordingError(ValueError):
    """A bag cannot be created or written: existing path, unknown topic, bad timestamp."""


def offered_qos(spec: TopicSpec) -> Any:
    """The rosbags ``Qos`` a publisher of ``spec`` offers (keep-last ``depth``)."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    infinite = QosTime(sec=9223372036, nsec=854775807)  # RMW_DURATION_INFINITE, as Jazzy writes it
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=spec.depth,
        reliability=(
            QosReliability.RELIABLE
            if spec.reliability == "reliable"
            else QosReliability.BEST_EFFORT
        ),
        durability=(
            QosDurability.TRANSIENT_LOCAL
            if spec.durability == "transient_local"
            else QosDurability.VOLATILE
        ),
        deadline=infinite,
        lifespan=infinite,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=infinite,
        avoid_ros_namespace_conventions=False,
    )


@dataclass
class _FileInfo:
    name: str
    start_ns: int
    end_ns: int
    count: int
    #: the file's items of metadata.yaml's two lists (rendered when the file is finished)
    yaml_path: str = ""
    yaml_entry: str = ""

    def render(self) -> None:
        """Render the file's ``relative_file_paths`` and ``files`` items (indent 2)."""
        entry = {
            "path": self.name,
            "starting_time": {"nanoseconds_since_epoch": self.start_ns},
            "duration": {"nanoseconds": self.end_ns - self.start_ns},
            "message_count": self.count,
        }
        self.yaml_path = _indent(yaml.dump([self.name], Dumper=_YAML_DUMPER))
        self.yaml_entry = _indent(yaml.dump([entry], Dumper=_YAML_DUMPER, sort_keys=False))


def _indent(text: str) -> str:
    return "".join("  " + line for line in text.splitlines(keepends=True))


@dataclass(frozen=True)
class _TopicDef:
    spec: TopicSpec
    msgdef: str
    rihs01: str
    qos: Any
    topic: str  # the name in the bag (the system's namespace applied)
    qos_v9: Any  # the offered QoS as metadata.yaml lists it (rosbag2 version 9)
    qos_text: str  # the same as YAML text, the MCAP channel's ``offered_qos_profiles``


def _topic_def(spec: TopicSpec, msgdef: str, rihs01: str, topic: str) -> _TopicDef:
    from rosbags.rosbag2.metadata import dump_qos_v9

    qos = offered_qos(spec)
    qos_v9 = dump_qos_v9([qos])
    text = qos_v9 if isinstance(qos_v9, str) else yaml.dump(qos_v9, Dumper=_YAML_DUMPER)
    return _TopicDef(spec, msgdef, rihs01, qos, topic, qos_v9, text.strip())


class _McapFile:
    """One MCAP file of a bag, written with the ``mcap`` library (profile ``ros2``).

    The layout rosbag2 and rosbags write: one ``ros2msg`` schema per message type, one
    ``cdr`` channel per topic whose metadata holds the ``offered_qos_profiles``, messages
    with log time = publish time, chunks of up to 1 MiB, no compression. Opening and closing
    a file costs well under a millisecond (rosbags' ``Writer`` spent about 50 ms of YAML
    on each, once per split: a burst that delayed the realtime loop every second).
    """

    def __init__(self, path: Path, topic_defs: Mapping[str, _TopicDef]) -> None:
        from mcap.writer import CompressionType
        from mcap.writer import Writer as McapWriter

        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._stream = path.open("xb")
        self._writer = McapWriter(self._stream, compression=CompressionType.NONE)
        self._writer.start(profile="ros2", library=MCAP_LIBRARY)
        schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        for name, t in topic_defs.items():
            if t.spec.msgtype not in schemas:
                schemas[t.spec.msgtype] = self._writer.register_schema(
                    t.spec.msgtype, "ros2msg", t.msgdef.encode()
                )
            self._channels[name] = self._writer.register_channel(
                t.topic, "cdr", schemas[t.spec.msgtype], {"offered_qos_profiles": t.qos_text}
            )
        #: messages written to this file, per topic name
        self.counts: dict[str, int] = dict.fromkeys(topic_defs, 0)

    def write(self, name: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        self._writer.add_message(self._channels[name], timestamp_ns, bytes(data), timestamp_ns)
        self.counts[name] += 1

    def close(self) -> None:
        self._writer.finish()  # type: ignore[no-untyped-call]
        self._stream.close()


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
        self._topics: dict[str, _TopicDef] = {}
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
            self._topics[spec.name] = _topic_def(spec, msgdef, rihs01, name)
        self._custom = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._counts: dict[str, int] = dict.fromkeys(self._topics, 0)
        self._files: list[_FileInfo] = []
        self._writer: _McapFile | None = None
        self._segment: int | None = None
        self._current: _FileInfo | None = None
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
        self._writer = _McapFile(self.path / ACTIVE_DIR / f"{name}.mcap", self._topics)
        self._segment = segment
        self._current = _FileInfo(f"{name}.mcap", ts, ts, 0)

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
        if self._files:
            start = min(f.start_ns for f in self._files)
            end = max(f.end_ns for f in self._files)
        else:
            start = end = 0
        # counts of the finished files only (what the listed files hold)
        listed = sum(f.count for f in self._files)
        per_topic = self._listed_counts()
        return {
            "rosbag2_bagfile_information": {
                "version": ROSBAG2_VERSION,
                "storage_identifier": "mcap",
                "relative_file_paths": [f.name for f in self._files],
                "duration": {"nanoseconds": end - start},
                "starting_time": {"nanoseconds_since_epoch": start},
                "message_count": listed,
                "topics_with_message_count": [
                    {
                        "topic_metadata": {
                            "name": t.topic,
                            "type": t.spec.msgtype,
                            "serialization_format": "cdr",
                            "offered_qos_profiles": t.qos_v9,
                            "type_description_hash": t.rihs01,
                        },
                        "message_count": per_topic[t.spec.name],
                    }
                    for t in self._topics.values()
                ],
                "compression_format": "",
                "compression_mode": "",
                "files": [
                    {
                        "path": f.name,
                        "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                        "duration": {"nanoseconds": f.end_ns - f.start_ns},
                        "message_count": f.count,
                    }
                    for f in self._files
                ],
                "custom_data": self._custom or None,
                "ros_distro": "jazzy",
            }
        }

    def _metadata_text(self) -> str:
        """``metadata.yaml``'s text: :meth:`_metadata` as YAML, its two per-file lists
        spliced in from fragments rendered once per file (rendering the whole document at
        every split grew with the number of files: 10 ms at 50 files, seconds per split
        after an hour of recording)."""
        meta = self._metadata()
        info = meta["rosbag2_bagfile_information"]
        lists = {
            "relative_file_paths": [f.yaml_path for f in self._files],
            "files": [f.yaml_entry for f in self._files],
        }
        for key in lists:
            info[key] = _LIST_MARK + key
        text: str = yaml.dump(meta, Dumper=_YAML_DUMPER, sort_keys=False)
        for key, fragments in lists.items():
            body = ":\n" + "".join(fragments) if fragments else ": []\n"
            text = text.replace(f"{key}: {_LIST_MARK}{key}\n", key + body, 1)
        return text

    def _listed_counts(self) -> dict[str, int]:
        counts = dict(self._counts)
        if self._writer is not None:  # not yet listed: the open file's messages
            for name, count in self._writer.counts.items():
                counts[name] -= count
        return counts

    def _write_metadata(self) -> None:
        target = self.path / "metadata.yaml"
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(self._metadata_text(), encoding="utf-8")
        os.replace(tmp, target)


@dataclass
class Salvage:
    """What :func:`salvage_mcap` recovered from one MCAP file.

    Attributes
    ----------
    file : the file's name.
    count : messages recovered.
    start_ns, end_ns : log times of the first and last recovered message (None: none).
    stopped_by : why reading stopped before the footer ("" if it reached the end).
    """

    file: str
    count: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    stopped_by: str = ""

    def time_range(self) -> str:
        """``t = a .. b s`` of the recovered messages, or ``no message``."""
        if self.start_ns is None or self.end_ns is None:
            return "no message"
        return f"t = {self.start_ns / NS_PER_S:.6g} .. {self.end_ns / NS_PER_S:.6g} s"


def salvage_mcap(path: str | os.PathLike[str], report: Salvage) -> Iterator[tuple[str, int, bytes]]:
    """``(topic, log_time_ns, cdr_bytes)`` of every message in the complete chunks of a file.

    Reads the file as a stream (``mcap.stream_reader.StreamReader``) up to the first
    record that is cut off or unreadable (a truncated file, the unfinished file of a
    killed recorder), so a file without summary or footer still yields what its
    complete chunks hold. ``report`` is filled in as the messages are read.

    Parameters
    ----------
    path
        The MCAP file.
    report
        Receives the count, the time range and the reason reading stopped.
    """
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    channels: dict[int, str] = {}
    try:
        with Path(path).open("rb") as fh:
            for record in StreamReader(fh, record_size_limit=1 << 30).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message) and record.channel_id in channels:
                    ts = int(record.log_time)
                    report.count += 1
                    report.start_ns = ts if report.start_ns is None else min(report.start_ns, ts)
                    report.end_ns = ts if report.end_ns is None else max(report.end_ns, ts)
                    yield channels[record.channel_id], ts, bytes(record.data)
    except Exception as exc:  # EndOfFile, struct.error, bad record: the rest is lost
        report.stopped_by = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


#: Room a bag's file names need beyond the directory name (``NAME_1234.mcap``).
_FILE_SUFFIX_ROOM = len("_99999.mcap")


def check_output_path(path: str | os.PathLike[str], what: str = "--out") -> Path:
    """Refuse an output bag path that cannot be created, before any work is done.

    Parameters
    ----------
    path
        The bag directory to create.
    what
        The option named in the message.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    RecordingError
        If the path exists, a component is longer than the file system allows
        (``NAME_MAX``, with room for ``NAME_<i>.mcap``), an existing ancestor is not a
        directory, or the nearest existing ancestor is not writable.
    """
    out = Path(path)
    shown = str(out) if len(str(out)) <= 80 else str(out)[:60] + "..." + str(out)[-15:]
    ancestor = out.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    try:
        name_max = int(os.pathconf(ancestor, "PC_NAME_MAX"))
    except (OSError, ValueError):
        name_max = 255
    for part in out.parts:
        if len(os.fsencode(part)) > name_max:
            raise RecordingError(
                f"{what} {shown!r}: a name of {len(os.fsencode(part))} bytes is too long; "
                f"the file system allows at most {name_max}"
            )
    if len(os.fsencode(out.name)) + _FILE_SUFFIX_ROOM > name_max:
        raise RecordingError(
            f"{what} {shown!r}: the bag name must be at most "
            f"{name_max - _FILE_SUFFIX_ROOM} bytes (its files are NAME_<i>.mcap)"
        )
    if out.exists() or out.is_symlink():
        raise RecordingError(f"{what} {shown!r} exists; refusing to overwrite it")
    if not ancestor.is_dir():
        raise RecordingError(f"{what} {shown!r}: {str(ancestor)!r} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise RecordingError(f"{what} {shown!r}: directory {str(ancestor)!r} is not writable")
    return out


def read_counts(path: str | os.PathLike[str]) -> dict[str, int]:
    """Per-topic message counts of a bag as its ``metadata.yaml`` states them."""
    meta = Path(path) / "metadata.yaml"
    try:
        doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
        info = doc["rosbag2_bagfile_information"]
        return {
            str(t["topic_metadata"]["name"]): int(t["message_count"])
            for t in info["topics_with_message_count"]
        }
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise RecordingError(f"bag {str(path)!r}: cannot read metadata.yaml: {exc}") from exc
