"""Benchmarks of the loop through DDS (prints figures; not a test).

1. Lockstep plant_sim (its own process, the installed executable) against an echo
   controller in this process (answers each /clock t_k with a force stamped t_k):
   steps per second.
2. The 3-process lockstep loop (plant_sim, observer, controller executables): real-time
   factor, measured on /clock between the first and the last step (start-up excluded).
3. Realtime mode (plant paced by a wall timer at dt): measurement-to-force latency,
   the wall time from receiving /dcv/payload/accel for step k to receiving
   /dcv/crane/force for step k, both seen by this process: p50 / p99.

The probe in this process subscribes only to the topics an item needs (/clock for 2;
/clock and the accelerometer, whose subscriber the plant waits for, for 1; /clock, the
accelerometer and the force for 3), receives them as CDR bytes and spins on
the nodes' executor (:func:`dcv_control.ros.ros_io.make_executor`), so that it takes as little
of the machine's CPU from the loop it measures as possible. ``DCV_EXECUTOR=single`` runs
the nodes and the probe on rclpy's SingleThreadedExecutor instead.

Usage: ``.venv/bin/python benchmarks/bench_lockstep.py [--duration S]``
"""

from __future__ import annotations

import argparse
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.context import Context
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from dcv_control.core.config import load_scenario
from dcv_control.io import topics, wire
from dcv_control.ros.ros_io import make_executor, qos_of, stamp_seconds
from dcv_control.ros.supervisor import ros_env as _ros_env
from dcv_control.ros.system import resolve_executable, write_run_params

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "params" / "dcv_paper.yaml"


class Probe(Node):
    """Watches /clock and the topics in ``watch`` ('accel', 'force'); optionally echoes a
    constant force for each tick."""

    def __init__(self, context: Context, *, echo: bool, watch: tuple[str, ...]) -> None:
        super().__init__("bench_probe", context=context)
        self.echo = echo
        self.clock_wall: list[float] = []
        self.accel_wall: dict[int, float] = {}
        self.force_wall: dict[int, float] = {}
        self.dt = load_scenario(PARAMS).grid.dt
        self.tau = load_scenario(PARAMS).grid.tau
        self.pub = self.create_publisher(WrenchStamped, topics.FORCE.name, qos_of(topics.FORCE))
        self.create_subscription(
            Clock, topics.CLOCK.name, self.on_clock, qos_of(topics.CLOCK), raw=True
        )
        if "accel" in watch:
            self.create_subscription(
                Imu, topics.ACCEL.name, self.on_accel, qos_of(topics.ACCEL), raw=True
            )
        if "force" in watch:
            self.create_subscription(
                WrenchStamped, topics.FORCE.name, self.on_force, qos_of(topics.FORCE), raw=True
            )

    def on_clock(self, data: bytes) -> None:
        self.clock_wall.append(time.perf_counter())
        if self.echo:
            self.pub.publish(wire.wrench(wire.decode_clock(data), 1.0e5))

    def on_accel(self, data: bytes) -> None:
        t = stamp_seconds(wire.decode_imu(data).stamp_ns)
        self.accel_wall.setdefault(round((t + self.tau) / self.dt), time.perf_counter())

    def on_force(self, data: bytes) -> None:
        k = round(stamp_seconds(wire.decode_wrench(data)[0]) / self.dt)
        self.force_wall.setdefault(k, time.perf_counter())


def _run(
    executables: list[str],
    overrides: dict[str, object],
    *,
    echo: bool,
    domain: int,
    watch: tuple[str, ...] = (),
) -> Probe:
    env = _ros_env()
    env["ROS_DOMAIN_ID"] = str(domain)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    work = Path(tempfile.mkdtemp(prefix="dcv-bench-"))
    params = write_run_params(PARAMS, overrides, work)
    ctx = Context()
    rclpy.init(context=ctx)
    probe = Probe(ctx, echo=echo, watch=watch)
    ex = make_executor(ctx)
    ex.add_node(probe)
    procs = [
        subprocess.Popen(
            [str(resolve_executable(e)), "--ros-args", "--params-file", str(params)], env=env
        )
        for e in executables
    ]
    try:
        while procs[-1].poll() is None:
            ex.spin_once(timeout_sec=0.01)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
            p.wait(timeout=10)
        ex.shutdown()
        probe.destroy_node()
        rclpy.shutdown(context=ctx)
    return probe


def _clock_rate(probe: Probe) -> tuple[int, float, float]:
    """Steps, wall time between the first and the last /clock, and steps per wall second."""
    walls = np.array(probe.clock_wall)
    wall = float(walls[-1] - walls[0])
    return walls.size - 1, wall, (walls.size - 1) / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run")
    args = parser.parse_args()
    dur = args.duration
    base = os.getpid() % 50 + 100

    probe = _run(
        ["plant_sim"],
        {"sim.duration": dur, "sim.start_subscribers": 1},
        echo=True,
        domain=base,
        watch=("accel",),
    )
    steps, wall, rate = _clock_rate(probe)
    print(
        f"1. lockstep plant_sim <-> echo controller (2 processes): {steps} steps, "
        f"{rate:.0f} steps/s, real-time factor {rate * probe.dt:.2f}"
    )

    probe = _run(
        ["observer", "controller", "plant_sim"],
        {"sim.duration": dur, "sim.start_subscribers": 1},
        echo=False,
        domain=base + 1,
    )
    steps, wall, rate = _clock_rate(probe)
    print(
        f"2. 3-process lockstep loop: {steps} steps in {wall:.2f} s wall, "
        f"{rate:.0f} steps/s, real-time factor {rate * probe.dt:.2f} (target >= 1)"
    )

    probe = _run(
        ["observer", "controller", "plant_sim"],
        {"sim.duration": dur, "sim.mode": "realtime", "sim.start_subscribers": 1},
        echo=False,
        domain=base + 2,
        watch=("accel", "force"),
    )
    lat = np.array(
        [
            probe.force_wall[k] - probe.accel_wall[k]
            for k in probe.accel_wall
            if k in probe.force_wall
        ]
    )
    walls = np.array(probe.clock_wall)
    achieved = (walls.size - 1) / (walls[-1] - walls[0]) if walls.size > 1 else float("nan")
    if lat.size == 0:
        print(f"3. realtime mode: no sample matched to a force; plant achieved {achieved:.0f}")
        return
    print(
        f"3. realtime mode: {lat.size} samples matched to forces, latency accel -> force "
        f"p50 {1e3 * np.percentile(lat, 50):.3f} ms, p99 {1e3 * np.percentile(lat, 99):.3f} ms, "
        f"max {1e3 * lat.max():.3f} ms; plant achieved {achieved:.0f} steps/s "
        f"(nominal {1 / probe.dt:.0f})"
    )


if __name__ == "__main__":
    main()
