"""A node's cable topic: plant_sim's ``/dcv/truth/cable``, the observer's
``/dcv/estimate/cable`` (``visualization_msgs/MarkerArray``, the bytes of
:mod:`dcv_control.io.markers`, every ``viz.rate``), and with ``viz.live_port`` set the
same messages on a Foxglove WebSocket server on localhost (plant_sim on the port, the
observer on the port + 1; :class:`dcv_control.io.live.LiveView`).

The PyPI ROS wheels have no ``tf2_msgs``, so the nodes publish no ``/tf`` (``dcv-sim``
bags carry it; the markers need none: they are in frame ``world``).
"""

from __future__ import annotations

import math
from typing import Any

from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from dcv_control.core.config import Scenario
from dcv_control.io import markers, topics, wire
from dcv_control.io.live import LiveView
from dcv_control.ros.ros_io import qos_of

__all__ = ["CablePublisher"]


class CablePublisher:
    """The cable topic ``spec`` of ``node`` (see module docstring).

    Parameters
    ----------
    node : the publishing node.
    spec : :data:`~dcv_control.io.topics.TRUTH_CABLE` or ``ESTIMATE_CABLE``.
    scenario, plant : the model's scenario and the plant's own (the truth is drawn on it).
    """

    def __init__(
        self, node: Node, spec: topics.TopicSpec, scenario: Scenario, plant: Scenario | None = None
    ) -> None:
        self.spec = spec
        self.scene = markers.CableScene.of(scenario, plant)
        self.dt = scenario.grid.dt
        self.start_time = scenario.sim.start_time  # t_k = start_time + k dt
        self.pub = node.create_publisher(MarkerArray, spec.ros_name, qos_of(spec))
        self._ahead: list[tuple[int, bytes]] = []
        self.live: LiveView | None = None
        port = scenario.viz.live_port
        if port:
            own = port + (spec is topics.ESTIMATE_CABLE)
            self.live = LiveView([spec], own, namespace=node.get_namespace(), name=node.get_name())

    def _send(self, stamp: int, data: bytes) -> None:
        self.pub.publish(data)
        if self.live is not None:
            self.live.log(self.spec, stamp, data)

    def truth(self, k: int, truth: Any, *, hold: bool = False) -> None:
        """Plant_sim at step k (``truth``: a TruthView: z, w, b0, b_L; an ocean current
        if it has one); ``hold``: a step ahead of wall time, sent by :meth:`flush`."""
        if self.scene.due(k):
            stamp = wire.seconds_to_ns(self.start_time + k * self.dt)
            current = float(getattr(truth, "current", math.nan))
            data, _tf = self.scene.truth(stamp, truth.z, truth.w, truth.b0, truth.b_L, current)
            if hold:
                self._ahead.append((stamp, data))
            else:
                self._send(stamp, data)

    def flush(self) -> None:
        """Send the cables held back by :meth:`truth` (with their period's batch)."""
        for stamp, data in self._ahead:
            self._send(stamp, data)
        self._ahead.clear()

    def estimate(self, k: int, est: Any) -> None:
        """The observer's estimate ``est`` (z, w, b_L_hat, t) published at step k."""
        if self.scene.due(k):
            stamp = wire.seconds_to_ns(float(est.t))
            self._send(stamp, self.scene.estimate(stamp, est.z, est.w, est.b_L_hat))
