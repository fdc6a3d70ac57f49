"""The ``dcv_crane_msgs`` message definitions for rosbags, from their ``.msg`` text.

The offline side (``dcv-sim``, ``dcv-analyze``, ``dcv-replay``, the recorder) never
imports the generated ROS package: it registers the same types in the rosbags typestore
from the ``.msg`` files, so no colcon build is needed offline and the bags carry the
same ``ros2msg`` schemas (and RIHS01 hashes) as the ROS nodes' messages.

The ``.msg`` files are read from the first directory that has them:
``$DCV_CRANE_MSGS_DIR``; the source tree (``<repo>/dcv_crane_msgs/msg``, an editable or
source checkout); ``share/dcv_crane_msgs/msg`` of an ``AMENT_PREFIX_PATH`` entry (a
sourced workspace or a ROS install); ``install/dcv_crane_msgs`` of this source tree.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

PACKAGE = "dcv_crane_msgs"
#: The messages of the package (file stem = type name), dependencies first.
MESSAGES = (
    "TruthSample",
    "Measurement",
    "AccelBatch",
    "ObserverEstimate",
    "ObserverPhysical",
    "TruthState",
    "TruthTension",
    "TruthSummary",
    "GeneralBatch",
    "GeneralState",
)


class MsgTypesError(ValueError):
    """The ``.msg`` files of ``dcv_crane_msgs`` are not found or do not parse."""


def msg_type(name: str) -> str:
    """``'AccelBatch'`` -> ``'dcv_crane_msgs/msg/AccelBatch'``."""
    return f"{PACKAGE}/msg/{name}"


def msg_dir() -> Path:
    """The directory holding the package's ``.msg`` files (order in the module docstring).

    Raises
    ------
    MsgTypesError
        If none of the places has them.
    """
    here = Path(__file__).resolve().parents[2]
    candidates: list[Path] = []
    given = os.environ.get("DCV_CRANE_MSGS_DIR")
    if given:
        candidates.append(Path(given))
    candidates.append(here / PACKAGE / "msg")
    for entry in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if entry:
            candidates.append(Path(entry) / "share" / PACKAGE / "msg")
    candidates.append(here / "install" / PACKAGE / "share" / PACKAGE / "msg")
    for path in candidates:
        if all((path / f"{m}.msg").is_file() for m in MESSAGES):
            return path
    raise MsgTypesError(
        f"the .msg files of {PACKAGE} ({', '.join(MESSAGES)}) are in none of "
        + ", ".join(str(p) for p in candidates)
    )


def msg_texts() -> dict[str, str]:
    """ROS type name -> ``.msg`` text of every message of the package."""
    path = msg_dir()
    return {msg_type(m): (path / f"{m}.msg").read_text(encoding="utf-8") for m in MESSAGES}


def register(typestore: Any) -> None:
    """Add the package's messages to a rosbags ``Typestore`` (in place).

    Raises
    ------
    MsgTypesError
        If a ``.msg`` file does not parse.
    """
    from rosbags.typesys import get_types_from_msg

    types: dict[str, Any] = {}
    for name, text in msg_texts().items():
        try:
            types.update(get_types_from_msg(text, name))
        except Exception as exc:  # rosbags raises its TypesysError, or a parser error
            raise MsgTypesError(f"{name}: cannot parse its .msg text: {exc}") from exc
    typestore.register(types)
