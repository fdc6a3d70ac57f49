"""The floor of a 3-process lockstep chain: a bare ring A -> B -> C -> A through DDS.

Three processes (this script with a role), each on the package's executor
(:func:`dcv_control.ros.ros_io.make_executor`), pass one message around a ring and forward it
at once, without any other work: the round trips per second bound what a lockstep loop
with three serial hops (plant -> observer -> controller -> plant) can reach on the
machine it runs on with rclpy + Fast DDS, whatever the nodes compute. Payloads: the accelerometer
sample (sensor_msgs/Imu) and an array of the estimate's size (Float64MultiArray, 33 kB).

Run: ``.venv/bin/python benchmarks/bench_dds_ring.py [--trips 3000]``. Prints round trips
per second, time per hop and the median publish call at A. Asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray

from dcv_control.io import wire
from dcv_control.ros.ros_io import make_executor

NEXT = {"a": "b", "b": "c", "c": "a"}
PAYLOADS: dict[str, type] = {"imu": Imu, "estimate": Float64MultiArray}


def _estimate_sized() -> bytes:
    return wire.float64_array(np.zeros(4 + 2 * 2029 + 101 + 2), "estimate-sized")


def member(role: str, trips: int, payload: str) -> None:
    """One member of the ring; ``a`` starts it and prints the figures."""
    msgtype = PAYLOADS[payload]
    data = wire.imu(0, 1.0) if payload == "imu" else _estimate_sized()
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node(f"ring_{role}", context=ctx)
    qos = QoSProfile(
        depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
    )
    pub = node.create_publisher(msgtype, f"/bench_ring_{NEXT[role]}", qos)
    received = [0]
    publish_s: list[float] = []

    def forward(msg: bytes) -> None:
        received[0] += 1
        t0 = time.perf_counter()
        pub.publish(msg)
        publish_s.append(time.perf_counter() - t0)

    node.create_subscription(msgtype, f"/bench_ring_{role}", forward, qos, raw=True)
    executor = make_executor(ctx)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 60.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        if role == "a":
            settle = time.monotonic() + 1.0  # every member matched both ways
            while time.monotonic() < settle:
                executor.spin_once(timeout_sec=0.01)
            t0 = time.perf_counter()
            pub.publish(data)
            while received[0] < trips:
                executor.spin_once(timeout_sec=0.1)
            wall = time.perf_counter() - t0
            print(
                f"  {payload:9s} {trips / wall:7.0f} round trips/s  {wall / trips / 3 * 1e6:6.0f} "
                f"us per hop  publish {np.median(publish_s) * 1e6:5.0f} us (median at A)"
            )
        else:
            while received[0] < trips and ctx.ok():
                executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trips", type=int, default=3000)
    parser.add_argument("--role", choices=sorted(NEXT), help=argparse.SUPPRESS)
    parser.add_argument("--payload", choices=sorted(PAYLOADS), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role is not None:
        member(args.role, args.trips, args.payload)
        return
    print("3-process DDS ring (the floor of a 3-hop lockstep step):")
    for i, payload in enumerate(("imu", "estimate")):
        env = dict(os.environ)
        env["ROS_DOMAIN_ID"] = str(150 + (os.getpid() + i) % 50)
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        cmd = [sys.executable, __file__, "--trips", str(args.trips), "--payload", payload]
        procs = [subprocess.Popen([*cmd, "--role", r], env=env) for r in ("b", "c", "a")]
        for p in procs[::-1]:
            p.wait(timeout=300)


if __name__ == "__main__":
    main()
