"""The live view: a run's CDR messages on a Foxglove WebSocket server on localhost.

:class:`LiveView` starts a ``foxglove-sdk`` WebSocket server (its own thread, in Rust)
and advertises one channel per topic with the topic's ``ros2msg`` schema, the definition
rosbags' typestore generates (the text every bag embeds), so the Foxglove app and any
client of the Foxglove WebSocket protocol decode the ``cdr`` messages by field name.
:meth:`LiveView.log` hands the bytes a run writes or publishes to the server and returns
at once: a channel nobody subscribed to costs a check, and a slow client loses its oldest
messages (the server's per-client backlog), it never holds up the loop. A port that
cannot be opened is a warning, after which :meth:`log` does nothing.

``dcv-run --live [--port P]`` streams what its recorder records; plant_sim and the
observer stream their cable topics when ``viz.live_port`` is set
(``docs/visualisation.md``). Nothing here imports ROS.
"""

from __future__ import annotations

import argparse
import atexit
import sys
from collections.abc import Iterable
from typing import Any, TextIO

from dcv_control.io.topics import (
    CABLE_TOPICS,
    NamespaceError,
    TopicSpec,
    normalise_namespace,
    system_topic_name,
)
from dcv_control.io.wire import typestore

__all__ = ["DEFAULT_PORT", "LiveView", "add_live_arguments", "live_view", "schema_text"]

#: The Foxglove app's default connection (ws://localhost:8765).
DEFAULT_PORT = 8765
#: Messages kept per client before the oldest are dropped (the SDK's default is 1024).
BACKLOG = 1024


def schema_text(msgtype: str) -> str:
    """The ``ros2msg`` definition of ``msgtype`` with its dependencies (as in a bag)."""
    text, _ = typestore().generate_msgdef(msgtype, ros_version=2)
    return str(text)


class LiveView:
    """A Foxglove WebSocket server streaming ``specs`` (see module docstring).

    Parameters
    ----------
    specs : the topics (channels are advertised for all of them at once).
    port : TCP port on 127.0.0.1; 0 = a free port (see :attr:`port`).
    namespace : the run's namespace (channel names as a recorder of the run names them).
    listener : a ``foxglove.ServerListener`` (``on_subscribe`` etc.), e.g. to learn that a
        client subscribed.
    warn : where a server that cannot start is reported (stderr).

    A topic logged that is not in ``specs`` gets its channel at its first message.
    """

    def __init__(
        self,
        specs: Iterable[TopicSpec],
        port: int = DEFAULT_PORT,
        *,
        namespace: str = "/",
        name: str = "dcv_crane",
        listener: Any = None,
        warn: TextIO | None = None,
    ) -> None:
        import foxglove

        self._context = foxglove.Context()
        self._channels: dict[str, Any] = {}
        self._namespace = namespace
        self.server: Any = None
        try:
            self.server = foxglove.start_server(
                name=name,
                host="127.0.0.1",
                port=port,
                context=self._context,
                server_listener=listener,
                message_backlog_size=BACKLOG,
            )
        except Exception as exc:  # the SDK raises its own error on a port in use
            out = warn if warn is not None else sys.stderr
            out.write(f"{name}: warning: live view off: no server on port {port}: {exc}\n")
            return
        for spec in specs:
            self._channel(spec)
        atexit.register(self.close)

    def _channel(self, spec: TopicSpec) -> Any:
        import foxglove

        schema = foxglove.Schema(
            name=spec.msgtype, encoding="ros2msg", data=schema_text(spec.msgtype).encode()
        )
        channel = foxglove.Channel(
            system_topic_name(spec, self._namespace),
            schema=schema,
            message_encoding="cdr",
            context=self._context,
        )
        self._channels[spec.name] = channel
        return channel

    @property
    def port(self) -> int:
        """The port the server listens on (0 if it did not start)."""
        return int(self.server.port) if self.server is not None else 0

    @property
    def active(self) -> bool:
        """Whether the server runs."""
        return self.server is not None

    def log(self, spec: TopicSpec, stamp_ns: int, data: bytes | memoryview) -> None:
        """Hand one message (CDR bytes, stamped ``stamp_ns`` of simulation time) to the
        subscribed clients; returns at once."""
        if self.server is None:
            return
        channel = self._channels.get(spec.name)
        if channel is None:
            channel = self._channel(spec)
        if channel.has_sinks():
            channel.log(bytes(data), log_time=int(stamp_ns))

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self.server is not None:
            server, self.server = self.server, None
            for channel in self._channels.values():
                channel.close()
            server.stop()


def add_live_arguments(parser: argparse.ArgumentParser) -> None:
    """``--live`` and ``--port P`` of ``dcv-run``."""
    parser.add_argument(
        "--live",
        action="store_true",
        help="stream every topic on a Foxglove WebSocket server on localhost while the run "
        "goes on (open ws://localhost:PORT in the Foxglove app; docs/visualisation.md)",
    )
    parser.add_argument(
        "--port", type=int, default=DEFAULT_PORT, help=f"--live: the port ({DEFAULT_PORT})"
    )


def live_view(args: argparse.Namespace) -> LiveView | None:
    """The server of ``dcv-run --live`` (None without ``--live``): the cable topics
    advertised at once, the others at their first message; its address on stderr."""
    if not args.live:
        return None
    try:
        namespace = normalise_namespace(args.namespace)
    except NamespaceError:
        namespace = "/"  # dcv-run refuses the namespace itself
    view = LiveView(CABLE_TOPICS, args.port, namespace=namespace, name="dcv-run")
    if view.active:
        sys.stderr.write(f"dcv-run: live view on ws://localhost:{view.port}\n")
    return view
