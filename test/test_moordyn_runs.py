"""The MoorDyn plant through the run commands: dcv-sim --plant moordyn records a bag that
dcv-replay --closed-loop reproduces; a diverging line stops the run by name with a
non-zero exit and a closed bag marked incomplete (issue 23)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.replay import replay
from dcv_control.apps.replay_streams import read_custom_data
from dcv_control.apps.sim_cli import command as sim

PASSIVE = ["--plant", "moordyn", "--disturbance", "off", "--payload-sign", "passive"]


def test_dcv_sim_on_moordyn_records_a_bag_replay_reproduces(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = tmp_path / "moordyn_run"
    assert (
        sim([*PASSIVE, "--control", "off", "--duration", "1.0", "--out", str(bag), "--json"]) == 0
    )
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == 0 and np.isfinite(summary["payload_displacement_final_m"])
    custom = read_custom_data(bag)
    assert custom["sim.plant"] == "moordyn" and custom["plant_backend"] == "moordyn"
    assert custom["moordyn.segments"] == "40" and "hydro.cable_cd_normal" in custom
    res = replay(bag, closed_loop=True)
    assert res.status == 0 and res.reproduced, res.message


def test_a_diverging_moordyn_run_exits_2_with_a_closed_incomplete_bag(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    params = tmp_path / "diverge.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    sim: {dt: 0.02}\n    controller: {period: 0.02}\n"
        "    delay: {tau: 0.1004}\n    moordyn: {dt: 0.02, segments: 400}\n"
    )
    bag = tmp_path / "diverged"
    argv = [*PASSIVE, "--params", str(params), "--control", "off", "--duration", "2.0"]
    argv += ["--out", str(bag)]
    assert sim(argv) == 2
    assert "MoorDyn diverged" in capsys.readouterr().err
    assert read_custom_data(bag)["complete"] == "false"
