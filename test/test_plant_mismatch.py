"""Model mismatch (``dcv-sim --plant-params``): the plant on its own grid, samples and
forces exchanged at the model's step by a zero-order hold."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.runner import plant_grid_scenario, run_scenario
from dcv_control.apps.sim_cli import command
from dcv_control.core.config import Scenario, load_scenario
from dcv_plant_sim.core.mismatch import ZeroOrderHold
from dcv_plant_sim.core.plant import Plant

DT = 0.01


def _scenario(**physical: float) -> Scenario:
    base = load_scenario(validate=False)
    return replace(
        base,
        physical=replace(base.physical, **physical),
        sim=replace(base.sim, dt=DT),
        disturbance=replace(base.disturbance, enabled=False),
    )


def test_same_physics_is_the_plain_run() -> None:
    sc = _scenario()
    a = run_scenario(sc, control="positioning", duration=5.0)
    b = run_scenario(sc, control="positioning", duration=5.0, plant_scenario=sc)
    np.testing.assert_array_equal(a.b_L, b.b_L)
    np.testing.assert_array_equal(a.force, b.force)


@pytest.mark.parametrize("change", [{"ML": 4.8e5}, {"ML": 3.2e5}, {"L": 1100.0}, {"L": 900.0}])
def test_plant_grid_and_hold(change: dict[str, float]) -> None:
    model, plant_sc = _scenario(), plant_grid_scenario(_scenario(**change))
    assert plant_sc.grid.N != model.grid.N or plant_sc.grid.dt != model.grid.dt
    assert abs(plant_sc.tau - model.tau) <= 0.5 * plant_sc.grid.dt + 1e-12
    plant = Plant(plant_sc, disturbance_enabled=False, track_displacement=False)
    hold = ZeroOrderHold(plant, model.grid.dt)
    for k in range(1, 400):
        hold.step(0.0)
        assert abs(plant.t - k * model.grid.dt) <= 0.5 * plant.dt + 1e-9


def test_held_force_reaches_the_plant_over_model_steps() -> None:
    """A constant force: the mismatched plant gets it on every one of its steps."""
    plant_sc = plant_grid_scenario(_scenario(L=1100.0))
    r = run_scenario(_scenario(), control="constant", constant_force=1.0e5,
                     duration=3.0, plant_scenario=plant_sc)  # fmt: skip
    ref = Plant(plant_sc, disturbance_enabled=False, track_displacement=False)
    ref.run(round(3.0 / plant_sc.grid.dt), 1.0e5)
    assert abs(r.t[-1] - ref.t) <= 0.5 * ref.dt + 1e-9
    assert r.b_L[-1] == pytest.approx(ref.b_L, rel=1e-9, abs=1e-12)


def test_cli_layers_plant_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    def yaml(name: str, body: str) -> str:
        p = tmp_path / name
        p.write_text("/**:\n  ros__parameters:\n" + body)
        return str(p)

    coarse = yaml("coarse.yaml", "    sim:\n      dt: 0.01\n")
    heavy = yaml("heavy.yaml", "    model:\n      ML: 4.8e5\n      d_L: 1.0e5\n")
    back = yaml("back.yaml", "    model:\n      ML: 4.0e5\n")
    args = ["--params", "params/dcv_paper.yaml", "--params", coarse, "--control", "off",
            "--disturbance", "off", "--duration", "4", "--json"]  # fmt: skip

    def b_final(*extra: str) -> float:
        assert command([*args, *extra]) == 0
        return float(json.loads(capsys.readouterr().out)["payload_displacement_final_m"])

    nominal = b_final()
    assert b_final("--plant-params", heavy) != nominal
    only_d_l = b_final("--plant-params", yaml("dl.yaml", "    model:\n      d_L: 1.0e5\n"))
    assert b_final("--plant-params", heavy, "--plant-params", back) == only_d_l


def test_plant_entries_in_a_params_file_are_the_plant_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``plant.model.ML`` in a --params file (as plant_sim reads it) is --plant-params'
    ``model.ML``; the bag records it and the plant is rebuilt from the bag exactly."""
    from dcv_control.apps.replay_streams import read_custom_data
    from dcv_control.core.config import load_params_files
    from dcv_control.io.scenario_record import params_from_custom_data
    from dcv_plant_sim.core.mismatch import plant_scenario

    coarse = tmp_path / "coarse.yaml"
    coarse.write_text("/**:\n  ros__parameters:\n    sim:\n      dt: 0.01\n")
    heavy = tmp_path / "heavy.yaml"
    heavy.write_text("/**:\n  ros__parameters:\n    model:\n      L: 1100.0\n")
    direct = tmp_path / "direct.yaml"
    direct.write_text("/**:\n  ros__parameters:\n    plant:\n      model:\n        L: 1100.0\n")
    base = ["--params", str(coarse), "--control", "off", "--duration", "2", "--json"]
    finals = []
    for extra, bag in ((["--plant-params", str(heavy)], "a"), (["--params", str(direct)], "b")):
        assert command([*base, *extra, "--out", str(tmp_path / bag)]) == 0
        finals.append(json.loads(capsys.readouterr().out)["payload_displacement_final_m"])
    assert finals[0] == finals[1]
    custom = read_custom_data(tmp_path / "a")
    assert {k: v for k, v in custom.items() if k.startswith("plant.")} == {
        "plant.model.L": "1100.0"
    }  # its delay is the model's, rounded to its grid: not recorded
    recorded = params_from_custom_data(custom)
    assert recorded is not None and recorded["plant.model.L"] == 1100.0
    rebuilt = plant_scenario(recorded)
    direct_sc = plant_scenario(load_params_files([str(coarse), str(direct)]))
    assert rebuilt is not None and direct_sc is not None
    assert rebuilt.grid == direct_sc.grid and rebuilt.physical == direct_sc.physical
    assert rebuilt.grid.tau != 0.1 and abs(rebuilt.grid.tau - 0.1) <= rebuilt.grid.dt / 2


def test_plant_files_refuse_what_the_plant_does_not_read(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A gain in a plant file, different from the model's, is refused naming it (it was
    silently ignored); the same value as the model's is accepted (a full params file)."""
    other = tmp_path / "gain.yaml"
    other.write_text("/**:\n  ros__parameters:\n    gains:\n      L1: 0.5\n")
    args = ["--control", "off", "--duration", "0.5", "--json", "--plant-params"]
    assert command([*args, str(other)]) == 2
    err = capsys.readouterr().err
    assert "parameter gains.L1 = 0.5 is not read by the plant" in err
    assert command([*args, "params/dcv_paper.yaml"]) == 0
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    plant:\n      gains:\n        L1: 0.5\n")
    assert command(["--params", str(bad), "--control", "off", "--duration", "0.5"]) == 2
    assert "'plant.gains.L1' is not a plant parameter" in capsys.readouterr().err
