"""One parameter of the schema: name, type, default, unit, range, who reads it, tunable.

:class:`ParameterSpec` is the unit the parameter schema (:mod:`dcv_control.core.schema`)
is made of. Every consumer derives what it needs from it: the offline loader's type and
range checks (:func:`coerce`), the ROS parameter descriptors (``dcv_control.ros.ros_io``),
the live-tunable sets of the nodes and ``docs/parameters.md``. Control laws declare their
own parameters with it (:mod:`dcv_control.core.laws`).

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

__all__ = [
    "ConfigError",
    "ParameterSpec",
    "ParameterValue",
    "Scope",
    "coerce",
]

#: The Python types a ROS 2 parameter of this package can have.
ParameterValue = bool | int | float | str
#: Who reads a parameter: every node and the offline core (``scenario``), or one node
#: (and the offline core, for the same role): ``observer`` or ``controller``.
Scope = Literal["scenario", "observer", "controller"]


class ConfigError(ValueError):
    """A parameter file is missing, malformed, or holds a wrong or unknown key."""


@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: the single statement of its default, type, unit and static range.

    Parameters
    ----------
    name : dotted ROS name (``gains.F0``).
    default : default value; its Python type is the parameter's type (a float default makes
        a double: YAML must write ``1.0``, not ``1``).
    unit : SI unit (``"N s/m"``; ``"-"`` for a dimensionless number or a name).
    description : one line for the descriptor and the docs.
    bounds : inclusive static range ``(lo, hi)`` of a number, or None. Dynamic bounds (Hurwitz
        conditions, grid consistency) are the model's checks, not the schema's.
    choices : the allowed strings of a string parameter, or None.
    scope : who reads it (see :data:`Scope`).
    tunable : nodes on which a running change is accepted (all others: read-only).
    """

    name: str
    default: ParameterValue
    unit: str
    description: str
    bounds: tuple[float, float] | None = None
    choices: tuple[str, ...] | None = None
    scope: Scope = "scenario"
    tunable: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.choices is not None and self.default not in self.choices:
            raise ValueError(f"{self.name}: default {self.default!r} not in {self.choices}")
        if self.bounds is not None:
            coerce(self, self.default)

    @property
    def kind(self) -> str:
        """``bool``, ``integer``, ``double`` or ``string``."""
        d = self.default
        if isinstance(d, bool):
            return "bool"
        if isinstance(d, int):
            return "integer"
        return "double" if isinstance(d, float) else "string"


def _typed(spec: ParameterSpec, value: object) -> ParameterValue:
    """``value`` as the spec's type, or ConfigError naming the parameter."""
    name, kind = spec.name, spec.kind
    if value is None:
        raise ConfigError(
            f"parameter {name} has no value (write e.g. {name.split('.')[-1]}: {spec.default!r})"
        )
    if kind == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"parameter {name} = {value!r} must be a bool")
        return value
    if kind == "integer":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"parameter {name} = {value!r} must be an integer")
        return value
    if kind == "double":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"parameter {name} = {value!r} must be a double")
        if not math.isfinite(float(value)):
            raise ConfigError(f"parameter {name} = {value!r} must be finite")
        return float(value)
    if not isinstance(value, str):
        raise ConfigError(f"parameter {name} = {value!r} must be a string")
    return value


def _range_text(spec: ParameterSpec) -> str:
    """``be >= 1``, ``be <= 3`` or ``lie in [0, 1]`` for the spec's bounds."""
    assert spec.bounds is not None
    lo, hi = spec.bounds
    integer = spec.kind == "integer"

    def fmt(v: float) -> str:
        return str(int(v)) if integer else f"{v:g}"

    if math.isinf(hi):
        return f"be >= {fmt(lo)}"
    if math.isinf(lo):
        return f"be <= {fmt(hi)}"
    return f"lie in [{fmt(lo)}, {fmt(hi)}]"


def coerce(spec: ParameterSpec, value: object) -> ParameterValue:
    """``value`` checked against ``spec``: type, static range, choices.

    An integer given for a double is accepted and converted (YAML files read offline);
    the ROS typing rule (``1.0``, not ``1``) is checked separately where ROS reads them.

    Raises
    ------
    ConfigError
        Naming the parameter and the type, range or choice it broke.
    """
    typed = _typed(spec, value)
    if spec.bounds is not None and isinstance(typed, (int, float)):
        lo, hi = spec.bounds
        if not lo <= typed <= hi:
            raise ConfigError(f"parameter {spec.name} = {typed!r} must {_range_text(spec)}")
    if spec.choices is not None and typed not in spec.choices:
        known = ", ".join(repr(c) for c in spec.choices)
        raise ConfigError(f"parameter {spec.name} = {typed!r} must be one of {known}")
    return typed
