"""One parameter schema: every default stated once, the YAML and the docs derived from it,
and the law chosen by ``controller.law`` (an unknown one refused, naming the known)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from dcv_control.core.config import (
    ConfigError,
    load_params_file,
    load_scenario,
    scenario_from_params,
)
from dcv_control.core.laws import LAWS, law_names
from dcv_control.core.parameters import ParameterSpec, coerce
from dcv_control.core.schema import SCHEMA, parameters_markdown

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / "params" / "dcv_paper.yaml"


def test_params_file_states_the_schema_defaults() -> None:
    """``params/dcv_paper.yaml`` is the paper's scenario: the schema's defaults, all of the
    scenario and controller ones (the observer options are the node's own)."""
    values = load_params_file(PARAMS)
    for name, value in values.items():
        assert name in SCHEMA, name
        default = SCHEMA[name].default
        if isinstance(default, float):
            assert math.isclose(value, default, rel_tol=0, abs_tol=0), name
        else:
            assert value == default, name
    expected = {n for n, s in SCHEMA.items() if s.scope in ("scenario", "controller")}
    expected -= {n for n in SCHEMA if n.split(".")[0] in {c.name for c in LAWS.values()}}
    expected -= {"constant.force"}
    assert expected <= set(values), sorted(expected - set(values))


def test_parameter_docs_are_generated_from_the_schema() -> None:
    committed = (ROOT / "docs" / "parameters.md").read_text()
    assert committed == parameters_markdown(), (
        "docs/parameters.md is stale: python -m dcv_control.core.schema > docs/parameters.md"
    )
    assert "`controller.law`" in committed


def test_every_law_is_a_choice_of_controller_law() -> None:
    assert SCHEMA["controller.law"].choices == law_names()
    assert law_names()[0] == "paper" == SCHEMA["controller.law"].default


def test_unknown_law_is_refused_naming_the_known_ones() -> None:
    with pytest.raises(ConfigError) as err:
        scenario_from_params({"controller.law": "bang_bang"})
    msg = str(err.value)
    assert "controller.law" in msg and "bang_bang" in msg
    for name in law_names():
        assert repr(name) in msg


@pytest.mark.parametrize(
    ("name", "value", "needle"),
    [
        ("sim.force_timeout", -1.0, "sim.force_timeout = -1.0 must lie in [0.001, 3600]"),
        ("disturbance.seed", -1, "disturbance.seed = -1 must lie in [0, 2147483647]"),
        ("sim.truth_decimation", 0, "sim.truth_decimation = 0 must be >= 1"),
        ("controller.saturation", -5.0, "controller.saturation = -5.0 must be >= 0"),
        ("sim.mode", "fast", "sim.mode = 'fast' must be one of 'lockstep', 'realtime'"),
        ("gains.F0", "big", "gains.F0 = 'big' must be a double"),
    ],
)
def test_offline_loading_checks_the_schema_bounds(name: str, value: object, needle: str) -> None:
    """The offline core refuses what the nodes refuse (one validation)."""
    with pytest.raises(ConfigError, match=None) as err:
        scenario_from_params({name: value})
    assert needle in str(err.value)


def test_scenario_carries_the_law_and_its_parameters() -> None:
    sc = load_scenario(PARAMS)
    assert sc.law == "paper"
    assert sc.controller["controller.saturation"] == 0.0
    off = sc.with_law("off")
    assert off.law == "off" and sc.law == "paper"
    with pytest.raises(ConfigError, match="known laws|must be one of"):
        sc.with_law("nope")


def test_spec_checks_its_own_default() -> None:
    with pytest.raises(ValueError, match="not in"):
        ParameterSpec("x.y", "c", "-", "test", choices=("a", "b"))
    spec = ParameterSpec("x.n", 3, "-", "test", bounds=(1, 5))
    assert coerce(spec, 4) == 4
    with pytest.raises(ConfigError, match=r"x.n = 7 must lie in \[1, 5\]"):
        coerce(spec, 7)
    with pytest.raises(ConfigError, match="must be an integer"):
        coerce(spec, 4.0)
