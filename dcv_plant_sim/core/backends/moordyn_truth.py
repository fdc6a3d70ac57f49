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


def _slope_weights(depth: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Weights (a, b, c) of the second-order derivative on the nodes ``depth``:
    u_x[i] = a[i] u[i-1] + b[i] u[i] + c[i] u[i+1] in the interior, and the one-sided
    second-order stencils at the ends (``numpy.gradient(..., edge_order=2)``)."""
    n = depth.size
    a, b, c = np.zeros(n), np.zeros(n), np.zeros(n)
    h = np.diff(depth)
    hm, hp = h[:-1], h[1:]
    a[1:-1] = -hp / (hm * (hm + hp))
    b[1:-1] = (hp - hm) / (hm * hp)
    c[1:-1] = hm / (hp * (hm + hp))
    return a, b, c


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
        self._w3 = _slope_weights(self._depth)
        d = self._depth
        h0, h1 = d[1] - d[0], d[2] - d[1]
        self._start = (
            -(2 * h0 + h1) / (h0 * (h0 + h1)),
            (h0 + h1) / (h0 * h1),
            -h0 / (h1 * (h0 + h1)),
        )
        g0, g1 = d[-1] - d[-2], d[-2] - d[-3]
        self._end = (
            g0 / (g1 * (g0 + g1)),
            -(g0 + g1) / (g0 * g1),
            (2 * g0 + g1) / (g0 * (g0 + g1)),
        )
        self._dx = np.diff(d)
        self._zw: tuple[FloatArray, FloatArray] | None = None

    def invalidate(self) -> None:
        """The plant stepped: read the nodes again when asked."""
        self._zw = None

    def nodes(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Still-water depth below the crane (m), lateral displacement (m) and velocity
        (m/s) of the line's nodes 0..N (0 = the crane)."""
        line, n = self._plant.line, self._n
        get_pos, get_vel = cmoordyn.line_get_node_pos, cmoordyn.line_get_node_vel
        u = np.fromiter((get_pos(line, i)[0] for i in range(n)), float, n)
        ut = np.fromiter((get_vel(line, i)[0] for i in range(n)), float, n)
        return self._depth, u, ut

    def tension(self) -> FloatArray:
        """Tension at the line's nodes (N), from the crane down."""
        p = self._plant
        ten = np.array([cmoordyn.line_get_node_ten(p.line, i) for i in range(self._n)])
        return np.asarray(np.linalg.norm(ten, axis=1))

    def _riemann(self) -> tuple[FloatArray, FloatArray]:
        if self._zw is None:
            _, u, ut = self.nodes()
            a, b, c = self._w3
            ux = b * u
            ux[1:-1] += a[1:-1] * u[:-2] + c[1:-1] * u[2:]
            s0, s1, s2 = self._start
            ux[0] = s0 * u[0] + s1 * u[1] + s2 * u[2]
            e0, e1, e2 = self._end
            ux[-1] = e0 * u[-3] + e1 * u[-2] + e2 * u[-1]
            cux = self._c * ux
            self._zw = (ut - cux, ut + cux)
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
        z, w = self._riemann()
        s = z * z + w * w
        return float(0.25 * self._rho * np.dot(0.5 * (s[1:] + s[:-1]), self._dx))
