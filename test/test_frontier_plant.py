"""The frontier on the plant (dcv_control.apps.frontier_plant): on a linear plant it is
the linear frontier (one program about the free run lands on the linear optimum); on
MoorDyn every figure is attained by the input it returns, within the crane's limits, and
no worse than the zero input."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.frontier_limits import LimitedFrontier
from dcv_control.apps.frontier_plant import PlantFrontier, design_scenario
from dcv_control.core.config import load_scenario

ROOT = Path(__file__).resolve().parents[1]
PAPER_REAL = ROOT / "params" / "scenarios" / "paper_real.yaml"


def _linear_paper_real(tmp_path: Path) -> object:
    over = tmp_path / "linear.yaml"
    over.write_text("/**:\n  ros__parameters:\n    sim:\n      plant: linear\n      dt: 0.01\n")
    return load_scenario([PAPER_REAL, over])


def test_design_scenario_is_the_model_at_rest_without_current() -> None:
    sc = load_scenario([ROOT / "params" / "scenarios" / "relocate.yaml"])
    d = design_scenario(sc)
    assert d.sim.plant == "linear" and d.current.speed == 0.0 and not d.disturbance.enabled
    assert (d.initial.settled, d.initial.b0, d.initial.bL) == (False, 0.0, 0.0)
    assert d.physical == sc.physical and d.crane == sc.crane


def test_on_a_linear_plant_it_is_the_linear_frontier(tmp_path: Path) -> None:
    sc = _linear_paper_real(tmp_path)
    plant = PlantFrontier(sc, slot=0.5, horizon=30.0)
    linear = LimitedFrontier(sc, slot=0.5, horizon=30.0)
    free = plant.run(np.zeros(plant.model.n))
    # the same model; the plant's drive brakes the crane's initial 2 m/s to its governor's
    # margin below speed_max, where the linear frontier's runs have no drive
    np.testing.assert_allclose(free["b_L"], linear.free["b_L"], atol=1e-4)
    # the linear frontier bounds the plant's figure; the plant's drive governs the speed
    # within every step, the program only at the slot boundaries: the drive's margin and
    # its braking inside a slot cost a little
    best = plant.best_at(20.0)
    bound = linear.best_at(20.0)
    assert bound is not None and bound - 1e-6 <= best.value <= bound + 0.05
    assert best.iterations >= 1 and best.runs >= 1
    band, bound = plant.hold_band_after(25.0), linear.hold_band_after(25.0)
    assert bound is not None and bound - 1e-6 <= band.value <= bound + 0.05
    t_plant, t_linear = plant.earliest_hold(2.5), linear.earliest_hold(2.5)
    assert t_plant is not None and t_linear is not None
    assert t_linear <= t_plant <= t_linear + 2 * plant.slot + 1e-9


def test_on_moordyn_each_figure_is_attained_within_the_limits() -> None:
    sc = load_scenario([PAPER_REAL])
    f = PlantFrontier(sc, slot=1.0, horizon=14.0)
    zero = f.run(np.zeros(f.model.n))
    i = f.model._index(12.0)
    best = f.best_at(12.0)
    assert best.value < abs(zero["b_L"][i]) - 0.1  # the crane moves the payload
    again = f.run(best.forces / 1e6)  # the returned input, run once more
    assert abs(again["b_L"][i]) == pytest.approx(best.value, abs=1e-9)
    lim = sc.crane
    assert np.max(np.abs(again["X"])) <= lim.speed_max * (1 + 1e-6)
    assert np.max(np.abs(again["b0"] - again["b0"][0])) <= lim.stroke
    assert np.max(np.abs(best.forces)) <= lim.force_max
    assert np.max(np.abs(np.diff(np.r_[0.0, best.forces]))) <= lim.force_rate_max * f.slot + 1


def test_a_slower_crane_cannot_do_better(tmp_path: Path) -> None:
    """Halving the speed limit (a subset of the inputs) gives a figure no lower."""
    sc = load_scenario([PAPER_REAL])
    slow = replace(sc, crane=replace(sc.crane, speed_max=1.0))
    fast_value = PlantFrontier(sc, slot=1.0, horizon=14.0).best_at(12.0).value
    slow_value = PlantFrontier(slow, slot=1.0, horizon=14.0).best_at(12.0).value
    assert slow_value >= fast_value - 1e-3
