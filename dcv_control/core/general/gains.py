"""Gains L0, L1, F0, F1 of a general system by pole placement (``eq:barA0``-``eq:bA1``).

``Abar1 = A1 - e^{tau A1} L1 C1 e^{-tau A1} = e^{tau A1} (A1 - L1 C1) e^{-tau A1}`` has the
eigenvalues of ``A1 - L1 C1``, so L1 is placed on the pair (A1^T, C1^T) like L0 on
(A0^T, C0^T); F0, F1 on (A0, B0), (A1, B1). The result is a
:class:`dcv_control.core.model.Gains` (L0 (n, 1), L1 (m, 1), F0 (1, n), F1 (1, m)) and is
checked by :func:`dcv_control.core.model.design_matrices`. Nothing here imports ROS.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.signal

from dcv_control.core.general.system import FloatArray, GeneralSystem
from dcv_control.core.model import GainError, Gains, design_matrices

__all__ = ["place_gain", "place_gains"]


def place_gain(a: FloatArray, b: FloatArray, poles: Sequence[float], name: str) -> FloatArray:
    """K (1, k) with eig(a - b K) = poles, for a (k, k) and b (k, 1).

    Raises
    ------
    GainError
        If the number of poles is not k, a pole is not real and negative, or the placement
        fails (the pair is not controllable), naming the gain.
    """
    k = a.shape[0]
    if len(poles) != k:
        raise GainError(f"{name}: {len(poles)} poles given, the state has dimension {k}")
    if not all(np.isfinite(p) and p < 0.0 for p in poles):
        raise GainError(f"{name}: poles {list(poles)} must be real, finite and negative")
    if k == 1:  # place_poles needs distinct poles; the scalar case in closed form
        return np.array([[(a[0, 0] - poles[0]) / b[0, 0]]])
    try:
        res = scipy.signal.place_poles(a, b, np.asarray(poles, dtype=np.float64))
    except ValueError as exc:
        raise GainError(f"{name}: pole placement failed ({exc})") from exc
    return np.asarray(res.gain_matrix, dtype=np.float64).reshape(1, k)


def place_gains(
    system: GeneralSystem,
    observer_poles: tuple[Sequence[float], Sequence[float]],
    controller_poles: tuple[Sequence[float], Sequence[float]],
) -> Gains:
    """L0, L1 from the observer poles (of Abar0, Abar1), F0, F1 from the controller poles
    (of Ahat0, Ahat1); each pole list has the dimension of its ODE.

    Raises
    ------
    GainError
        See :func:`place_gain`; and if a resulting matrix is not Hurwitz.
    """
    s = system
    L0 = place_gain(s.A0.T, s.C0.T, observer_poles[0], "L0").T
    L1 = place_gain(s.A1.T, s.C1.T, observer_poles[1], "L1").T
    F0 = place_gain(s.A0, s.B0, controller_poles[0], "F0")
    F1 = place_gain(s.A1, s.B1, controller_poles[1], "F1")
    gains = Gains(L0=L0, L1=L1, F0=F0, F1=F1)
    design_matrices(s.sandwiched(), gains)
    return gains
