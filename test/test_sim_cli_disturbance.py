"""``dcv-sim --disturbance``: without the flag the params file's ``disturbance.enabled``
holds; with it the flag wins."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from dcv_control.apps.sim_cli import command
from dcv_control.ros.system import write_run_params

ROOT = Path(__file__).resolve().parent.parent


def _final(argv: list[str], capsys: pytest.CaptureFixture[str]) -> float:
    assert command([*argv, "--duration", "2.0", "--control", "off", "--json"]) == 0
    return float(json.loads(capsys.readouterr().out)["payload_displacement_final_m"])


def test_the_params_file_decides_without_the_flag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    off = write_run_params(
        ROOT / "params" / "dcv_paper.yaml", {"disturbance.enabled": False}, tmp_path
    )
    quiet = _final(["--params", str(off)], capsys)
    assert quiet == _final(["--params", str(off), "--disturbance", "off"], capsys)
    disturbed = _final(["--params", str(off), "--disturbance", "paper"], capsys)
    assert disturbed != quiet  # the flag turns it on
    on = ["--params", str(ROOT / "params" / "dcv_paper.yaml")]
    assert _final(on, capsys) == disturbed  # dcv_paper.yaml has it on
