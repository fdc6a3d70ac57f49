"""The state of the discretised sandwiched system and the types of its step's inputs.

:class:`SandwichState` is (X, Y, z, w) at one node time of the characteristic grid
(:mod:`dcv_control.core.discretisation`); :data:`SourceSpec` and :data:`ScalarInput` are the
forms a step's node sources and ODE input rates take; :class:`DiscretisationError` is what
every part of the discretisation raises.

Nothing here imports ROS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dcv_control.core.model import ModelError

__all__ = ["DiscretisationError", "FloatArray", "SandwichState", "ScalarInput", "SourceSpec"]

FloatArray = NDArray[np.float64]
#: A source on the nodes: one (N+1,) array held over the step, or a pair (at t_k, at t_{k+1}).
SourceSpec = FloatArray | tuple[FloatArray, FloatArray] | None
#: A scalar ODE input rate: held over the step, or a pair (at t_k, at t_{k+1}).
ScalarInput = float | tuple[float, float]


class DiscretisationError(ModelError):
    """The system or grid does not fit the characteristic-grid discretisation."""


@dataclass
class SandwichState:
    """State of the discretised sandwiched system at one node time.

    Attributes
    ----------
    X : proximal ODE state (for the DCV: crane velocity, m/s).
    Y : distal ODE state (payload velocity, m/s).
    z : (N+1,) rightward Riemann variable on the nodes x_j = j/N (m/s).
    w : (N+1,) leftward Riemann variable on the nodes (m/s).
    """

    X: float
    Y: float
    z: FloatArray
    w: FloatArray

    def copy(self) -> SandwichState:
        """A deep copy (new z, w arrays)."""
        return SandwichState(X=self.X, Y=self.Y, z=self.z.copy(), w=self.w.copy())
