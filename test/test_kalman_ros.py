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

import pytest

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
    argv = ["--params", str(params), "--out", str(ros), "--discovery-wait", "1"]
    out = _run("dcv_control.ros.system", argv)
    assert out.returncode == 0, out.stderr[-3000:]
    summaries = []
    for bag in (offline, ros):
        out = _run("dcv_control.apps.analyze", [str(bag), "--json"])
        assert out.returncode == 0, out.stderr[-3000:]
        summaries.append(json.loads(out.stdout))
    keys = ("payload_displacement_final_m", "position_fixes_received", "force_max_abs_N")
    assert summaries[0]["position_fixes_received"] == 15
    assert [summaries[0][k] for k in keys] == [summaries[1][k] for k in keys]
    fixes = [_fixes(bag) for bag in (offline, ros)]
    assert len(fixes[0]) == 15
    assert [f[1:] for f in fixes[0]] == [f[1:] for f in fixes[1]]  # stamps, values, variances
    for log_ns, stamp_ns, x, var in fixes[0]:
        # taken at the stamp, logged with the period it arrived in: 1000 m of water later
        assert 0.6e9 < log_ns - stamp_ns < 1.0e9
        assert abs(x) < 20.0 and var == pytest.approx(4.0, rel=0.01)
    # the IMU beside the batch: the same samples, stamps and covariance in both bags
    imus = [_imus(bag) for bag in (offline, ros)]
    assert len(imus[0]) > 1000 and imus[0] == imus[1]
    # the bias estimate, its truth and the fix outcomes reach both bags' /diagnostics; the
    # nodes' last reports are not at the offline recorder's step: the walk moves the truth
    # by about bias_walk sqrt(1 s) = 5e-6 m/s^2 (0.5 %) between them
    for key in ("bias_estimate_m_s2", "bias_true_m_s2"):
        assert summaries[0][key] is not None, key
        assert summaries[1][key] == pytest.approx(summaries[0][key], rel=0.02), key
    assert summaries[0]["position_fixes_fused"] == summaries[1]["position_fixes_fused"] >= 14


def _imus(bag: Path) -> list[tuple[int, float, float]]:
    """(header stamp (ns), linear_acceleration.x, its variance) of /dcv/payload/imu."""
    from rosbags.highlevel import AnyReader

    from dcv_control.io import wire

    out = []
    with AnyReader([bag], default_typestore=wire.typestore()) as reader:
        conns = [c for c in reader.connections if c.topic == "/dcv/payload/imu"]
        for conn, _log_ns, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            acc = msg.linear_acceleration
            out.append((stamp, acc.x, msg.linear_acceleration_covariance[0]))
    return out


def _fixes(bag: Path) -> list[tuple[int, int, float, float]]:
    """(log time, header stamp (ns), b_L (m), variance (m^2)) of /dcv/payload/position_fix."""
    from rosbags.highlevel import AnyReader

    from dcv_control.io import wire

    out = []
    with AnyReader([bag], default_typestore=wire.typestore()) as reader:
        conns = [c for c in reader.connections if c.topic == "/dcv/payload/position_fix"]
        for conn, log_ns, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            out.append((log_ns, stamp, msg.pose.pose.position.x, msg.pose.covariance[0]))
    return out
