"""The MoorDyn plant against the linear plant (docs/plant_validation.md, issue 23 item 3).

With added mass and drag off and a neutrally buoyant cable of the same inertia (diameter
reduced until the displaced water is rho = 8.02 kg/m: uniform tension T0) MoorDyn is the
design model's string: travel time and first mode within 2 %, the forced b_L(t) on
[0, 40] s within 5 % of its largest value. Convergence: N -> 2N segments moves the first
mode by at most 1 %.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dcv_control.core.config import scenario_from_params
from dcv_plant_sim.core.validation import (
    HYDRO_OFF,
    NEUTRAL_DIAMETER_M,
    VALIDATION_BASE,
    first_mode,
    forced_series,
    travel_time,
)

BASE = VALIDATION_BASE
LIKE_LINEAR = {**HYDRO_OFF, "hydro.cable_diameter": NEUTRAL_DIAMETER_M}


@pytest.fixture(scope="module")
def linear():
    return scenario_from_params({**BASE, "sim.plant": "linear"})


@pytest.fixture(scope="module")
def moordyn_like_linear():
    return scenario_from_params(
        {**BASE, **LIKE_LINEAR, "sim.plant": "moordyn", "moordyn.segments": 20}
    )


def test_travel_time_and_first_mode_agree_within_2_percent(linear, moordyn_like_linear) -> None:
    t_lin, t_md = travel_time(linear), travel_time(moordyn_like_linear)
    assert t_lin == pytest.approx(linear.constants.travel_time, rel=0.02)
    assert t_md == pytest.approx(t_lin, rel=0.02)
    f_lin, f_md = first_mode(linear), first_mode(moordyn_like_linear)
    # the string between two heavy ends: c / 2L
    assert f_lin == pytest.approx(1.0 / (2.0 * linear.constants.travel_time), rel=0.02)
    assert f_md == pytest.approx(f_lin, rel=0.02)


def test_forced_payload_response_agrees_within_5_percent_of_its_max(
    linear, moordyn_like_linear
) -> None:
    t_lin, b_lin = forced_series(linear)
    t_md, b_md = forced_series(moordyn_like_linear)
    b_md_on_lin = np.interp(t_lin, t_md, b_md)
    peak = float(np.max(np.abs(b_lin)))
    assert peak > 1.0  # the payload moves metres: a real comparison
    assert float(np.max(np.abs(b_md_on_lin - b_lin))) <= 0.05 * peak


def test_first_mode_converges_in_segments_and_time_step() -> None:
    def mode(**extra: object) -> float:
        return first_mode(scenario_from_params({**BASE, "sim.plant": "moordyn", **extra}))

    f10, f20 = mode(**{"moordyn.segments": 10}), mode(**{"moordyn.segments": 20})
    assert abs(f20 - f10) <= 0.01 * f20
    f20_fine = mode(**{"moordyn.segments": 20, "moordyn.dt": 5.0e-4})
    assert abs(f20_fine - f20) <= 0.01 * f20
    # added mass lowers the first mode: about sqrt(rho / (rho + rho_s pi d^2 / 4))
    lin = scenario_from_params(BASE)
    ratio = math.sqrt(8.02 / (8.02 + 1024.0 * math.pi * 0.01))
    assert f20 == pytest.approx(ratio / (2.0 * lin.constants.travel_time), rel=0.1)
