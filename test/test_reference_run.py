"""Behaviour pinned: a short closed loop (paper law, both payload signs, disturbance on)
reproduces the committed reference run (``test/data/reference_closed_loop.npz``, made
before the architecture change) to 1e-12 relative. The reference is the paper's loop, a
new force every grid step: ``controller.period`` is pinned to one step (1 ms)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.runner import run_scenario
from dcv_control.core.config import load_scenario

REFERENCE = Path(__file__).parent / "data" / "reference_closed_loop.npz"
DURATION_S = 1.5


@pytest.mark.parametrize("sign", ["paper", "passive"])
def test_closed_loop_reproduces_the_reference(sign: str) -> None:
    ref = np.load(REFERENCE)
    scenario = load_scenario(None)
    scenario = replace(
        scenario,
        payload_sign=sign,
        period=1.0e-3,
        disturbance=replace(scenario.disturbance, enabled=True),
    )
    assert scenario.period_steps == 1
    result = run_scenario(scenario, control="paper", duration=DURATION_S)
    for name in ("force", "b_L", "X", "energy"):
        got = result.cable_energy if name == "energy" else getattr(result, name)
        want = ref[f"{sign}_{name}"]
        scale = float(np.max(np.abs(want)))
        assert got.shape == want.shape
        assert float(np.max(np.abs(got - want))) <= 1e-12 * scale, name
