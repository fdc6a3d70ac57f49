"""The MoorDyn plant's physical set-up from a scenario, without MoorDyn itself.

What :class:`~dcv_plant_sim.core.backends.moordyn_plant.MoorDynPlant` hands to MoorDyn
and integrates beside it, computed from the scenario's Table 1 (``model.*``), ``hydro.*``,
``moordyn.*`` and ``current.*``:

- :class:`CableSetup`: the line's properties (EA = E pi R_D^2 / 4 from Table 1, mass per
  length rho, the volume-equivalent diameter of ``hydro.cable_diameter`` (0: R_D) for
  buoyancy, drag and added mass), its unstretched length (the hanging line, stretched by
  its own tension, is L long in still water), the payload's mass, volume, drag area
  D_c h_c and added mass;
- :func:`input_file_text`: the MoorDyn v2 input file (one line between two coupled
  points: the crane at the surface, the payload at depth L);
- :func:`current_velocity`: the current at a depth and time (profile, heading, ramp;
  from :mod:`dcv_plant_sim.core.current`, re-exported);
- :func:`initial_lateral_state`: the paper's initial data (z, w) mapped onto the nodes.

Nothing here imports MoorDyn or ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.config import Scenario
from dcv_control.core.model import ModelError
from dcv_plant_sim.core.current import current_speed, current_velocity

__all__ = [
    "CableSetup",
    "MoorDynSetupError",
    "current_speed",
    "current_velocity",
    "initial_lateral_state",
    "input_file_text",
]

FloatArray = NDArray[np.float64]


class MoorDynSetupError(ModelError):
    """A MoorDyn-plant parameter is outside what the line model allows."""


@dataclass(frozen=True)
class CableSetup:
    """The line, the payload and the water of the MoorDyn plant (SI units).

    Attributes
    ----------
    L : still-water length of the hanging cable (m; model.L).
    diameter : volume-equivalent diameter (m).  area : pi diameter^2 / 4 (m^2).
    rho : cable mass per length (kg/m).  EA : axial stiffness (N).
    wet_weight : (rho - rho_s area) g per unstretched length (N/m; < 0 floats).
    segments : line segments N.  unstretched : unstretched length (m).
    payload_net_weight : ML g - rho_s V g (N): the tension at the payload.
    payload_mass : ML + Ca rho_s V (kg): the payload's inertia with added mass.
    payload_volume : pi/4 D_c^2 h_c (m^3).  payload_cda : Cd D_c h_c (m^2).
    """

    L: float
    diameter: float
    area: float
    rho: float
    EA: float
    wet_weight: float
    segments: int
    unstretched: float
    payload_net_weight: float
    payload_mass: float
    payload_volume: float
    payload_cda: float

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> CableSetup:
        """The set-up of ``scenario`` (MoorDynSetupError naming a parameter out of range)."""
        ph, hy, md = scenario.physical, scenario.hydro, scenario.moordyn
        diameter = hy.cable_diameter if hy.cable_diameter > 0.0 else ph.R_D
        area = math.pi * diameter**2 / 4.0
        EA = ph.E * math.pi * ph.R_D**2 / 4.0
        volume = math.pi / 4.0 * ph.D_c**2 * ph.h_c
        net = ph.ML * ph.g - ph.rho_s * volume * ph.g
        wet = (ph.rho - ph.rho_s * area) * ph.g
        if net <= 0.0:
            raise MoorDynSetupError(
                f"model.ML = {ph.ML:g} kg: the payload floats (net weight {net:.6g} N)"
            )
        if net + min(wet, 0.0) * ph.L <= 0.0:
            raise MoorDynSetupError(
                f"hydro.cable_diameter = {diameter:g} m: the cable's buoyancy "
                f"{-wet * ph.L:.6g} N exceeds the payload's net weight {net:.6g} N (no tension "
                "at the crane)"
            )
        unstretched = _unstretched_length(ph.L, EA, net, wet, md.segments)
        return cls(
            L=ph.L,
            diameter=diameter,
            area=area,
            rho=ph.rho,
            EA=EA,
            wet_weight=wet,
            segments=int(md.segments),
            unstretched=unstretched,
            payload_net_weight=net,
            payload_mass=ph.ML + hy.payload_ca * ph.rho_s * volume,
            payload_volume=volume,
            payload_cda=hy.payload_cd * ph.D_c * ph.h_c,
        )

    def segment_tensions(self) -> FloatArray:
        """Still-water tension of each segment (N), from the top (crane) down."""
        l0 = self.unstretched / self.segments
        # node weights lumped as MoorDyn does: half a segment at each end node
        below = np.arange(self.segments)[::-1] + 0.5  # segments' mid-points above the payload
        return np.asarray(self.payload_net_weight + self.wet_weight * l0 * below, dtype=float)

    def node_depths(self) -> FloatArray:
        """Still-water depth of the nodes 0..N below the crane (m; the last is L)."""
        l0 = self.unstretched / self.segments
        stretched = l0 * (1.0 + self.segment_tensions() / self.EA)
        return np.concatenate(([0.0], np.cumsum(stretched)))


def _unstretched_length(L: float, EA: float, net: float, wet: float, segments: int) -> float:
    """The unstretched length whose hanging line, stretched by its still-water tension, is
    ``L`` long (fixed point; the stretch is ~1e-2 L)."""
    l0 = L / segments
    for _ in range(50):
        below = np.arange(segments) + 0.5
        tension = net + wet * l0 * below
        new = L / float(np.sum(1.0 + tension / EA))
        if abs(new - l0) <= 1e-13 * L:
            l0 = new
            break
        l0 = new
    return l0 * segments


def input_file_text(scenario: Scenario, setup: CableSetup, dt_moordyn: float) -> str:
    """The MoorDyn v2 input file: the line between two coupled points (crane = point 1 at
    the surface, payload = point 2 at depth L), external water kinematics (the current).

    No initial-condition solve (``TmaxIC`` 0: :func:`set_line_state` sets the nodes), but
    through the dynamic solver (``ICgenDynamic`` 1, drag scale ``CdScaleIC`` 1, so the
    drag is exactly the given one): only that path sets the line's own time before the
    first step. The static path leaves it uninitialised, and MoorDyn's ``Serialize``
    never returns if the word happens to hold an infinite double."""
    ph, hy, md = scenario.physical, scenario.hydro, scenario.moordyn
    depth = 10.0 * setup.L  # no seabed contact
    return f"""--------------------- MoorDyn Input File ------------------------------------
dcv_crane: crane - cable - payload (sim.plant moordyn)
---------------------- LINE TYPES -----------------------------------
TypeName  Diam  Mass/m  EA  BA/-zeta  EI  Cd  Ca  CdAx  CaAx
(name)  (m)  (kg/m)  (N)  (N-s/-)  (N-m^2)  (-)  (-)  (-)  (-)
cable  {setup.diameter!r}  {setup.rho!r}  {setup.EA!r}  {-md.axial_damping!r}  0.0  \
{hy.cable_cd_normal!r}  {hy.cable_ca_normal!r}  {hy.cable_cd_tangential!r}  \
{hy.cable_ca_tangential!r}
---------------------- POINTS ---------------------------------------
ID  Attachment  X  Y  Z  Mass  Volume  CdA  Ca
(#)  (word/ID)  (m)  (m)  (m)  (kg)  (m^3)  (m^2)  (-)
1  Coupled  0.0  0.0  0.0  0.0  0.0  0.0  0.0
2  Coupled  0.0  0.0  {-setup.L!r}  0.0  0.0  0.0  0.0
---------------------- LINES ----------------------------------------
ID  LineType  AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)  (name)  (ID)  (ID)  (m)  (-)  (-)
1  cable  1  2  {setup.unstretched!r}  {setup.segments}  -
---------------------- OPTIONS -----------------------------------------
{dt_moordyn!r}  dtM
{ph.g!r}  g
{ph.rho_s!r}  rho
{depth!r}  WtrDpth
1  WaveKin
0.0  TmaxIC
1  ICgenDynamic
1.0  CdScaleIC
0  writeLog
1  disableOutput
1  disableOutTime
--------------------- need this line ------------------
"""


def initial_lateral_state(
    scenario: Scenario, depth: FloatArray
) -> tuple[FloatArray, FloatArray, float, float]:
    """The paper's initial data on nodes at ``depth`` (m below the crane, 0 .. L).

    Returns the lateral displacement u (m) and velocity u_t (m/s) at the nodes and the
    crane and payload velocities X(0), Y(0) (m/s). u_t = (z + w) / 2 exactly; the slope
    u_x = (w - z) / (2 c) up to a constant, chosen so that u(0) = b0(0) and u(L) = b_L(0)
    (the paper's data state z, w and b0 = b_L = 0, which fix the slope only up to that).
    """
    from dcv_plant_sim.core.plant import paper_initial_state

    state = paper_initial_state(scenario)
    c = scenario.constants.wave_speed
    L = scenario.physical.L
    x = np.linspace(0.0, L, state.z.size)
    ut = 0.5 * (state.z + state.w)
    ux = (state.w - state.z) / (2.0 * c)
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (ux[1:] + ux[:-1]) * np.diff(x))))
    s = x / L
    b0, bL = scenario.initial.b0, scenario.initial.bL
    u = b0 + (bL - b0) * s + integral - s * integral[-1]
    d = np.clip(np.asarray(depth, dtype=float), 0.0, L)
    return np.interp(d, x, u), np.interp(d, x, ut), float(state.X), float(state.Y)
