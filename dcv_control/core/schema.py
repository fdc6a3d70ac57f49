"""The parameter schema: every parameter of the package, each default stated once.

:data:`SCHEMA` maps each dotted ROS name to its
:class:`~dcv_control.core.parameters.ParameterSpec` (type, default, unit, static range,
scope, live-tunable nodes, description). Loading and validation
(:mod:`dcv_control.core.config`), the nodes' parameter descriptors and tunable sets
(``dcv_control.ros.ros_io``) and ``docs/parameters.md`` (:func:`parameters_markdown`) are all
derived from it.

Where the defaults are stated: Table 1 in :class:`~dcv_control.core.model.PhysicalParameters`,
the gains in :data:`~dcv_control.core.model.DEFAULT_GAINS`, the sections in the dataclasses
below, each law's parameters in its module (:mod:`dcv_control.core.laws`), the rest in
:data:`_OTHER`. ``params/dcv_paper.yaml`` writes the same values (a test checks it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from dcv_control.core.crane_limits import CraneLimits
from dcv_control.core.laws import DEFAULT_LAW, law_names, law_parameters
from dcv_control.core.model import (
    DEFAULT_GAINS,
    PAPER_PAYLOAD_VELOCITY_AT_START,
    PAYLOAD_SIGNS,
    PhysicalParameters,
)
from dcv_control.core.parameters import ParameterSpec, ParameterValue, Scope
from dcv_control.core.schema_plant import (
    PLANT_DESCRIBED,
    PLANT_SECTIONS,
    CurrentConfig,
    HydroConfig,
    MoorDynConfig,
)
from dcv_control.core.schema_sensing import SENSING_DESCRIBED, SENSING_SECTIONS
from dcv_control.core.schema_water import WATER_DESCRIBED

__all__ = [
    "PLANT_PREFIX", "PLANT_SCHEMA", "SCHEMA", "CraneStateConfig", "CurrentConfig",
    "DisturbanceConfig", "HydroConfig", "InitialConfig", "MoorDynConfig", "ObserverConfig",
    "SimConfig", "SystemConfig", "VizConfig", "defaults", "parameters_markdown",
    "plant_parameter_names", "scope_names",
]  # fmt: skip

INF = math.inf
_POS = (0.0, INF)  # > 0 is checked by the model; the static range is [0, inf]
_SEED = (0, 2**31 - 1)
_ANY = (-INF, INF)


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
    settled: bool = False


@dataclass(frozen=True)
class SimConfig:
    """Simulation settings."""

    dt: float = 1.0e-3
    duration: float = 20.0
    mode: str = "lockstep"
    force_timeout: float = 0.5
    truth_decimation: int = 100
    start_subscribers: int = 1
    recorders: int = 0
    measurement_noise_std: float = 0.0
    noise_seed: int = 2
    realtime_priority: int = 20
    plant: str = "linear"
    sensors: str = ""
    start_time: float = 0.0


@dataclass(frozen=True)
class CraneStateConfig:
    """The crane's own position and velocity sensor (``sim.sensors: crane_state``)."""

    rate: float = 10.0
    position_std: float = 0.01
    velocity_std: float = 0.005


@dataclass(frozen=True)
class ObserverConfig:
    """The state estimator every node and command builds (the estimator seam)."""

    estimator: str = "paper"


@dataclass(frozen=True)
class SystemConfig:
    """A general system run by the nodes instead of the DCV (``docs/general_systems.md``)."""

    file: str = ""
    cells: int = 0


@dataclass(frozen=True)
class VizConfig:
    """The cable as shapes (``docs/visualisation.md``): not part of the physics."""

    lateral_scale: float = 20.0
    rate: float = 10.0
    live_port: int = 0


#: Sections of the scenario stated by a dataclass above.
SECTIONS: dict[str, Any] = {
    "disturbance": DisturbanceConfig,
    "initial": InitialConfig,
    "sim": SimConfig,
    "system": SystemConfig,
    "viz": VizConfig,
    **PLANT_SECTIONS,
    "observer": ObserverConfig,
    "crane_state": CraneStateConfig,
    "crane": CraneLimits,
    **SENSING_SECTIONS,
}

_OBS: tuple[str, ...] = ("observer",)
_CTL: tuple[str, ...] = ("controller",)
_BOTH: tuple[str, ...] = ("observer", "controller")

# name, unit, description, bounds, choices, tunable: the parameters whose defaults are
# stated elsewhere (Table 1, gains, sections)
_DESCRIBED: tuple[
    tuple[str, str, str, tuple[float, float] | None, tuple[str, ...] | None, tuple[str, ...]], ...
] = (
    ("model.L", "m", "cable length", _POS, None, ()),
    ("model.R_D", "m", "cable diameter", _POS, None, ()),
    ("model.E", "N/m^2", "cable Young's modulus, unused by the linear model", _POS, None, ()),
    ("model.rho", "kg/m", "cable linear density", _POS, None, ()),
    ("model.M0", "kg", "crane mass", _POS, None, ()),
    ("model.ML", "kg", "payload mass", _POS, None, ()),
    ("model.g", "m/s^2", "gravity", _POS, None, ()),
    ("model.d_c", "N s/m^2", "cable damping", _POS, None, ()),
    ("model.h_c", "m", "payload height", _POS, None, ()),
    ("model.D_c", "m", "payload diameter", _POS, None, ()),
    ("model.d_L", "N s/m", "payload damping", _POS, None, ()),
    ("model.d0", "N s/m", "crane damping", _POS, None, ()),
    ("model.rho_s", "kg/m^3", "seawater density", _POS, None, ()),
    *WATER_DESCRIBED,
    ("gains.L0", "1/s", "observer gain at the crane ODE, Abar0 = A0 - L0 C0", None, None, _BOTH),
    ("gains.L1", "1/s", "observer gain at the payload ODE, Abar1 = A1 - L1 C1", None, None, _BOTH),
    ("gains.F0", "N s/m", "paper-law gain on Z^, Ahat0 = A0 - B0 F0", None, None, _CTL),
    ("gains.F1", "-", "paper-law gain on Y^, Ahat1 = A1 - B1 F1", None, None, _CTL),
    ("disturbance.enabled", "-", "ocean-current disturbance on/off", None, None, ()),
    (
        "disturbance.scale",
        "-",
        "'per_mass' (f/rho, eq:5.3) or 'literal' (f added as printed)",
        None,
        ("per_mass", "literal"),
        (),
    ),
    ("disturbance.P_min", "m/s", "lower bound of the surface current speed", None, None, ()),
    ("disturbance.P_max", "m/s", "upper bound of the surface current speed", None, None, ()),
    ("disturbance.P0", "m/s", "initial surface current speed", None, None, ()),
    ("disturbance.mu", "1/s", "Gauss-Markov rate", _POS, None, ()),
    ("disturbance.noise_std", "m/s^1.5", "Gauss-Markov white-noise intensity", _POS, None, ()),
    ("disturbance.C_d", "-", "drag coefficient", _POS, None, ()),
    ("disturbance.A_D", "-", "amplitude of the oscillating drag", _POS, None, ()),
    ("disturbance.S_t", "-", "Strouhal number", _POS, None, ()),
    ("disturbance.phase", "rad", "phase angle of the oscillating drag", None, None, ()),
    ("disturbance.full_depth", "m", "depth down to which the current is P(t)", _POS, None, ()),
    ("disturbance.bottom_fraction", "-", "P(L, t) = bottom_fraction P(t)", (0.0, 1.0), None, ()),
    ("disturbance.seed", "-", "disturbance random seed", _SEED, None, ()),
    ("initial.z_amplitude", "m/s", "z(x, 0) = z_amplitude sin(pi x / L)", None, None, ()),
    ("initial.w_amplitude", "m/s", "w(x, 0) = w_amplitude cos(pi x / L)", None, None, ()),
    ("initial.b0", "m", "initial crane displacement", None, None, ()),
    ("initial.bL", "m", "initial payload displacement", None, None, ()),
    (
        "initial.settled",
        "-",
        "sim.plant moordyn: start at rest in the static equilibrium of the current, the "
        "payload at initial.bL and the crane upstream by the offset (a damped settling run, "
        "cached); the z, w amplitudes are then not used; the linear plant has no current "
        "and ignores it",
        None,
        None,
        (),
    ),
    (
        "sim.dt",
        "s",
        "nominal time step; the grid uses dt = L/(N c), N = round(L/(c dt))",
        _POS,
        None,
        (),
    ),
    ("sim.duration", "s", "run length (simulation time)", _POS, None, ()),
    (
        "sim.start_time",
        "s",
        "the run's first instant: the plant's time, the stamps, the estimate's t and every "
        "node's clock (/clock) start here instead of at 0; the physics and the scenario's "
        "instants (setpoint.move_at, the sensors' schedules) count from the run's start, "
        "and dcv-analyze measures its figures from it (dcv_control/core/run_clock.py)",
        (0.0, 1.0e7),
        None,
        (),
    ),
    ("sim.mode", "-", "how the plant runs", None, ("lockstep", "realtime", "open_loop"), ()),
    (
        "sim.force_timeout",
        "s",
        "lockstep wait (wall time) for the force of a step before holding the last force",
        (1.0e-3, 3600.0),
        None,
        ("plant_sim",),
    ),
    (
        "sim.truth_decimation",
        "-",
        "full-state ground truth every this many steps",
        (1, INF),
        None,
        (),
    ),
    (
        "sim.start_subscribers",
        "-",
        "step 0 waits for this many accelerometer subscribers",
        (0, 1000),
        None,
        (),
    ),
    (
        "sim.recorders",
        "-",
        "recorders of every topic (dcv-run's: 1); the plant's /clock and truth publishers, "
        "the observer's estimates and the controller's force each wait until they have "
        "matched this many subscribers besides the loop's own",
        (0, 1000),
        None,
        (),
    ),
    (
        "sim.measurement_noise_std",
        "m/s^2",
        "accelerometer noise standard deviation",
        _POS,
        None,
        (),
    ),
    ("sim.noise_seed", "-", "accelerometer noise random seed", _SEED, None, ()),
    (
        "sim.realtime_priority",
        "-",
        "sim.mode realtime: SCHED_FIFO priority of every thread of the three nodes (1-99; "
        "needs root or CAP_SYS_NICE, else a warning and normal scheduling, as "
        "ros2_control's thread_priority); 0 = normal scheduling",
        (0, 99),
        None,
        (),
    ),
    (
        "observer.estimator",
        "-",
        "the state estimator (dcv_control/core/estimators, or a DCV_PLUGINS module's): "
        "paper = the paper's delay-compensated observer; kalman = with fixes (docs/sensing.md)",
        None,
        None,
        (),
    ),
    (
        "sim.plant",
        "-",
        "the plant backend (dcv_control/core/plant_backends.py, or a DCV_PLUGINS module's): "
        "linear = the exact characteristic plant of the design model (the paper's)",
        None,
        None,
        (),
    ),
    (
        "sim.sensors",
        "-",
        "optional sensors besides the payload accelerometer, comma-separated "
        "(dcv_plant_sim/core/sensors): crane_state, position_fix; empty = the accelerometer alone",
        None,
        None,
        (),
    ),
    ("crane_state.rate", "Hz", "crane_state sensor: readings per second", (1.0e-3, INF), None, ()),
    ("crane_state.position_std", "m", "crane_state sensor: position noise std", _POS, None, ()),
    ("crane_state.velocity_std", "m/s", "crane_state sensor: velocity noise std", _POS, None, ()),
    (
        "crane.force_max",
        "N",
        "crane drive: |applied force| <= value (the plant clips it); the laws' "
        "controller.saturation defaults to it; 0 = no limit",
        _POS,
        None,
        (),
    ),
    (
        "crane.force_rate_max",
        "N/s",
        "crane drive: |change of the applied force| <= value dt per model step; 0 = no limit",
        _POS,
        None,
        (),
    ),
    (
        "crane.speed_max",
        "m/s",
        "crane drive: |crane velocity| <= value (the drive reduces its force, docs/crane.md); "
        "0 = no limit",
        _POS,
        None,
        (),
    ),
    (
        "crane.stroke",
        "m",
        "crane drive: |crane position - its position at the run's start| <= value (the "
        "drive brakes into the stroke end and holds the crane there); 0 = no limit",
        _POS,
        None,
        (),
    ),
    (
        "system.file",
        "-",
        "a general system file (params/systems/*.yaml, docs/general_systems.md): the three "
        "nodes run its vector plant, observer and law, a new force every step, instead of "
        "the DCV of the other parameters; '' = the DCV",
        None,
        None,
        (),
    ),
    (
        "system.cells",
        "-",
        "with system.file: grid cells N of the general system (dt = 1/(N q1)); 0 = dt "
        "closest to 1 ms",
        (0, 100000),
        None,
        (),
    ),
    (
        "viz.lateral_scale",
        "-",
        "/dcv/truth/cable, /dcv/estimate/cable, /tf and dcv-analyze --animate: lateral "
        "displacements drawn multiplied by this (depths at true scale; recorded in the bag "
        "and in each MarkerArray's label)",
        (1.0e-3, 1.0e6),
        None,
        (),
    ),
    (
        "viz.rate",
        "Hz",
        "rate of the cable topics in simulation time (rounded to whole control periods); "
        "0 = no cable topics",
        (0.0, 1000.0),
        None,
        (),
    ),
    (
        "viz.live_port",
        "-",
        "plant_sim and observer: stream their topics on a Foxglove WebSocket server on "
        "localhost at this port (plant_sim) and this port + 1 (observer); dcv-run --live "
        "serves every topic on one port instead; 0 = off",
        (0, 65534),
        None,
        (),
    ),
)

#: Parameters whose default is stated here: the payload sign, the delay, the node options.
_OTHER: tuple[ParameterSpec, ...] = (
    ParameterSpec("model.payload_sign", "paper", "-",
                  "payload boundary sign: 'paper' (+T0 u_x(L), eq:5.5 as printed) or "
                  "'passive' (-T0 u_x(L))", choices=PAYLOAD_SIGNS),
    ParameterSpec("delay.tau", 0.1, "s", "acoustic sensor delay; a whole number of grid steps",
                  bounds=_POS),
    ParameterSpec("controller.period", 0.01, "s",
                  "control period: the law computes one force per period, held (zero-order "
                  "hold) over it by the plant; a whole number of grid steps sim.dt (one step "
                  "is allowed); the observer still takes every sample",
                  bounds=_POS),
    ParameterSpec("controller.law", DEFAULT_LAW, "-",
                  "the crane force law (see docs/architecture.md): " + ", ".join(law_names()),
                  choices=law_names(), scope="controller"),
    ParameterSpec("controller.saturation", 0.0, "N",
                  "the law's own command bound |U| <= value (the plant's drive enforces "
                  "crane.force_max on the applied force); 0 = crane.force_max (off if that "
                  "is 0 too)",
                  bounds=_POS, scope="controller", tunable=_CTL),
    ParameterSpec("controller.autostart", True, "-",
                  "the managed (lifecycle) controller configures and activates itself at "
                  "start-up; false: it waits for the lifecycle transitions (configure, "
                  "activate) of a lifecycle manager",
                  scope="controller"),
    ParameterSpec("observer.payload_velocity_at_start", PAPER_PAYLOAD_VELOCITY_AT_START, "m/s",
                  "Y(0), start of the velocity integrated from the accelerometer; a restarted "
                  "observer (first sample after step 0) starts from 0 m/s",
                  bounds=_ANY, scope="observer"),
    ParameterSpec("observer.accel_limit", 1000.0, "m/s^2",
                  "|accelerometer| above this is physically absurd and rejected",
                  bounds=(1.0e-6, INF), scope="observer", tunable=_OBS),
    ParameterSpec("observer.sample_timeout", 0.25, "s",
                  "wait (wall time) for the sample of a step after /clock reached it before "
                  "predicting without it; 0 = wait for a later sample or the step's force",
                  bounds=(0.0, 3600.0), scope="observer", tunable=_OBS),
)  # fmt: skip


def _stated_default(name: str) -> ParameterValue:
    section, field_name = name.split(".", 1)
    if section == "model":
        value: ParameterValue = getattr(PhysicalParameters(), field_name)
    elif section == "gains":
        value = DEFAULT_GAINS.as_dict()[field_name]
    else:
        value = getattr(SECTIONS[section](), field_name)
    return value


def _build() -> dict[str, ParameterSpec]:
    described = (*_DESCRIBED, *PLANT_DESCRIBED, *SENSING_DESCRIBED)
    specs = [
        ParameterSpec(name, _stated_default(name), unit, text, bounds, choices, "scenario", tun)
        for name, unit, text, bounds, choices, tun in described
    ]
    specs += [*_OTHER, *law_parameters()]
    out: dict[str, ParameterSpec] = {}
    for spec in specs:
        if spec.name in out:
            raise ValueError(f"parameter {spec.name} is declared twice in the schema")
        out[spec.name] = spec
    stated = {f"model.{f.name}" for f in fields(PhysicalParameters)}
    for section, cls in SECTIONS.items():
        stated |= {f"{section}.{f.name}" for f in fields(cls)}
    missing = stated - set(out)
    if missing:
        raise ValueError(f"the schema does not describe {sorted(missing)}")
    return out


#: Every parameter of the package by dotted name.
SCHEMA: dict[str, ParameterSpec] = _build()


#: Prefix of the plant's own parameters (model mismatch): ``plant.model.ML`` is the payload
#: mass of plant_sim's plant; the observer and the controller keep ``model.ML``.
PLANT_PREFIX = "plant."
#: What the plant reads, so what a plant of its own may differ in: its physics, delay,
#: disturbance, initial data, its step (its own grid) and its accelerometer noise.
_PLANT_SECTIONS = (
    "model.",
    "delay.",
    "disturbance.",
    "initial.",
    *(f"{section}." for section in PLANT_SECTIONS),
)
_PLANT_SIM = ("sim.dt", "sim.measurement_noise_std", "sim.noise_seed")


def plant_parameter_names() -> list[str]:
    """The scenario parameters the plant reads (those a ``plant.*`` name may set), in
    schema order: ``model.*``, ``delay.tau``, ``disturbance.*``, ``initial.*``, ``sim.dt``,
    ``sim.measurement_noise_std``, ``sim.noise_seed``."""
    return [
        n
        for n, s in SCHEMA.items()
        if s.scope == "scenario" and (n.startswith(_PLANT_SECTIONS) or n in _PLANT_SIM)
    ]


def _plant_spec(name: str) -> ParameterSpec:
    spec = SCHEMA[name]
    text = f"the plant's own {name} (model mismatch, plant_sim only); default: {name}"
    return replace(spec, name=PLANT_PREFIX + name, description=text, tunable=())


#: ``plant.<name>`` -> its spec (type, unit and static range of ``<name>``): the plant's
#: own value of a parameter of :func:`plant_parameter_names`; unset, the model's.
PLANT_SCHEMA: dict[str, ParameterSpec] = {
    PLANT_PREFIX + n: _plant_spec(n) for n in plant_parameter_names()
}


def scope_names(*scopes: Scope) -> list[str]:
    """Names of the parameters of the given scopes, in schema order."""
    return [n for n, s in SCHEMA.items() if s.scope in scopes]


def defaults(*scopes: Scope) -> dict[str, ParameterValue]:
    """name -> default of the parameters of the given scopes (all scopes if none given)."""
    return {n: s.default for n, s in SCHEMA.items() if not scopes or s.scope in scopes}


def _bounds_text(spec: ParameterSpec) -> str:
    if spec.choices is not None:
        return " \\| ".join(spec.choices)
    if spec.bounds is None:
        return ""
    lo, hi = spec.bounds
    return f"[{lo:g}, {hi:g}]"


def parameters_markdown() -> str:
    """``docs/parameters.md``: the schema as a table (generated; a test keeps it fresh)."""
    lines = [
        "# Parameters",
        "",
        "Generated from `dcv_control/core/schema.py` by `python -m dcv_control.core.schema`;"
        " do not edit.",
        "Scope: `scenario` parameters are read by every node and by the offline core; "
        "`observer` and `controller` ones by that node (and by the offline core for the same "
        "role). Tunable: the nodes that accept a change while running; all others are "
        "read-only. Doubles are written `1.0` in YAML, not `1`.",
        "",
        "| name | type | default | unit | range / choices | scope | tunable on | description |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for spec in SCHEMA.values():
        tun = ", ".join(spec.tunable)
        lines.append(
            f"| `{spec.name}` | {spec.kind} | `{spec.default!r}` | {spec.unit} | "
            f"{_bounds_text(spec)} | {spec.scope} | {tun} | {spec.description} |"
        )
    plant = ", ".join(f"`{n}`" for n in plant_parameter_names())
    lines += [
        "",
        "## The plant's own parameters (model mismatch)",
        "",
        f"`{PLANT_PREFIX}<name>` (read-only, `plant_sim` only) is the plant's own value of "
        f"`<name>`, for these names: {plant}. Type, unit and range are those of `<name>`; "
        "unset, the plant takes the model's value. The observer and the controller never "
        "read them: they keep the model's. A plant whose physics change its travel time "
        "(`model.ML` through T0 and c, `model.L`) runs on its own grid, "
        "N_p = round((L/c)_p / sim.dt), its delay rounded to whole plant steps, and "
        "exchanges samples and forces with the loop at the model's step through a "
        "zero-order hold (`dcv_plant_sim/core/mismatch.py`). `dcv-sim --plant-params FILE` "
        "and `dcv-run --plant-params FILE` (repeatable, later files win) read plain names "
        "(`model: {ML: 4.8e5}`) from FILE, layered over `--params`, and give them to the "
        "plant as `plant.*`; a FILE value of a parameter the plant does not read (a gain, "
        "`controller.*`, `sim.duration`, ...) that differs from the model's is refused. A "
        "params file may also hold `plant.*` directly (the observer and the controller "
        "ignore them). A run's bag records the plant's values that differ from the model's "
        "as `plant.*` entries of its `custom_data`.",
    ]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(parameters_markdown(), end="")
