"""No law keeps a clock (issue 25): forces depend on time only through the estimate, the
set point and the law's own state.

- Time shift: every law driven by the same closed loop, its estimates stamped 1000 s
  later, gives the same forces (to 1e-9 of max |U|).
- Rest then move: a run that rests at its set point for K periods before the set point
  moves (``setpoint.move_at``) gives, from the move on, the forces of the run that moves
  at once, K periods later.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from loop_forces import period_forces

from dcv_control.core.config import Scenario, scenario_from_params
from dcv_control.core.laws import law_names
from dcv_control.core.loop import ClosedLoop
from dcv_plant_sim.core.backends import make_plant

SHIFT_S = 1000.0
K_PERIODS = 150
LAWS = list(law_names())
#: The laws with a payload set point (the others rest at zero force throughout).
PLACING = ("positioning", "mpc")


class _Shifted:
    """An estimator whose estimates carry t + SHIFT_S (the clock of a run that began
    1000 s earlier); everything else is the estimator's own."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def update(self, accel: float | None, measurements: Any = ()) -> Any:
        est = self.inner.update(accel, measurements)
        return replace(est, t=est.t + SHIFT_S)

    def advance(self, U: float) -> None:
        self.inner.advance(U)


def _scenario(law: str, **extra: Any) -> Scenario:
    params: dict[str, Any] = {"controller.law": law, "disturbance.enabled": False,
                              "sim.dt": 0.01, "model.payload_sign": "passive"}  # fmt: skip
    return scenario_from_params(params | extra)


def _forces(
    sc: Scenario, seconds: float, *, shifted: bool = False, v0: float | None = None
) -> np.ndarray:
    kw = {} if v0 is None else {"payload_velocity_at_start": v0}
    loop = ClosedLoop.for_law(sc.law, sc.law_context(), **kw)
    if shifted and loop.observer is not None:
        loop.observer = _Shifted(loop.observer)  # type: ignore[assignment]
    return period_forces(loop, make_plant(sc), seconds, sc.grid.dt)


@pytest.mark.parametrize("law", LAWS)
def test_forces_do_not_depend_on_the_estimate_clock(law: str) -> None:
    extra = {"constant.force": 1.0e5} if law == "constant" else {}
    sc = _scenario(law, **extra)
    base = _forces(sc, 45.0)
    late = _forces(sc, 45.0, shifted=True)
    scale = max(float(np.max(np.abs(base))), 1.0)
    assert np.max(np.abs(base - late)) <= 1e-9 * scale


@pytest.mark.parametrize("law", LAWS)
def test_rest_then_move_is_the_immediate_move_later(law: str) -> None:
    """The plant at rest (no initial wave, payload at rest, the observer told so), the
    set point 0 m for K periods, then 2 m: from the move on, the forces of the run whose
    set point is 2 m from the start."""
    rest = {"initial.z_amplitude": 0.0, "initial.w_amplitude": 0.0}
    extra = rest | ({"constant.force": 1.0e5} if law == "constant" else {})
    if law != "constant":
        extra |= {"controller.payload_setpoint": 2.0}
    sc_now = _scenario(law, **extra)
    move_at = K_PERIODS * sc_now.control_period
    sc_later = _scenario(law, **extra, **{"setpoint.move_at": move_at})
    seconds = 30.0
    now = _forces(sc_now, seconds, v0=0.0)
    later = _forces(sc_later, seconds + move_at, v0=0.0)
    scale = max(float(np.max(np.abs(now))), 1.0)
    assert np.max(np.abs(later[K_PERIODS:] - now)) <= 1e-9 * scale
    if law in PLACING:
        assert np.max(np.abs(now)) > 1e4  # the move asks for force
