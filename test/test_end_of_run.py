"""A node that ends normally waits until its reliable subscribers acknowledged all it
sent (:func:`dcv_control.ros.ros_io.wait_for_acks`), at most a bounded time: a subscriber
process stopped with SIGSTOP (it cannot acknowledge) holds the wait to its bound and is
named; once it runs again the wait ends with everything acknowledged."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("rclpy")

from std_msgs.msg import Float64

from dcv_control.ros.ros_io import wait_for_acks

DOMAIN = "128"  # of its own (docs: the test domains)
TOPIC = "/ack_test"
SUBSCRIBER = f"""
import sys, time
import rclpy
from rclpy.context import Context
from std_msgs.msg import Float64
ctx = Context()
rclpy.init(context=ctx)
node = rclpy.create_node("ack_subscriber", context=ctx)
node.create_subscription(Float64, "{TOPIC}", lambda m: None, 10)
print("ready", flush=True)
sys.stdin.read()  # never spins: acknowledging is the middleware's, not the executor's
"""


def test_wait_for_acks_names_a_stopped_subscriber_then_completes() -> None:
    import rclpy
    from rclpy.context import Context

    env = dict(os.environ, ROS_DOMAIN_ID=DOMAIN, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    os.environ.update(ROS_DOMAIN_ID=DOMAIN, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    child = subprocess.Popen(
        [sys.executable, "-c", SUBSCRIBER],
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "ready"
        node = rclpy.create_node("ack_publisher", context=ctx)
        pub = node.create_publisher(Float64, TOPIC, 10)
        deadline = time.monotonic() + 120.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.05)  # discovery (no message is waited for by time)
        assert pub.get_subscription_count() == 1
        for i in range(5):
            pub.publish(Float64(data=float(i)))
        assert wait_for_acks(node, 60.0) == []
        os.kill(child.pid, signal.SIGSTOP)
        for i in range(5):
            pub.publish(Float64(data=float(i)))
        t0 = time.monotonic()
        assert wait_for_acks(node, 0.5) == [TOPIC]
        assert time.monotonic() - t0 >= 0.5  # it waited its bound
        os.kill(child.pid, signal.SIGCONT)
        assert wait_for_acks(node, 60.0) == []
        node.destroy_node()
    finally:
        os.kill(child.pid, signal.SIGCONT)
        child.kill()
        child.wait()
        rclpy.shutdown(context=ctx)
