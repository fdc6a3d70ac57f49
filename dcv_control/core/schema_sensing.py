"""The parameter sections of the sensors and the fusion estimator (issue 24,
``docs/sensing.md``).

Part of the one schema (:mod:`dcv_control.core.schema` imports them): the payload
accelerometer's errors (``accelerometer.*``, applied to every plant backend), the acoustic
position fix (``position_fix.*``, ``sim.sensors: position_fix``) and the ``kalman``
estimator's model of its sensors (``kalman.*``). Each default is stated once, in the
dataclasses below; the unit, bounds and description of each parameter in
:data:`SENSING_DESCRIBED`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = [
    "SENSING_DESCRIBED",
    "SENSING_SECTIONS",
    "AccelerometerConfig",
    "KalmanConfig",
    "PositionFixConfig",
]

INF = math.inf
_POS = (0.0, INF)
_ANY = (-INF, INF)


@dataclass(frozen=True)
class AccelerometerConfig:
    """Errors of the payload accelerometer, applied to every backend's channel (all zero:
    the ideal sensor, bit for bit; ``dcv_plant_sim/core/sensors/accelerometer.py``)."""

    bias: float = 0.0
    bias_walk: float = 0.0
    noise_density: float = 0.0
    scale_factor: float = 0.0
    quantisation: float = 0.0
    dropout_rate: float = 0.0


@dataclass(frozen=True)
class PositionFixConfig:
    """The acoustic payload position fix (``sim.sensors: position_fix``)."""

    mode: str = "usbl"
    range_fraction: float = 0.002
    sigma: float = 0.2
    period: float = 2.0
    processing_time: float = 0.1
    sound_speed: float = 1500.0
    outlier_rate: float = 0.0
    outlier_size: float = 30.0
    dropout_rate: float = 0.0
    outage_start: float = 0.0
    outage_duration: float = 0.0


@dataclass(frozen=True)
class KalmanConfig:
    """The fusion estimator's model of its sensors (``observer.estimator: kalman``)."""

    accel_noise_density: float = 2.0e-4
    bias_walk: float = 1.0e-5
    initial_position_std: float = 1.0
    initial_velocity_std: float = 0.01
    initial_bias_std: float = 0.05
    fix_std: float = 2.0
    gate_sigma: float = 4.0
    history: float = 5.0
    crane_velocity_gain: float = 1.0


#: Section name -> its dataclass.
SENSING_SECTIONS: dict[str, Any] = {
    "accelerometer": AccelerometerConfig,
    "position_fix": PositionFixConfig,
    "kalman": KalmanConfig,
}

_FRACTION = (0.0, 1.0)
#: name, unit, description, bounds, choices, tunable of each parameter of the sections.
SENSING_DESCRIBED: tuple[
    tuple[str, str, str, tuple[float, float] | None, tuple[str, ...] | None, tuple[str, ...]], ...
] = (
    ("accelerometer.bias", "m/s^2", "accelerometer: constant bias", _ANY, None, ()),
    ("accelerometer.bias_walk", "m/s^2/sqrt(s)", "accelerometer: bias random-walk density",
     _POS, None, ()),
    ("accelerometer.noise_density", "m/s^2/sqrt(Hz)",
     "accelerometer: white-noise density (std per sample = density / sqrt(dt))", _POS, None, ()),
    ("accelerometer.scale_factor", "-", "accelerometer: scale-factor error (reading "
     "(1 + scale_factor) a)", (-0.5, 0.5), None, ()),
    ("accelerometer.quantisation", "m/s^2", "accelerometer: resolution (one LSB); 0 = none",
     _POS, None, ()),
    ("accelerometer.dropout_rate", "-", "accelerometer: probability that a sample is lost",
     _FRACTION, None, ()),
    ("position_fix.mode", "-", "usbl: std range_fraction x slant range; lbl: std sigma",
     None, ("usbl", "lbl"), ()),
    ("position_fix.range_fraction", "-", "usbl: fix std / slant range", _POS, None, ()),
    ("position_fix.sigma", "m", "lbl: fix std", _POS, None, ()),
    ("position_fix.period", "s", "time between fixes", (1.0e-3, INF), None, ()),
    ("position_fix.processing_time", "s",
     "latency beyond the acoustic travel (slant range / sound_speed)", _POS, None, ()),
    ("position_fix.sound_speed", "m/s", "speed of sound in sea water", (1.0, INF), None, ()),
    ("position_fix.outlier_rate", "-", "probability that a fix is an outlier", _FRACTION,
     None, ()),
    ("position_fix.outlier_size", "m", "an outlier is off by +-outlier_size", _POS, None, ()),
    ("position_fix.dropout_rate", "-", "probability that a fix is lost", _FRACTION, None, ()),
    ("position_fix.outage_start", "s", "start of an outage (no fix sampled)", _POS, None, ()),
    ("position_fix.outage_duration", "s", "length of the outage; 0 = none", _POS, None, ()),
    ("kalman.accel_noise_density", "m/s^2/sqrt(Hz)",
     "kalman estimator: accelerometer white-noise density it assumes", _POS, None, ()),
    ("kalman.bias_walk", "m/s^2/sqrt(s)", "kalman estimator: bias random-walk density it "
     "assumes", _POS, None, ()),
    ("kalman.initial_position_std", "m", "kalman estimator: std of b_L(0)", (1.0e-9, INF),
     None, ()),
    ("kalman.initial_velocity_std", "m/s", "kalman estimator: std of Y(0)", (1.0e-9, INF),
     None, ()),
    ("kalman.initial_bias_std", "m/s^2", "kalman estimator: std of the accelerometer bias",
     (1.0e-9, INF), None, ()),
    ("kalman.fix_std", "m", "kalman estimator: std of a position fix that states none",
     (1.0e-9, INF), None, ()),
    ("kalman.gate_sigma", "-", "kalman estimator: a fix whose innovation exceeds this many "
     "standard deviations is gated out; 0 = no gate", (0.0, INF), None, ()),
    ("kalman.history", "s", "kalman estimator: a fix older than this (at its arrival) is "
     "refused as stale", (1.0e-3, 3600.0), None, ()),
    ("kalman.crane_velocity_gain", "-", "kalman estimator: fraction of the crane velocity "
     "innovation (sim.sensors: crane_state) taken into X^ at each reading; 0 = not fused",
     _FRACTION, None, ()),
)  # fmt: skip
