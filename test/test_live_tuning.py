"""Live re-tuning during a lockstep run: validated sets, background rebuild, swap, bag.

plant_sim, observer, controller and the dcv-run recorder run composed on a private
Context (in a subprocess: one ROS run per process). At t = 0.3 s a tuner node sets, over
the ROS parameter services, an invalid gain (rejected with the model's message, the loop
keeps its gains) and then new gains on the observer (L1) and the controller (L1, F0). The
test checks that the forces equal the untuned run's up to the swap step and differ from
it afterwards, that the parameter events reached the bag, and that the bag reproduces
the run offline (same forces) from its recorded swap steps and parameter values.
"""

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
DURATION = 2.0
SET_AT = 0.3
# one force per grid step (controller.period = 1 ms): the swap step is a step. The
# plant's lockstep watchdog is long: a background build competing for the interpreter
# on a loaded machine must not make the plant hold a force (that is test_faults' subject).
PARAMS: dict[str, Any] = {
    "sim.duration": DURATION,
    "sim.start_subscribers": 2,
    "controller.period": 0.001,
    "sim.force_timeout": 60.0,
}
NEW_OBSERVER = {"gains.L1": 0.2}
NEW_CONTROLLER = {"gains.L1": 0.2, "gains.F0": 7.0e5}
BAD_CONTROLLER = {"gains.F1": 60.0}


def run(bag: Path) -> dict[str, Any]:
    """The tuned lockstep run, its bag and the offline reproductions (JSON-able)."""
    import time

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from dcv_control.core.config import load_params_files, scenario_from_params
    from dcv_control.core.controller import Controller
    from dcv_control.core.model import Gains
    from dcv_control.core.run_clock import RunClock
    from dcv_control.io import topics
    from dcv_control.io.recording import BagRecorder
    from dcv_control.ros.controller_node import ControllerNode
    from dcv_control.ros.observer_node import ObserverNode
    from dcv_control.ros.system import RecorderNode
    from dcv_plant_sim.ros.plant_sim_node import PlantSimNode

    scenario = scenario_from_params(load_params_files(None) | PARAMS)
    g0 = scenario.gains.as_dict()
    ctrl_gains = Gains.scalar(**(g0 | {k.split(".")[1]: v for k, v in NEW_CONTROLLER.items()}))
    obs_gains = Gains.scalar(**(g0 | {k.split(".")[1]: v for k, v in NEW_OBSERVER.items()}))
    # Warm the kernel cache so that the background rebuild is a cache read, well inside
    # the run (a cold solve lasts many lockstep steps).
    Controller(scenario.system, scenario.grid, ctrl_gains)

    context = Context()
    rclpy.init(context=context)
    params = [Parameter(k, value=v) for k, v in PARAMS.items()]
    recorder = BagRecorder(bag, topics=(*topics.ALL_TOPICS, *topics.VIZ_TOPICS))  # dcv-run's
    executor = SingleThreadedExecutor(context=context)
    results: dict[str, Any] = {}
    nodes: list[Node] = []
    try:
        rec = RecorderNode(
            recorder,
            estimate_every=scenario.sim.truth_decimation,
            clock=RunClock(scenario.sim.start_time, scenario.grid.dt),
            context=context,
        )
        obs = ObserverNode(context=context, parameter_overrides=params)
        ctrl = ControllerNode(context=context, parameter_overrides=params)
        tuner = Node("tuner", context=context)
        nodes += [rec, obs, ctrl, tuner]
        plant = PlantSimNode(context=context, parameter_overrides=params)
        nodes.append(plant)
        for n in nodes:
            executor.add_node(n)
        clients = {
            "observer": AsyncParameterClient(tuner, "observer"),
            "controller": AsyncParameterClient(tuner, "controller"),
        }

        def set_remote(node: str, values: dict[str, float]) -> list[Any]:
            # atomically: one validation and one background build for the whole set
            future = clients[node].set_parameters_atomically(
                [Parameter(k, value=v) for k, v in values.items()]
            )
            executor.spin_until_future_complete(future, timeout_sec=30.0)
            return [future.result().result]

        deadline = time.monotonic() + 120.0
        tuned = False
        while not plant.done and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if not tuned and plant.plant.t >= SET_AT:
                tuned = True
                for c in clients.values():
                    assert c.wait_for_services(timeout_sec=10.0)
                bad = set_remote("controller", BAD_CONTROLLER)
                results["bad"] = [(r.successful, r.reason) for r in bad]
                results["bad_at_step"] = plant.plant.k
                # the plant step when the first good set is sent: no swap can come before
                results["set_at_step"] = plant.plant.k
                good_obs = set_remote("observer", NEW_OBSERVER)
                good_ctrl = set_remote("controller", NEW_CONTROLLER)
                results["good"] = [r.successful for r in good_obs + good_ctrl]
        for _ in range(100):
            executor.spin_once(timeout_sec=0.01)
        results["done"] = plant.done
        results["node_swap_steps"] = [obs.tuning.swap_step, ctrl.tuning.swap_step]
        results["controller_gains"] = ctrl.law.context.gains.as_dict()
        results["observer_gains"] = obs.gains.as_dict()
    finally:
        recorder.close()
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown(context=context)

    bag_info = read_bag(bag)
    results.update(bag_info)
    obs_swap, ctrl_swap = (
        bag_info["swap_steps"]["dcv/observer"],
        bag_info["swap_steps"]["dcv/controller"],
    )
    # the new values as the bag records them (parameter events), then the offline loop
    ev = bag_info["events"]
    obs_new = Gains.scalar(**(g0 | {k.split(".")[1]: v for k, v in ev["/observer"].items()}))
    ctrl_new = Gains.scalar(**(g0 | {k.split(".")[1]: v for k, v in ev["/controller"].items()}))
    assert obs_new.as_dict() == obs_gains.as_dict() and ctrl_new.as_dict() == ctrl_gains.as_dict()
    results["offline_tuned"] = offline(scenario, (obs_swap, obs_new), (ctrl_swap, ctrl_new))
    results["offline_untuned"] = offline(scenario, None, None)
    return results


def read_bag(bag: Path) -> dict[str, Any]:
    """Forces, gain swap steps (diagnostics) and parameter changes (parameter events)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader

    from dcv_control.io import wire

    forces: list[float] = []
    swaps: dict[str, int] = {}
    events: dict[str, dict[str, float]] = {}
    changes: list[tuple[str, str]] = []
    with Reader(bag) as reader:
        for conn, _ts, raw in reader.messages():
            if conn.topic == "/dcv/crane/force":
                forces.append(wire.decode_wrench(raw)[1])
            elif conn.topic == "/diagnostics":
                for st in deserialize_message(raw, DiagnosticArray).status:
                    v = {kv.key: kv.value for kv in st.values}
                    if v.get("swap_step"):
                        swaps.setdefault(st.name, int(v["swap_step"]))
            elif conn.topic == "/parameter_events":
                msg = deserialize_message(raw, ParameterEvent)
                for p in msg.changed_parameters:
                    changes.append((msg.node, p.name))
                    events.setdefault(msg.node, {})[p.name] = p.value.double_value
    return {"forces": forces, "swap_steps": swaps, "events": events, "changes": changes}


def offline(scenario: Any, obs_swap: Any, ctrl_swap: Any) -> list[float]:
    """The lockstep loop without ROS, with the gains swapped at the recorded steps."""
    from dcv_control.core.controller import Controller
    from dcv_control.core.observer import Observer
    from dcv_plant_sim.core.plant import Plant

    n = round(scenario.sim.duration / scenario.grid.dt)
    plant = Plant(scenario)
    obs = Observer(scenario.system, scenario.grid, scenario.gains)
    ctrl = Controller(scenario.system, scenario.grid, scenario.gains)
    forces = []
    for k in range(n):
        if obs_swap is not None and k == obs_swap[0]:
            obs = obs.with_gains(obs_swap[1])
        if ctrl_swap is not None and k == ctrl_swap[0]:
            new = Controller(scenario.system, scenario.grid, ctrl_swap[1])
            new._xf[:] = ctrl._xf  # the node carries the filter state over
            ctrl = new
        est = obs.update(plant.measurement())
        u = float(ctrl.force(est))
        obs.advance(u)
        plant.step(u)
        forces.append(u)
    return forces


@pytest.fixture(scope="module")
def tuned(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    tmp = tmp_path_factory.mktemp("tuning")
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(20 + os.getpid() % 20)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    out = tmp / "result.json"
    proc = subprocess.run(
        [sys.executable, str(Path(__file__)), str(tmp / "bag"), str(out)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    return dict(json.loads(out.read_text()))


def test_rejected_set_keeps_the_gains(tuned: dict[str, Any]) -> None:
    ((ok, reason),) = tuned["bad"]
    assert not ok
    assert "F1 = 60" in reason and "Ahat1" in reason, reason
    assert tuned["done"] and all(tuned["good"])
    assert tuned["controller_gains"]["F1"] == 0.0  # the rejected F1 never ran


def test_swap_changes_forces_from_the_swap_step(tuned: dict[str, Any]) -> None:
    obs_swap, ctrl_swap = tuned["node_swap_steps"]
    assert tuned["swap_steps"] == {"dcv/observer": obs_swap, "dcv/controller": ctrl_swap}
    assert tuned["set_at_step"] <= min(obs_swap, ctrl_swap)
    first = min(obs_swap, ctrl_swap)
    forces, untuned = tuned["forces"], tuned["offline_untuned"]
    assert len(forces) == len(untuned)
    assert forces[:first] == untuned[:first]  # the old gains keep controlling until the swap
    assert forces[first] != untuned[first]
    print(f"\nobserver swap at step {obs_swap}, controller swap at step {ctrl_swap}")


def test_bag_reproduces_the_tuned_run(tuned: dict[str, Any]) -> None:
    # the gain changes (and not the rejected F1) are in the bag's /parameter_events
    changes = {tuple(c) for c in tuned["changes"]}
    assert ("/observer", "gains.L1") in changes
    assert ("/controller", "gains.F0") in changes and ("/controller", "gains.L1") in changes
    assert ("/controller", "gains.F1") not in changes
    forces, offline = tuned["forces"], tuned["offline_tuned"]
    scale = max(abs(f) for f in offline)
    assert max(abs(a - b) for a, b in zip(forces, offline, strict=True)) <= 1e-9 * scale


if __name__ == "__main__":
    Path(sys.argv[2]).write_text(json.dumps(run(Path(sys.argv[1]))))
