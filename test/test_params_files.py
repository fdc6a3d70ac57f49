"""Standard ROS parameter files: ROS's own keys and other nodes' sections are accepted,
the DCV keys validated, every ``--params-file`` checked (launch-style layering)."""

from __future__ import annotations

from pathlib import Path

import pytest

from dcv_control.apps import sim_cli as runner
from dcv_control.core.config import ConfigError, load_params_file, scenario_from_params

LAUNCH_STYLE = """\
/**:
  ros__parameters:
    use_sim_time: true
    qos_overrides:
      /clock:
        subscription:
          depth: 5
    sim:
      duration: 0.05
/observer:
  ros__parameters:
    observer:
      accel_limit: 50.0
/ship1/controller:
  ros__parameters:
    controller:
      saturation: 1.0e7
/rviz:
  ros__parameters:
    fixed_frame: map
    some_rate: 3
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_ros_keys_and_other_nodes_are_accepted(tmp_path: Path) -> None:
    path = _write(tmp_path, "launch.yaml", LAUNCH_STYLE)
    every = load_params_file(path)
    assert "use_sim_time" not in every and not any(k.startswith("qos") for k in every)
    assert "fixed_frame" not in every  # the rviz section is another node's
    assert every["observer.accel_limit"] == 50.0 and every["controller.saturation"] == 1.0e7
    observer = load_params_file(path, "observer")
    assert "observer.accel_limit" in observer and "controller.saturation" not in observer
    controller = load_params_file(path, "controller")  # /ship1/controller: a namespace
    assert controller["controller.saturation"] == 1.0e7
    sc = scenario_from_params(every)
    assert sc.sim.duration == 0.05 and sc.controller["controller.saturation"] == 1.0e7


def test_dcv_sim_runs_a_launch_style_file(tmp_path: Path) -> None:
    path = _write(tmp_path, "launch.yaml", LAUNCH_STYLE)
    assert runner.command(["--params", str(path), "--control", "off", "--json"]) == 0


def test_a_typo_in_a_dcv_section_is_still_refused(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        "typo.yaml",
        "/**:\n  ros__parameters:\n    use_sim_time: true\n    gainz:\n      L0: 0.05\n",
    )
    with pytest.raises(ConfigError, match="unknown parameter 'gainz.L0'"):
        scenario_from_params(load_params_file(path))


def test_every_params_file_is_checked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from dcv_control.ros.observer_node import ObserverNode
    from dcv_control.ros.ros_io import check_params_file, run_node

    good = _write(tmp_path, "good.yaml", LAUNCH_STYLE)
    bad = _write(tmp_path, "bad.yaml", "/**:\n  ros__parameters:\n    sim:\n      dt: -1.0\n")
    check_params_file(["observer", "--ros-args", "--params-file", str(good)], "observer")
    for order in ([good, bad], [bad, good]):  # not only the last file
        argv = ["observer", "--ros-args"]
        for f in order:
            argv += ["--params-file", str(f)]
        assert run_node(ObserverNode, argv) == 2
        assert "sim.dt = -1.0" in capsys.readouterr().err
