"""The truth of the MoorDyn plant at its node time (:class:`MoorDynTruth`).

Crane and payload from the package's ODEs; the cable's Riemann variables on the line's
nodes from their lateral velocities and slopes, z = u_t - c u_x, w = u_t + c u_x, with
the model's wave speed c (u_x by second-order differences in depth below the crane), so
they are comparable with the design model's; the cable energy in the model's measure,
(rho/4) int (z^2 + w^2) dx. Read once per step (cached until the plant steps).

Nothing here imports ROS.
"""

from __future__ import annotations

import operator
from typing import Any

import cmoordyn  # type: ignore[import-not-found]
import numpy as np
from numpy.typing import NDArray

__all__ = ["MoorDynTruth"]

FloatArray = NDArray[np.float64]
_first = operator.itemgetter(0)


def _slope_matrix(depth: FloatArray) -> FloatArray:
    """The matrix D of the second-order derivative on the nodes ``depth``
    (``numpy.gradient(u, depth, edge_order=2) = D u``)."""
    n = depth.size
    D = np.zeros((n, n))
    h = np.diff(depth)
    for i in range(1, n - 1):
        hm, hp = h[i - 1], h[i]
        D[i, i - 1 : i + 2] = (-hp / (hm * (hm + hp)), (hp - hm) / (hm * hp), hm / (hp * (hm + hp)))
    h0, h1 = h[0], h[1]
    D[0, :3] = (-(2 * h0 + h1) / (h0 * (h0 + h1)), (h0 + h1) / (h0 * h1), -h0 / (h1 * (h0 + h1)))
    g0, g1 = h[-1], h[-2]
    D[-1, -3:] = (g0 / (g1 * (g0 + g1)), -(g0 + g1) / (g0 * g1), (2 * g0 + g1) / (g0 * (g0 + g1)))
    return D


class MoorDynTruth:
    """The :class:`~dcv_plant_sim.core.backends.base.TruthView` of a MoorDyn plant.

    u_x on the still-water node depths (the nodes' depths change only to second order in
    the cable's angle); node reads and z, w cached until the plant steps.
    """

    def __init__(self, plant: Any) -> None:
        """``plant``: the :class:`~dcv_plant_sim.core.backends.moordyn_plant.MoorDynPlant`
        (its crane and payload state, its MoorDyn line)."""
        self._plant = plant
        self._c = plant.model.constants.wave_speed
        self._rho = plant.scenario.physical.rho
        self._n = plant.setup.segments + 1
        self._depth = plant.setup.node_depths()
        self._lines = [plant.line] * self._n  # the getters' arguments, built once
        self._index = range(self._n)
        # u_x = D u: second order inside (numpy.gradient's stencil), one-sided at the ends
        self._D = _slope_matrix(self._depth)
        # trapezoid weights of the cable energy over the nodes' depths
        h = np.diff(self._depth)
        self._trap = np.concatenate(([0.5 * h[0]], 0.5 * (h[:-1] + h[1:]), [0.5 * h[-1]]))
        self._zw: tuple[FloatArray, FloatArray] | None = None
        self._energy = 0.0
        self._bulk = self._bulk_positions()

    def invalidate(self) -> None:
        """The plant stepped: read the nodes again when asked."""
        self._zw = None

    def nodes(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Still-water depth below the crane (m), lateral displacement (m) and velocity
        (m/s) of the line's nodes 0..N (0 = the crane)."""
        n, lines, index = self._n, self._lines, self._index
        if self._bulk:
            u = np.asarray(cmoordyn.ext_wave_coords(self._plant.system)[: 3 * n : 3])
        else:
            u = np.fromiter(map(_first, map(cmoordyn.line_get_node_pos, lines, index)), float, n)
        ut = np.fromiter(map(_first, map(cmoordyn.line_get_node_vel, lines, index)), float, n)
        return self._depth, u, ut

    def _bulk_positions(self) -> bool:
        """Whether MoorDyn's water-kinematics points start with the line's nodes 0..N (one
        call reads their positions); checked against the node getters once."""
        n = self._n
        line = self._plant.line
        coords = np.asarray(cmoordyn.ext_wave_coords(self._plant.system), dtype=float)
        if coords.size < 3 * n:
            return False
        nodes = np.array([cmoordyn.line_get_node_pos(line, i) for i in range(n)])
        return bool(np.array_equal(coords[: 3 * n].reshape(n, 3), nodes))

    def tension(self) -> FloatArray:
        """Tension at the line's nodes (N), from the crane down."""
        p = self._plant
        ten = np.array([cmoordyn.line_get_node_ten(p.line, i) for i in range(self._n)])
        return np.asarray(np.linalg.norm(ten, axis=1))

    def tension_profile(self) -> tuple[FloatArray, FloatArray]:
        """The nodes' still-water depth below the crane (m) and their tension (N)."""
        return self._depth, self.tension()

    def _riemann(self) -> tuple[FloatArray, FloatArray]:
        if self._zw is None:
            _, u, ut = self.nodes()
            cux = self._c * (self._D @ u)
            self._zw = (ut - cux, ut + cux)
            # z^2 + w^2 = 2 (u_t^2 + (c u_x)^2): the energy from the same step's reads
            self._energy = 0.5 * self._rho * float(np.dot(ut * ut + cux * cux, self._trap))
        return self._zw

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
        self._riemann()
        return self._energy
