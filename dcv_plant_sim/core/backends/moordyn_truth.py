"""The truth of the MoorDyn plant at its node time (:class:`MoorDynTruth`).

Crane and payload from the package's ODEs; the cable's Riemann variables on the line's
nodes from their lateral velocities and slopes, z = u_t - c u_x, w = u_t + c u_x, with
the model's wave speed c (u_x by second-order differences in depth below the crane), so
they are comparable with the design model's; the cable energy in the model's measure,
(rho/4) int (z^2 + w^2) dx. Read once per step (cached until the plant steps).

Nothing here imports ROS.
"""

from __future__ import annotations

from typing import Any

import cmoordyn  # type: ignore[import-not-found]
import numpy as np
from numpy.typing import NDArray

__all__ = ["MoorDynTruth"]

FloatArray = NDArray[np.float64]


class MoorDynTruth:
    """The :class:`~dcv_plant_sim.core.backends.base.TruthView` of a MoorDyn plant."""

    def __init__(self, plant: Any) -> None:
        """``plant``: the :class:`~dcv_plant_sim.core.backends.moordyn_plant.MoorDynPlant`
        (its crane and payload state, its MoorDyn line)."""
        self._plant = plant
        self._c = plant.model.constants.wave_speed
        self._rho = plant.scenario.physical.rho
        self._nodes: tuple[FloatArray, FloatArray, FloatArray] | None = None

    def invalidate(self) -> None:
        """The plant stepped: read the nodes again when asked."""
        self._nodes = None

    def nodes(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Depth below the crane (m), lateral displacement (m) and velocity (m/s) of the
        line's nodes 0..N (0 = the crane)."""
        if self._nodes is None:
            p = self._plant
            n = p.setup.segments
            pos = np.array([cmoordyn.line_get_node_pos(p.line, i) for i in range(n + 1)])
            vel = np.array([cmoordyn.line_get_node_vel(p.line, i) for i in range(n + 1)])
            depth = pos[0, 2] - pos[:, 2]
            self._nodes = (depth, pos[:, 0], vel[:, 0])
        return self._nodes

    def tension(self) -> FloatArray:
        """Tension at the line's nodes (N), from the crane down."""

        p = self._plant
        n = p.setup.segments
        ten = np.array([cmoordyn.line_get_node_ten(p.line, i) for i in range(n + 1)])
        return np.asarray(np.linalg.norm(ten, axis=1))

    def _riemann(self) -> tuple[FloatArray, FloatArray]:
        depth, u, ut = self.nodes()
        ux = np.gradient(u, depth, edge_order=2)
        return ut - self._c * ux, ut + self._c * ux

    @property
    def t(self) -> float:
        return float(self._plant.t)

    @property
    def X(self) -> float:
        return float(self._plant._X)

    @property
    def Y(self) -> float:
        return float(self._plant._q[0])

    @property
    def b0(self) -> float:
        return float(self._plant._b0)

    @property
    def b_L(self) -> float:
        return float(self._plant._p[0])

    @property
    def payload_acceleration(self) -> float:
        return float(self._plant._accel)

    @property
    def z(self) -> FloatArray:
        return self._riemann()[0]

    @property
    def w(self) -> FloatArray:
        return self._riemann()[1]

    def cable_energy(self) -> float:
        """(rho/4) int_0^L (z^2 + w^2) dx (J), trapezoid over the nodes' depths."""
        depth = self.nodes()[0]
        z, w = self._riemann()
        s = z * z + w * w
        return float(0.25 * self._rho * np.sum(0.5 * (s[1:] + s[:-1]) * np.diff(depth)))
