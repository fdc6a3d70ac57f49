"""The run's per-step series (``dcv_control.apps.runner._Series``): on a backend whose
cable reads are costly (MoorDyn) the energy and the state norm are read every
``series_every`` steps and interpolated between; on the linear plant every step."""

from __future__ import annotations

import numpy as np

from dcv_control.apps.runner import _Series
from dcv_control.core.config import scenario_from_params
from dcv_control.core.metrics import state_norm
from dcv_plant_sim.core.backends import make_plant

PASSIVE = {"model.payload_sign": "passive", "disturbance.enabled": False}


def _record(plant_name: str, steps: int) -> tuple[_Series, np.ndarray, np.ndarray, int]:
    sc = scenario_from_params({**PASSIVE, "sim.plant": plant_name})
    plant = make_plant(sc)
    series = _Series(steps + 1)
    series.every = plant.series_every
    energy, norm = np.empty(steps + 1), np.empty(steps + 1)
    try:
        for k in range(steps + 1):
            truth = plant.truth
            energy[k] = truth.cable_energy()
            norm[k] = state_norm(truth.X, truth.Y, truth.z, truth.w)
            series.sample(k, truth)
            if k < steps:
                plant.step(2.0e5 * np.sin(0.05 * k))
    finally:
        close = getattr(plant, "close", None)
        if close is not None:
            close()
    return series, energy, norm, series.every


def test_moordyn_series_reads_the_fields_every_10_ms_and_interpolates_between() -> None:
    series, energy, norm, every = _record("moordyn", 205)
    assert every == 10
    res = series.result(1.0, None, {}, "off")
    taken = np.r_[np.arange(0, 206, every), 205]
    np.testing.assert_array_equal(res.cable_energy[taken], energy[taken])
    np.testing.assert_array_equal(res.state_norm[taken], norm[taken])
    # between the reads: the chord, within the field's own variation over 10 ms
    assert np.max(np.abs(res.cable_energy - energy)) <= 0.05 * np.ptp(energy)
    assert np.max(np.abs(res.state_norm - norm)) <= 0.05 * np.ptp(norm)
    mid = 5
    assert abs(res.cable_energy[mid] - 0.5 * (energy[0] + energy[10])) <= 1e-12 * energy[0]


def test_linear_series_reads_every_step() -> None:
    series, energy, norm, every = _record("linear", 50)
    assert every == 1
    res = series.result(1.0, None, {}, "off")
    np.testing.assert_array_equal(res.cable_energy, energy)
    np.testing.assert_array_equal(res.state_norm, norm)
