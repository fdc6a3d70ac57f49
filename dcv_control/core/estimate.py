"""What a control law reads of a state estimate (the observer's, or the plant's own state).

:class:`dcv_control.core.observer.Estimate` satisfies :class:`EstimateLike`; so does the
plant (``dcv_plant_sim.core.plant.Plant``), which is how a law runs on full-state feedback.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["EstimateLike", "FloatArray"]

FloatArray = NDArray[np.float64]


class EstimateLike(Protocol):
    """The state at one node time: crane X (m/s), payload Y (m/s), Riemann variables z, w
    (m/s, shape (N+1,)) and the payload displacement b_L (m)."""

    @property
    def X(self) -> float: ...

    @property
    def Y(self) -> float: ...

    @property
    def z(self) -> FloatArray: ...

    @property
    def w(self) -> FloatArray: ...
