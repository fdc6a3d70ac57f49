"""The DCV parameters on a ROS node: descriptors from the one schema (description with
units, static range, read-only unless live-tunable), their declaration (the scenario's,
the plant's own ``plant.*``, the node's own, ``run_id``) and the early check of the
``--params-file`` files a node process is started with.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

from dcv_control.core.config import (
    Scenario,
    check_node_parameters,
    known_parameter_names,
    load_params_file,
    scenario_from_params,
)
from dcv_control.core.schema import PLANT_PREFIX, PLANT_SCHEMA, SCHEMA, plant_parameter_names
from dcv_plant_sim.core.mismatch import plant_scenario

__all__ = [
    "RUN_ID_PARAMETER",
    "SYSTEM_FILE_PARAMETER",
    "check_params_file",
    "declare_node_parameters",
    "declare_plant",
    "declare_run_id",
    "declare_scenario",
    "parameter_descriptor",
    "params_files_from_argv",
    "selected_file",
    "tunable_on",
    "wants_help",
]


def params_files_from_argv(argv: Sequence[str]) -> list[str]:
    """Every ``--params-file FILE`` given after ``--ros-args``, in order (later files win,
    as rcl layers them)."""
    args = list(argv)
    return [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--params-file"]


SYSTEM_FILE_PARAMETER = "system.file"


def selected_file(argv: Sequence[str], node: str | None = None) -> str:
    """``system.file`` of the ``--params-file`` files in ``argv`` (later files win) or of a
    ``-p system.file:=FILE`` ('' if none sets it, or a file does not load: the node's own
    check then reports it): which node class an executable starts. Here, not in
    ``general_nodes``: the DCV nodes' executables call it before they import the
    general nodes, whose imports include ``scipy.signal``."""
    value = ""
    for path in params_files_from_argv(argv):
        try:
            value = str(load_params_file(path, node).get(SYSTEM_FILE_PARAMETER, value))
        except ValueError:
            return ""
    for flag, arg in itertools.pairwise(argv):  # -p system.file:=FILE wins
        if flag in ("-p", "--param") and arg.startswith(SYSTEM_FILE_PARAMETER + ":="):
            value = arg.split(":=", 1)[1].strip("'\"")
    return value


def check_params_file(argv: Sequence[str], node: str | None = None) -> None:
    """Fail early, with the offline checks' message, on a bad ``--params-file``.

    Every file is checked on its own (the message names it) and the layered result as the
    node will see it (the sections of ``node`` and ``/**``). Raises ConfigError /
    ModelError naming the parameter (unknown key with the closest known name, wrong type,
    broken bound), before any node is created.
    """
    layered: dict[str, Any] = {}
    for path in params_files_from_argv(argv):
        params = load_params_file(path, node)
        check_node_parameters(params)
        layered.update(params)
    if layered:
        scenario_from_params(layered, validate=False)
        plant_scenario(layered)  # the plant's own values (plant.*), if any


def tunable_on(node_name: str) -> tuple[str, ...]:
    """The parameters the schema marks live-tunable on ``node_name``."""
    return tuple(n for n, spec in SCHEMA.items() if node_name in spec.tunable)


def parameter_descriptor(name: str, *, read_only: bool) -> ParameterDescriptor:
    """The descriptor of a DCV parameter from the schema: description with units, static
    range (or the allowed strings), read_only."""
    spec = SCHEMA[name] if name in SCHEMA else PLANT_SCHEMA[name]
    text = spec.description + (f" ({spec.unit})" if spec.unit != "-" else "")
    if spec.choices is not None:
        text += f"; one of {', '.join(spec.choices)}"
    desc = ParameterDescriptor(description=text, read_only=read_only)
    if spec.bounds is not None:
        lo, hi = spec.bounds
        if spec.kind == "integer":
            hi_int = 2**63 - 1 if math.isinf(hi) else int(hi)
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=hi_int, step=1)]
        else:
            desc.floating_point_range = [
                FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
            ]
    return desc


def declare_scenario(node: Node, tunable: Sequence[str] = ()) -> Scenario:
    """Declare every scenario parameter on ``node`` and build the validated :class:`Scenario`.

    Each parameter gets a :func:`parameter_descriptor`; those not in ``tunable`` are
    read-only (a change on a running node makes no sense for it: model, grid, delay).
    Values come from ``--params-file`` overrides; defaults are the schema's (the values of
    ``params/dcv_paper.yaml``), so a node started without a params file runs the same
    scenario as the offline runner's default.
    """
    values: dict[str, Any] = {}
    for name in known_parameter_names():
        desc = parameter_descriptor(name, read_only=name not in tunable)
        values[name] = node.declare_parameter(name, SCHEMA[name].default, desc).value
    return scenario_from_params(values)


def declare_plant(node: Node, scenario: Scenario) -> Scenario:
    """Declare the plant's own parameters ``plant.<name>`` (read-only; default: the model's
    ``<name>``, declared by :func:`declare_scenario` before) and build the plant's scenario.

    Returns ``scenario`` itself when no value differs from the model's; else the plant's
    scenario on its own grid (:func:`dcv_plant_sim.core.mismatch.plant_scenario`).
    Raises ConfigError / ModelError naming the ``plant.*`` parameter.
    """
    model = {n: node.get_parameter(n).value for n in known_parameter_names()}
    values: dict[str, Any] = {}
    for name in plant_parameter_names():
        key = PLANT_PREFIX + name
        desc = parameter_descriptor(key, read_only=True)
        values[key] = node.declare_parameter(key, model[name], desc).value
    if all(values[PLANT_PREFIX + n] == model[n] for n in plant_parameter_names()):
        return scenario
    own = plant_scenario(model | values)
    assert own is not None  # values has plant.* entries
    return own


def declare_node_parameters(
    node: Node, names: Sequence[str], tunable: Sequence[str] = ()
) -> dict[str, Any]:
    """Declare node-specific parameters (defaults: the schema's); their checked values.

    Raises ConfigError naming a parameter of the wrong type, out of range, or (for
    ``controller.law``) not a registered law, listing the known ones.
    """
    out: dict[str, Any] = {}
    for name in names:
        desc = parameter_descriptor(name, read_only=name not in tunable)
        out[name] = node.declare_parameter(name, SCHEMA[name].default, desc).value
    checked = check_node_parameters(out)
    return {name: checked[name] for name in names}


def wants_help(argv: Sequence[str]) -> bool:
    """``--help`` among the arguments before ``--ros-args``."""
    args = list(argv)
    head = args[: args.index("--ros-args")] if "--ros-args" in args else args
    return "--help" in head or "-h" in head


#: String parameter of every node: the run it belongs to (set by ``dcv-run``; "" = any).
RUN_ID_PARAMETER = "run_id"


def declare_run_id(node: Node) -> str:
    """Declare the read-only string parameter ``run_id`` and return its value."""
    desc = ParameterDescriptor(
        description="run id set by dcv-run; messages of other runs are dropped ('' = accept all)",
        read_only=True,
    )
    return str(node.declare_parameter(RUN_ID_PARAMETER, "", desc).value)
