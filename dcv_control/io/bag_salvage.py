"""What a bag's MCAP files hold when their writer never finished them: the messages of
the complete chunks of a file without summary or footer (a killed recorder's last file),
read as a stream.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from dcv_control.io.cdr import NS_PER_S

__all__ = ["Salvage", "salvage_mcap"]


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
