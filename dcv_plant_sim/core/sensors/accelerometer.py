"""The payload accelerometer's errors, applied to every plant backend's channel.

A backend's :meth:`~dcv_plant_sim.core.backends.base.PlantBackend.measurement` is the
ideal delayed sample a = Y'(t_k - tau) (m/s^2). :class:`AccelerometerModel` turns it into
what a real sensor reports (``accelerometer.*``)::

    a_m = (1 + scale_factor) a + bias + b_w(t_k) + sigma n_k,   sigma = noise_density / sqrt(dt)
    b_w(t_{k+1}) = b_w(t_k) + bias_walk sqrt(dt) m_k             (n_k, m_k standard normal)

then rounded to a multiple of ``quantisation`` (if > 0), and lost (NaN: a missing sample)
with probability ``dropout_rate``. With every error zero (the default) the model is the
identity: the sample is returned unchanged and no random number is drawn, so a run of the
ideal sensor is the paper's bit for bit. The random stream is its own, seeded from
``sim.noise_seed`` and the sensor's name (independent of the other sensors' streams).
"""

from __future__ import annotations

import math
import zlib

import numpy as np

from dcv_control.core.config import Scenario
from dcv_plant_sim.core.truth_view import PlantBackendError

__all__ = ["AccelerometerModel"]


class AccelerometerModel:
    """Bias, bias random walk, white noise, scale factor, quantisation and dropouts.

    Parameters
    ----------
    scenario : the plant's scenario (``accelerometer.*``, ``sim.noise_seed``).
    dt : the step between samples (s).
    """

    def __init__(self, scenario: Scenario, dt: float) -> None:
        cfg = scenario.accelerometer
        if not (math.isfinite(dt) and dt > 0.0):
            raise PlantBackendError(f"accelerometer: dt = {dt!r} s must be positive")
        self.config = cfg
        self.dt = float(dt)
        self.bias = float(cfg.bias)
        self.walk_step = float(cfg.bias_walk) * math.sqrt(self.dt)
        self.noise_std = float(cfg.noise_density) / math.sqrt(self.dt)
        self.gain = 1.0 + float(cfg.scale_factor)
        self.lsb = float(cfg.quantisation)
        self.dropout = float(cfg.dropout_rate)
        #: The random-walk part of the bias now (m/s^2).
        self.walk = 0.0
        #: Whether any error is set (False: the identity, no random draw).
        self.active = any(
            v != 0.0
            for v in (cfg.bias, cfg.bias_walk, cfg.noise_density, cfg.scale_factor,
                      cfg.quantisation, cfg.dropout_rate)
        )  # fmt: skip
        seed = [int(scenario.sim.noise_seed), zlib.crc32(b"accelerometer")]
        self.rng = np.random.default_rng(seed)
        #: Samples lost so far.
        self.dropped = 0

    @property
    def total_bias(self) -> float:
        """The bias of the sample taken now: constant plus random walk (m/s^2)."""
        return self.bias + self.walk

    def diagnostics(self) -> dict[str, str]:
        """``accelerometer_bias`` (:attr:`total_bias`, m/s^2) and ``accelerometer_dropped``
        for ``/diagnostics`` (the truth ``dcv-analyze`` scores a bias estimate against);
        none when the model is the identity."""
        if not self.active:
            return {}
        return {
            "accelerometer_bias": f"{self.total_bias:.9g}",
            "accelerometer_dropped": str(self.dropped),
        }

    def apply(self, a: float) -> float:
        """The reported sample for the ideal sample ``a`` (m/s^2); NaN if it is lost.

        Call once per step: the random walk advances by one step after each sample.
        """
        if not self.active:
            return a
        n, m, u = self.rng.standard_normal(), self.rng.standard_normal(), self.rng.random()
        value = self.gain * a + self.bias + self.walk + self.noise_std * float(n)
        self.walk += self.walk_step * float(m)
        if self.lsb > 0.0:
            value = self.lsb * round(value / self.lsb)
        if float(u) < self.dropout:
            self.dropped += 1
            return math.nan
        return float(value)
