"""``--plant-params`` reads a plain ``section: {name: value}`` file as it reads the ROS
format (``/**: ros__parameters:``), as ``docs/parameters.md`` says; ``--params`` does not."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dcv_control.apps.sim_cli import command
from dcv_control.core.config import ConfigError, load_params_file


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, object]:
    assert command([*argv, "--duration", "1", "--json"]) == 0
    out: dict[str, object] = json.loads(capsys.readouterr().out)
    out.pop("real_time_factor")  # wall time, not a result
    return out


def test_plain_plant_file_is_the_ros_format_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plain = tmp_path / "plain.yaml"
    plain.write_text("model:\n  ML: 4.8e5\n  d_L: 1.6e5\n")
    ros = tmp_path / "ros.yaml"
    ros.write_text("/**:\n  ros__parameters:\n    model:\n      ML: 4.8e5\n      d_L: 1.6e5\n")
    a = _run(capsys, "--plant-params", str(plain))
    b = _run(capsys, "--plant-params", str(ros))
    assert a == b
    assert a["payload_displacement_final_m"] != _run(capsys)["payload_displacement_final_m"]


def test_a_plain_file_is_still_checked_and_refused_as_params(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("model:\n  ML: 480000\n")  # an int where a double is required
    assert command(["--plant-params", str(bad), "--duration", "1"]) == 2
    assert "model.ML = 480000 must be a double" in capsys.readouterr().err
    good = tmp_path / "good.yaml"
    good.write_text("model:\n  ML: 4.8e5\n")
    assert load_params_file(good, plain=True) == {"model.ML": 4.8e5}
    with pytest.raises(ConfigError, match="has no 'ros__parameters'"):
        load_params_file(good)
