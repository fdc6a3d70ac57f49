"""``/dcv/truth/tension``: the cable's tension along it, every sim.truth_decimation steps
with /dcv/truth/state, in dcv-sim's bags (and from plant_sim, through the same helper):
uniform T0 on the linear plant, the line's node tensions on MoorDyn (issue 23)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.runner import run_scenario
from dcv_control.core.config import scenario_from_params
from dcv_control.io import topics, wire
from dcv_control.io.bag_reader import bag_metadata, iter_messages
from dcv_plant_sim.core import validation
from dcv_plant_sim.core.backends import make_plant
from dcv_plant_sim.core.truth import truth_tension

PASSIVE = {"model.payload_sign": "passive", "disturbance.enabled": False}


def _tensions(bag: Path) -> list[wire.StateMessage]:
    info = bag_metadata(bag)
    wanted = {topics.TRUTH_TENSION.name}
    return [
        wire.decode_state(wire.TRUTH_TENSION_TYPE, data)
        for _topic, data in iter_messages(bag, info, [], wanted)
    ]


@pytest.mark.parametrize("plant", ["linear", "moordyn"])
def test_dcv_sim_bags_carry_the_tension_at_the_truth_states_rate(
    tmp_path: Path, plant: str
) -> None:
    sc = scenario_from_params({**PASSIVE, "sim.plant": plant})
    res = run_scenario(sc, control="off", duration=0.5, out=tmp_path / "bag")
    assert res.status == 0
    msgs = _tensions(tmp_path / "bag")
    decim = sc.sim.truth_decimation
    n_steps = round(0.5 / sc.grid.dt)
    assert len(msgs) == n_steps // decim + 1
    t = np.array([m.scalars[0] for m in msgs])
    np.testing.assert_allclose(np.diff(t), decim * sc.grid.dt, rtol=1e-9)
    depth, tension = msgs[0].arrays
    assert depth[0] == 0.0 and depth[-1] == pytest.approx(sc.physical.L, rel=1e-9)
    top, bottom = validation.tensions(sc)  # still water, the figures of dcv-plant-check
    if plant == "linear":
        assert depth.size == sc.grid.N + 1
        np.testing.assert_array_equal(tension, sc.constants.T0)
    else:
        assert depth.size == sc.moordyn.segments + 1
        # the cable's displaced water outweighs its 8.02 kg/m: it pulls up on the payload,
        # the tension falls from the payload to the crane
        assert np.all(np.diff(tension) > 0.0)
        # near the still-water figures: the run starts from the paper's moving data
        assert tension[0] == pytest.approx(top, rel=5e-3)
        assert tension[-1] == pytest.approx(bottom, rel=5e-3)


def test_the_helper_gives_the_moordyn_lines_own_tension() -> None:
    sc = scenario_from_params({**PASSIVE, "sim.plant": "moordyn", "moordyn.segments": 10})
    plant = make_plant(sc)
    try:
        depth, tension = truth_tension(plant.truth, plant.scenario)
        np.testing.assert_array_equal(tension, plant.tension())  # type: ignore[attr-defined]
        np.testing.assert_array_equal(depth, plant.setup.node_depths())  # type: ignore[attr-defined]
    finally:
        plant.close()  # type: ignore[attr-defined]
