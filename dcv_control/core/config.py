"""Scenario configuration: the ROS parameter YAML read without ROS.

The same file (``params/dcv_paper.yaml``, format ``/**: ros__parameters:``) is
read by the nodes through ``--ros-args --params-file`` and here by the offline
core. Nested keys are flattened to the dotted names ROS uses (``gains.L1``).
"""

from __future__ import annotations

import difflib
import math
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from dcv_control.core.grid import CharacteristicGrid, characteristic_grid
from dcv_control.core.model import (
    PAYLOAD_SIGNS,
    DerivedConstants,
    Gains,
    ModelError,
    PayloadSign,
    PhysicalParameters,
    SandwichedSystem,
    derived_constants,
    sandwiched_system,
    validate_design,
)

PARAMS_FILENAME = "dcv_paper.yaml"


class _ParamsLoader(yaml.SafeLoader):  # type: ignore[misc]
    """SafeLoader that reads ``4.0e9`` as a double, like the ROS 2 parameter parser.

    PyYAML follows YAML 1.1, where an exponent without a sign makes a string.
    """


_ParamsLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


class ConfigError(ValueError):
    """A parameter file is missing, malformed, or holds a wrong or unknown key."""


def default_params_path() -> Path:
    """The installed ``share/dcv_crane/params/dcv_paper.yaml``, else the source tree's copy."""
    here = Path(__file__).resolve().parents[2] / "params" / PARAMS_FILENAME
    if here.is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("dcv_crane")) / "params" / PARAMS_FILENAME
    except Exception:
        pass
    prefix = Path(os.environ.get("VIRTUAL_ENV", "/usr"))
    return prefix / "share" / "dcv_crane" / "params" / PARAMS_FILENAME


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mapping -> dotted keys, the way ROS 2 names nested parameters."""
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def load_params_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a ROS 2 parameter YAML and return the flattened parameters of ``/**``.

    Entries for named nodes are merged over ``/**`` in file order.

    Raises
    ------
    ConfigError
        If the file is missing, is not valid YAML, or lacks ``ros__parameters``.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"params file {str(p)!r} does not exist")
    try:
        doc = yaml.load(p.read_text(), Loader=_ParamsLoader)
    except yaml.YAMLError as exc:
        raise ConfigError(f"params file {str(p)!r} is not valid YAML: {exc}") from exc
    if not isinstance(doc, dict) or not doc:
        raise ConfigError(f"params file {str(p)!r} must map node names to ros__parameters")
    merged: dict[str, Any] = {}
    for node, body in doc.items():
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ConfigError(f"params file {str(p)!r}: entry {node!r} has no 'ros__parameters'")
        params = body["ros__parameters"]
        if not isinstance(params, dict):
            raise ConfigError(f"params file {str(p)!r}: {node!r}.ros__parameters must be a mapping")
        merged.update(flatten(params))
    return merged


@dataclass(frozen=True)
class DisturbanceConfig:
    """Ocean-current disturbance (Section 6.1.3, ``eq:fxt``, ``eq:fL``)."""

    enabled: bool = True
    scale: str = "per_mass"
    P_min: float = 1.6
    P_max: float = 2.4
    P0: float = 2.0
    mu: float = 0.0
    noise_std: float = 0.1
    C_d: float = 1.0
    A_D: float = 400.0
    S_t: float = 0.2
    phase: float = math.pi
    full_depth: float = 300.0
    bottom_fraction: float = 0.1
    seed: int = 1


@dataclass(frozen=True)
class InitialConfig:
    """Initial data (Section 6.3.1): z = a_z sin(pi x/L), w = a_w cos(pi x/L), u = 0."""

    z_amplitude: float = 4.0
    w_amplitude: float = 4.0
    b0: float = 0.0
    bL: float = 0.0


@dataclass(frozen=True)
class SimConfig:
    """Simulation settings."""

    dt: float = 1.0e-3
    duration: float = 20.0
    mode: str = "lockstep"
    force_timeout: float = 0.5
    truth_decimation: int = 100
    start_subscribers: int = 1
    measurement_noise_std: float = 0.0
    noise_seed: int = 2


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs, validated."""

    physical: PhysicalParameters = field(default_factory=PhysicalParameters)
    payload_sign: PayloadSign = "paper"
    tau: float = 0.1
    gains: Gains = field(default_factory=lambda: Gains.scalar(0.05, 0.1, 8.57e5, 0.0))
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    initial: InitialConfig = field(default_factory=InitialConfig)
    sim: SimConfig = field(default_factory=SimConfig)

    @property
    def constants(self) -> DerivedConstants:
        """Derived constants of Table 1."""
        return derived_constants(self.physical)

    @property
    def grid(self) -> CharacteristicGrid:
        """The characteristic grid (dx = c dt) the plant, observer and controller share."""
        return characteristic_grid(self.constants.travel_time, self.sim.dt, self.tau)

    @property
    def system(self) -> SandwichedSystem:
        """Sandwiched-system coefficients with the grid's effective delay."""
        return sandwiched_system(self.physical, self.grid.tau, self.payload_sign)


_SECTIONS: dict[str, Any] = {
    "disturbance": DisturbanceConfig,
    "initial": InitialConfig,
    "sim": SimConfig,
}


#: Node-specific parameters (declared by one node, ignored by the scenario).
NODE_PARAMETERS: dict[str, Any] = {
    "controller.saturation": 0.0,
    "controller.filter_omega_c": 0.0,
    "observer.payload_velocity_at_start": -2.0,
    "observer.accel_limit": 1000.0,
    "observer.sample_timeout": 0.25,
}


def known_parameter_names() -> list[str]:
    """Every dotted scenario parameter name a params file may hold."""
    names = [f"model.{f}" for f in PhysicalParameters.__dataclass_fields__]
    names += ["model.payload_sign", "delay.tau", "gains.L0", "gains.L1", "gains.F0", "gains.F1"]
    for section, cls in _SECTIONS.items():
        names += [f"{section}.{f}" for f in cls.__dataclass_fields__]
    return names


def _coerce(name: str, value: Any, default: Any) -> Any:
    if value is None:
        raise ConfigError(
            f"parameter {name} has no value (write e.g. {name.split('.')[-1]}: {default!r})"
        )
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"parameter {name} = {value!r} must be a bool")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"parameter {name} = {value!r} must be an integer")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"parameter {name} = {value!r} must be a double")
        if not math.isfinite(float(value)):
            raise ConfigError(f"parameter {name} = {value!r} must be finite")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ConfigError(f"parameter {name} = {value!r} must be a string")
        return value
    raise ConfigError(f"parameter {name}: unsupported type {type(value).__name__}")


def scenario_from_params(
    params: dict[str, Any], *, allow_unknown: bool = False, validate: bool = True
) -> Scenario:
    """Build and validate a :class:`Scenario` from flattened parameters.

    Unknown keys raise :class:`ConfigError` (with the closest known name), unless
    ``allow_unknown``. Model and gain problems raise :class:`ModelError`.
    """
    known = known_parameter_names() + list(NODE_PARAMETERS)
    if not allow_unknown:
        for key in params:
            if key not in known:
                close = difflib.get_close_matches(key, known, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise ConfigError(f"unknown parameter {key!r}{hint}")
    base = Scenario()
    phys_kw = {}
    for f, default in vars(base.physical).items():
        key = f"model.{f}"
        if key in params:
            phys_kw[f] = _coerce(key, params[key], default)
    physical = PhysicalParameters(**phys_kw)
    sign = params.get("model.payload_sign", base.payload_sign)
    if sign not in PAYLOAD_SIGNS:
        raise ConfigError(f"parameter model.payload_sign = {sign!r} must be one of {PAYLOAD_SIGNS}")
    tau = _coerce("delay.tau", params.get("delay.tau", base.tau), 0.0)
    g = base.gains.as_dict()
    for k in g:
        key = f"gains.{k}"
        if key in params:
            g[k] = _coerce(key, params[key], 0.0)
    sections: dict[str, Any] = {}
    for section, cls in _SECTIONS.items():
        default_obj = cls()
        kw = {}
        for f, default in vars(default_obj).items():
            key = f"{section}.{f}"
            if key in params:
                kw[f] = _coerce(key, params[key], default)
        sections[section] = replace(default_obj, **kw)
    scenario = Scenario(
        physical=physical,
        payload_sign=sign,
        tau=tau,
        gains=Gains.scalar(**g),
        disturbance=sections["disturbance"],
        initial=sections["initial"],
        sim=sections["sim"],
    )
    check_scenario(scenario, validate_gains=validate)
    return scenario


def check_scenario(scenario: Scenario, *, validate_gains: bool = True) -> None:
    """Range checks that name the parameter and the bound it broke."""
    d = scenario.disturbance
    if d.scale not in ("literal", "per_mass"):
        raise ConfigError(
            f"parameter disturbance.scale = {d.scale!r} must be 'literal' or 'per_mass'"
        )
    if not d.P_min <= d.P_max:
        raise ConfigError(
            f"parameter disturbance.P_min = {d.P_min} must not exceed disturbance.P_max = {d.P_max}"
        )
    if not d.P_min <= d.P0 <= d.P_max:
        raise ConfigError(
            f"parameter disturbance.P0 = {d.P0} must lie in [P_min, P_max] = [{d.P_min}, {d.P_max}]"
        )
    if not 0.0 <= d.full_depth <= scenario.physical.L:
        raise ConfigError(
            f"parameter disturbance.full_depth = {d.full_depth} must lie in "
            f"[0, L = {scenario.physical.L}]"
        )
    for name in ("noise_std", "A_D", "C_d", "mu"):
        if getattr(d, name) < 0.0:
            raise ConfigError(f"parameter disturbance.{name} = {getattr(d, name)} must be >= 0")
    s = scenario.sim
    if not s.dt > 0.0:
        raise ConfigError(f"parameter sim.dt = {s.dt} must be > 0")
    if not s.duration > 0.0:
        raise ConfigError(f"parameter sim.duration = {s.duration} must be > 0")
    if s.mode not in ("lockstep", "realtime", "open_loop"):
        raise ConfigError(
            f"parameter sim.mode = {s.mode!r} must be 'lockstep', 'realtime' or 'open_loop'"
        )
    if s.truth_decimation < 1:
        raise ConfigError(f"parameter sim.truth_decimation = {s.truth_decimation} must be >= 1")
    if s.measurement_noise_std < 0.0:
        raise ConfigError(
            f"parameter sim.measurement_noise_std = {s.measurement_noise_std} must be >= 0"
        )
    if not scenario.tau >= 0.0:
        raise ConfigError(f"parameter delay.tau = {scenario.tau} must be >= 0")
    system = scenario.system  # raises ModelError on bad physics or delay/grid
    if validate_gains:
        try:
            validate_design(system, scenario.gains)
        except ModelError as exc:
            raise ModelError(f"gains rejected: {exc}") from exc


ParamsPaths = str | os.PathLike[str] | list[str | os.PathLike[str]] | None


def load_params_files(paths: ParamsPaths) -> dict[str, Any]:
    """Flattened parameters of one file or of several layered in order (later files win),
    as repeated ``--params-file`` arguments do; default: the installed ``dcv_paper.yaml``."""
    if paths is None:
        return load_params_file(default_params_path())
    if isinstance(paths, (str, os.PathLike)):
        return load_params_file(paths)
    merged: dict[str, Any] = {}
    for p in paths or [default_params_path()]:
        merged.update(load_params_file(p))
    return merged


def load_scenario(path: ParamsPaths = None, **kwargs: Any) -> Scenario:
    """Read params file(s) (default: the installed ``dcv_paper.yaml``) into a :class:`Scenario`."""
    return scenario_from_params(load_params_files(path), **kwargs)


def check_node_parameters(params: dict[str, Any]) -> dict[str, Any]:
    """Type-check the node-specific parameters present in ``params`` (see NODE_PARAMETERS).

    Returns them coerced (ints given for doubles become floats); raises ConfigError naming
    the parameter on a wrong type, a missing value or a non-finite double.
    """
    return {
        key: _coerce(key, params[key], default)
        for key, default in NODE_PARAMETERS.items()
        if key in params
    }
