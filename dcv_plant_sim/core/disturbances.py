"""Ocean-current disturbances of the DCV (Section 6.1.3: ``eq:fxt``, ``eq:fL``).

Surface current
---------------
First-order Gauss-Markov process ``P' + mu P = G(t)`` with G Gaussian white noise of
intensity ``noise_std`` (E[G(t) G(s)] = noise_std^2 delta(t - s)), sampled exactly on the
time grid::

    P_{k+1} = e^{-mu dt} P_k + noise_std sqrt((1 - e^{-2 mu dt}) / (2 mu)) xi_k,  xi_k ~ N(0, 1)

(``sqrt(dt)`` for mu = 0), then **reflected** into [P_min, P_max] (a value beyond a bound
is mirrored back about it, repeatedly if needed). Reflection keeps the process a
(reflected) random walk in the interval; clipping would make the bounds sticky.
Seeded by ``DisturbanceConfig.seed`` through ``numpy.random.default_rng``.

Depth profile
-------------
``P(d, t) = P(t)`` for depth d <= full_depth, then linear decline to
``bottom_fraction P(t)`` at d = L. For L = 1000 m, full_depth = 300 m and
bottom_fraction = 0.1 this is the paper's ``(970 - 0.9 d) / 700 P(t)``.

Forces
------
``f(d, t) = 0.5 rho_s C_d P(d,t)^2 R_D A_D cos(4 pi S_t P(d,t) t / R_D + phase)`` (N/m,
``eq:fxt``) and ``f_L(t) = 0.5 C_d rho_s h_c D_c |P(L,t)| P(L,t)`` (N, ``eq:fL``).

Scale convention (``DisturbanceConfig.scale``)
----------------------------------------------
``"literal"``: f is added to z_t and w_t and f_L to Y' unscaled, as printed in
``eq:x2``, ``eq:x3``, ``eq:5.4b``. ``"per_mass"``: f / rho is added to z_t and w_t (each with
the full f / rho, since the Riemann form gives z_t + c z_x = u_tt - c^2 u_xx) and
f_L / M_L to Y' (the consistent reading of ``eq:5.3``, ``eq:5.5``).

Amplitudes for Table 1 and the default config (A_D = 400, P = 2 m/s): cable drag
amplitude 0.5 * 1024 * 1 * 2^2 * 0.2 * 400 = 1.6384e5 N/m at frequency
2 S_t P / R_D = 4 Hz; literal source 1.6384e5 m/s^2, per_mass source f / rho = 2.0429e4
m/s^2. Payload drag at P(L) = 0.2 m/s: f_L = 1024 N; literal Y' input 1024 m/s^2,
per_mass f_L / M_L = 2.56e-3 m/s^2.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dcv_control.core import jit
from dcv_control.core.config import DisturbanceConfig
from dcv_control.core.model import ModelError, PhysicalParameters

__all__ = [
    "NORMAL_BLOCK",
    "SCALES",
    "TRIG_BLOCK",
    "DisturbanceAmplitudes",
    "DisturbanceError",
    "FloatArray",
    "OceanCurrent",
    "OceanDisturbance",
    "amplitudes",
    "cable_drag",
    "depth_profile",
    "payload_drag",
    "reflect_into",
]

FloatArray = NDArray[np.float64]
SCALES: tuple[str, ...] = ("literal", "per_mass")
#: Standard normals of the current process are drawn in blocks of this size.
NORMAL_BLOCK = 4096
#: Block length of the angle-addition evaluation of the cosine in ``eq:fxt``.
TRIG_BLOCK = 48


def _lower_source_row(
    out: FloatArray,
    n_upper: int,
    upper: float,
    profile2: FloatArray,
    scale: float,
    alpha0: float,
    psi: float,
    cos_b: FloatArray,
    sin_b: FloatArray,
) -> None:
    """One source row: ``out[:n_upper] = upper``, then on the lower nodes m = 0, 1, ...::

        out[n_upper + m] = scale cos(alpha0 - psi m) profile2[m]

    by angle addition over blocks m = B a + b (B = len(cos_b)): cos(alpha_a) cos(psi b)
    + sin(alpha_a) sin(psi b), alpha_a = alpha0 - psi B a, both angle families by rotation
    recurrences (three cosine/sine pairs per row: psi, psi B, alpha0; rounding grows by
    about one ulp per rotation, B + n_blocks rotations in all).
    """
    for j in range(n_upper):
        out[j] = upper
    n_lower = profile2.shape[0]
    if n_lower == 0:
        return
    B = cos_b.shape[0]
    c1 = math.cos(psi)
    s1 = math.sin(psi)
    cos_b[0] = 1.0
    sin_b[0] = 0.0
    for b in range(1, B):
        cos_b[b] = cos_b[b - 1] * c1 - sin_b[b - 1] * s1
        sin_b[b] = sin_b[b - 1] * c1 + cos_b[b - 1] * s1
    cB = math.cos(psi * B)
    sB = math.sin(psi * B)
    ca = math.cos(alpha0)
    sa = math.sin(alpha0)
    m = 0
    while m < n_lower:
        stop = min(B, n_lower - m)
        for b in range(stop):
            out[n_upper + m + b] = scale * (ca * cos_b[b] + sa * sin_b[b]) * profile2[m + b]
        m += B
        ca, sa = ca * cB + sa * sB, sa * cB - ca * sB


_lower_source_row_compiled = jit.compiled(_lower_source_row, "lower_source_row")


class DisturbanceError(ModelError):
    """A disturbance parameter or argument is outside its allowed range."""


def _check_config(config: DisturbanceConfig) -> None:
    if config.scale not in SCALES:
        raise DisturbanceError(f"disturbance.scale = {config.scale!r} must be one of {SCALES}")
    if not config.P_min <= config.P_max:
        raise DisturbanceError(
            f"disturbance.P_min = {config.P_min} must not exceed P_max = {config.P_max}"
        )
    if not config.P_min <= config.P0 <= config.P_max:
        raise DisturbanceError(
            f"disturbance.P0 = {config.P0} must lie in [P_min, P_max] = "
            f"[{config.P_min}, {config.P_max}]"
        )
    for name in ("mu", "noise_std", "C_d", "A_D", "full_depth"):
        if getattr(config, name) < 0.0:
            raise DisturbanceError(f"disturbance.{name} = {getattr(config, name)} must be >= 0")
    if not 0.0 <= config.bottom_fraction:
        raise DisturbanceError(
            f"disturbance.bottom_fraction = {config.bottom_fraction} must be >= 0"
        )


def reflect_into(value: float, lower: float, upper: float) -> float:
    """Fold ``value`` into [lower, upper] by mirror reflection at the bounds."""
    if lower == upper:
        return lower
    width = upper - lower
    r = (value - lower) % (2.0 * width)
    return lower + (r if r <= width else 2.0 * width - r)


class OceanCurrent:
    """Surface current P(t) (m/s): reflected first-order Gauss-Markov process on a time grid.

    Parameters
    ----------
    config : ``P0``, ``mu`` (1/s), ``noise_std`` (m/s^1.5), ``P_min``, ``P_max``, ``seed``.
    dt : sampling step (s).
    """

    def __init__(self, config: DisturbanceConfig, dt: float) -> None:
        _check_config(config)
        if not (math.isfinite(dt) and dt > 0.0):
            raise DisturbanceError(f"dt = {dt!r} s must be a positive finite step")
        self.config = config
        self.dt = float(dt)
        self.decay = math.exp(-config.mu * dt)
        if config.mu > 0.0:
            var = -math.expm1(-2.0 * config.mu * dt) / (2.0 * config.mu)
        else:
            var = dt
        self.step_std = config.noise_std * math.sqrt(var)
        self.rng = np.random.default_rng(config.seed)
        self.value = float(config.P0)
        self.k = 0
        self._normals: list[float] = []
        self._next = 0

    def advance(self) -> float:
        """P(t_{k+1}) from P(t_k); returns the new value.

        The standard normals xi_k are drawn from the seeded generator in blocks of
        ``NORMAL_BLOCK`` (the same stream as one draw per step, fewer calls).
        """
        c = self.config
        if self._next >= len(self._normals):
            self._normals = self.rng.standard_normal(NORMAL_BLOCK).tolist()
            self._next = 0
        xi = self._normals[self._next]
        self._next += 1
        raw = self.decay * self.value + self.step_std * xi
        lo, hi = c.P_min, c.P_max
        self.value = raw if lo <= raw <= hi else reflect_into(raw, lo, hi)
        self.k += 1
        return self.value


def depth_profile(
    depth: FloatArray, length: float, full_depth: float, bottom_fraction: float
) -> FloatArray:
    """Factor P(d, t) / P(t) at depths ``depth`` (m), shape preserved.

    1 for d <= full_depth, then linear to ``bottom_fraction`` at d = ``length``.
    """
    d = np.asarray(depth, dtype=np.float64)
    if full_depth >= length:
        return np.ones_like(d)
    slope = (1.0 - bottom_fraction) / (length - full_depth)
    out: FloatArray = np.where(d <= full_depth, 1.0, 1.0 - slope * (d - full_depth))
    return out


def cable_drag(
    P_local: FloatArray | float,
    t: float,
    config: DisturbanceConfig,
    phys: PhysicalParameters,
) -> FloatArray:
    """``eq:fxt``: f = 0.5 rho_s C_d P^2 R_D A_D cos(4 pi S_t P t / R_D + phase) (N/m)."""
    P = np.asarray(P_local, dtype=np.float64)
    amp = 0.5 * phys.rho_s * config.C_d * phys.R_D * config.A_D
    out: FloatArray = (
        amp * P**2 * np.cos(4.0 * math.pi * config.S_t * P * t / phys.R_D + config.phase)
    )
    return out


def payload_drag(P_bottom: float, config: DisturbanceConfig, phys: PhysicalParameters) -> float:
    """``eq:fL``: f_L = 0.5 C_d rho_s h_c D_c |P(L)| P(L) (N)."""
    return 0.5 * config.C_d * phys.rho_s * phys.h_c * phys.D_c * abs(P_bottom) * P_bottom


@dataclass(frozen=True)
class DisturbanceAmplitudes:
    """Peak values at a given surface current P (see module docstring)."""

    P: float
    cable_force: float  # N/m, amplitude of eq:fxt at depth <= full_depth
    cable_frequency: float  # Hz, 2 S_t P / R_D
    payload_force: float  # N, eq:fL at P(L) = bottom_fraction P
    literal_cable_source: float  # m/s^2 added to z_t, w_t
    per_mass_cable_source: float  # m/s^2, f / rho
    literal_payload_input: float  # m/s^2 added to Y'
    per_mass_payload_input: float  # m/s^2, f_L / M_L


def amplitudes(
    config: DisturbanceConfig, phys: PhysicalParameters, P: float | None = None
) -> DisturbanceAmplitudes:
    """Amplitudes of f and f_L and of the sources they give in both scale conventions."""
    Pv = config.P0 if P is None else float(P)
    f = 0.5 * phys.rho_s * config.C_d * Pv**2 * phys.R_D * config.A_D
    fl = payload_drag(config.bottom_fraction * Pv, config, phys)
    return DisturbanceAmplitudes(
        P=Pv,
        cable_force=f,
        cable_frequency=2.0 * config.S_t * Pv / phys.R_D,
        payload_force=fl,
        literal_cable_source=f,
        per_mass_cable_source=f / phys.rho,
        literal_payload_input=fl,
        per_mass_payload_input=fl / phys.ML,
    )


class OceanDisturbance:
    """Disturbance sources on the characteristic-grid nodes, in the chosen scale convention.

    Parameters
    ----------
    config : disturbance configuration (``enabled``, ``scale``, ...).
    phys : Table 1 (L, rho, ML, rho_s, R_D, h_c, D_c).
    n_cells : N; nodes at depths d_j = j L / N, j = 0..N.
    dt : time step (s) of the current process.

    Attributes
    ----------
    current : the :class:`OceanCurrent` P(t).
    profile : (N+1,) depth profile factor P(d_j, t) / P(t).
    cable_scale : 1 (literal) or 1 / rho (per_mass): factor from f to the z_t, w_t source.
    payload_scale : 1 (literal) or 1 / M_L (per_mass): factor from f_L to the Y' input.
    """

    def __init__(
        self, config: DisturbanceConfig, phys: PhysicalParameters, n_cells: int, dt: float
    ) -> None:
        _check_config(config)
        if n_cells < 1:
            raise DisturbanceError(f"n_cells = {n_cells} must be >= 1")
        self.config = config
        self.phys = phys
        self.n_cells = int(n_cells)
        self.current = OceanCurrent(config, dt)
        self.depth = np.linspace(0.0, phys.L, n_cells + 1)
        self.profile = depth_profile(self.depth, phys.L, config.full_depth, config.bottom_fraction)
        per_mass = config.scale == "per_mass"
        self.cable_scale = 1.0 / phys.rho if per_mass else 1.0
        self.payload_scale = 1.0 / phys.ML if per_mass else 1.0
        # precomputed pieces of eq:fxt: the upper nodes (profile == 1) share one value; on the
        # lower nodes the profile is affine in the node index, profile_m = pr0 - beta m,
        # m = j - n_upper, so cos(theta profile_m + phase) = cos(A - psi m) is evaluated by
        # angle addition over blocks m = TRIG_BLOCK a + b: cos(A - psi B a) cos(psi b)
        # + sin(A - psi B a) sin(psi b), one (n_a, 2) @ (2, B) product per step (the
        # amplitude folded into the (n_a, 2) factor), then one product with profile^2.
        self._n_upper = int(np.count_nonzero(self.profile == 1.0))
        lower = self.profile[self._n_upper :]
        self._n_lower = int(lower.shape[0])
        self._amp = 0.5 * phys.rho_s * config.C_d * phys.R_D * config.A_D * self.cable_scale
        self._lower_profile2 = lower * lower
        self._omega = 4.0 * math.pi * config.S_t / phys.R_D
        if self._n_lower > 0:
            slope = (1.0 - config.bottom_fraction) / (phys.L - config.full_depth)
            self._pr0 = 1.0 - slope * (self.depth[self._n_upper] - config.full_depth)
            self._beta = slope * phys.L / n_cells
        else:
            self._pr0 = 1.0
            self._beta = 0.0
        n_blocks = -(-self._n_lower // TRIG_BLOCK)
        self._b_index = np.arange(TRIG_BLOCK, dtype=np.float64)
        self._a_index = TRIG_BLOCK * np.arange(n_blocks, dtype=np.float64)
        self._cos_b = np.empty(TRIG_BLOCK)
        self._sin_b = np.empty(TRIG_BLOCK)
        # f_L input = payload_scale 0.5 C_d rho_s h_c D_c |P(L)| P(L), P(L) = profile(L) P
        self._bottom = float(self.profile[-1])
        self._payload_factor = self.payload_scale * payload_drag(1.0, config, phys)
        if jit.AVAILABLE and config.enabled:  # compile (or load) the source loop now
            self.cable_source_into(0.0, 0.0, np.zeros(n_cells + 1))

    @property
    def enabled(self) -> bool:
        """Whether the disturbance is switched on (``config.enabled``)."""
        return bool(self.config.enabled)

    def cable_source_into(self, t: float, P: float, out: FloatArray, weight: float = 1.0) -> None:
        """Write ``weight`` x the z_t / w_t source (scaled f(d_j, t)) on the nodes into ``out``.

        ``out`` has shape (N+1,); ``weight`` = dt/2 gives the pre-weighted source of
        :func:`dcv_control.core.discretisation.sandwich_step_into` (``sources_prescaled``).
        Compiled (:mod:`dcv_control.core.jit`): the rotation form of :func:`_lower_source_row`;
        otherwise one row of :meth:`cable_source_rows_into`. The two agree to rounding
        (relative 1e-15 |theta|, tested), not bit for bit.
        """
        if not (jit.AVAILABLE and self.config.enabled):
            self.cable_source_rows_into(
                np.array([float(t)]), np.array([float(P)]), out.reshape(1, -1), weight
            )
            return
        theta = self._omega * P * t
        scale = weight * self._amp * P * P
        phase = self.config.phase
        _lower_source_row_compiled(
            out,
            self._n_upper,
            scale * math.cos(theta + phase),
            self._lower_profile2,
            scale,
            theta * self._pr0 + phase,
            theta * self._beta,
            self._cos_b,
            self._sin_b,
        )

    def cable_source_rows_into(
        self, t: FloatArray, P: FloatArray, out: FloatArray, weight: float = 1.0
    ) -> None:
        """``weight`` x the z_t / w_t source for several (t_i, P_i) at once: row i of ``out``.

        ``t`` and ``P`` have shape (B,), ``out`` (B, N+1) (the plant evaluates its sources
        in blocks of steps). Upper nodes: one value per row; lower nodes: the
        angle-addition product described in ``__init__`` (relative difference from a direct
        evaluation of ``eq:fxt`` below 1e-15 |theta|, tested).
        """
        if not self.config.enabled:
            out.fill(0.0)
            return
        nu = self._n_upper
        phase = self.config.phase
        theta = self._omega * P * t
        scale = weight * self._amp * P * P
        out[:, :nu] = (scale * np.cos(theta + phase))[:, None]
        if self._n_lower == 0:
            return
        psi = theta * self._beta
        rows = t.shape[0]
        n_blocks = self._a_index.shape[0]
        alpha = self._a_index[None, :] * (-psi)[:, None]
        alpha += (theta * self._pr0 + phase)[:, None]
        ang_b = self._b_index[None, :] * psi[:, None]
        trig_a = np.empty((rows, n_blocks, 2))
        np.cos(alpha, out=trig_a[:, :, 0])
        np.sin(alpha, out=trig_a[:, :, 1])
        trig_a *= scale[:, None, None]
        trig_b = np.empty((rows, 2, TRIG_BLOCK))
        np.cos(ang_b, out=trig_b[:, 0])
        np.sin(ang_b, out=trig_b[:, 1])
        block = np.matmul(trig_a, trig_b).reshape(rows, -1)
        np.multiply(block[:, : self._n_lower], self._lower_profile2, out=out[:, nu:])

    def cable_source(self, t: float, P: float) -> FloatArray:
        """The z_t / w_t source on the nodes (N+1,), units of z per second."""
        out = np.empty(self.n_cells + 1)
        self.cable_source_into(t, P, out)
        return out

    def payload_input(self, P: float) -> float:
        """The Y' input (scaled f_L) for surface current P."""
        if not self.config.enabled:
            return 0.0
        P_bottom = self._bottom * P
        return self._payload_factor * abs(P_bottom) * P_bottom
