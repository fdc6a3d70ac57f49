"""Scenario configuration: the ROS parameter YAML read without ROS.

The same file (``params/dcv_paper.yaml``, format ``/**: ros__parameters:``) is
read by the nodes through ``--ros-args --params-file`` and here by the offline
core. Nested keys are flattened to the dotted names ROS uses (``gains.L1``).
"""

from __future__ import annotations

import difflib
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from functools import cached_property
from pathlib import Path
from typing import Any, cast

import yaml

from dcv_control.core import design_cache
from dcv_control.core.crane_limits import CraneLimits
from dcv_control.core.estimators import EstimatorContext, estimator_class
from dcv_control.core.grid import CharacteristicGrid, characteristic_grid, period_steps
from dcv_control.core.laws import LawContext, law_class
from dcv_control.core.model import (
    DEFAULT_GAINS,
    DerivedConstants,
    Gains,
    ModelError,
    PayloadSign,
    PhysicalParameters,
    SandwichedSystem,
    derived_constants,
    sandwiched_system,
)
from dcv_control.core.parameters import ConfigError, ParameterValue, Scope, coerce
from dcv_control.core.plant_backends import plant_backend_path
from dcv_control.core.schema import (
    PLANT_PREFIX,
    PLANT_SCHEMA,
    SCHEMA,
    SECTIONS,
    CraneStateConfig,
    DisturbanceConfig,
    InitialConfig,
    ObserverConfig,
    SimConfig,
    SystemConfig,
    VizConfig,
    defaults,
    scope_names,
)
from dcv_control.core.schema_plant import CurrentConfig, HydroConfig, MoorDynConfig
from dcv_control.core.schema_sensing import AccelerometerConfig, KalmanConfig, PositionFixConfig

__all__ = [
    "NODE_PARAMETERS",
    "ConfigError",
    "DisturbanceConfig",
    "InitialConfig",
    "ParamsPaths",
    "Scenario",
    "SimConfig",
    "SystemConfig",
    "check_known",
    "check_node_parameters",
    "check_ros_types",
    "check_scenario",
    "default_params_path",
    "known_parameter_names",
    "load_params_file",
    "load_params_files",
    "load_scenario",
    "plant_values",
    "scenario_from_params",
]

PARAMS_FILENAME = "dcv_paper.yaml"


class DuplicateKeyError(yaml.YAMLError):  # type: ignore[misc]
    """A mapping of a params file gives the same key twice."""


class _ParamsLoader(yaml.SafeLoader):  # type: ignore[misc]
    """SafeLoader that reads ``4.0e9`` as a double, like the ROS 2 parameter parser.

    PyYAML follows YAML 1.1, where an exponent without a sign makes a string. A key
    given twice in one mapping is an error (PyYAML would keep the last one silently).
    """

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        """A mapping; a duplicate key raises a YAML error naming the key and its line."""
        seen: dict[Any, int] = {}
        for key_node, _value in node.value:
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            if key in seen:
                raise DuplicateKeyError(
                    f"key {key!r} is given twice (lines {seen[key]} and {line})"
                )
            seen[key] = line
        return super().construct_mapping(node, deep)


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


#: The nodes of this package: their sections of a params file apply (``/**`` too).
DCV_NODES = ("plant_sim", "observer", "controller")
#: ROS's own parameters, accepted in any section and left to rclpy.
ROS_KEYS = ("use_sim_time", "start_type_description_service")
ROS_KEY_PREFIXES = ("qos_overrides.",)


def _applies(section: str, node: str | None) -> bool:
    """Whether a params-file section (``/**``, ``/ns/observer``, ``controller``) is read:
    the wildcard always; a named one if it is ``node`` (or any DCV node, node None)."""
    name = section.strip("/").rsplit("/", 1)[-1]
    if section.strip("/") in ("**", "*") or name in ("**", "*"):
        return True
    return name == node if node is not None else name in DCV_NODES


def _dcv_keys(params: dict[str, Any]) -> dict[str, Any]:
    """The parameters of this package: ROS's own keys (use_sim_time, qos_overrides...) out."""
    return {
        k: v for k, v in params.items() if k not in ROS_KEYS and not k.startswith(ROS_KEY_PREFIXES)
    }


def load_params_file(
    path: str | os.PathLike[str], node: str | None = None, *, plain: bool = False
) -> dict[str, Any]:
    """Read a ROS 2 parameter YAML; return the flattened DCV parameters that apply.

    Sections that apply are ``/**`` and those of ``node`` (any of :data:`DCV_NODES` if
    None), merged in file order; sections of other nodes are left alone, and ROS's own
    keys (``use_sim_time``, ``qos_overrides.*``) are accepted and not returned, as
    launch-style files hold them. With ``plain`` (``--plant-params`` files), a file with
    no ``ros__parameters`` section is read as the parameters themselves
    (``model: {ML: 4.8e5}``).

    Raises
    ------
    ConfigError
        If the file is missing, a directory, not UTF-8 text, not valid YAML (a key given
        twice in one mapping is refused, naming it), or lacks ``ros__parameters``.
    """
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"params file {str(p)!r} is a directory, not a YAML file")
    if not p.is_file():
        raise ConfigError(f"params file {str(p)!r} does not exist")
    try:
        doc = yaml.load(p.read_text(encoding="utf-8"), Loader=_ParamsLoader)
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"params file {str(p)!r} is not a text (UTF-8) file: byte {exc.start} is "
            f"{exc.object[exc.start : exc.start + 1]!r}"
        ) from None
    except OSError as exc:
        raise ConfigError(f"params file {str(p)!r} cannot be read: {exc.strerror}") from None
    except DuplicateKeyError as exc:
        raise ConfigError(f"params file {str(p)!r}: {exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"params file {str(p)!r} is not valid YAML: {exc}") from exc
    if not isinstance(doc, dict) or not doc:
        raise ConfigError(f"params file {str(p)!r} must map node names to ros__parameters")
    merged: dict[str, Any] = {}
    if plain and not any(isinstance(b, dict) and "ros__parameters" in b for b in doc.values()):
        doc = {"/**": {"ros__parameters": doc}}
    for section, body in doc.items():
        if not isinstance(body, dict) or "ros__parameters" not in body:
            raise ConfigError(f"params file {str(p)!r}: entry {section!r} has no 'ros__parameters'")
        params = body["ros__parameters"]
        if not isinstance(params, dict):
            raise ConfigError(
                f"params file {str(p)!r}: {section!r}.ros__parameters must be a mapping"
            )
        if _applies(str(section), node):
            merged.update(_dcv_keys(flatten(params)))
    check_ros_types(merged, where=f"params file {str(p)!r}: ")
    return merged


_DEFAULT_SIGN = cast(PayloadSign, SCHEMA["model.payload_sign"].default)
#: Parameter section (a dataclass of :data:`~dcv_control.core.schema.SECTIONS`) -> the
#: :class:`Scenario` field holding it. A new section is one entry here and one field.
SCENARIO_SECTIONS: dict[str, str] = {
    "disturbance": "disturbance",
    "initial": "initial",
    "sim": "sim",
    "system": "general",
    "observer": "observer",
    "crane_state": "crane_state",
    "viz": "viz",
    "moordyn": "moordyn",
    "hydro": "hydro",
    "current": "current",
    "crane": "crane",
    "accelerometer": "accelerometer",
    "position_fix": "position_fix",
    "kalman": "kalman",
}

_DEFAULT_TAU = float(SCHEMA["delay.tau"].default)
_DEFAULT_PERIOD = float(SCHEMA["controller.period"].default)


@dataclass(frozen=True)
class Scenario:
    """Everything one run needs, validated.

    ``controller`` holds the ``controller``-scope parameters (``controller.law``,
    ``controller.saturation``, each law's own) by dotted name. The derived constants, the
    grid and the system are computed once per scenario (cached) and handed down.
    """

    physical: PhysicalParameters = field(default_factory=PhysicalParameters)
    payload_sign: PayloadSign = _DEFAULT_SIGN
    tau: float = _DEFAULT_TAU
    period: float = _DEFAULT_PERIOD
    gains: Gains = DEFAULT_GAINS
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    initial: InitialConfig = field(default_factory=InitialConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    #: ``system.*``: a general system file the nodes run instead of the DCV ('' = none)
    general: SystemConfig = field(default_factory=SystemConfig)
    #: ``viz.*``: the cable as shapes (docs/visualisation.md)
    viz: VizConfig = field(default_factory=VizConfig)
    #: ``moordyn.*``, ``hydro.*``, ``current.*``: the MoorDyn plant's (sim.plant: moordyn)
    moordyn: MoorDynConfig = field(default_factory=MoorDynConfig)
    hydro: HydroConfig = field(default_factory=HydroConfig)
    current: CurrentConfig = field(default_factory=CurrentConfig)
    #: ``observer.estimator``: the estimator seam's choice
    observer: ObserverConfig = field(default_factory=ObserverConfig)
    #: ``crane_state.*``: the crane state sensor's rate and noise
    crane_state: CraneStateConfig = field(default_factory=CraneStateConfig)
    #: ``crane.*``: the crane drive's limits (force, rate, speed, stroke; 0 = none)
    crane: CraneLimits = field(default_factory=CraneLimits)
    #: ``accelerometer.*``: the payload accelerometer's errors (all zero: ideal)
    accelerometer: AccelerometerConfig = field(default_factory=AccelerometerConfig)
    #: ``position_fix.*``: the acoustic position fix sensor
    position_fix: PositionFixConfig = field(default_factory=PositionFixConfig)
    #: ``kalman.*``: the kalman estimator's model of its sensors
    kalman: KalmanConfig = field(default_factory=KalmanConfig)
    controller: Mapping[str, ParameterValue] = field(default_factory=lambda: defaults("controller"))

    @cached_property
    def constants(self) -> DerivedConstants:
        """Derived constants of Table 1."""
        return derived_constants(self.physical)

    @cached_property
    def grid(self) -> CharacteristicGrid:
        """The characteristic grid (dx = c dt) the plant, observer and controller share."""
        return characteristic_grid(self.constants.travel_time, self.sim.dt, self.tau)

    @cached_property
    def system(self) -> SandwichedSystem:
        """Sandwiched-system coefficients with the grid's effective delay."""
        return sandwiched_system(self.physical, self.grid.tau, self.payload_sign)

    @cached_property
    def period_steps(self) -> int:
        """``controller.period`` in steps m of ``sim.dt`` (ModelError naming it if not a
        whole number); the period actually run is m grid steps (:attr:`control_period`)."""
        return period_steps(self.period, self.sim.dt)

    @property
    def control_period(self) -> float:
        """The control period actually used, m dt (s)."""
        return self.period_steps * self.grid.dt

    @property
    def law(self) -> str:
        """The ``controller.law`` of this scenario."""
        return str(self.controller["controller.law"])

    def estimator_context(self) -> EstimatorContext:
        """What the scenario's estimator (``observer.estimator``) is designed from."""
        return EstimatorContext(
            self.system,
            self.grid,
            self.gains,
            values=self.estimator_values(),
            start_time=self.sim.start_time,
        )

    def estimator_values(self) -> dict[str, ParameterValue]:
        """The estimators' own parameters by dotted name (``kalman.*``)."""
        return {f"kalman.{f.name}": getattr(self.kalman, f.name) for f in fields(KalmanConfig)}

    def law_context(self) -> LawContext:
        """What the scenario's law is designed from (:class:`LawContext`)."""
        return LawContext(
            self.system,
            self.grid,
            self.gains,
            self.controller,
            period_steps=self.period_steps,
            crane=self.crane,
        )

    def with_law(self, law: str, values: Mapping[str, ParameterValue] | None = None) -> Scenario:
        """The same scenario with ``controller.law = law`` and other ``controller``-scope
        ``values`` (dotted names), checked by the schema (ConfigError naming them)."""
        merged = dict(self.controller) | dict(values or {}) | {"controller.law": law}
        return replace(self, controller=check_node_parameters(merged, scope="controller"))


#: Node-specific parameters (the ``observer`` and ``controller`` scopes): name -> default.
NODE_PARAMETERS: dict[str, ParameterValue] = defaults("observer", "controller")


def known_parameter_names() -> list[str]:
    """Every dotted scenario-scope parameter name a params file may hold."""
    return scope_names("scenario")


def check_known(params: Mapping[str, Any]) -> None:
    """ConfigError naming the first key of ``params`` that is no parameter (with the
    closest known name), or a ``plant.*`` name of no plant parameter."""
    for key in params:
        if key not in SCHEMA and key not in PLANT_SCHEMA:
            if key.startswith(PLANT_PREFIX):
                plant = ", ".join(PLANT_SCHEMA)
                raise ConfigError(
                    f"parameter {key!r} is not a plant parameter: the plant's own values "
                    f"are {plant}"
                )
            close = difflib.get_close_matches(key, list(SCHEMA), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"unknown parameter {key!r}{hint}")


def plant_values(params: Mapping[str, Any]) -> dict[str, ParameterValue]:
    """The plant's own values of ``params`` (its ``plant.*`` entries) by the plain name
    (``plant.model.ML`` -> ``model.ML``), checked by the schema.

    Raises
    ------
    ConfigError
        Naming the ``plant.*`` parameter: not a plant parameter, wrong type, out of range.
    """
    check_known({k: v for k, v in params.items() if k.startswith(PLANT_PREFIX)})
    return {
        key.removeprefix(PLANT_PREFIX): coerce(PLANT_SCHEMA[key], value)
        for key, value in params.items()
        if key.startswith(PLANT_PREFIX)
    }


def _section(prefix: str, cls: Any, params: Mapping[str, Any]) -> Any:
    """The dataclass ``cls`` with the ``prefix.*`` values of ``params`` (schema-checked)."""
    kw = {}
    for f in fields(cls):
        key = f"{prefix}.{f.name}"
        if key in params:
            kw[f.name] = coerce(SCHEMA[key], params[key])
    return cls(**kw)


def scenario_from_params(
    params: dict[str, Any], *, allow_unknown: bool = False, validate: bool = True
) -> Scenario:
    """Build and validate a :class:`Scenario` from flattened parameters.

    Every value is checked against :data:`~dcv_control.core.schema.SCHEMA` (type, static
    range, choices). Unknown keys raise :class:`ConfigError` (with the closest known name),
    unless ``allow_unknown``. Model and gain problems raise :class:`ModelError`. The
    plant's own values (``plant.*``) are checked (:func:`plant_values`) and left out: this
    is the model's scenario (the plant's: :func:`dcv_plant_sim.core.mismatch.plant_scenario`).
    """
    if not allow_unknown:
        check_known(params)
        plant_values(params)
    node_values = check_node_parameters(params)  # the observer's options are checked too
    sign = coerce(SCHEMA["model.payload_sign"], params.get("model.payload_sign", "paper"))
    tau = coerce(SCHEMA["delay.tau"], params.get("delay.tau", SCHEMA["delay.tau"].default))
    period = coerce(SCHEMA["controller.period"], params.get("controller.period", _DEFAULT_PERIOD))
    g = {k: float(coerce(SCHEMA[f"gains.{k}"], params.get(f"gains.{k}", v)))
         for k, v in DEFAULT_GAINS.as_dict().items()}  # fmt: skip
    scenario = Scenario(
        physical=_section("model", PhysicalParameters, params),
        payload_sign=cast(PayloadSign, sign),
        tau=float(tau),
        period=float(period),
        gains=Gains.scalar(**g),
        **{
            attr: _section(prefix, SECTIONS[prefix], params)
            for prefix, attr in SCENARIO_SECTIONS.items()
        },
        controller={k: v for k, v in node_values.items() if SCHEMA[k].scope == "controller"},
    )
    check_scenario(scenario, validate_gains=validate and law_class(scenario.law).designs_on_gains)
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
    _check_seams(scenario)
    system = scenario.system  # raises ModelError on bad physics or delay/grid
    scenario.period_steps  # noqa: B018  raises ModelError naming controller.period
    if validate_gains:
        try:
            design_cache.validate_design(system, scenario.gains)
        except ModelError as exc:
            raise ModelError(f"gains rejected: {exc}") from exc


def _check_seams(scenario: Scenario) -> None:
    """``sim.plant`` and ``observer.estimator`` name registered entries (plugins loaded)."""
    try:
        plant_backend_path(scenario.sim.plant)
        estimator_class(scenario.observer.estimator)
    except ValueError as exc:
        raise ConfigError(f"parameter {exc}") from None


ParamsPaths = str | os.PathLike[str] | list[str | os.PathLike[str]] | None


def check_ros_types(params: Mapping[str, Any], where: str = "") -> None:
    """ROS parameters are typed: an integer written for a double parameter is an error
    (``1`` instead of ``1.0``), in a params file read by a node and offline alike."""
    for key, value in params.items():
        spec = SCHEMA.get(key) or PLANT_SCHEMA.get(key)
        is_int = isinstance(value, int) and not isinstance(value, bool)
        if spec is not None and spec.kind == "double" and is_int:
            raise ConfigError(
                f"{where}parameter {key} = {value!r} must be a double: write {value}.0 "
                "(ROS 2 parameters are typed)"
            )


def load_params_files(paths: ParamsPaths, *, plain: bool = False) -> dict[str, Any]:
    """Flattened parameters of one file or of several layered in order (later files win),
    as repeated ``--params-file`` arguments do; default: the installed ``dcv_paper.yaml``.
    ``plain``: also read files without ``ros__parameters`` (:func:`load_params_file`)."""
    if paths is None:
        return load_params_file(default_params_path())
    if isinstance(paths, (str, os.PathLike)):
        return load_params_file(paths, plain=plain)
    merged: dict[str, Any] = {}
    for p in paths or [default_params_path()]:
        merged.update(load_params_file(p, plain=plain))
    return merged


def load_scenario(path: ParamsPaths = None, **kwargs: Any) -> Scenario:
    """Read params file(s) (default: the installed ``dcv_paper.yaml``) into a :class:`Scenario`."""
    return scenario_from_params(load_params_files(path), **kwargs)


def check_node_parameters(
    params: Mapping[str, Any], *, scope: Scope | None = None
) -> dict[str, ParameterValue]:
    """The node-scope parameters (``observer``, ``controller``, or one ``scope``) checked
    against the schema, with the defaults of those not in ``params``.

    Raises ConfigError naming the parameter on a wrong type, a missing value, a bound or
    an unknown choice (e.g. ``controller.law``, naming the known laws).
    """
    scopes: tuple[Scope, ...] = (scope,) if scope is not None else ("observer", "controller")
    out = defaults(*scopes)
    for key in out:
        if key in params:
            out[key] = coerce(SCHEMA[key], params[key])
    return out
