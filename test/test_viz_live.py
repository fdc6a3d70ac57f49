"""The live view: a WebSocket client decodes cable messages while a lockstep dcv-run goes
on; a client that hangs up and a port in use never hold up the loop."""

from __future__ import annotations

import asyncio
import io
import json
import struct
import threading
from pathlib import Path
from typing import Any

import pytest
import yaml

import foxglove
from dcv_control.io import markers, topics
from dcv_control.io.live import LiveView

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "params" / "dcv_paper.yaml"
#: A private ROS domain for this file's run.
DOMAIN = 91
#: Foxglove WebSocket protocol: the SDK server's subprotocol, the binary opcode of a message.
SUBPROTOCOL = "foxglove.sdk.v1"
OP_MESSAGE_DATA = 1
#: Upper bounds of the waits (the test waits on events; these only bound a failure).
BOUND_S = 120.0


class Subscribed(foxglove.ServerListener):
    """Sets an event once ``want`` subscriptions reached the server."""

    def __init__(self, want: int, event: threading.Event) -> None:
        self.want, self.count, self.event = want, 0, event

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.count += 1
        if self.count >= self.want:
            self.event.set()


class Client(threading.Thread):
    """A Foxglove WebSocket client (``websockets``) subscribing to ``topic``: decodes
    each message as a MarkerArray (``hang_up``: closes the connection at the first)."""

    def __init__(self, port: int, topic: str, *, hang_up: bool = False) -> None:
        super().__init__(daemon=True)
        self.port, self.topic, self.hang_up = port, topic, hang_up
        self.decoded: list[tuple[int, list[markers.Marker]]] = []
        self.got_three = threading.Event()
        #: set when the session failed (the test then stops waiting for subscriptions)
        self.failed = threading.Event()
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            asyncio.run(self._session())
        except BaseException as exc:  # reported by the test
            self.error = exc
            self.got_three.set()
            self.failed.set()

    async def _session(self) -> None:
        import websockets

        url = f"ws://127.0.0.1:{self.port}"
        async with websockets.connect(url, subprotocols=[SUBPROTOCOL]) as ws:  # type: ignore[list-item]
            async for frame in ws:
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    for ch in msg.get("channels", []) if msg.get("op") == "advertise" else []:
                        if ch["topic"] == self.topic:
                            assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg"
                            sub = {"id": 1, "channelId": ch["id"]}
                            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [sub]}))
                    continue
                if frame[0] != OP_MESSAGE_DATA:
                    continue
                if self.hang_up:
                    return  # closes the connection mid-stream
                _sub, _log_time = struct.unpack_from("<IQ", frame, 1)
                self.decoded.append(markers.decode_marker_array(frame[13:]))
                if len(self.decoded) >= 3:
                    self.got_three.set()
                    return


def test_client_decodes_cables_during_a_lockstep_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dcv_control.ros.system import run_system

    monkeypatch.setenv("ROS_DOMAIN_ID", str(DOMAIN))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    fast = tmp_path / "fast.yaml"
    fast.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"sim": {"dt": 0.005}}}}))
    ready = threading.Event()  # both subscribed, or a client failed
    listener = Subscribed(2, ready)
    view = LiveView(topics.CABLE_TOPICS, 0, listener=listener)
    try:
        good = Client(view.port, topics.TRUTH_CABLE.name)
        rude = Client(view.port, topics.TRUTH_CABLE.name, hang_up=True)
        good.failed, rude.failed = ready, ready
        good.start()
        rude.start()
        assert ready.wait(BOUND_S), "the clients did not subscribe"
        assert good.error is None and rude.error is None, (good.error, rude.error)
        outcome = run_system(
            [PAPER, fast], tmp_path / "run", overrides={"sim.duration": 2.0}, live=view,
            discovery_wait_s=1.0,
        )  # fmt: skip
        assert good.got_three.wait(BOUND_S)
        rude.join(BOUND_S)
    finally:
        view.close()
    assert good.error is None and rude.error is None
    assert outcome.complete and outcome.counts[topics.TRUTH_CABLE.name] == 21
    stamps = [stamp for stamp, _ms in good.decoded]
    assert stamps == sorted(stamps) and len(stamps) == 3
    line = good.decoded[0][1][0]
    assert line.ns == "truth" and line.type == markers.LINE_STRIP and len(line.points) > 2


def test_port_in_use_is_a_warning_and_log_does_nothing() -> None:
    first = LiveView(topics.CABLE_TOPICS, 0)
    warn = io.StringIO()
    try:
        second = LiveView(topics.CABLE_TOPICS, first.port, warn=warn)
        assert not second.active and second.port == 0
        assert "live view off" in warn.getvalue()
        second.log(topics.TRUTH_CABLE, 0, b"\x00\x01\x00\x00")  # returns, sends nothing
        first.log(topics.TRUTH_CABLE, 0, b"\x00\x01\x00\x00")  # nobody subscribed
    finally:
        first.close()
    first.close()  # idempotent


def test_node_parameter_serves_the_cable_topic_on_its_port() -> None:
    """``viz.live_port`` P: the observer's cable publisher serves on P + 1 (plant_sim's on
    P) and streams what it publishes."""
    from dataclasses import replace

    import numpy as np
    from conftest import private_ros_context
    from rclpy.node import Node

    from dcv_control.core.config import load_scenario
    from dcv_control.core.schema import VizConfig
    from dcv_control.ros.cable_publisher import CablePublisher

    probe = LiveView((), 0)  # a free port P, then P + 1 for the observer
    port = probe.port
    probe.close()
    scenario = load_scenario()
    scenario = replace(scenario, viz=VizConfig(live_port=port))
    n = scenario.grid.N + 1
    with private_ros_context(DOMAIN + 1) as ctx:
        node = Node("observer", context=ctx)
        try:
            cable = CablePublisher(node, topics.ESTIMATE_CABLE, scenario)
            assert cable.live is not None and cable.live.port == port + 1
            est = type("Est", (), {"t": 0.0, "z": np.zeros(n), "w": np.ones(n), "b_L_hat": 1.0})
            cable.estimate(0, est)  # published, and offered to the (unsubscribed) server
            cable.live.close()
        finally:
            node.destroy_node()
