"""The topic type of the DCV system: :class:`TopicSpec` (name, message type, QoS, rate,
meaning) and the namespace rules it follows; the topics themselves are in
:mod:`dcv_control.io.topics`, which re-exports every name here (no ROS import)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

__all__ = [
    "GLOBAL_TOPIC_NAMES",
    "Durability",
    "NamespaceError",
    "Reliability",
    "TopicSpec",
    "normalise_namespace",
]

Reliability = Literal["reliable", "best_effort"]
#: Topics that stay absolute whatever the node's namespace (ROS conventions).
GLOBAL_TOPIC_NAMES: frozenset[str] = frozenset(
    {"/clock", "/diagnostics", "/parameter_events", "/tf"}
)
_NAMESPACE_PART = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class NamespaceError(ValueError):
    """A ROS namespace that breaks the naming rules, or a bag mixing namespaces."""


def normalise_namespace(namespace: str) -> str:
    """``''``, ``'/'`` -> ``'/'``; ``'ship1'``, ``'/a/b'`` -> ``'/ship1'``, ``'/a/b'``.

    Raises
    ------
    NamespaceError
        If a part is empty or not ``[A-Za-z_][A-Za-z0-9_]*`` (the ROS 2 name rules).
    """
    ns = namespace.strip()
    if ns in ("", "/"):
        return "/"
    parts = ns.strip("/").split("/")
    bad = [p for p in parts if not _NAMESPACE_PART.fullmatch(p)]
    if bad or ns.endswith("/"):
        raise NamespaceError(
            f"namespace = {namespace!r} is not a ROS namespace: parts must match "
            "[A-Za-z_][A-Za-z0-9_]*, separated by single '/', no trailing '/'"
        )
    return "/" + "/".join(parts)


Durability = Literal["volatile", "transient_local"]


@dataclass(frozen=True)
class TopicSpec:
    """A topic: name, ROS message type (``pkg/msg/Type``), QoS, rate and meaning."""

    name: str
    msgtype: str
    reliability: Reliability = "reliable"
    durability: Durability = "volatile"
    depth: int = 100
    rate: str = "every step (1/dt, about 1 kHz)"
    meaning: str = ""

    @property
    def ros_name(self) -> str:
        """The name nodes create endpoints with: relative (namespaced, remappable), except
        the global topics."""
        return self.name if self.name in GLOBAL_TOPIC_NAMES else self.name.lstrip("/")

    def in_namespace(self, namespace: str) -> str:
        """The fully qualified name in ``namespace`` (no remapping), e.g. ``/ship1/dcv/...``."""
        if self.name in GLOBAL_TOPIC_NAMES:
            return self.name
        ns = normalise_namespace(namespace)
        return self.name if ns == "/" else f"{ns}/{self.ros_name}"
