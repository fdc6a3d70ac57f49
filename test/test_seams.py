"""The seams hold: a toy plant backend, a toy sensor and a toy estimator, each one file in
``test/plugins/`` and one registration (``DCV_PLUGINS``), run through ``dcv-sim`` and the
three nodes in lockstep and give the same numbers both ways.

ROS domain 233 is refused by Fast DDS; this file uses 14 (free between the other files'
ranges: test_faults 1-18 uses it only when pid % 18 lands there, so it takes 225).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dcv_control.core.config import load_scenario
from dcv_control.io.recorded_run import load_run
from dcv_control.ros.system import write_run_params

ROOT = Path(__file__).resolve().parent.parent
PLUGINS = Path(__file__).resolve().parent / "plugins"
DURATION = 2.0
SEAMS = {
    "sim.duration": DURATION,
    "sim.force_timeout": 60.0,
    "sim.plant": "toy_spring",
    "sim.sensors": "toy_fix,crane_state",
    "observer.estimator": "fix_hold",
    "controller.law": "positioning",
}


def _env(domain: int) -> dict[str, str]:
    path = os.pathsep.join([str(PLUGINS), os.environ.get("PYTHONPATH", "")])
    return dict(
        os.environ,
        DCV_PLUGINS="toy_spring_plant,toy_fix_sensor,toy_fix_estimator",
        PYTHONPATH=path,
        ROS_DOMAIN_ID=str(domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
    )


def _run(module: str, args: list[str], domain: int = 225) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
        env=_env(domain),
    )


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, Path]:
    tmp = tmp_path_factory.mktemp("seams")
    params = write_run_params(ROOT / "params" / "dcv_paper.yaml", SEAMS, tmp)
    offline, ros = tmp / "offline", tmp / "ros"
    out = _run("dcv_control.apps.sim_cli", ["--params", str(params), "--out", str(offline)])
    assert out.returncode == 0, out.stderr[-3000:]
    argv = ["--params", str(params), "--out", str(ros), "--discovery-wait", "1"]
    out = _run("dcv_control.ros.system", argv)
    assert out.returncode == 0, out.stderr[-3000:]
    return params, offline, ros


def test_toy_seams_run_offline(bags: tuple[Path, Path, Path]) -> None:
    """The toy plant's truth, the toy sensor's fixes (sampled before they arrive) and the
    crane_state readings are in the bag; the estimator's b_L_hat is the last fix."""
    _params, offline, _ros = bags
    run = load_run(offline, progress=False)
    assert run.loop is not None
    fixes = [m for m in run.loop.measurements if m.sensor == "toy_fix"]
    crane = [m for m in run.loop.measurements if m.sensor == "crane_state"]
    assert len(fixes) == int((DURATION - 0.3) / 0.5) + 1  # every 0.5 s, 0.3 s late
    dt = load_scenario(
        ROOT / "params" / "dcv_paper.yaml"
    ).grid.dt  # a fix arrives at the first node time 0.3 s on
    assert all(abs(m.arrival_time - m.sample_time - 0.3) <= 0.5 * dt + 1e-12 for m in fixes)
    assert len(crane) == round(DURATION * 10.0)  # 10 Hz, taken when received
    assert all(m.arrival_time == m.sample_time and len(m.value) == 2 for m in crane)
    # the fix is the toy plant's payload displacement at its sample time
    t, bl = run.column("t"), run.column("payload_displacement")
    for m in fixes:
        i = int(np.argmin(np.abs(t - m.sample_time)))
        assert abs(t[i] - m.sample_time) < 1e-9 and m.value[0] == pytest.approx(bl[i], abs=1e-12)
    scenario = load_scenario(ROOT / "params" / "dcv_paper.yaml")  # the toy run's grid
    assert run.truth is not None and run.truth.z.shape[1] == 2  # the toy plant's 2 nodes
    assert run.force.size == round(DURATION / scenario.control_period)
    assert np.all(np.isfinite(run.force)) and float(np.max(np.abs(run.force))) > 0.0


def test_toy_seams_ros_lockstep_equals_offline(bags: tuple[Path, Path, Path]) -> None:
    """The three nodes carry the measurements in the batches, fuse them at the step they
    arrive, and command dcv-sim's forces."""
    _params, offline, ros = bags
    run, ref = load_run(ros, progress=False), load_run(offline, progress=False)
    assert run.loop is not None and ref.loop is not None
    assert run.loop.measurements == ref.loop.measurements
    scale = float(np.max(np.abs(ref.force)))
    assert run.force.size == ref.force.size and scale > 0.0
    assert float(np.max(np.abs(run.force - ref.force))) <= 1e-9 * scale


def test_an_unknown_backend_is_refused_by_name(tmp_path: Path) -> None:
    params = write_run_params(ROOT / "params" / "dcv_paper.yaml", {"sim.plant": "nope"}, tmp_path)
    out = _run("dcv_control.apps.sim_cli", ["--params", str(params), "--duration", "0.1"])
    assert out.returncode == 2 and "sim.plant" in out.stderr and "toy_spring" in out.stderr


def test_dcv_sim_json_names_the_seams(bags: tuple[Path, Path, Path]) -> None:
    params, _offline, _ros = bags
    out = _run("dcv_control.apps.sim_cli", ["--params", str(params), "--json"])
    assert out.returncode == 0, out.stderr[-2000:]
    summary = json.loads(out.stdout)
    assert summary["control_law"] == "positioning" and summary["status"] == 0


def test_reset_returns_a_backend_to_its_initial_data() -> None:
    """``PlantBackend.reset``: the same steps after a reset give the same truth."""
    from dcv_plant_sim.core.backends import make_plant

    scenario = load_scenario(ROOT / "params" / "dcv_paper.yaml")
    plant = make_plant(scenario)
    first = [plant.advance(1.0e5, 5).samples for _ in range(3)]
    b_L = plant.truth.b_L
    plant.reset()
    assert plant.k == 0 and plant.truth.b_L == scenario.initial.bL
    again = [plant.advance(1.0e5, 5).samples for _ in range(3)]
    assert again == first and plant.truth.b_L == b_L
