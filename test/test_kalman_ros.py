"""The kalman estimator with the position fix through the three nodes in lockstep: the
fixes ride in the accel batches, the observer node fuses them at their sample time, and
the run gives dcv-sim's numbers bit for bit.

ROS domain 214, of its own.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from dcv_control.ros.system import write_run_params

ROOT = Path(__file__).resolve().parent.parent
RUN = {
    "sim.dt": 0.01,
    "sim.duration": 30.0,
    "sim.force_timeout": 60.0,
    "controller.period": 0.01,
    "controller.law": "positioning",
    "disturbance.enabled": False,
}


def _run(module: str, args: list[str]) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, ROS_DOMAIN_ID="214", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    cmd = [sys.executable, "-m", module, *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=900, check=False, env=env)


def test_nav_usbl_through_the_nodes_equals_dcv_sim(tmp_path: Path) -> None:
    files = [ROOT / "params" / "dcv_paper.yaml", ROOT / "params" / "sensors" / "nav_usbl.yaml"]
    params = write_run_params(files, RUN, tmp_path)
    offline, ros = tmp_path / "offline", tmp_path / "ros"
    out = _run(
        "dcv_control.apps.sim_cli",
        ["--params", str(params), "--disturbance", "off", "--out", str(offline)],
    )
    assert out.returncode == 0, out.stderr[-3000:]
    out = _run("dcv_control.ros.system", ["--params", str(params), "--out", str(ros)])
    assert out.returncode == 0, out.stderr[-3000:]
    summaries = []
    for bag in (offline, ros):
        out = _run("dcv_control.apps.analyze", [str(bag), "--json"])
        assert out.returncode == 0, out.stderr[-3000:]
        summaries.append(json.loads(out.stdout))
    keys = ("payload_displacement_final_m", "position_fixes_received", "force_max_abs_N")
    assert summaries[0]["position_fixes_received"] == 15
    assert [summaries[0][k] for k in keys] == [summaries[1][k] for k in keys]
