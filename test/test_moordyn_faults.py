"""Faults of the MoorDyn plant: each stops the run with a named error (issue 23)."""

from __future__ import annotations

import math

import pytest

from dcv_control.apps.plant_check import command
from dcv_control.core.config import ConfigError, scenario_from_params
from dcv_plant_sim.core.backends import PlantBackendError, make_plant

BASE = {"sim.plant": "moordyn", "model.payload_sign": "passive", "disturbance.enabled": False}


def _run(steps: int, **extra: object) -> None:
    plant = make_plant(scenario_from_params({**BASE, **extra}))
    for _ in range(steps):
        plant.step(0.0)
        assert math.isfinite(plant.truth.payload_acceleration)


def test_a_diverging_line_names_the_moordyn_time_step() -> None:
    # 2.5 m segments: the axial wave crosses one in 0.6 ms, MoorDyn's step is 10 ms
    extra = {
        "sim.dt": 0.02,
        "controller.period": 0.02,
        "delay.tau": 0.0,
        "moordyn.dt": 0.02,
        "moordyn.segments": 400,
    }
    with pytest.raises(PlantBackendError, match=r"MoorDyn diverged .*moordyn\.dt"):
        _run(200, **extra)


def test_bad_line_and_hydro_parameters_are_named() -> None:
    with pytest.raises(PlantBackendError, match="hydro.cable_diameter"):
        _run(1, **{"hydro.cable_diameter": 2.0})
    with pytest.raises(ConfigError, match="hydro.cable_cd_normal"):
        scenario_from_params({**BASE, "hydro.cable_cd_normal": -1.0})
    with pytest.raises(ConfigError, match="moordyn.segments"):
        scenario_from_params({**BASE, "moordyn.segments": 1})


def test_a_current_that_drives_the_payload_out_of_range_stops_the_run() -> None:
    still = {"initial.z_amplitude": 0.0, "initial.w_amplitude": 0.0, "moordyn.segments": 10}
    _run(2000, **still, **{"moordyn.offset_limit": 2.0})  # at rest in still water: in range
    extra = {**still, "current.speed": 2.0, "moordyn.offset_limit": 2.0}
    with pytest.raises(PlantBackendError, match=r"out of range .*moordyn\.offset_limit") as exc:
        _run(30000, **extra)
    assert "current.speed = 2 m/s" in str(exc.value)


def test_plant_check_exits_2_naming_the_parameter(tmp_path, capsys) -> None:
    params = tmp_path / "buoyant.yaml"
    params.write_text("/**:\n  ros__parameters:\n    hydro:\n      cable_diameter: 2.0\n")
    assert command(["--plant", "moordyn", "--params", str(params)]) == 2
    assert "hydro.cable_diameter" in capsys.readouterr().err
