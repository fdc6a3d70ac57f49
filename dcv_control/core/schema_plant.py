"""The parameter sections of the high-fidelity plant (``sim.plant: moordyn``, issue 23).

Part of the one schema (:mod:`dcv_control.core.schema` imports them): the MoorDyn line's
discretisation (``moordyn.*``), the hydrodynamic coefficients (``hydro.*``) and the ocean
current (``current.*``). Each default is stated once, in the dataclasses below; the unit,
bounds and description of each parameter in :data:`PLANT_DESCRIBED`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = [
    "CURRENT_PROFILES",
    "PLANT_DESCRIBED",
    "PLANT_SECTIONS",
    "CurrentConfig",
    "HydroConfig",
    "MoorDynConfig",
]

_POS = (0.0, math.inf)
_COEF = (0.0, 100.0)

#: ``current.profile`` choices: speed constant with depth; linear from the surface speed
#: to ``bottom_fraction`` of it at depth L; a power law over ``water_depth``.
CURRENT_PROFILES: tuple[str, ...] = ("uniform", "linear", "power")


@dataclass(frozen=True)
class MoorDynConfig:
    """The MoorDyn plant's line discretisation, time step and range (``moordyn.*``)."""

    segments: int = 40
    dt: float = 2.0e-3
    axial_damping: float = 0.8
    offset_limit: float = 300.0


@dataclass(frozen=True)
class HydroConfig:
    """Morison drag and added-mass coefficients of the cable and the payload (``hydro.*``)."""

    cable_cd_normal: float = 1.2
    cable_ca_normal: float = 1.0
    cable_cd_tangential: float = 0.0
    cable_ca_tangential: float = 0.0
    cable_diameter: float = 0.0
    payload_cd: float = 1.0
    payload_ca: float = 1.0


@dataclass(frozen=True)
class CurrentConfig:
    """A steady ocean current with an optional linear ramp of its speed (``current.*``)."""

    speed: float = 0.0
    direction: float = 0.0
    profile: str = "uniform"
    bottom_fraction: float = 0.1
    exponent: float = 1.0 / 7.0
    water_depth: float = 2000.0
    ramp_to: float = 0.0
    ramp_start: float = 0.0
    ramp_time: float = 0.0


#: Section name -> dataclass, merged into :data:`dcv_control.core.schema.SECTIONS`.
PLANT_SECTIONS: dict[str, Any] = {
    "moordyn": MoorDynConfig,
    "hydro": HydroConfig,
    "current": CurrentConfig,
}

_M = "sim.plant moordyn: "

#: name, unit, description, bounds, choices, tunable (as ``schema._DESCRIBED``).
PLANT_DESCRIBED: tuple[
    tuple[str, str, str, tuple[float, float] | None, tuple[str, ...] | None, tuple[str, ...]], ...
] = (
    ("moordyn.segments", "-", _M + "segments of the MoorDyn line (the cable)", (2, 2000), None, ()),
    (
        "moordyn.dt",
        "s",
        _M + "MoorDyn's own time step dtM (RK2); each model step is split into whole "
        "substeps no longer than this",
        (1.0e-6, 1.0),
        None,
        (),
    ),
    (
        "moordyn.axial_damping",
        "-",
        _M + "the line's internal axial damping, a fraction of the critical damping of one "
        "segment (MoorDyn's BA = -zeta)",
        (0.0, 10.0),
        None,
        (),
    ),
    (
        "moordyn.offset_limit",
        "m",
        _M + "largest lateral payload offset from the crane |b_L - b0|; beyond it the run "
        "stops (out of range)",
        (1.0, 1.0e5),
        None,
        (),
    ),
    ("hydro.cable_cd_normal", "-", "cable normal drag coefficient (on d l)", _COEF, None, ()),
    (
        "hydro.cable_ca_normal",
        "-",
        "cable normal added-mass coefficient (on the displaced water per length)",
        _COEF,
        None,
        (),
    ),
    ("hydro.cable_cd_tangential", "-", "cable tangential drag (on pi d l)", _COEF, None, ()),
    ("hydro.cable_ca_tangential", "-", "cable tangential added-mass coefficient", _COEF, None, ()),
    (
        "hydro.cable_diameter",
        "m",
        "cable volume-equivalent diameter for buoyancy, drag and added mass; 0 = model.R_D",
        (0.0, 100.0),
        None,
        (),
    ),
    ("hydro.payload_cd", "-", "payload drag coefficient on its area D_c h_c", _COEF, None, ()),
    (
        "hydro.payload_ca",
        "-",
        "payload added-mass coefficient on its volume pi/4 D_c^2 h_c",
        _COEF,
        None,
        (),
    ),
    (
        "current.speed",
        "m/s",
        "current speed at the surface (sim.plant linear: its Morison drag linearised about it)",
        (0.0, 10.0),
        None,
        (),
    ),
    (
        "current.direction",
        "deg",
        "current heading in the horizontal plane from the lateral axis of b0, b_L "
        "(0 = in the control plane, towards +b)",
        (-360.0, 360.0),
        None,
        (),
    ),
    (
        "current.profile",
        "-",
        "current speed with depth: uniform; linear (to bottom_fraction of the surface speed "
        "at depth L); power (surface speed (1 - depth/water_depth)^exponent)",
        None,
        CURRENT_PROFILES,
        (),
    ),
    (
        "current.bottom_fraction",
        "-",
        "current.profile linear: speed at depth L over the surface speed",
        (0.0, 1.0),
        None,
        (),
    ),
    ("current.exponent", "-", "current.profile power: the exponent", (0.0, 2.0), None, ()),
    (
        "current.water_depth",
        "m",
        "current.profile power: the water depth of the profile (> model.L)",
        _POS,
        None,
        (),
    ),
    (
        "current.ramp_to",
        "m/s",
        "surface speed the current ramps to (with current.ramp_time > 0)",
        (0.0, 10.0),
        None,
        (),
    ),
    ("current.ramp_start", "s", "start of the ramp of the current speed", _POS, None, ()),
    (
        "current.ramp_time",
        "s",
        "duration of the linear ramp from current.speed to current.ramp_to; 0 = no ramp",
        _POS,
        None,
        (),
    ),
)
