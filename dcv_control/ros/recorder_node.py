"""The recorder node of ``dcv-run``: subscribes to every topic of the system and writes
the raw CDR bytes to a :class:`~dcv_control.io.recording.BagRecorder`, stamped with the
latest ``/clock`` time, the full estimate decimated like the offline runner's: the estimate
of step ``k`` is kept when ``k`` is a multiple of the decimation, ``k`` read from the
message's own stamp, so that an estimate lost on the way is a gap in the bag, never a
shifted grid.
"""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterEvent
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from visualization_msgs.msg import MarkerArray

from dcv_control.core.run_clock import RunClock
from dcv_control.io import markers, topics, wire
from dcv_control.io.live import LiveView
from dcv_control.io.recording import BagRecorder
from dcv_control.ros import interfaces
from dcv_control.ros.ros_io import stamp_seconds, steady_timer

__all__ = [
    "MESSAGE_CLASSES",
    "RECORDER_GATE_CLOSED_LOOP",
    "RECORDER_GATE_GENERAL",
    "RECORDER_GATE_OPEN_LOOP",
    "RecorderNode",
]

MESSAGE_CLASSES: dict[str, Any] = {
    "rosgraph_msgs/msg/Clock": Clock,
    "sensor_msgs/msg/Imu": Imu,
    "geometry_msgs/msg/WrenchStamped": WrenchStamped,
    "geometry_msgs/msg/PoseWithCovarianceStamped": PoseWithCovarianceStamped,
    "nav_msgs/msg/Odometry": Odometry,
    "diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray,
    "rcl_interfaces/msg/ParameterEvent": ParameterEvent,
    "visualization_msgs/msg/MarkerArray": MarkerArray,
    **interfaces.MESSAGE_CLASSES,
}

#: Topics whose publishers the recorder must have matched before it subscribes to the
#: accelerometer batch (closed loop); the plant starts only once the batch has its
#: subscribers (``sim.start_subscribers``), so no message of these is lost to a late match.
RECORDER_GATE_CLOSED_LOOP = (
    topics.CLOCK,
    topics.TRUTH,
    topics.TRUTH_STATE,
    topics.FORCE,
    topics.ESTIMATE,
    topics.ESTIMATE_PHYSICAL,
    *topics.CABLE_TOPICS,
)
RECORDER_GATE_OPEN_LOOP = (topics.CLOCK, topics.TRUTH, topics.TRUTH_STATE, topics.TRUTH_CABLE)
#: The gate of a general system (``--system``): its batch is subscribed last.
RECORDER_GATE_GENERAL = (
    topics.CLOCK,
    topics.TRUTH,
    topics.GENERAL_TRUTH_STATE,
    topics.FORCE,
    topics.GENERAL_ESTIMATE,
)


class RecorderNode(Node):
    """Subscribes to every DCV topic and writes raw CDR to a :class:`BagRecorder`.

    The accelerometer batch is subscribed last, once every publisher of the gate topics
    (:data:`RECORDER_GATE_CLOSED_LOOP`, or the open-loop set) is matched: the plant waits
    for the batch's subscribers before its first step, so the recorder has matched the
    controller's force and the observer's estimates by then (a late match of a volatile
    topic would lose its first messages).

    In a ``namespace`` it subscribes to the system's names there
    (:func:`~dcv_control.io.topics.system_topic_name`) and keeps only the parameter events
    of nodes in that namespace: a system in another namespace on the domain is not recorded.
    """

    def __init__(
        self,
        recorder: BagRecorder | None,
        *,
        estimate_every: int,
        clock: RunClock,
        context: Context | None = None,
        closed_loop: bool = True,
        namespace: str = "/",
        general: bool = False,
    ) -> None:
        super().__init__("dcv_recorder", context=context, namespace=namespace)
        #: the DCV's topics, or a general system's (``dcv-run --system``)
        self.topic_set = (
            topics.GENERAL_SYSTEM_TOPICS if general else (*topics.ALL_TOPICS, *topics.CABLE_TOPICS)
        )
        #: what the bag holds: the topics subscribed, and /tf derived from the truth cable
        self.recorded_topics = self.topic_set if general else (*self.topic_set, topics.TF)
        #: ``dcv-run --live``: every message recorded also goes to this server
        self.live: LiveView | None = None
        self.batch = topics.GENERAL_BATCH if general else topics.ACCEL_BATCH
        self.estimate = topics.GENERAL_ESTIMATE if general else topics.ESTIMATE
        self.system_namespace = topics.normalise_namespace(namespace)
        self.strangers = 0  # parameter events of nodes outside the namespace (not recorded)
        #: None until the bag is created (messages before that are counted, not written)
        self.recorder = recorder
        self.now_ns = 0
        #: the full estimate of step k is recorded when k % estimate_every == 0
        self.estimate_every = max(1, estimate_every)
        self.clock = clock
        self.received: dict[str, int] = {t.name: 0 for t in self.topic_set}
        self.subscriptions_by_topic: dict[str, Subscription] = {}
        self.gate: tuple[topics.TopicSpec, ...] = (
            RECORDER_GATE_CLOSED_LOOP if closed_loop else RECORDER_GATE_OPEN_LOOP
        )
        if general:
            self.gate = RECORDER_GATE_GENERAL
        for spec in self.topic_set:
            if spec.name != self.batch.name:
                self._subscribe(spec)
        self._gate_timer = steady_timer(self, 0.005, self._open_gate)

    def _subscribe(self, spec: topics.TopicSpec) -> None:
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_ALL,
            reliability=(
                ReliabilityPolicy.RELIABLE
                if spec.reliability == "reliable"
                else ReliabilityPolicy.BEST_EFFORT
            ),
        )

        # no matched-event callback: rclpy's EventsExecutor can crash when an event
        # callback's entity is destroyed while a peer's endpoints vanish (ros2/rclpy#1644,
        # a node killed mid-run); the gate polls the matched count instead
        self.subscriptions_by_topic[spec.name] = self.create_subscription(
            MESSAGE_CLASSES[spec.msgtype],
            topics.system_topic_name(spec, self.system_namespace),
            self._writer_for(spec),
            qos,
            raw=True,
        )

    def _open_gate(self) -> None:
        """Subscribe to the batch once every gate topic has a matched publisher."""
        subs = self.subscriptions_by_topic
        if all(subs[t.name].get_publisher_count() >= 1 for t in self.gate):
            self._gate_timer.cancel()
            self.destroy_timer(self._gate_timer)
            self._subscribe(self.batch)

    def _writer_for(self, spec: topics.TopicSpec) -> Any:
        def write(data: bytes) -> None:
            self.on_message(spec, data)

        return write

    def on_message(self, spec: topics.TopicSpec, data: bytes) -> None:
        """Write one message (decimating the full estimate)."""
        self.received[spec.name] += 1
        if spec.name == topics.CLOCK.name:
            self.now_ns = wire.decode_clock(data)
        if spec.name == self.estimate.name and not self._estimate_due(data):
            return
        if spec.name == topics.PARAMETER_EVENTS.name and not self._own_event(data):
            self.strangers += 1
            return
        if self.live is not None:  # what the bag records, as it is recorded
            self.live.log(spec, self.now_ns, data)
        if self.recorder is not None and not self.recorder.closed:
            self.recorder.write(spec, self.now_ns, data)
            if spec.name == topics.TRUTH_CABLE.name:  # the frames, as dcv-sim records them
                self.recorder.write(topics.TF, self.now_ns, markers.tf_of_truth_cable(data))

    def _estimate_due(self, data: bytes) -> bool:
        """The estimate's step (from its stamp) is on the recorded grid."""
        t = stamp_seconds(wire.decode_header_stamp(data, self.estimate.msgtype))
        return self.clock.step(t) % self.estimate_every == 0

    def _own_event(self, data: bytes) -> bool:
        """A parameter event of a node in this system's namespace."""
        try:
            node = wire.decode_parameter_event_node(data)
        except wire.WireError:
            return False
        return (node.rsplit("/", 1)[0] or "/") == self.system_namespace
