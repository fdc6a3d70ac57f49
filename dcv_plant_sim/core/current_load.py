"""The current of ``current.*`` on the linear plant: Morison drag linearised about it.

On a cable element of diameter D (``hydro.cable_diameter``, 0: R_D) with lateral velocity
u_t in a current v_c(d, t) = s(t) phi(d) (cos th, sin th, 0) (surface speed s with its
ramp, profile phi, heading th = ``current.direction``), the normal Morison drag per unit
length is f = 1/2 rho_s Cd_n D |v_r| v_r, v_r = v_c - u_t e_x (the cable is vertical, so
the horizontal plane is its normal plane). Its lateral component, to first order in u_t
about u_t = 0 (with V = |s| phi, V_x = s phi cos th, d|v_r|/du_t = -V_x / V)::

    f_x = 1/2 rho_s Cd_n D V V_x  -  1/2 rho_s Cd_n D V (1 + cos^2 th) u_t + O(u_t^2)
        = f_c(d, t)               -  d_w(d, t) u_t

a constant load f_c = 1/2 rho_s Cd_n D phi^2 s |s| cos th (N/m) and a linear damping
d_w = 1/2 rho_s Cd_n D phi |s| (1 + cos^2 th) (N s/m^2; rho_s Cd_n D |v_c| in the control
plane). The payload the same with Cd_n D -> Cd D_c h_c (``hydro.payload_cd``, its
broadside area) at its depth L: F_c (N) and d_p (N s/m). In the plant's equations
(``dcv_plant_sim/core/plant.py``)::

    rho_lat u_tt = T0 u_xx - (d_c + d_w) u_t + f_c,   M_lat bL'' = ... - (d_L + d_p) bL' + F_c

The damping's reference part, d_w at t = 0 averaged over the cable (trapezoid; exactly
its value for the uniform profile) and d_p at t = 0, joins d_c and d_L in the
characteristic scheme (exact); the rest, d_w - its reference (a profile, a ramp), acts as
an explicit source -(d_w - ref) u_t / rho_lat from the state at t_k, the load as the
source f_c / rho_lat (both the z_t and w_t source of the scheme), the payload's as the Y'
input (F_c - (d_p - ref) Y) / M_lat. At the static equilibrium u_t = 0 the linearisation
is exact: the settled offset is the taut string's deflection under the full drag.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import Scenario
from dcv_control.core.model import PhysicalParameters
from dcv_plant_sim.core.current import current_profile, current_speed

__all__ = ["CurrentLoad"]

FloatArray = NDArray[np.float64]


class CurrentLoad:
    """The linearised drag of the scenario's current on the nodes x_j = j L / N.

    Parameters
    ----------
    scenario : the plant's scenario (``current.*``, ``hydro.*``, Table 1).
    n_cells : N, the plant's cells.

    Attributes
    ----------
    cable_damping_ref : the reference d_w (N s/m^2) added to d_c in the scheme.
    payload_damping_ref : the reference d_p (N s/m) added to d_L.
    varying : whether d_w or d_p departs from its reference (a profile or a ramp): the
        explicit damping source is then evaluated each step.
    steady : whether the load is constant in time (no ramp).
    """

    def __init__(self, scenario: Scenario, n_cells: int) -> None:
        ph, hy, cu = scenario.physical, scenario.hydro, scenario.current
        self.scenario = scenario
        diameter = hy.cable_diameter if hy.cable_diameter > 0.0 else ph.R_D
        self.depth = np.linspace(0.0, ph.L, int(n_cells) + 1)
        self.profile = np.asarray(current_profile(scenario, self.depth), dtype=np.float64)
        heading = math.radians(cu.direction)
        cos_th = math.cos(heading)
        self._rho = ph.lateral_density
        self._mass = ph.payload_inertia
        half_cable = 0.5 * ph.rho_s * hy.cable_cd_normal * diameter
        half_payload = 0.5 * ph.rho_s * hy.payload_cd * ph.D_c * ph.h_c
        # per |s| s: the load's node values and the payload's; per |s|: the dampings
        self._load_shape = half_cable * cos_th * self.profile**2
        self._payload_load = half_payload * cos_th * float(self.profile[-1]) ** 2
        self._damp_shape = half_cable * (1.0 + cos_th**2) * self.profile
        self._payload_damp = half_payload * (1.0 + cos_th**2) * float(self.profile[-1])
        self.steady = not (cu.ramp_time > 0.0 and cu.ramp_to != cu.speed)
        s0 = abs(current_speed(scenario, 0.0)[0])
        d0 = s0 * self._damp_shape
        uniform = bool(np.all(d0 == d0[0]))
        self.cable_damping_ref = float(d0[0]) if uniform else _trapezoid_mean(d0)
        self.payload_damping_ref = s0 * self._payload_damp
        self.varying = not (uniform and self.steady)
        self._row = np.empty_like(self.depth)

    def damped(self, phys: PhysicalParameters) -> PhysicalParameters:
        """``phys`` with the reference dampings added to d_c and d_L (the scheme's)."""
        return replace(
            phys, d_c=phys.d_c + self.cable_damping_ref, d_L=phys.d_L + self.payload_damping_ref
        )

    def cable_damping(self, t: float) -> FloatArray:
        """d_w on the nodes at ``t`` (N s/m^2)."""
        return abs(current_speed(self.scenario, t)[0]) * self._damp_shape

    def payload_damping(self, t: float) -> float:
        """d_p at ``t`` (N s/m)."""
        return abs(current_speed(self.scenario, t)[0]) * self._payload_damp

    def cable_load(self, t: float) -> FloatArray:
        """f_c on the nodes at ``t`` (N/m)."""
        s = current_speed(self.scenario, t)[0]
        return s * abs(s) * self._load_shape

    def payload_load(self, t: float) -> float:
        """F_c at ``t`` (N)."""
        s = current_speed(self.scenario, t)[0]
        return s * abs(s) * self._payload_load

    def cable_source_into(
        self, t: float, ut: FloatArray, out: FloatArray, weight: float = 1.0
    ) -> None:
        """``out`` = ``weight`` (f_c - (d_w - ref) u_t) / rho_lat on the nodes at ``t``
        (m/s^2 times ``weight``), ``ut`` the nodes' lateral velocity (m/s)."""
        s = current_speed(self.scenario, t)[0]
        np.multiply(self._load_shape, (weight / self._rho) * s * abs(s), out=out)
        if self.varying:
            row = self._row
            np.multiply(self._damp_shape, abs(s), out=row)
            row -= self.cable_damping_ref
            row *= ut
            out -= (weight / self._rho) * row

    def payload_input(self, t: float, Y: float) -> float:
        """The Y' input (F_c - (d_p - ref) Y) / M_lat at ``t`` (m/s^2), Y (m/s)."""
        s = current_speed(self.scenario, t)[0]
        extra = abs(s) * self._payload_damp - self.payload_damping_ref
        return (s * abs(s) * self._payload_load - extra * Y) / self._mass


def _trapezoid_mean(values: FloatArray) -> float:
    """Mean over equally spaced nodes by the trapezoid rule."""
    n = values.size - 1
    return float((np.sum(values) - 0.5 * (values[0] + values[-1])) / n)
