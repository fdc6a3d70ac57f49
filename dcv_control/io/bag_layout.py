"""The layout of a DCV bag directory, as rosbag2's MCAP storage writes it.

A bag is a directory ``NAME/`` holding ``metadata.yaml`` and the MCAP files
``NAME_0.mcap``, ``NAME_1.mcap``, ... (a rosbag2 *split* bag, as
``ros2 bag record --max-bag-duration`` makes). Every file is written with the ``mcap``
library (:class:`McapFile`): ros2msg schemas embedded (the message definitions rosbags'
typestore generates), ``cdr`` serialisation, the offered QoS of each
:class:`~dcv_control.io.topics.TopicSpec` in the channel metadata and in ``metadata.yaml``
(:func:`metadata_text`); rosbags, ``mcap`` and mcap-ros2-support read them. The file
being written lives in ``NAME/`` :data:`ACTIVE_DIR` until it is finished.
:class:`~dcv_control.io.recording.BagRecorder` writes bags in this layout.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml

from dcv_control.io.topics import TopicSpec

__all__ = [
    "ACTIVE_DIR",
    "MCAP_LIBRARY",
    "ROSBAG2_VERSION",
    "FileInfo",
    "McapFile",
    "RecordingError",
    "TopicDef",
    "bag_metadata",
    "check_output_path",
    "metadata_text",
    "offered_qos",
    "read_counts",
    "topic_def",
]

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
class FileInfo:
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
class TopicDef:
    spec: TopicSpec
    msgdef: str
    rihs01: str
    qos: Any
    topic: str  # the name in the bag (the system's namespace applied)
    qos_v9: Any  # the offered QoS as metadata.yaml lists it (rosbag2 version 9)
    qos_text: str  # the same as YAML text, the MCAP channel's ``offered_qos_profiles``


def topic_def(spec: TopicSpec, msgdef: str, rihs01: str, topic: str) -> TopicDef:
    from rosbags.rosbag2.metadata import dump_qos_v9

    qos = offered_qos(spec)
    qos_v9 = dump_qos_v9([qos])
    text = qos_v9 if isinstance(qos_v9, str) else yaml.dump(qos_v9, Dumper=_YAML_DUMPER)
    return TopicDef(spec, msgdef, rihs01, qos, topic, qos_v9, text.strip())


class McapFile:
    """One MCAP file of a bag, written with the ``mcap`` library (profile ``ros2``).

    The layout rosbag2 and rosbags write: one ``ros2msg`` schema per message type, one
    ``cdr`` channel per topic whose metadata holds the ``offered_qos_profiles``, messages
    with log time = publish time, chunks of up to 1 MiB, no compression. Opening and closing
    a file writes no YAML (the metadata is written once, at the end), so a split does not
    hold up a realtime loop.
    """

    def __init__(self, path: Path, topic_defs: Mapping[str, TopicDef]) -> None:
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


def bag_metadata(
    files: Sequence[FileInfo],
    topic_defs: Iterable[TopicDef],
    per_topic: Mapping[str, int],
    custom: Mapping[str, str],
) -> dict[str, Any]:
    """``metadata.yaml``'s document (rosbag2 version 9): the finished ``files``, every
    topic of ``topic_defs`` with its count in ``per_topic`` (what the listed files
    hold), ``custom`` as ``custom_data``."""
    if files:
        start = min(f.start_ns for f in files)
        end = max(f.end_ns for f in files)
    else:
        start = end = 0
    # counts of the finished files only (what the listed files hold)
    listed = sum(f.count for f in files)
    return {
        "rosbag2_bagfile_information": {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "relative_file_paths": [f.name for f in files],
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
                for t in topic_defs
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
                for f in files
            ],
            "custom_data": custom or None,
            "ros_distro": "jazzy",
        }
    }


def metadata_text(
    files: Sequence[FileInfo],
    topic_defs: Iterable[TopicDef],
    per_topic: Mapping[str, int],
    custom: Mapping[str, str],
) -> str:
    """``metadata.yaml``'s text: :func:`bag_metadata` as YAML, its two per-file lists
    spliced in from fragments rendered once per file (rendering the whole document at
    every split grew with the number of files: 10 ms at 50 files, seconds per split
    after an hour of recording)."""
    meta = bag_metadata(files, topic_defs, per_topic, custom)
    info = meta["rosbag2_bagfile_information"]
    lists = {
        "relative_file_paths": [f.yaml_path for f in files],
        "files": [f.yaml_entry for f in files],
    }
    for key in lists:
        info[key] = _LIST_MARK + key
    text: str = yaml.dump(meta, Dumper=_YAML_DUMPER, sort_keys=False)
    for key, fragments in lists.items():
        body = ":\n" + "".join(fragments) if fragments else ": []\n"
        text = text.replace(f"{key}: {_LIST_MARK}{key}\n", key + body, 1)
    return text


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
