"""What a replay runs (:class:`ReplayPlan`): the bag's recorded scenario with the
``--params`` files and ``--set`` overrides layered over it, and what changed."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dcv_control.apps.replay_params import ReplayError, parse_set
from dcv_control.apps.replay_streams import read_custom_data
from dcv_control.core.config import (
    Scenario,
    load_params_files,
    scenario_from_params,
)
from dcv_control.core.laws import DEFAULT_LAW, law_names
from dcv_control.core.schema import PLANT_PREFIX
from dcv_control.io.scenario_record import (
    CONSTANT_FORCE_KEY,
    CONTROL_KEY,
    SCENARIO_FORMAT_KEY,
    ScenarioRecordError,
    params_from_custom_data,
    parse_value,
    scenario_params,
)
from dcv_plant_sim.core.backends import backend_class
from dcv_plant_sim.core.mismatch import plant_scenario

__all__ = ["ReplayPlan", "check_recorded_grid", "plan_replay"]

#: Parameters that define the grid the recorded samples are on (fixed in open loop).
_GRID_FIELDS = ("N", "dt", "n_delay")


@dataclass
class ReplayPlan:
    """What a replay runs: the recorded and the replayed scenario, and what changed."""

    path: Path
    custom: dict[str, Any]
    recorded_control: str
    recorded: dict[str, Any] | None
    rec_scenario: Scenario | None
    scenario: Scenario
    changed: dict[str, tuple[Any, Any]]
    source: str
    expect: bool
    #: the plant's own scenario (a mismatched plant: ``plant.*`` of the bag or the files)
    plant: Scenario | None = None


def _recorded_control(custom: Mapping[str, Any], path: Path) -> tuple[str, float]:
    """The recorded law (``dcv.control``) and constant force of a bag's custom_data."""
    control = str(custom.get(CONTROL_KEY, DEFAULT_LAW))
    if control not in law_names():
        known = ", ".join(law_names())
        raise ReplayError(
            f"bag {str(path)!r} custom_data {CONTROL_KEY} = {control!r} is not a known law "
            f"({known})"
        )
    constant_force = parse_value(
        CONSTANT_FORCE_KEY, str(custom.get(CONSTANT_FORCE_KEY, "0.0")), 0.0, f"bag {str(path)!r}"
    )
    return control, float(constant_force)


def plan_replay(
    path: Path,
    set_values: Sequence[str] | Mapping[str, Any],
    params: Sequence[str | os.PathLike[str]] | None,
) -> ReplayPlan:
    """Read the bag's scenario, layer ``params`` and ``set_values`` over it."""
    overrides = parse_set(set_values)
    custom = read_custom_data(path)
    if custom.get("system.file"):  # dcv-run --system: no DCV measurement to replay
        raise ReplayError(
            f"bag {str(path)!r} records the general system of system.file = "
            f"{custom['system.file']!r} (dcv-run --system): dcv-replay replays the DCV only; "
            "dcv-sim --system FILE reproduces its forces (docs/general_systems.md section 9)"
        )
    try:
        recorded = params_from_custom_data(custom, str(path))
    except ScenarioRecordError as exc:
        raise ReplayError(str(exc)) from None
    control, constant_force = _recorded_control(custom, path)
    if recorded is None and not params:
        raise ReplayError(
            f"bag {str(path)!r} carries no scenario (custom_data has no "
            f"{SCENARIO_FORMAT_KEY!r}); give it with --params FILE"
        )
    if recorded is not None:  # bags of format 1 name the law only in dcv.control
        recorded = {"controller.law": control, "constant.force": constant_force} | recorded
    merged: dict[str, Any] = dict(recorded or {})
    if params:
        merged.update(load_params_files(list(params)))
    merged.update(overrides)
    source = "bag" if recorded is not None else "files"
    if recorded is not None and params:
        source = "bag+files"
    # the scenario of the recorded run defines the grid the samples are on
    rec_scenario = scenario_from_params(recorded, validate=False) if recorded else None
    scenario = scenario_from_params(merged)
    plant = plant_scenario(merged)
    effective = scenario_params(scenario)
    if recorded is not None:
        changed = {
            k: (recorded.get(k), v) for k, v in sorted(effective.items()) if recorded.get(k) != v
        }
        own = sorted({k for k in [*recorded, *merged] if k.startswith(PLANT_PREFIX)})
        changed |= {k: (recorded.get(k), merged.get(k)) for k in own
                    if recorded.get(k) != merged.get(k)}  # fmt: skip
    else:  # nothing recorded to compare with: list what --set gave
        changed = {k: (None, effective.get(k, v)) for k, v in sorted(overrides.items())}
    changed |= _backend_changes(custom, scenario, plant)
    expect = recorded is not None and not changed
    return ReplayPlan(
        path, custom, control, recorded, rec_scenario, scenario, changed, source, expect, plant
    )


def _backend_changes(
    custom: Mapping[str, Any], scenario: Scenario, plant: Scenario | None
) -> dict[str, tuple[Any, Any]]:
    """The recorded backend's entries (``plant_backend*``: the backend and what its
    parameters do not say, such as MoorDyn's version) that the rebuilt backend does not
    give again; none for a bag that records no backend."""
    if "plant_backend" not in custom:
        return {}
    now = backend_class((plant or scenario).sim.plant).describe(scenario, plant)
    keys = sorted(set(now) | {k for k in custom if k.startswith("plant_backend")})
    return {k: (custom.get(k), now.get(k)) for k in keys if custom.get(k) != now.get(k)}


def check_recorded_grid(plan: ReplayPlan) -> None:
    """Open loop: the samples are on the recorded grid, so it must not change."""
    if plan.rec_scenario is None:
        return
    g0, g1 = plan.rec_scenario.grid, plan.scenario.grid
    for name in _GRID_FIELDS:
        if getattr(g0, name) != getattr(g1, name):
            names = ", ".join(sorted(plan.changed)) or "--params"
            raise ReplayError(
                f"open-loop replay needs the recorded grid, but {names} changes "
                f"grid.{name} from {getattr(g0, name)} to {getattr(g1, name)}; "
                "use --closed-loop to re-simulate the plant"
            )
