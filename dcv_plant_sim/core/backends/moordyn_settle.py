"""``initial.settled``: the MoorDyn plant's static equilibrium in its current, cached.

MoorDyn's own initial-condition solve ignores currents, so the equilibrium is found in
two steps, in the scenario's current (its speed at t = 0; a later ramp is the scenario's,
not the equilibrium's):

1. a trim solve (:func:`trim_shape`): the lumped-mass line at rest marched node by node
   from the payload up, with MoorDyn's own node loads (weight and buoyancy of half a
   segment on each side, Morison drag of the current normal and tangential to the node's
   tangent), each segment along its tension and stretched by it; the payload's net weight
   and drag start the march; repeated with the depths it found (the current depends on
   depth);
2. a damped settling run on MoorDyn from that shape (``SETTLE_S`` seconds: the crane
   held at 0 by a stiff PD force, 2 rad/s; the payload's d_L set to the critical damping
   of its pendulum mode; the equilibrium depends on neither), which removes what the
   trim's approximations (its tangent at the node) leave.

The nodes' positions and velocities at the end are the equilibrium; the MoorDyn plant
shifts them laterally so that the payload is over its target ``initial.bL`` (the crane
upstream by the offset).

Cached on disk (``dcv_control.core.design_cache``, kind ``moordyn-settled``) by every
value the equilibrium depends on: Table 1, ``hydro.*``, ``moordyn.*``, the current's
speed, heading and profile, the model step.

Nothing here imports ROS.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import fields, replace
from typing import Any

import cmoordyn  # type: ignore[import-not-found]
import numpy as np

from dcv_control.core import design_cache
from dcv_control.core.config import Scenario
from dcv_plant_sim.core.backends.moordyn_model import CableSetup, current_velocity

__all__ = ["SETTLE_S", "settled_state", "trim_shape"]

#: Length of the settling run after the trim (s).
SETTLE_S = 30.0
#: Bump when the settling procedure changes: older cache entries are then not used.
_VERSION = 3


def _parts(model: Scenario, scenario: Scenario) -> tuple[Any, ...]:
    cur = replace(scenario.current, ramp_to=0.0, ramp_start=0.0, ramp_time=0.0)
    values: list[Any] = [_VERSION, float(model.grid.dt)]
    for cfg in (scenario.physical, scenario.hydro, scenario.moordyn, cur):
        values += [getattr(cfg, f.name) for f in fields(cfg)]
    return tuple(values)


def settled_state(
    model: Scenario, scenario: Scenario, backend: Callable[..., Any]
) -> dict[str, np.ndarray]:
    """``pos``, ``vel`` (N + 1, 3) of the line's nodes in equilibrium, the crane at x = 0
    (node 0), the payload at node N; ``backend(model, scenario)`` builds the settling
    plant (the MoorDyn plant's class)."""

    def build() -> dict[str, np.ndarray]:
        return _settle(model, scenario, backend)

    return dict(design_cache.cached_arrays("moordyn-settled", _parts(model, scenario), build))


def _settle(
    model: Scenario, scenario: Scenario, backend: Callable[..., Any]
) -> dict[str, np.ndarray]:
    ph = scenario.physical
    volume = math.pi / 4.0 * ph.D_c**2 * ph.h_c
    mass = ph.ML + scenario.hydro.payload_ca * ph.rho_s * volume
    d_crit = 2.0 * math.sqrt(scenario.constants.T0 / ph.L * mass)
    init = replace(
        scenario.initial, settled=False, z_amplitude=0.0, w_amplitude=0.0, b0=0.0, bL=0.0
    )
    cur = replace(scenario.current, ramp_time=0.0)
    damped = replace(ph, d_L=d_crit)
    trim = trim_shape(replace(scenario, current=cur))
    zero = np.zeros_like(trim)
    plant = backend(
        model, replace(scenario, initial=init, current=cur, physical=damped), nodes=(trim, zero)
    )
    kp, kd = 4.0 * ph.M0, 3.6 * ph.M0
    try:
        for _ in range(round(SETTLE_S / plant.dt)):
            truth = plant.truth
            plant.step(-kp * truth.b0 - kd * truth.X)
        n = plant.setup.segments + 1
        pos = np.array([cmoordyn.line_get_node_pos(plant.line, i) for i in range(n)])
        vel = np.array([cmoordyn.line_get_node_vel(plant.line, i) for i in range(n)])
    finally:
        plant.close()
    return {"pos": pos, "vel": vel}


def _node_loads(
    scenario: Scenario, setup: CableSetup, depth: float, length: float, q: np.ndarray
) -> np.ndarray:
    """Weight and buoyancy (-wet_weight per length, up for a light cable) and the current's drag
    on a node at rest (N): ``length`` of
    unstretched line around it, tangent ``q``."""
    hy, rho_w = scenario.hydro, scenario.physical.rho_s
    u = current_velocity(scenario, np.array([depth]), 0.0)[0][0]
    vq = float(u @ q) * q
    vp = u - vq
    shared = 0.5 * rho_w * setup.diameter * length
    drag = shared * hy.cable_cd_normal * float(np.linalg.norm(vp)) * vp
    drag += shared * hy.cable_cd_tangential * math.pi * float(np.linalg.norm(vq)) * vq
    return np.asarray(drag + np.array([0.0, 0.0, -setup.wet_weight * length]))


def _march(scenario: Scenario, setup: CableSetup, depths: np.ndarray) -> np.ndarray:
    """Node positions (N + 1, 3) from the payload (node N at the origin) up, the loads
    evaluated at ``depths`` (m below the surface)."""
    n, l0 = setup.segments, setup.unstretched / setup.segments
    ph, rho_w = scenario.physical, scenario.physical.rho_s
    u_p = current_velocity(scenario, np.array([depths[-1]]), 0.0)[0][0]
    payload = 0.5 * rho_w * setup.payload_cda * float(np.linalg.norm(u_p)) * u_p
    payload[2] -= setup.payload_net_weight
    pos = np.zeros((n + 1, 3))
    up = np.array([0.0, 0.0, 1.0])
    # the bottom segment's tension (towards node N - 1) balances the payload and node N
    T = -(payload + _node_loads(scenario, setup, depths[-1], 0.5 * l0, up))
    for i in range(n - 1, -1, -1):
        e = T / float(np.linalg.norm(T))
        pos[i] = pos[i + 1] + e * l0 * (1.0 + float(np.linalg.norm(T)) / setup.EA)
        if i == 0:
            break
        e_up = e
        for _ in range(3):  # the node's tangent needs the segment above: a fixed point
            q = (e + e_up) / float(np.linalg.norm(e + e_up))
            T_up = T - _node_loads(scenario, setup, depths[i], l0, q)
            e_up = T_up / float(np.linalg.norm(T_up))
        T = T_up
    _ = ph
    return pos


def trim_shape(scenario: Scenario) -> np.ndarray:
    """The line's static shape in the current at rest (N + 1, 3), node 0 (the crane) at
    the origin: the march of the module docstring, three passes."""
    setup = CableSetup.from_scenario(scenario)
    depths = setup.node_depths()
    for _ in range(3):
        pos = _march(scenario, setup, depths)
        pos -= pos[0]
        depths = -pos[:, 2]
    return pos
