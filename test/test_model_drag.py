"""model.drag_speed: the design model's quadratic drag linearised about a flow speed.

Analytic references: the slope of the Morison force at v_d, the defaults bit for bit,
and the decay rate of the cable's string modes, which for a uniform damping d per
length is d / (2 rho_lat) (recomputed from the eigenvalues of the model's step map).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dcv_control.core.config import scenario_from_params
from dcv_control.core.model import ModelError, PhysicalParameters, derived_constants
from dcv_control.core.step_map import one_step_map


def test_zero_drag_speed_is_the_paper_model_bit_for_bit() -> None:
    phys = PhysicalParameters()
    assert phys.cable_damping == phys.d_c
    assert phys.payload_damping == phys.d_L
    assert derived_constants(phys).c1 == 0.5 / (2.0 * 8.02)


@pytest.mark.parametrize("v_d", [0.25, 0.5, 1.0])
def test_the_damping_is_the_slope_of_the_morison_force(v_d: float) -> None:
    phys = PhysicalParameters(drag_speed=v_d)

    def cable(v: float) -> float:  # per length, N/m
        return 0.5 * phys.rho_s * phys.drag_cd * phys.R_D * abs(v) * v

    def payload(v: float) -> float:  # N
        return 0.5 * phys.rho_s * phys.payload_drag_cd * phys.D_c * phys.h_c * abs(v) * v

    h = 1e-6
    slope_c = (cable(v_d + h) - cable(v_d - h)) / (2 * h)
    slope_p = (payload(v_d + h) - payload(v_d - h)) / (2 * h)
    assert phys.cable_damping - phys.d_c == pytest.approx(slope_c, rel=1e-8)
    assert phys.payload_damping - phys.d_L == pytest.approx(slope_p, rel=1e-8)


def test_string_modes_decay_at_the_linearised_rate() -> None:
    sc = scenario_from_params(
        {"model.drag_speed": 0.5, "model.added_mass": 1.0, "model.payload_sign": "passive"}
    )
    phys = sc.physical
    A, _, dt = one_step_map(sc.system, 40)
    rates = np.log(np.linalg.eigvals(A).astype(complex)) / dt
    expected = phys.cable_damping / (2.0 * phys.lateral_density)
    assert expected == pytest.approx(1024 * 1.2 * 0.2 * 0.5 / (2 * 40.19), rel=0.01)
    # the string modes above the ends' influence (3 rad/s) and below the grid's Nyquist
    # band decay at d / (2 rho_lat); without drag they decay at d_c / (2 rho_lat) = 0.006
    string = rates[(np.abs(rates.imag) > 3.0) & (np.abs(rates.imag) < 26.0)]
    assert string.size > 20
    np.testing.assert_allclose(-string.real, expected, rtol=0.02)


def test_a_negative_drag_speed_is_refused_by_name() -> None:
    with pytest.raises(ModelError, match="drag_speed"):
        PhysicalParameters(drag_speed=-0.1)
    with pytest.raises(ValueError, match="model.drag_speed"):
        scenario_from_params({"model.drag_speed": -1.0})
    assert math.isfinite(scenario_from_params({"model.drag_speed": 0.5}).constants.c1)
