"""The ROS system (3 processes, and composed) gives the offline runner's forces."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from dcv_control.apps.replay_streams import read_custom_data
from dcv_control.apps.run_summary import summarize
from dcv_control.apps.runner import run_scenario
from dcv_control.core.config import load_params_file, scenario_from_params
from dcv_control.io.recorded_run import load_run
from dcv_control.ros.system import MISSING_KEY, write_run_params

ROOT = Path(__file__).resolve().parent.parent
DURATION = 0.3


def _params(tmp_path: Path, period: float, law: str = "paper") -> Path:
    # The default (tuned) gains; a short run with the per-mass disturbance on.
    return write_run_params(
        ROOT / "params" / "dcv_paper.yaml",
        {
            "sim.duration": DURATION,
            "disturbance.scale": "per_mass",
            "controller.period": period,
            "controller.law": law,
            # a long lockstep watchdog: a loaded machine must not make the plant hold a
            # force (holds are test_faults' and test_system_faults' subject)
            "sim.force_timeout": 60.0,
        },
        tmp_path,
    )


@pytest.mark.parametrize(
    ("mode", "law", "period"),
    [
        ("composed", "paper", 0.01),  # the default period
        ("processes", "paper", 0.01),
        ("processes", "positioning", 0.01),
        ("composed", "paper", 0.001),  # one step
        ("processes", "paper", 0.001),
    ],
)
def test_ros_run_reproduces_offline_forces(
    mode: str, law: str, period: float, tmp_path: Path
) -> None:
    os.environ["ROS_DOMAIN_ID"] = str(
        200 + (os.getpid() * 5 + len(mode) + len(law) + int(period > 0.005)) % 30
    )
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    params = _params(tmp_path, period, law)
    bag = tmp_path / "bag"
    # dcv-run as a user starts it (a fresh process per run).
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "dcv_control.ros.system",
            "--params",
            str(params),
            "--out",
            str(bag),
            "--mode",
            mode,
            "--discovery-wait",  # a domain of its own: no other system to wait for
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    received = json.loads(out.stdout.split("received per topic: ", 1)[1].splitlines()[0])
    run = load_run(bag, progress=False)
    scenario = scenario_from_params(load_params_file(params))
    m = scenario.period_steps
    offline_bag = tmp_path / "offline_bag"
    assert scenario.law == law
    offline = run_scenario(scenario, out=offline_bag)
    ref = load_run(offline_bag, progress=False)
    # The observer node and the offline core give the same estimates (recorded ones).
    phys = "/dcv/observer/physical"
    assert run.counts[phys] == ref.counts[phys] == ref.counts["/dcv/truth/state"] - 1
    # the tension along the cable with every truth state, from plant_sim as from dcv-sim
    tension, state = "/dcv/truth/tension", "/dcv/truth/state"
    assert run.counts[tension] == run.counts[state] and ref.counts[tension] == ref.counts[state]
    # and the plant backend, as dcv-sim's bag records it
    assert read_custom_data(bag)["plant_backend"] == read_custom_data(offline_bag)["plant_backend"]
    assert read_custom_data(bag)[MISSING_KEY] == "{}" and "never reached" not in out.stderr
    # (the node may add one prediction-only estimate after the plant's last sample)
    n_est = ref.estimate_t.size
    assert n_est > 0 and run.estimate_t.size in (n_est, n_est + 1)
    np.testing.assert_array_equal(run.estimate_t[:n_est], ref.estimate_t)
    est_scale = max(1.0, float(np.max(np.abs(ref.estimate_head))))
    diff = np.abs(run.estimate_head[:n_est] - ref.estimate_head)
    assert float(np.max(diff)) <= 1e-12 * est_scale
    assert run.matched is not None and ref.matched is not None
    for field in ("z", "w"):
        a, b = getattr(run.matched, field)[:n_est], getattr(ref.matched, field)
        assert float(np.max(np.abs(a - b))) <= 1e-12 * max(1.0, float(np.max(np.abs(b))))
    n = offline.t.size - 1
    periods = -(-n // m)
    # one commanded force per period, the force applied over every step
    assert run.force.size == periods, f"recorded {run.force.size} forces, expected {periods}"
    assert received["/dcv/crane/force"] == periods
    assert run.counts["/dcv/crane/force"] == received["/dcv/crane/force"]
    assert run.counts["/dcv/payload/accel_batch"] == received["/dcv/payload/accel_batch"]
    assert received["/dcv/payload/accel_batch"] == periods + 1
    assert summarize(run)["node_faults"] == {}  # no node reported a fault
    assert run.counts["/clock"] == periods + 1  # once per period, not per step
    assert run.loop is not None and ref.loop is not None
    assert run.loop.applied.size == n and run.loop.deadline_misses == 0
    scale = max(1.0, float(np.max(np.abs(offline.force))))
    assert float(np.max(np.abs(run.loop.applied - offline.force[:n]))) <= 1e-9 * scale
    assert float(np.max(np.abs(run.force - offline.force[:n:m]))) <= 1e-9 * scale
    bl = run.column("payload_displacement")
    assert bl.size == n + 1
    assert float(np.max(np.abs(bl - offline.b_L))) <= 1e-9 * max(1.0, float(np.max(np.abs(bl))))
    assert replace(scenario.sim).mode == "lockstep"
