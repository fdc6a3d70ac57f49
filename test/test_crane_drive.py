"""The crane drive of the plant seam: force, rate, speed and stroke limits (docs/crane.md).

Runs are checked on what the bag recorded of the truth (the applied force and the crane's
velocity and position of /dcv/truth/summary), not on the drive's own counters.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.run_summary import CSV_COLUMNS, crane_figures, resample_on_force
from dcv_control.apps.runner import run_scenario
from dcv_control.core.config import ConfigError, Scenario, scenario_from_params
from dcv_control.core.crane_limits import CraneLimits
from dcv_control.core.laws import make_law
from dcv_control.io.recorded_run import load_run
from dcv_control.io.scenario_record import scenario_params
from dcv_plant_sim.core.backends import make_plant
from dcv_plant_sim.core.backends.crane_drive import CraneDrive, LimitedCraneDrive

LIMITS = {
    "crane.force_max": 2.5e6,
    "crane.force_rate_max": 1.0e6,
    "crane.speed_max": 2.0,
    "crane.stroke": 60.0,
}
REL = 1.0e-9


def _scenario(law: str, **extra: object) -> Scenario:
    params = {"controller.law": law, "disturbance.enabled": False, "sim.duration": 12.0}
    return scenario_from_params(params | LIMITS | extra)


def _check_within(figures: dict[str, float | None], limits: dict[str, float]) -> None:
    for key, name in (
        ("applied_force_max_abs_N", "crane.force_max"),
        ("applied_force_rate_max_abs_Nps", "crane.force_rate_max"),
        ("crane_speed_max_abs_mps", "crane.speed_max"),
        ("crane_stroke_max_abs_m", "crane.stroke"),
    ):
        value = figures[key]
        assert value is not None and math.isfinite(value), key
        assert value <= limits[name] * (1.0 + REL), f"{key} = {value} > {name} = {limits[name]}"


@pytest.mark.parametrize("law", ["positioning", "paper", "mpc"])
def test_recorded_truth_stays_within_every_limit(law: str, tmp_path: Path) -> None:
    """A run that asks for more than the crane can do (the positioning law wants 6.7 MN
    and 8 m/s) stays within every limit on the recorded truth, and the force topic holds
    finite forces only."""
    sc = _scenario(law)
    result = run_scenario(sc, out=tmp_path / "bag")
    run = load_run(tmp_path / "bag")
    figures = crane_figures(run)
    _check_within(figures, LIMITS)
    assert np.all(np.isfinite(run.force))
    assert result.counts["nonfinite_forces"] == 0
    rows = resample_on_force(run)
    assert rows.shape[1] == len(CSV_COLUMNS)
    assert np.nanmax(np.abs(rows[:, CSV_COLUMNS.index("crane_position_m")])) <= 60.0 * (1 + REL)
    # the bag records the limits with its scenario
    assert run.custom["crane.speed_max"] == "2.0"


def test_the_speed_limit_binds_and_the_stroke_end_holds_the_crane() -> None:
    """A constant 2 MN pushes the crane toward its stroke end: the speed governor caps
    it below 0.8 m/s, the crane slows into the 5 m stroke end and stays there, held by
    the drive's force (the applied force, reported), which is not the commanded one."""
    sc = scenario_from_params(
        {
            "controller.law": "constant",
            "constant.force": 2.0e6,
            "disturbance.enabled": False,
            "initial.z_amplitude": 0.0,
            "initial.w_amplitude": 0.0,
            "crane.speed_max": 0.8,
            "crane.stroke": 5.0,
            "crane.force_rate_max": 5.0e6,
        }
    )
    plant = make_plant(sc)
    X, b0, U = [], [], []
    for _ in range(round(20.0 / sc.grid.dt)):
        U.append(plant.step(2.0e6))
        X.append(plant.truth.X)
        b0.append(plant.truth.b0)
    X_a, b0_a, U_a = np.array(X), np.array(b0), np.array(U)
    assert X_a.max() <= 0.8 and X_a.max() > 0.79  # the speed limit binds
    assert b0_a.max() <= 5.0 and b0_a[-1] > 4.9  # at the stroke end
    assert abs(X_a[-1]) < 1e-3  # stopped there
    assert U_a[-1] < 2.0e6  # the drive holds it with less than the command
    diag = plant.diagnostics()
    assert diag["crane_speed_over"] == 0 and diag["crane_stroke_over"] == 0
    assert diag["crane_governed"] > 0


def test_force_and_rate_limits_of_the_drive() -> None:
    """The force is clipped to force_max and moves by at most force_rate_max dt per step."""
    drive = LimitedCraneDrive(0.001, CraneLimits(force_max=1.0e6, force_rate_max=1.0e8), 1.0e6)
    applied = [drive.apply(5.0e6, 0.0) for _ in range(20)]
    assert applied[0] == pytest.approx(1.0e5)
    assert max(applied) == pytest.approx(1.0e6)
    assert np.all(np.diff(applied) <= 1.0e5 * (1 + REL))
    assert drive.apply(-5.0e6, 0.0) == pytest.approx(9.0e5)
    assert drive.counts["force_limited"] > 0 and drive.counts["rate_limited"] > 0


def test_no_limit_is_the_ideal_crane_bit_for_bit() -> None:
    """Without limits the plant builds the plain hold (the ideal crane's numbers, bit for
    bit); the law's bound is crane.force_max when set, its own default otherwise."""
    sc = _scenario("positioning", **{k: 0.0 for k in LIMITS})
    plant = make_plant(sc)
    assert type(plant.drive) is CraneDrive
    assert not sc.crane.any
    far = replace(sc, crane=CraneLimits(force_max=1e12))
    law_far = make_law("positioning", far.law_context())
    assert law_far.saturation == 1e12  # controller.saturation 0 takes crane.force_max
    law = make_law("positioning", sc.law_context())
    assert law.saturation == 6.7e6  # the law's own default without crane.force_max


def test_saturation_set_wins_over_force_max() -> None:
    sc = _scenario("paper", **{"controller.saturation": 1.0e6})
    assert make_law("paper", sc.law_context()).saturation == 1.0e6
    assert make_law("paper", _scenario("paper").law_context()).saturation == 2.5e6


def test_a_negative_limit_names_the_parameter() -> None:
    with pytest.raises(ConfigError, match="crane.stroke"):
        scenario_from_params({"crane.stroke": -1.0})
    assert scenario_params(Scenario())["crane.force_max"] == 0.0
