"""Reading a rosbag2 bag directory (MCAP, as :mod:`dcv_control.io.recording` writes it):
its metadata checked before rosbags opens it, its messages in file order (truncated files
salvaged), its topics named in the root namespace, and a progress bar for long reads.

Used by :mod:`dcv_control.io.recorded_run` (``dcv-analyze``) and by ``dcv-replay``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

import yaml

from dcv_control.io.recording import ACTIVE_DIR, Salvage, salvage_mcap
from dcv_control.io.topics import ALL_TOPICS, canonical_topic

__all__ = [
    "MCAP_MAGIC",
    "NAMESPACE_KEY",
    "TRUNCATED_KEY",
    "AnalysisError",
    "Progress",
    "bag_metadata",
    "iter_messages",
    "metadata_topics",
    "metadata_types",
]

MCAP_MAGIC = b"\x89MCAP0\r\n"
#: Key of :func:`bag_metadata`'s result holding the recorded system's namespace.
NAMESPACE_KEY = "dcv_namespace"
#: Key of :func:`bag_metadata`'s result listing the files without an MCAP footer.
TRUNCATED_KEY = "dcv_truncated_files"


class AnalysisError(ValueError):
    """A bag is missing, truncated, corrupt, or lacks the data an analysis needs."""


class Progress:
    """A one-line progress bar on a text stream (no-op when disabled)."""

    def __init__(self, total: int, stream: TextIO, enabled: bool, label: str) -> None:
        self.total = max(total, 1)
        self.stream = stream
        self.enabled = enabled
        self.label = label
        self.done = 0
        self._shown = -1

    def update(self, n: int = 1) -> None:
        """Count ``n`` more messages; redraw when the percentage changes."""
        self.done += n
        if not self.enabled:
            return
        pct = min(100, 100 * self.done // self.total)
        if pct != self._shown:
            self._shown = pct
            bar = "#" * (pct // 4) + "." * (25 - pct // 4)
            self.stream.write(f"\r{self.label} [{bar}] {pct:3d}% {self.done}/{self.total}")
            self.stream.flush()

    def finish(self) -> None:
        """End the line."""
        if self.enabled and self._shown >= 0:
            self.stream.write("\n")
            self.stream.flush()


def bag_metadata(bag: Path) -> dict[str, Any]:
    """Check the directory and its files before rosbags opens them; return metadata."""
    if not bag.exists():
        raise AnalysisError(f"bag {str(bag)!r} does not exist")
    if not bag.is_dir():
        raise AnalysisError(
            f"bag {str(bag)!r} is not a rosbag2 bag directory (give the directory "
            "holding metadata.yaml)"
        )
    meta_path = bag / "metadata.yaml"
    if not meta_path.is_file():
        hint = (
            " (the recorder did not finish a single file before it stopped)"
            if (bag / ACTIVE_DIR).exists()
            else ""
        )
        raise AnalysisError(f"bag {str(bag)!r} has no metadata.yaml{hint}")
    try:
        doc = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
        info = doc["rosbag2_bagfile_information"]
        files = [str(x) for x in info["relative_file_paths"]]
        storage = info["storage_identifier"]
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise AnalysisError(
            f"bag {str(bag)!r}: metadata.yaml is not valid rosbag2 metadata: {exc}"
        ) from None
    if storage != "mcap":
        raise AnalysisError(f"bag {str(bag)!r}: storage {storage!r} is not mcap")
    truncated: list[str] = []
    for name in files:
        f = bag / Path(name).name
        if not f.is_file():
            raise AnalysisError(
                f"bag {str(bag)!r}: file {f.name} listed in metadata.yaml is missing"
            )
        size = f.stat().st_size
        with f.open("rb") as fh:
            head = fh.read(8)
            fh.seek(max(size - 8, 0))
            tail = fh.read(8)
        if head != MCAP_MAGIC:
            raise AnalysisError(f"bag {str(bag)!r}: file {f.name} is not an MCAP file")
        if size < 16 or tail != MCAP_MAGIC:
            truncated.append(f.name)
    out = dict(info)
    out[TRUNCATED_KEY] = truncated
    out[NAMESPACE_KEY] = _bag_namespace(bag, info)
    return out


def _bag_namespace(bag: Path, info: dict[str, Any]) -> str:
    """The one ROS namespace of the system the bag recorded (``/`` for none).

    Raises
    ------
    AnalysisError
        If the bag holds the topics of systems in two namespaces.
    """
    names = [
        str(e["topic_metadata"]["name"])
        for e in info.get("topics_with_message_count") or []
        if isinstance(e, dict) and isinstance(e.get("topic_metadata"), dict)
    ]
    found = {ns for n in names if (ns := canonical_topic(n)[1]) is not None}
    if len(found) > 1:
        raise AnalysisError(
            f"bag {str(bag)!r} holds the topics of systems in {len(found)} namespaces "
            f"({', '.join(sorted(found))}): record one system per bag"
        )
    return found.pop() if found else "/"


def _canonical(topic: str, namespace: str) -> str:
    """A bag's topic name -> ``TopicSpec.name`` if it is of the bag's system's namespace
    (or global), else unchanged (not one of ours: ignored by the readers)."""
    name, ns = canonical_topic(topic)
    return name if ns is None or ns == namespace else topic


def iter_messages(
    bag: Path, info: dict[str, Any], warnings: list[str], wanted: set[str] | None = None
) -> Iterator[tuple[str, bytes]]:
    """``(topic, cdr_bytes)`` of a bag in file order, salvaging what can be salvaged.

    Topics are named in the root namespace (``TopicSpec.name``) whatever namespace the
    recorded system ran in (``info[NAMESPACE_KEY]``).

    A bag whose listed files all end in an MCAP footer is read with rosbags' reader. If a
    listed file is truncated (no footer), every listed file is read as a stream instead
    and the complete chunks of the truncated one are kept (:func:`salvage_mcap`). The
    unfinished file of a killed recorder (``.active/``) is salvaged the same way. Each
    salvaged file adds a warning naming the time range it gave.

    Parameters
    ----------
    bag
        Bag directory (checked by :func:`bag_metadata`, which gives ``info``).
    info
        Its metadata (with the truncated file names under ``TRUNCATED_KEY``).
    warnings
        Receives one line per salvaged file.
    wanted
        Topics to yield (None: all).
    """
    from rosbags.rosbag2 import Reader

    truncated = list(info.get(TRUNCATED_KEY, []))
    files = [bag / Path(str(n)).name for n in info["relative_file_paths"]]
    ns = str(info.get(NAMESPACE_KEY, "/"))
    if not truncated:
        with Reader(bag) as reader:
            names = {c.id: _canonical(c.topic, ns) for c in reader.connections}
            conns = [c for c in reader.connections if wanted is None or names[c.id] in wanted]
            for conn, _ts, raw in reader.messages(connections=conns):
                yield names[conn.id], raw
    else:
        for f in files:
            yield from _salvaged(f, f.name in truncated, warnings, wanted, ns)
    # the open file: .active/NAME_k.mcap (.active/NAME_k/NAME_k.mcap in older bags)
    stage = bag / ACTIVE_DIR
    active = sorted([*stage.glob("*.mcap"), *stage.glob("*/*.mcap")]) if stage.is_dir() else []
    for f in active:
        yield from _salvaged(f, True, warnings, wanted, ns)


def _salvaged(
    f: Path, truncated: bool, warnings: list[str], wanted: set[str] | None, ns: str
) -> Iterator[tuple[str, bytes]]:
    report = Salvage(f.name)
    for bag_topic, _ts, raw in salvage_mcap(f, report):
        topic = _canonical(bag_topic, ns)
        if wanted is None or topic in wanted:
            yield topic, raw
    if truncated or report.stopped_by:
        warnings.append(
            f"file {f.name} is truncated ({f.stat().st_size} bytes, no MCAP footer); "
            f"recovered {report.count} messages from its complete chunks, {report.time_range()}"
        )


def metadata_topics(info: dict[str, Any]) -> dict[str, int]:
    """Topic -> message count as ``metadata.yaml`` lists them (empty if it lists none)."""
    out: dict[str, int] = {}
    ns = str(info.get(NAMESPACE_KEY, "/"))
    for entry in info.get("topics_with_message_count") or []:
        try:
            name = _canonical(str(entry["topic_metadata"]["name"]), ns)
            out[name] = int(entry["message_count"])
        except (KeyError, TypeError, ValueError):
            continue
    return out


def metadata_types(info: dict[str, Any]) -> dict[str, str]:
    """Topic (``TopicSpec.name``, namespace removed) -> message type as ``metadata.yaml``
    lists them, the current type of :mod:`dcv_control.io.topics` for a topic it does not
    list. A bag of the old layout
    names ``std_msgs/msg/Float64MultiArray`` for the state topics; the decoders of
    :mod:`dcv_control.io.wire` take either."""
    out = {t.name: t.msgtype for t in ALL_TOPICS}
    ns = str(info.get(NAMESPACE_KEY, "/"))
    for entry in info.get("topics_with_message_count") or []:
        try:
            name = _canonical(str(entry["topic_metadata"]["name"]), ns)
            out[name] = str(entry["topic_metadata"]["type"])
        except (KeyError, TypeError):
            continue
    return out
