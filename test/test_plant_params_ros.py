"""``dcv-run --plant-params``: the ROS system with a mismatched plant gives ``dcv-sim``'s forces.

ROS domains 19, 90 and 101 (free between the other files' ranges; test_general_ros.py has
230-232, and Fast DDS refuses domain ids above 232: the ports overflow).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from dcv_control.apps import sim_cli as runner
from dcv_control.apps.replay import replay
from dcv_control.apps.replay_streams import read_custom_data
from dcv_control.apps.run_summary import summarize
from dcv_control.core.config import load_scenario
from dcv_control.io.recorded_run import load_run
from dcv_control.ros.system import resolve_executable, write_run_params

ROOT = Path(__file__).resolve().parent.parent
DURATION = 0.3  # simulated s: 300 model steps, 30 control periods


def _params(tmp_path: Path) -> Path:
    return write_run_params(
        ROOT / "params" / "dcv_paper.yaml",
        # a long lockstep watchdog: a loaded machine must not make the plant hold a force
        {"sim.duration": DURATION, "sim.force_timeout": 60.0},
        tmp_path,
    )


def _yaml(path: Path, body: str) -> Path:
    path.write_text("/**:\n  ros__parameters:\n" + body)
    return path


def _dcv_run(args: list[str], domain: int) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.run(
        [sys.executable, "-m", "dcv_control.ros.system", *args, "--discovery-wait", "1"],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
        env=env,
    )


def _plant_entries(bag: Path) -> dict[str, str]:
    return {k: v for k, v in read_custom_data(bag).items() if k.startswith("plant.")}


@pytest.mark.parametrize(
    ("mode", "body", "recorded", "domain"),
    [
        # ML +20 %: T0 and so c change, the plant's grid has N_p != N
        ("composed", "    model:\n      ML: 4.8e5\n", {"plant.model.ML": "480000.0"}, 19),
        # L +10 %: the travel time changes; the delay is rounded to the plant's grid
        ("processes", "    model:\n      L: 1100.0\n", {"plant.model.L": "1100.0"}, 90),
    ],
)
def test_mismatched_ros_run_gives_dcv_sim_forces(
    mode: str,
    body: str,
    recorded: dict[str, str],
    domain: int,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    params = _params(tmp_path)
    plant = _yaml(tmp_path / "plant.yaml", body)
    bag, offline_bag, nominal_bag = tmp_path / "bag", tmp_path / "offline", tmp_path / "nominal"
    files = ["--params", str(params), "--plant-params", str(plant)]
    out = _dcv_run([*files, "--out", str(bag), "--mode", mode], domain)
    assert out.returncode == 0, out.stderr[-3000:]
    assert runner.command([*files, "--out", str(offline_bag), "--json"]) == 0
    assert runner.command(["--params", str(params), "--out", str(nominal_bag), "--json"]) == 0
    capsys.readouterr()
    run, ref = load_run(bag, progress=False), load_run(offline_bag, progress=False)
    nominal = load_run(nominal_bag, progress=False)
    model = load_scenario(params)
    # the plant ran on its own grid: its truth state has other nodes than the observer's
    assert run.truth is not None and ref.truth is not None and run.matched is None
    assert run.truth.z.shape[1] == ref.truth.z.shape[1] != model.grid.N + 1
    assert run.force.size == ref.force.size == round(DURATION / model.control_period)
    scale = float(np.max(np.abs(ref.force)))
    assert float(np.max(np.abs(run.force - ref.force))) <= 1e-9 * scale
    assert run.loop is not None and ref.loop is not None and run.loop.deadline_misses == 0
    assert run.loop.applied.size == ref.loop.applied.size == round(DURATION / model.grid.dt)
    assert float(np.max(np.abs(run.loop.applied - ref.loop.applied))) <= 1e-9 * scale
    bl, bl_ref = run.column("payload_displacement"), ref.column("payload_displacement")
    assert float(np.max(np.abs(bl - bl_ref))) <= 1e-9 * float(np.max(np.abs(bl_ref)))
    # ... and the mismatch changed the forces (the comparison can fail)
    assert float(np.max(np.abs(nominal.force - ref.force))) > 1e-6 * scale
    # the bags record the plant's own values, the same ones
    assert _plant_entries(bag) == _plant_entries(offline_bag) == recorded
    assert _plant_entries(nominal_bag) == {}
    assert summarize(run)["plant_params"] == {k: float(v) for k, v in recorded.items()}
    assert run.length_m == float(recorded.get("plant.model.L", model.physical.L))  # truth plots
    # replay reproduces the bag: open loop (the samples are at the model's steps) and
    # closed loop (the plant re-simulated with the recorded plant.* values)
    for closed in (False, True):
        copy = tmp_path / f"replay_{closed}"
        r = replay(bag, closed_loop=closed, out=copy)
        assert r.status == 0 and r.expect_reproduction and r.rel_diff <= 1e-9, r.message
        assert _plant_entries(copy) == recorded  # its truth is the mismatched plant's
    name = next(iter(recorded))
    model_value = float(read_custom_data(bag)[name.removeprefix("plant.")])
    what_if = replay(bag, closed_loop=True, set_values={name: model_value})
    assert not what_if.expect_reproduction and what_if.overrides == {
        name: (float(recorded[name]), model_value)
    }
    assert what_if.rel_diff > 1e-6  # without its own values the plant is the model's


def test_bad_plant_params_are_refused_naming_them(tmp_path: Path) -> None:
    """dcv-run checks the plant files before starting anything; exit 2, no bag."""
    params = _params(tmp_path)
    cases = {
        "model:\n      ML: 0.0\n": "plant.model.ML = 0.0",  # physics: ML must be > 0
        "model:\n      ML: -1.0\n": "plant.model.ML = -1.0",  # static range
        "model:\n      ML: 400000\n": "parameter model.ML = 400000 must be a double",
        "gains:\n      L1: 5.0\n": "parameter gains.L1 = 5.0 is not read by the plant",
        "model:\n      MLL: 1.0\n": "model.MLL",
    }
    for i, (body, named) in enumerate(cases.items()):
        plant = _yaml(tmp_path / f"bad{i}.yaml", "    " + body)
        bag = tmp_path / f"bag{i}"
        argv = ["--params", str(params), "--plant-params", str(plant), "--out", str(bag)]
        out = _dcv_run(argv, 101)
        assert out.returncode == 2, out.stderr[-2000:]
        assert named in out.stderr, out.stderr[-2000:]
        assert not bag.exists()
    # a general system has no plant of its own
    plant = _yaml(tmp_path / "ml.yaml", "    model:\n      ML: 4.8e5\n")
    system = str(ROOT / "params" / "systems" / "example_n2_m3.yaml")
    argv = ["--system", system, "--plant-params", str(plant), "--out", str(tmp_path / "g")]
    out = _dcv_run(argv, 101)
    assert out.returncode == 2 and "a general system" in out.stderr, out.stderr[-2000:]
    assert not (tmp_path / "g").exists()


def test_plant_sim_refuses_bad_plant_parameters(tmp_path: Path) -> None:
    """The node itself: a params file (checked before rclpy starts) and a ``-p`` override
    (checked when the node declares it) of a plant value it cannot run; exit 2."""
    exe = str(resolve_executable("plant_sim"))
    env = dict(os.environ, ROS_DOMAIN_ID="101", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    bad = _yaml(tmp_path / "bad.yaml", "    plant:\n      model:\n        L: 0.0\n")
    for args in (["--params-file", str(bad)], ["-p", "plant.model.ML:=0.0"]):
        out = subprocess.run(
            [exe, "--ros-args", *args], capture_output=True, text=True, timeout=120, check=False,
            env=env,
        )  # fmt: skip
        assert out.returncode == 2, out.stderr[-2000:]
        named = "plant.model.L = 0.0" if "--params-file" in args else "plant.model.ML = 0.0"
        assert named in out.stderr, out.stderr[-2000:]
