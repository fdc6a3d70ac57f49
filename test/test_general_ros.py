"""``dcv-run --system FILE``: the three nodes run a general system in lockstep and give the
offline ``dcv-sim --system`` numbers (docs/general_systems.md section 9).

ROS domains 230-232 (Fast DDS refuses domain ids above 232: its port numbers overflow).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from dcv_control.core.general.roles import setup_from_file
from dcv_control.core.general.run import run_system
from dcv_control.core.general.system_file import load_system_file
from dcv_control.io.recorded_run import load_run
from dcv_control.ros.system import write_run_params

ROOT = Path(__file__).resolve().parent.parent
SYSTEMS = ROOT / "params" / "systems"
CELLS = 16
DECIMATION = 4  # truth states and recorded estimates every 4 steps
#: the keys of dcv-analyze that apply to a general system, and those that do not (None)
APPLY = ("cable_energy_initial_J", "cable_energy_final_J", "force_max_abs_N")
NOT_APPLY = (
    "payload_displacement_final_m",
    "crane_velocity_final_mps",
    "payload_velocity_final_mps",
    "payload_within_tolerance",
)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


def _run(tmp_path: Path, preset: str, duration: float, mode: str, domain: int) -> tuple[Path, dict]:
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    params = write_run_params(
        ROOT / "params" / "dcv_paper.yaml",
        {"sim.force_timeout": 60.0, "sim.truth_decimation": DECIMATION},
        tmp_path,
    )
    bag = tmp_path / "bag"
    cmd = [sys.executable, "-m", "dcv_control.ros.system", "--params", str(params)]
    cmd += ["--system", str(SYSTEMS / preset), "--cells", str(CELLS)]
    cmd += ["--duration", repr(duration), "--out", str(bag), "--mode", mode]
    cmd += ["--discovery-wait", "1"]  # a domain of its own: no other system to wait for
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    js = subprocess.run(
        [sys.executable, "-m", "dcv_control.apps.analyze", str(bag), "--json"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert js.returncode == 0, js.stderr[-3000:]
    return bag, json.loads(js.stdout)


@pytest.mark.parametrize(
    ("preset", "steps", "mode", "domain"),
    [
        ("example_n2_m3.yaml", 16, "processes", 230),  # dt = 1/16, n_delay = 3
        ("dcv_paper.yaml", 8, "processes", 231),  # the DCV through the vector code
        ("example_n2_m3.yaml", 16, "composed", 232),
    ],
)
def test_lockstep_run_gives_the_offline_forces(
    preset: str, steps: int, mode: str, domain: int, tmp_path: Path
) -> None:
    file = load_system_file(SYSTEMS / preset)
    duration = steps * setup_from_file(file, duration=1.0, cells=CELLS).dt
    bag, summary = _run(tmp_path, preset, duration, mode, domain)
    offline = run_system(file, duration=duration, cells=CELLS)
    assert offline.t.size == steps + 1 and steps % DECIMATION == 0
    run = load_run(bag)
    # the forces the plant held (truth summary row k: the force over step k - 1) ...
    held = run.column("force")
    assert held.size == steps + 1
    assert _rel(held[1:], offline.force[:-1]) <= 1e-9
    # ... and those the controller sent, at their stamps
    k = np.rint(run.force_t / offline.t[1]).astype(int)
    assert np.array_equal(k, np.arange(k.size)) and k.size >= steps
    assert _rel(run.force, offline.force[: k.size]) <= 1e-9
    # the offline summary's keys, where they apply
    ref = offline.summary()
    assert summary["complete"] is True and summary["control_law"] == "paper"
    assert summary["steps"] == steps + 1
    assert summary["t_end_s"] == pytest.approx(ref["t_end_s"], rel=1e-12)
    for key in APPLY:
        assert summary[key] == pytest.approx(ref[key], rel=1e-9), key
    # the observer error at the last step (truth and estimate both recorded there)
    assert summary["observer_error_time_s"] == pytest.approx(ref["t_end_s"], rel=1e-12)
    assert summary["observer_error_linf_final"] == pytest.approx(
        ref["observer_error_linf_final"], rel=1e-9
    )
    for key in NOT_APPLY:
        assert summary[key] is None, key
    assert summary["topics"]["/dcv/general/output_batch"] == steps + 1
    assert "/dcv/payload/accel_batch" not in summary["topics"]
    # each node reported its counters, none a fault
    levels = _diagnostics(bag)
    assert set(levels) == {"dcv/plant_sim", "dcv/observer", "dcv/controller"}, levels
    assert all(level == 0 for seen in levels.values() for level in seen), levels


def _diagnostics(bag: Path) -> dict[str, list[int]]:
    from rosbags.rosbag2 import Reader

    from dcv_control.io import wire

    out: dict[str, list[int]] = {}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/diagnostics"]
        for _c, _t, raw in reader.messages(connections=conns):
            for st in wire.decode("diagnostic_msgs/msg/DiagnosticArray", raw).status:
                out.setdefault(st.name, []).append(int(st.level))
    return out


def test_the_general_bag_is_refused_by_replay_naming_the_file(tmp_path: Path) -> None:
    from dcv_control.apps.replay import replay
    from dcv_control.apps.replay_params import ReplayError

    bag, _summary = _run(tmp_path, "example_n2_m3.yaml", 0.25, "composed", 230)
    with pytest.raises(ReplayError, match=r"system\.file = .*example_n2_m3\.yaml"):
        replay(bag)


def test_only_lockstep_and_cells_need_a_system(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Refused before anything starts (exit 2, naming the parameter)."""
    from dcv_control.ros.system import command

    example = str(SYSTEMS / "example_n2_m3.yaml")
    params = write_run_params(
        ROOT / "params" / "dcv_paper.yaml", {"sim.mode": "realtime"}, tmp_path
    )
    args = ["--params", str(params), "--system", example, "--out", str(tmp_path / "a")]
    assert command(args) == 2
    assert "sim.mode = 'realtime'" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()
    with pytest.raises(SystemExit) as exc:
        command(["--cells", "16", "--out", str(tmp_path / "b")])
    assert exc.value.code == 2
    assert "--cells needs --system" in capsys.readouterr().err


def test_the_executables_pick_the_general_nodes_from_system_file(tmp_path: Path) -> None:
    from dcv_control.ros.general_nodes import selected_file

    params = write_run_params(
        ROOT / "params" / "dcv_paper.yaml", {"system.file": "/x/s.yaml"}, tmp_path
    )
    assert selected_file(["plant_sim", "--ros-args", "--params-file", str(params)]) == "/x/s.yaml"
    dcv = ROOT / "params" / "dcv_paper.yaml"
    assert selected_file(["observer", "--ros-args", "--params-file", str(dcv)]) == ""
    cli = ["controller", "--ros-args", "--params-file", str(dcv), "-p", "system.file:=/y.yaml"]
    assert selected_file(cli) == "/y.yaml"
