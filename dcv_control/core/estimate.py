"""What a control law reads of a state estimate (the observer's, or the plant's own state).

:class:`dcv_control.core.observer.Estimate` satisfies :class:`EstimateLike`; so does the
plant (``dcv_plant_sim.core.plant.Plant``), which is how a law runs on full-state feedback.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["EstimateLike", "FloatArray", "ObserverEstimateLike"]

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


class ObserverEstimateLike(EstimateLike, Protocol):
    """An observer's estimate as recorded and sent: also its time t (s), the payload
    displacement b_L^ (m) and the delay line v (m/s^2 x C1, shape (n_delay+1,)).

    :class:`dcv_control.core.observer.Estimate` and
    :class:`dcv_control.io.estimate_msg.WireEstimate` satisfy it."""

    @property
    def t(self) -> float: ...

    @property
    def b_L_hat(self) -> float: ...

    @property
    def v(self) -> FloatArray: ...
