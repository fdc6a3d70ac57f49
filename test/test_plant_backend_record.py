"""A bag records the plant backend beside its scenario, dcv-sim's and dcv-run's alike
(``PlantBackend.describe``, without building the plant: dcv-run's runs in plant_sim), and
dcv-replay rebuilds that backend; a recorded backend that the rebuilt one does not give
again (another MoorDyn version, another step) is listed as changed (issue 23)."""

from __future__ import annotations

from pathlib import Path

import pytest

from dcv_control.apps.replay_plan import plan_replay
from dcv_control.core.config import scenario_from_params
from dcv_control.io.recording import BagRecorder
from dcv_control.io.scenario_record import scenario_custom_data
from dcv_plant_sim.core.backends import backend_class, make_plant
from dcv_plant_sim.core.backends.linear import LinearPlant
from dcv_plant_sim.core.backends.moordyn_plant import MoorDynPlant

MOORDYN = {
    "sim.plant": "moordyn",
    "model.payload_sign": "passive",
    "disturbance.enabled": False,
    "moordyn.segments": 20,
    "moordyn.dt": 4.0e-4,
}


def _bag(path: Path, custom: dict[str, str]) -> Path:
    rec = BagRecorder(path, custom_data=custom, handle_signals=False)
    rec.close()
    return path


@pytest.mark.parametrize(
    ("params", "cls"),
    [
        (MOORDYN, MoorDynPlant),
        ({"sim.plant": "linear", "current.speed": 0.5}, LinearPlant),
        ({"sim.plant": "linear"}, LinearPlant),
    ],
)
def test_describe_is_what_the_built_backend_records(params: dict[str, object], cls: type) -> None:
    sc = scenario_from_params(params)
    plant = make_plant(sc)
    try:
        assert isinstance(plant, cls)
        assert cls.describe(sc) == plant.metadata()
    finally:
        close = getattr(plant, "close", None)
        if close is not None:
            close()
    if cls is MoorDynPlant:
        meta = cls.describe(sc)
        assert float(meta["plant_backend.moordyn_step_s"]) == pytest.approx(sc.grid.dt / 3)
    else:
        assert ("plant_backend.current" in cls.describe(sc)) == (sc.current.speed > 0)


def test_replay_rebuilds_the_recorded_backend_and_flags_another(tmp_path: Path) -> None:
    sc = scenario_from_params(MOORDYN)
    # what dcv-run's recorder writes: the scenario and the backend the scenario selects
    custom = scenario_custom_data(sc, source="dcv-run") | backend_class("moordyn").describe(sc)
    plan = plan_replay(_bag(tmp_path / "run", custom), {}, None)
    assert plan.scenario.sim.plant == "moordyn" and plan.expect, plan.changed
    rebuilt = make_plant(plan.scenario, plan.plant)
    try:
        assert isinstance(rebuilt, MoorDynPlant)
        assert rebuilt.metadata() == {k: v for k, v in custom.items() if "plant_backend" in k}
        assert rebuilt.setup.segments == 20
    finally:
        rebuilt.close()
    other = custom | {"plant_backend.moordyn_version": "2.0.0"}
    plan = plan_replay(_bag(tmp_path / "other", other), {}, None)
    assert plan.changed["plant_backend.moordyn_version"][0] == "2.0.0"
    assert not plan.expect
