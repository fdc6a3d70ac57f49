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

from dcv_control.apps.analyze import load_run
from dcv_control.core.config import load_params_file, scenario_from_params
from dcv_control.ros.system import write_run_params
from dcv_plant_sim.apps.runner import run_scenario

ROOT = Path(__file__).resolve().parent.parent
DURATION = 0.3


def _params(tmp_path: Path, law: str = "paper") -> Path:
    # The default (tuned) gains; a short run with the per-mass disturbance on.
    return write_run_params(
        ROOT / "params" / "dcv_paper.yaml",
        {"sim.duration": DURATION, "disturbance.scale": "per_mass", "controller.law": law},
        tmp_path,
    )


@pytest.mark.parametrize(
    ("mode", "law"),
    [("composed", "paper"), ("processes", "paper"), ("processes", "positioning")],
)
def test_ros_run_reproduces_offline_forces(mode: str, law: str, tmp_path: Path) -> None:
    os.environ["ROS_DOMAIN_ID"] = str(60 + (os.getpid() + len(mode) + len(law)) % 40)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    params = _params(tmp_path, law)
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
    offline_bag = tmp_path / "offline_bag"
    assert scenario.law == law
    offline = run_scenario(scenario, out=offline_bag)
    ref = load_run(offline_bag, progress=False)
    # The observer node and the offline core give the same estimates (recorded ones).
    phys = "/dcv/observer/physical"
    assert run.counts[phys] == ref.counts[phys] == ref.counts["/dcv/truth/state"] - 1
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
    assert run.force.size == n, f"recorded {run.force.size} forces, expected {n}"
    assert received["/dcv/crane/force"] == n
    assert run.counts["/dcv/crane/force"] == received["/dcv/crane/force"]
    assert run.counts["/dcv/payload/accel"] == received["/dcv/payload/accel"] == n
    scale = max(1.0, float(np.max(np.abs(offline.force))))
    assert float(np.max(np.abs(run.force - offline.force[:n]))) <= 1e-9 * scale
    bl = run.column("payload_displacement")
    assert float(np.max(np.abs(bl - offline.b_L))) <= 1e-9 * max(1.0, float(np.max(np.abs(bl))))
    assert replace(scenario.sim).mode == "lockstep"
