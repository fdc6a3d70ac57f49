"""The linear plant in a current (``current.*``): the Morison drag linearised about the
current (``dcv_plant_sim/core/current_load.py``) as a distributed load and damping and a
payload force; its settled offset is the taut string's static deflection that
``dcv-plant-check`` reports (issue 23)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dcv_control.core.config import scenario_from_params
from dcv_plant_sim.core import validation
from dcv_plant_sim.core.backends import make_plant
from dcv_plant_sim.core.current_load import CurrentLoad

# a 5 ms step: the settled offset is a static figure (the same to 1e-5 as at 1 ms), and
# 450 s of settling cost a fifth of the steps
BASE = {**validation.VALIDATION_BASE, "sim.plant": "linear", "sim.dt": 0.005}


def _aitken(x0: float, x1: float, x2: float) -> float:
    """The limit of a single exponential approach from three equally spaced samples."""
    return x2 - (x2 - x1) ** 2 / ((x2 - x1) - (x1 - x0))


def _settle(params: dict[str, object], duration: float) -> float:
    """b_L - b0 (m) settled with the crane held, by Aitken's extrapolation of the last
    sixths of the run (a single exponential by then)."""
    sc = validation.still(scenario_from_params({**BASE, **params}))
    cur = scenario_from_params({**BASE, **params}).current
    sc = replace(sc, current=cur)
    M0 = sc.physical.M0
    hold = lambda p: -4.0 * M0 * p.truth.b0 - 3.6 * M0 * p.truth.X  # noqa: E731
    every = round(duration / 6.0 / sc.grid.dt)
    _, rows = validation._run(sc, duration, hold, lambda p: (p.truth.b_L - p.truth.b0,), every)
    return _aitken(*rows[-3:, 0])


def _at_rest(params: dict[str, object]) -> object:
    sc = scenario_from_params({**BASE, **params})
    return make_plant(replace(validation.still(sc), current=sc.current))


def test_a_current_moves_the_linear_plant_downstream() -> None:
    still = _at_rest({})
    moving = _at_rest({"current.speed": 0.5})
    against = _at_rest({"current.speed": 0.5, "current.direction": 180.0})
    assert still.plant.load is None and moving.plant.load is not None  # type: ignore[attr-defined]
    for _ in range(round(10.0 / still.dt)):  # type: ignore[attr-defined]
        for p in (still, moving, against):
            p.step(0.0)  # type: ignore[attr-defined]
    assert still.truth.b_L == 0.0  # type: ignore[attr-defined]
    # pushed towards +b by the current of direction 0, towards -b against it
    assert moving.truth.b_L > 0.1  # type: ignore[attr-defined]
    assert against.truth.b_L == pytest.approx(-moving.truth.b_L, rel=1e-9)  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("params", "duration"),
    [
        ({"current.speed": 0.5}, 450.0),
        ({"current.speed": 0.5, "current.profile": "linear"}, 450.0),
        ({"current.speed": 0.3, "current.direction": 40.0}, 450.0),
    ],
)
def test_settled_offset_is_the_taut_strings_static_deflection(
    params: dict[str, object], duration: float
) -> None:
    sc = scenario_from_params({**BASE, **params})
    speed = float(params["current.speed"])  # type: ignore[arg-type]
    static = validation._linear_offset(replace(validation.still(sc), current=sc.current), speed)
    assert _settle(params, duration) == pytest.approx(static, rel=5e-3)


def test_the_load_is_the_first_order_taylor_expansion_of_the_morison_drag() -> None:
    sc = scenario_from_params({**BASE, "current.speed": 0.8, "current.direction": 30.0})
    load = CurrentLoad(sc, 20)
    ph, hy = sc.physical, sc.hydro
    th = math.radians(30.0)
    v = 0.8 * np.array([math.cos(th), math.sin(th)])

    def drag_x(k: float, ut: float) -> float:
        rel = v - np.array([ut, 0.0])
        return float(k * np.linalg.norm(rel) * rel[0])

    k_cable = 0.5 * ph.rho_s * hy.cable_cd_normal * ph.R_D
    k_payload = 0.5 * ph.rho_s * hy.payload_cd * ph.D_c * ph.h_c
    eps = 1e-6
    for k, f0, damp in (
        (k_cable, load.cable_load(0.0)[5], load.cable_damping(0.0)[5]),
        (k_payload, load.payload_load(0.0), load.payload_damping(0.0)),
    ):
        assert f0 == pytest.approx(drag_x(k, 0.0), rel=1e-12)
        slope = (drag_x(k, eps) - drag_x(k, -eps)) / (2 * eps)
        assert -damp == pytest.approx(slope, rel=1e-7)


def test_a_ramp_changes_the_load_over_time_and_still_water_has_none() -> None:
    sc = scenario_from_params(
        {**BASE, "current.speed": 0.0, "current.ramp_to": 0.6, "current.ramp_time": 20.0}
    )
    load = CurrentLoad(sc, 10)
    assert load.varying and not load.steady and load.cable_damping_ref == 0.0
    assert load.payload_load(0.0) == 0.0 and load.payload_load(30.0) > 0.0
    plant = make_plant(replace(validation.still(sc), current=sc.current))
    for _ in range(round(5.0 / plant.dt)):
        plant.step(0.0)
    assert np.isfinite(plant.truth.b_L) and plant.truth.b_L > 0.0
    assert make_plant(scenario_from_params(BASE)).plant.load is None  # type: ignore[attr-defined]
