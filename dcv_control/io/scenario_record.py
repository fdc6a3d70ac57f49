"""A run's scenario in its bag: the parameters as ``metadata.yaml`` ``custom_data``.

Every recorder (``dcv-sim``, ``dcv-run``, ``dcv-replay --out``) writes the flattened
parameters with :func:`scenario_custom_data`; readers get them back, typed by the schema,
with :func:`params_from_custom_data`. Nothing here imports ROS.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from dcv_control.core.config import (
    NODE_PARAMETERS,
    SCENARIO_SECTIONS,
    Scenario,
    known_parameter_names,
)
from dcv_control.core.schema import PLANT_PREFIX, PLANT_SCHEMA, plant_parameter_names

__all__ = [
    "CONSTANT_FORCE_KEY",
    "CONTROL_KEY",
    "SCENARIO_FORMAT",
    "SCENARIO_FORMAT_KEY",
    "SOURCE_KEY",
    "ScenarioRecordError",
    "encode_value",
    "parameter_defaults",
    "params_from_custom_data",
    "parse_value",
    "plant_params",
    "scenario_custom_data",
    "scenario_params",
]


class ScenarioRecordError(ValueError):
    """A bag's ``custom_data`` scenario is incomplete or malformed."""


#: custom_data key that marks a bag carrying its scenario (value: format version).
SCENARIO_FORMAT_KEY = "dcv.scenario_format"
SCENARIO_FORMAT = "1"
#: custom_data keys beside the parameters.
CONTROL_KEY = "dcv.control"
CONSTANT_FORCE_KEY = "dcv.constant_force"
SOURCE_KEY = "dcv.source"


def scenario_params(scenario: Scenario) -> dict[str, Any]:
    """The flattened (dotted) parameters of ``scenario``: every name of
    :func:`~dcv_control.core.config.known_parameter_names`, as ``scenario_from_params`` reads
    them, and the ``controller``-scope values (the law and its parameters).
    """
    out: dict[str, Any] = {f"model.{k}": v for k, v in vars(scenario.physical).items()}
    out["model.payload_sign"] = scenario.payload_sign
    out["delay.tau"] = scenario.tau
    out["controller.period"] = scenario.period
    out.update({f"gains.{k}": v for k, v in scenario.gains.as_dict().items()})
    for section, attr in SCENARIO_SECTIONS.items():
        out.update({f"{section}.{k}": v for k, v in vars(getattr(scenario, attr)).items()})
    out.update(scenario.controller)
    return out


def plant_params(scenario: Scenario, plant: Scenario | None) -> dict[str, Any]:
    """The plant's values that differ from the model's, as ``plant.<name>`` entries (empty
    without a plant of its own): what a run's bag records of a mismatched plant. Its delay
    only if it is not the model's rounded to the plant's own grid
    (:func:`~dcv_plant_sim.core.mismatch.plant_grid_scenario`), which the plant's other
    values give again."""
    if plant is None:
        return {}
    from dcv_plant_sim.core.mismatch import plant_grid_scenario

    model, own = scenario_params(scenario), scenario_params(plant)
    if own["delay.tau"] == plant_grid_scenario(replace(plant, tau=scenario.tau)).tau:
        own["delay.tau"] = model["delay.tau"]
    return {PLANT_PREFIX + n: own[n] for n in plant_parameter_names() if own[n] != model[n]}


def parameter_defaults() -> dict[str, Any]:
    """Default value (and so type) of every parameter a bag or ``--set`` may name."""
    return scenario_params(Scenario()) | dict(NODE_PARAMETERS)


def encode_value(value: Any) -> str:
    """A parameter value as custom_data text (doubles exact, bools ``true``/``false``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # shortest repr: float(repr(x)) == x exactly
    return str(value)


def scenario_custom_data(
    scenario: Scenario,
    *,
    source: str = "",
    node_params: Mapping[str, Any] | None = None,
    plant: Scenario | None = None,
) -> dict[str, str]:
    """``custom_data`` that lets a bag carry its scenario (``BagRecorder(custom_data=...)``).

    One entry per flattened parameter (``"gains.L1": "0.1"``; doubles as their shortest
    exact ``repr``, bools ``true``/``false``) including the law and its parameters
    (``controller.law``, ``controller.saturation``, ...), the observer's node parameters
    given in ``node_params``, the plant's own values (``plant``: a mismatched plant's
    scenario; :func:`plant_params`, ``"plant.model.ML": "480000.0"``), and
    ``dcv.scenario_format``, ``dcv.control`` (the law's name), ``dcv.constant_force``,
    ``dcv.source`` (the recording program).
    """
    data = {k: encode_value(v) for k, v in scenario_params(scenario).items()}
    data |= {k: encode_value(v) for k, v in plant_params(scenario, plant).items()}
    for k, v in (node_params or {}).items():
        if k in NODE_PARAMETERS and k not in scenario.controller:
            data[k] = encode_value(v)
    data[SCENARIO_FORMAT_KEY] = SCENARIO_FORMAT
    data[CONTROL_KEY] = scenario.law
    data[CONSTANT_FORCE_KEY] = encode_value(float(scenario.controller["constant.force"]))
    if source:
        data[SOURCE_KEY] = source
    return data


def parse_value(name: str, text: str, default: Any, where: str) -> Any:
    """``text`` as the type of ``default`` (bool, int, double, string)."""
    if isinstance(default, bool):
        low = text.strip().lower()
        if low not in ("true", "false"):
            raise ScenarioRecordError(f"{where}: value {text!r} of {name} must be true or false")
        return low == "true"
    if isinstance(default, int):
        try:
            return int(text.strip())
        except ValueError:
            raise ScenarioRecordError(
                f"{where}: value {text!r} of {name} must be an integer"
            ) from None
    if isinstance(default, float):
        try:
            value = float(text.strip())
        except ValueError:
            raise ScenarioRecordError(
                f"{where}: value {text!r} of {name} must be a number"
            ) from None
        if not math.isfinite(value):
            raise ScenarioRecordError(f"{where}: value {text!r} of {name} must be finite")
        return value
    return text


#: Parameters added after bags were recorded whose default is what those bags ran: the
#: nodes' start-up coordination (no number of a run), ``viz.*`` (drawing only),
#: ``sim.plant`` (every earlier bag ran the linear plant) and ``sim.start_time`` (every
#: earlier bag started at t = 0). A bag without them takes their defaults.
DEFAULTED_IF_MISSING: frozenset[str] = frozenset(
    {
        "sim.recorders",
        "sim.realtime_priority",
        "sim.plant",
        "sim.sensors",
        "sim.start_time",
        "system.file",
        "system.cells",
        "observer.estimator",
        "viz.lateral_scale",
        "viz.rate",
        "viz.live_port",
        "initial.settled",
        "model.added_mass",
        "model.payload_added_mass",
        "model.drag_speed",
        "model.drag_cd",
        "model.payload_drag_cd",
    }
)
#: Sections added after bags were recorded: a bag without them ran without what they
#: configure (a sensor not in its ``sim.sensors``; no crane limits; the linear plant; the ideal
#: accelerometer, whose errors default to zero; an estimator it did not select), so
#: their defaults stand.
DEFAULTED_SECTIONS: tuple[str, ...] = (
    "crane_state.",
    "crane.",
    "moordyn.",
    "hydro.",
    "current.",
    "accelerometer.",
    "position_fix.",
    "kalman.",
)


def _defaulted(name: str) -> bool:
    return name in DEFAULTED_IF_MISSING or name.startswith(DEFAULTED_SECTIONS)


def params_from_custom_data(custom: Mapping[str, Any], bag: str = "") -> dict[str, Any] | None:
    """The flattened parameters a bag's ``custom_data`` carries; None if it carries none.
    A mismatched plant's values are among them as ``plant.*`` entries.

    Raises
    ------
    ScenarioRecordError
        If the scenario is marked present but a parameter is missing or malformed.
    """
    if SCENARIO_FORMAT_KEY not in custom:
        return None
    where = f"bag {bag!r} custom_data"
    defaults = parameter_defaults()
    missing = [
        name for name in known_parameter_names() if name not in custom and not _defaulted(name)
    ]
    if missing:
        raise ScenarioRecordError(f"{where} lacks the scenario parameters {', '.join(missing)}")
    params = {n: v for n, v in defaults.items() if _defaulted(n)}
    params.update(
        (key, parse_value(key, str(text), defaults[key], where))
        for key, text in custom.items()
        if key in defaults
    )
    params.update(
        (key, parse_value(key, str(text), PLANT_SCHEMA[key].default, where))
        for key, text in custom.items()
        if key in PLANT_SCHEMA
    )
    return params
