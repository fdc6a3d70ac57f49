"""model.added_mass and model.payload_added_mass: the design model's lateral inertia
(issue 23 item 4); the defaults are the paper's numbers bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dcv_control.core.config import scenario_from_params
from dcv_control.core.model import (
    ModelError,
    PhysicalParameters,
    derived_constants,
    sandwiched_system,
)


def test_defaults_are_the_paper_model_bit_for_bit() -> None:
    phys = PhysicalParameters()
    d = derived_constants(phys)
    T0 = phys.ML * phys.g - math.pi / 4.0 * phys.D_c**2 * phys.h_c * phys.rho_s * phys.g
    assert d.T0 == T0
    assert d.wave_speed == math.sqrt(T0 / 8.02)
    assert d.impedance == math.sqrt(T0 * 8.02)
    assert d.c1 == 0.5 / (2.0 * 8.02)
    s = sandwiched_system(phys, 0.1, "passive")
    assert s.A1[0, 0] == (-phys.d_L - math.sqrt(T0 * 8.02)) / 4.0e5


def test_added_mass_enters_the_lateral_inertia_not_the_tension() -> None:
    base = derived_constants(PhysicalParameters())
    phys = PhysicalParameters(added_mass=1.0, payload_added_mass=1.0)
    d = derived_constants(phys)
    rho_lat = 8.02 + 1024.0 * math.pi * 0.1**2
    assert phys.lateral_density == pytest.approx(rho_lat, rel=1e-15)
    assert rho_lat == pytest.approx(40.19, abs=0.01)
    assert d.T0 == base.T0
    assert d.wave_speed == pytest.approx(math.sqrt(base.T0 / rho_lat), rel=1e-15)
    assert d.c1 == pytest.approx(0.5 / (2.0 * rho_lat), rel=1e-15)
    ML_lat = 4.0e5 + 1024.0 * math.pi / 4.0 * 25.0 * 10.0
    s = sandwiched_system(phys, 0.1, "passive")
    np.testing.assert_allclose(s.B1, [[d.impedance / ML_lat]], rtol=1e-15)
    np.testing.assert_allclose(s.A0, [[(-8.0e5 - d.impedance) / 1.0e6]], rtol=1e-15)


def test_added_mass_is_a_scenario_parameter_and_a_negative_one_is_refused() -> None:
    sc = scenario_from_params({"model.added_mass": 1.0, "model.payload_sign": "passive"})
    assert sc.constants.travel_time == pytest.approx(
        1000.0 / math.sqrt(sc.constants.T0 / sc.physical.lateral_density)
    )
    assert sc.grid.N > scenario_from_params({}).grid.N  # a slower wave: a longer travel time
    with pytest.raises(ModelError, match="added_mass"):
        PhysicalParameters(added_mass=-1.0)
