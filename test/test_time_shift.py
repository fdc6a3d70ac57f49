"""``sim.start_time`` (issue 25, "No clocks"): a run started at 1000 s is the run started at
0 with its clock relabelled.

- Every registered law, offline (``dcv-sim``'s :func:`run_scenario`), in a scenario where
  it acts (mpc within the crane's limits of ``params/scenarios/crane_limits.yaml``): the
  same forces at ``sim.start_time`` 0 and 1000 s (to 1e-9 of max |U|), the plant's time
  starting at 1000 s.
- The bag: stamps and ``/clock`` from 1000 s, ``dcv-analyze``'s figures those of the run
  at 0; a bag without the parameter started at 0.
- ``dcv-replay`` of a bag started at 1000 s.
- The fixes of ``position_fix`` fused by ``kalman`` carry the run's clock.
- Rest then move at 1000 s: every law resting at its set point for K periods before
  ``setpoint.move_at`` gives, from the move on, the forces of the run that moves at once.
- The three nodes in lockstep (``use_sim_time``): stamps and the nodes' clocks from
  1000 s, the offline forces.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from loop_forces import period_forces

from dcv_control.apps.runner import RunResult, build_loop, run_scenario
from dcv_control.core.config import Scenario, load_params_files, scenario_from_params
from dcv_control.core.laws import law_names
from dcv_plant_sim.core.backends import make_plant

ROOT = Path(__file__).resolve().parent.parent
SHIFT_S = 1000.0
K_PERIODS = 120
LAWS = list(law_names())
#: The crane of a real drive, where the constrained law plans (docs/crane.md).
CRANE_LIMITS = ROOT / "params" / "scenarios" / "crane_limits.yaml"


def _params(law: str, start: float, **extra: Any) -> dict[str, Any]:
    """The nominal task (the paper's initial data, no disturbance) for ``law``; for mpc the
    crane of ``crane_limits.yaml`` and no wall-time budget (a late solve on a loaded
    machine would change the numbers, not the clock)."""
    params = load_params_files(None)
    if law == "mpc":
        params |= load_params_files([CRANE_LIMITS]) | {"mpc.time_budget": 0.0}
    params |= {"controller.law": law, "disturbance.enabled": False, "sim.dt": 0.002,
               "sim.start_time": start}  # fmt: skip
    if law == "constant":
        params["constant.force"] = 1.0e5
    return params | extra


def _scenario(law: str, start: float, **extra: Any) -> Scenario:
    return scenario_from_params(_params(law, start, **extra))


def _assert_same_forces(a: np.ndarray, b: np.ndarray) -> None:
    assert a.shape == b.shape
    scale = max(float(np.max(np.abs(a))), 1.0)
    assert np.max(np.abs(a - b)) <= 1e-9 * scale


@pytest.mark.parametrize("law", LAWS)
def test_forces_do_not_depend_on_the_start_time(law: str) -> None:
    runs: dict[float, RunResult] = {}
    for start in (0.0, SHIFT_S):
        runs[start] = run_scenario(_scenario(law, start), duration=30.0)
    plant = make_plant(_scenario(law, SHIFT_S))
    assert plant.t == plant.truth.t == SHIFT_S  # the plant's clock starts at 1000 s
    base, late = runs[0.0], runs[SHIFT_S]
    assert late.start_time == SHIFT_S and base.t[0] == late.t[0] == 0.0  # from the start
    np.testing.assert_allclose(late.t, base.t, rtol=0.0, atol=1e-9)
    _assert_same_forces(base.force, late.force)
    if law != "off":
        assert np.max(np.abs(base.force)) > 1.0e4  # the law acts
    figures = ("payload_displacement_max_abs_after_12s_m", "t_end_s", "force_max_abs_N")
    for key in figures:
        assert late.summary()[key] == pytest.approx(base.summary()[key], rel=1e-9, abs=1e-9)


def _first_clock_ns(bag: Path) -> int:
    from dcv_control.io import topics, wire
    from dcv_control.io.bag_reader import bag_metadata, iter_messages

    for _topic, raw in iter_messages(bag, bag_metadata(bag), [], {topics.CLOCK.name}):
        return int(wire.decode_clock(raw))
    raise AssertionError(f"{bag} holds no /clock")


def test_bag_and_analysis_count_from_the_start(tmp_path: Path) -> None:
    from dcv_control.apps.run_summary import summarize
    from dcv_control.io.recorded_run import load_run
    from dcv_control.io.scenario_record import params_from_custom_data

    summaries, runs = [], []
    for start in (0.0, SHIFT_S):
        bag = tmp_path / f"run_{start:g}"
        run_scenario(_scenario("paper", start), duration=3.0, out=bag)
        assert _first_clock_ns(bag) == round(start * 1e9)
        run = load_run(bag)
        assert run.start_time == start and run.custom["sim.start_time"] == repr(start)
        assert run.column("t")[0] == 0.0 and abs(run.force_t[0]) < 1e-9
        runs.append(run)
        summaries.append(summarize(run))
    np.testing.assert_allclose(runs[1].force_t, runs[0].force_t, rtol=0.0, atol=1e-9)
    for key, value in summaries[0].items():
        if key != "bag" and isinstance(value, float):
            assert summaries[1][key] == pytest.approx(value, rel=1e-9, abs=1e-9), key
    old = {k: v for k, v in runs[1].custom.items() if k != "sim.start_time"}
    assert params_from_custom_data(old)["sim.start_time"] == 0.0  # an older bag: from 0


def test_replay_of_a_late_bag(tmp_path: Path) -> None:
    """dcv-replay of a bag started at 1000 s: the forces reproduced, and its output bag
    holds every force and estimate of the recorded one (steps found on the run's clock)."""
    from dcv_control.apps.replay import replay
    from dcv_control.io import topics
    from dcv_control.io.recorded_run import load_run

    bag, out = tmp_path / "late", tmp_path / "replayed"
    run_scenario(_scenario("paper", SHIFT_S), duration=2.0, out=bag)
    res = replay(bag, out=out)
    assert res.status == 0 and res.max_abs_diff == 0.0
    counts, again = load_run(bag).counts, load_run(out).counts
    for topic in (topics.FORCE, topics.ESTIMATE, topics.ESTIMATE_CABLE):
        assert again[topic.name] == counts[topic.name] > 0, topic.name


def test_fixes_carry_the_run_clock() -> None:
    """kalman with position fixes and crane readings: the measurements' times start at
    1000 s, the fixes are fused at the same steps, the forces are the same."""
    extra = {"observer.estimator": "kalman", "sim.sensors": "position_fix,crane_state"}
    sc = {start: _scenario("positioning", start, **extra) for start in (0.0, SHIFT_S)}
    base, late = (run_scenario(sc[s], duration=20.0) for s in (0.0, SHIFT_S))
    _assert_same_forces(base.force, late.force)
    plant = make_plant(sc[SHIFT_S])
    seen: list[float] = []
    while not seen:
        seen = [m.sample_time for m in plant.measurements()]
        plant.step(0.0)
    assert seen[0] >= SHIFT_S


def _takes_setpoint(law: str) -> bool:
    """Whether the law's force depends on ``controller.payload_setpoint`` (the laws that
    place the payload), found by running it with two set points."""
    a, b = (_forces(_scenario(law, 0.0, **_REST, **{"controller.payload_setpoint": sp}), 5.0)
            for sp in (0.0, 2.0))  # fmt: skip
    return bool(np.max(np.abs(a - b)) > 0.0)


#: A rest state: no initial wave, crane and payload at rest at 0 m (the observer told so).
_REST = {"initial.z_amplitude": 0.0, "initial.w_amplitude": 0.0}


def _forces(sc: Scenario, seconds: float) -> np.ndarray:
    """The force of each control period: the scenario's plant, estimator and law (as
    ``dcv-sim`` builds them), the observer starting from the payload at rest."""
    loop = build_loop(replace(sc, payload_velocity_at_start=0.0))
    return period_forces(loop, make_plant(sc), seconds, sc.grid.dt)


@pytest.mark.parametrize("law", LAWS)
def test_rest_then_move_at_a_late_start(law: str) -> None:
    """At rest from 1000 s, the set point 0 m for K periods, then 2 m: from the move on,
    the forces of the run whose set point is 2 m from its start."""
    target = {**_REST, "controller.payload_setpoint": 2.0}
    now = _scenario(law, SHIFT_S, **target)
    move_at = K_PERIODS * now.control_period
    later = _scenario(law, SHIFT_S, **target, **{"setpoint.move_at": move_at})
    seconds = 20.0
    f_now, f_later = _forces(now, seconds), _forces(later, seconds + move_at)
    _assert_same_forces(f_later[K_PERIODS:], f_now)
    if _takes_setpoint(law):
        assert np.max(np.abs(f_now)) > 1.0e4  # the move asks for force
        assert np.max(np.abs(f_later[:K_PERIODS])) < 1e-6 * np.max(np.abs(f_now))  # at rest


#: mpc with its own filter (docs/crane.md) on the paper's observer: an estimate that is at
#: rest during the rest (the kalman's variance grows without fixes, and the filter reads
#: it: the estimate, not a clock, would then differ).
FILTERED = {"mpc.load_walk": 2.0, "mpc.load_rate_walk": 0.02}


@pytest.mark.parametrize("rate", [0.0, 0.5])
def test_mpc_with_its_filter_has_no_clock(rate: float) -> None:
    """The same forces at 0 and 1000 s, and rest-then-move, for mpc with its filter, its
    reference moving to the set point at once or at ``mpc.setpoint_rate``."""
    filtered = FILTERED | {"mpc.setpoint_rate": rate}
    base, late = (run_scenario(_scenario("mpc", s, **filtered), duration=20.0)
                  for s in (0.0, SHIFT_S))  # fmt: skip
    _assert_same_forces(base.force, late.force)
    target = {**_REST, **filtered, "controller.payload_setpoint": 2.0}
    now = _scenario("mpc", SHIFT_S, **target)
    move_at = K_PERIODS * now.control_period
    later = _scenario("mpc", SHIFT_S, **target, **{"setpoint.move_at": move_at})
    f_now, f_later = _forces(now, 20.0), _forces(later, 20.0 + move_at)
    _assert_same_forces(f_later[K_PERIODS:], f_now)
    assert np.max(np.abs(f_now)) > 1.0e4


def test_placing_laws_are_found() -> None:
    """The behavioural test of a set point finds the laws that place the payload."""
    assert _takes_setpoint("positioning") and _takes_setpoint("mpc")
    assert not _takes_setpoint("paper") and not _takes_setpoint("off")


# ------------------------------------------------------------------- the nodes in lockstep
NODE_PARAMS: dict[str, Any] = {
    "sim.duration": 0.2,
    "disturbance.enabled": False,
    "sim.start_time": SHIFT_S,
}


def run_nodes() -> dict[str, Any]:
    """The composed lockstep loop, ``use_sim_time`` on every node (JSON-able result)."""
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
    from dcv_control.ros.ros_io import qos_of, time_of
    from dcv_plant_sim.ros.plant_sim_node import PlantSimNode

    context = Context()
    rclpy.init(context=context)
    overrides = [Parameter(k, value=v) for k, v in NODE_PARAMS.items()]
    overrides.append(Parameter("use_sim_time", value=True))
    executor = SingleThreadedExecutor(context=context)
    forces: list[tuple[float, float]] = []
    nodes: list[Node] = []
    try:
        probe = Node("probe", context=context)
        probe.create_subscription(
            WrenchStamped,
            topics.FORCE.name,
            lambda m: forces.append((time_of(m.header.stamp), m.wrench.force.x)),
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
            "clocks_s": [n.get_clock().now().nanoseconds * 1e-9 for n in (obs, ctrl)],
            "t_end": plant.plant.t,
        }
    finally:
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown(context=context)
    return result


def test_lockstep_nodes_start_at_the_start_time(tmp_path: Path) -> None:
    pytest.importorskip("rclpy")
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(150 + os.getpid() % 20)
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
    assert res["done"]
    scenario = scenario_from_params(load_params_files(None) | NODE_PARAMS)
    offline = run_scenario(scenario)
    n, m, dt = offline.t.size - 1, scenario.period_steps, scenario.grid.dt
    stamps = np.array([s for s, _ in res["forces"]])
    assert stamps.size == -(-n // m)
    np.testing.assert_allclose(stamps, SHIFT_S + np.arange(0, n, m) * dt, rtol=0.0, atol=1e-9)
    # every node's ROS clock is the plant's /clock, from 1000 s
    assert all(SHIFT_S < c <= res["t_end"] + 1e-9 for c in res["clocks_s"])
    _assert_same_forces(np.array([f for _, f in res["forces"]]), offline.force[:n:m])


if __name__ == "__main__":
    Path(sys.argv[1]).write_text(json.dumps(run_nodes()))
