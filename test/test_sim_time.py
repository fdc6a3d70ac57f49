"""``use_sim_time: true`` on every node: the loop runs (the nodes' timers are on the steady
clock, the plant publishes ``/clock``) and gives the offline forces; the observer's and
controller's ROS clocks follow the plant's ``/clock``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("rclpy")

ROOT = Path(__file__).resolve().parent.parent
PARAMS: dict[str, Any] = {"sim.duration": 0.2, "disturbance.enabled": False}


def run() -> dict[str, Any]:
    """The composed lockstep loop with use_sim_time on every node (JSON-able result)."""
    import time

    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from dcv_control.io import topics
    from dcv_control.ros.controller_node import ControllerNode
    from dcv_control.ros.observer_node import ObserverNode
    from dcv_control.ros.ros_io import qos_of
    from dcv_plant_sim.ros.plant_sim_node import PlantSimNode

    context = Context()
    rclpy.init(context=context)
    overrides = [Parameter(k, value=v) for k, v in PARAMS.items()]
    overrides.append(Parameter("use_sim_time", value=True))
    executor = SingleThreadedExecutor(context=context)
    forces: list[float] = []
    nodes: list[Node] = []
    try:
        probe = Node("probe", context=context)
        probe.create_subscription(
            WrenchStamped,
            topics.FORCE.name,
            lambda m: forces.append(m.wrench.force.x),
            qos_of(topics.FORCE),
        )
        obs = ObserverNode(context=context, parameter_overrides=overrides)
        ctrl = ControllerNode(context=context, parameter_overrides=overrides)
        plant = PlantSimNode(context=context, parameter_overrides=overrides)
        nodes += [probe, obs, ctrl, plant]
        for n in nodes:
            executor.add_node(n)
        deadline = time.monotonic() + 300.0  # a hang guard, not a speed requirement
        while not plant.done and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for _ in range(50):
            executor.spin_once(timeout_sec=0.01)
        result = {
            "done": plant.done,
            "forces": forces,
            "sim_time": [n.get_parameter("use_sim_time").value for n in (obs, ctrl, plant)],
            "observer_clock_s": obs.get_clock().now().nanoseconds * 1e-9,
            "t_end": plant.plant.t,
        }
    finally:
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown(context=context)
    return result


def test_sim_time_run_gives_the_offline_forces(tmp_path: Path) -> None:
    from dcv_control.apps.runner import run_scenario
    from dcv_control.core.config import load_params_files, scenario_from_params

    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(130 + os.getpid() % 20)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    out = tmp_path / "result.json"
    proc = subprocess.run(
        [sys.executable, str(Path(__file__)), str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    res = json.loads(out.read_text())
    assert res["done"] and res["sim_time"] == [True, True, True]
    # the observer's ROS clock is the plant's simulation time, not the wall clock
    assert 0.0 < res["observer_clock_s"] <= res["t_end"] + 1e-9
    scenario = scenario_from_params(load_params_files(None) | PARAMS)
    offline = run_scenario(scenario)
    n = offline.t.size - 1
    m = scenario.period_steps  # one force per control period
    assert len(res["forces"]) == -(-n // m)
    scale = max(1.0, max(abs(f) for f in offline.force))
    assert max(abs(a - b) for a, b in zip(res["forces"], offline.force[:n:m], strict=True)) <= (
        1e-9 * scale
    )


if __name__ == "__main__":
    Path(sys.argv[1]).write_text(json.dumps(run()))
