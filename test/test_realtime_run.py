"""``dcv-run`` in ``sim.mode: realtime`` (3 processes) as a user starts it: the run is
complete, every period has its batch and its applied forces, the bag gives the loop keys,
and the nodes run under SCHED_FIFO at ``sim.realtime_priority`` (or say why not).
Asserts behaviour only: latencies and misses are the benchmark's
(``benchmarks/bench_period_loop.py``), never a test's, since a loaded machine moves them."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from dcv_control.apps.run_summary import summarize
from dcv_control.io.recorded_run import load_run
from dcv_control.ros.system import write_run_params

ROOT = Path(__file__).resolve().parent.parent
DURATION = 3.0
PRIORITY = 7


def test_realtime_run_is_complete_and_scheduled_fifo(tmp_path: Path) -> None:
    params = write_run_params(
        ROOT / "params" / "dcv_paper.yaml",
        {"sim.duration": DURATION, "sim.mode": "realtime", "sim.realtime_priority": PRIORITY},
        tmp_path,
    )
    env = dict(os.environ, ROS_DOMAIN_ID="129", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    bag = tmp_path / "bag"
    argv = ["--params", str(params), "--out", str(bag), "--mode", "processes"]
    argv += ["--discovery-wait", "1"]  # a domain of its own
    out = subprocess.run(
        [sys.executable, "-m", "dcv_control.ros.system", *argv],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
        env=env,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    doc = summarize(load_run(bag, progress=False))
    assert doc["complete"] is True
    periods = round(DURATION / doc["control_period_s"])
    assert doc["topics"]["/dcv/payload/accel_batch"] == periods + 1
    # the plant steps every step; an estimate and a force per period unless one was late
    assert doc["steps"] == round(DURATION / doc["dt_s"]) + 1
    assert 0 < doc["topics"]["/dcv/crane/force"] <= periods
    for key in ("real_time_factor", "loop_latency_p50_s", "loop_latency_p99_s"):
        assert doc[key] is not None and math.isfinite(doc[key]) and doc[key] > 0.0, key
    assert isinstance(doc["deadline_misses"], int) and doc["deadline_misses"] >= 0
    assert np.isfinite(doc["force_max_abs_N"])
    # every node says how it is scheduled (its log goes to dcv-run's stderr)
    applied = out.stderr.count(f"SCHED_FIFO priority {PRIORITY}")
    refused = out.stderr.count(f"sim.realtime_priority {PRIORITY} not applied")
    assert (applied, refused) in ((3, 0), (0, 3)), out.stderr[-3000:]
    if os.geteuid() == 0:
        assert applied == 3
