"""What every plant backend shows of itself: its truth, and its error type."""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.model import ModelError

__all__ = ["PlantBackendError", "TruthView"]

FloatArray = NDArray[np.float64]


class PlantBackendError(ModelError):
    """A plant backend cannot be built or run (unknown name, bad parameter, divergence)."""


class TruthView(Protocol):
    """The plant's truth at its current node time (what the truth topics carry).

    ``t`` (s), crane and payload velocity ``X``, ``Y`` (m/s) and displacement ``b0``,
    ``b_L`` (m), ``payload_acceleration`` (m/s^2), Riemann variables ``z``, ``w`` (m/s,
    shape (N_p + 1,) on the plant's own nodes) and :meth:`cable_energy` (J).
    """

    @property
    def t(self) -> float: ...

    @property
    def X(self) -> float: ...

    @property
    def Y(self) -> float: ...

    @property
    def b0(self) -> float: ...

    @property
    def b_L(self) -> float: ...

    @property
    def payload_acceleration(self) -> float: ...

    @property
    def z(self) -> FloatArray: ...

    @property
    def w(self) -> FloatArray: ...

    def cable_energy(self) -> float: ...
