"""initial.settled: the MoorDyn plant starts in the static equilibrium of its current,
the payload over its target, the crane upstream (issue 23 item 6)."""

from __future__ import annotations

import time

import cmoordyn  # type: ignore[import-not-found]
import numpy as np
import pytest

from dcv_control.core.config import scenario_from_params
from dcv_plant_sim.core.backends import make_plant
from dcv_plant_sim.core.backends.moordyn_plant import MoorDynPlant
from dcv_plant_sim.core.backends.moordyn_settle import trim_shape
from dcv_plant_sim.core.validation import current_offsets

BASE = {
    "sim.plant": "moordyn",
    "model.payload_sign": "passive",
    "disturbance.enabled": False,
    "moordyn.segments": 10,
    "current.speed": 0.8,
}


def test_the_trim_is_moordyns_static_equilibrium() -> None:
    sc = scenario_from_params({**BASE, "initial.z_amplitude": 0.0, "initial.w_amplitude": 0.0})
    trim = trim_shape(sc)
    plant = MoorDynPlant(sc, sc, nodes=(trim, np.zeros_like(trim)))
    forces = np.array([cmoordyn.line_get_node_force(plant.line, i) for i in range(1, 10)])
    tension = float(np.min(plant.tension()))
    assert float(np.max(np.abs(forces))) < 1e-6 * tension
    plant.close()


def test_settled_start_holds_the_payload_over_its_target(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("DCV_CACHE_DIR", str(tmp_path))
    sc = scenario_from_params({**BASE, "initial.settled": True, "initial.bL": 3.0})
    plant = make_plant(sc)
    truth = plant.truth
    assert truth.b_L == pytest.approx(3.0, abs=1e-9)
    offset = current_offsets(sc, (0.8,))["0.8"]
    assert offset > 10.0  # pushed downstream (+b) by tens of metres
    assert truth.b0 == pytest.approx(3.0 - offset, abs=0.05)  # the crane upstream
    assert abs(truth.X) < 1e-3 and abs(truth.Y) < 1e-3
    b0, bL = truth.b0, truth.b_L
    for _ in range(round(5.0 / plant.dt)):  # held by a stiff PD force at its start
        plant.step(-4.0e6 * (truth.b0 - b0) - 3.6e6 * truth.X)
    assert truth.b_L == pytest.approx(bL, abs=0.02)
    # the second start reads the cached equilibrium
    start = time.perf_counter()
    make_plant(sc)
    assert time.perf_counter() - start < 1.0


def test_the_settled_offset_is_near_the_taut_strings() -> None:
    md = scenario_from_params({**BASE, "moordyn.segments": 10})
    lin = scenario_from_params({**BASE, "sim.plant": "linear"})
    assert current_offsets(md, (0.5,))["0.5"] == pytest.approx(
        current_offsets(lin, (0.5,))["0.5"], rel=0.15
    )
