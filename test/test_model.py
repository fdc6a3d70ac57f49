"""Model layer: derived constants by hand, coefficients, assumption and gain checks."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dcv_control.core.model import (
    PAPER_GAINS,
    AssumptionError,
    GainError,
    Gains,
    ModelError,
    PhysicalParameters,
    check_assumptions,
    derived_constants,
    design_matrices,
    invariant_zeros,
    sandwiched_system,
    validate_design,
)

PHYS = PhysicalParameters()


def test_derived_constants_match_hand_formulas() -> None:
    d = derived_constants(PHYS)
    # F_b = pi/4 D_c^2 h_c rho_s g = pi/4 * 25 * 10 * 1024 * 9.8
    fb = math.pi / 4 * 25.0 * 10.0 * 1024.0 * 9.8
    assert d.buoyancy == pytest.approx(fb, rel=1e-15)
    assert d.buoyancy == pytest.approx(1.9704e6, rel=1e-4)
    # T0 = M_L g - F_b
    assert d.T0 == pytest.approx(4.0e5 * 9.8 - fb, rel=1e-15)
    assert d.T0 == pytest.approx(1.9496e6, rel=1e-4)
    # c = sqrt(T0/rho), sqrt(T0 rho), c1 = d_c/(2 rho)
    assert d.wave_speed == pytest.approx(math.sqrt(d.T0 / 8.02), rel=1e-15)
    assert d.wave_speed == pytest.approx(493.04, rel=1e-5)
    assert d.impedance == pytest.approx(3954.2, rel=1e-5)
    assert d.c1 == pytest.approx(0.5 / (2 * 8.02), rel=1e-15)
    assert d.travel_time == pytest.approx(2.028, rel=1e-3)


def test_coefficients_paper_sign() -> None:
    s = sandwiched_system(PHYS, 0.1, "paper")
    imp = math.sqrt(derived_constants(PHYS).T0 * 8.02)
    assert (s.p, s.q, s.C0[0, 0], s.C1[0, 0]) == (-1.0, -1.0, 2.0, 2.0)
    assert s.A0[0, 0] == pytest.approx((-8.0e5 - imp) / 1.0e6, rel=1e-14)
    assert s.A0[0, 0] == pytest.approx(-0.80395, abs=1e-5)
    assert s.E0[0, 0] == pytest.approx(3.9542e-3, rel=1e-4)
    assert s.B0[0, 0] == pytest.approx(1e-6, rel=1e-15)
    assert s.A1[0, 0] == pytest.approx((-2.0e5 + imp) / 4.0e5, rel=1e-14)
    assert s.A1[0, 0] == pytest.approx(-0.49011, abs=1e-5)
    assert s.B1[0, 0] == pytest.approx(-9.8855e-3, rel=1e-4)
    assert s.q1 == s.q2 == pytest.approx(0.49304, rel=1e-4)
    assert s.c1 / s.q1 == pytest.approx(0.063224, rel=1e-4)


def test_coefficients_passive_sign() -> None:
    s = sandwiched_system(PHYS, 0.1, "passive")
    imp = derived_constants(PHYS).impedance
    assert s.A1[0, 0] == pytest.approx((-2.0e5 - imp) / 4.0e5, rel=1e-14)
    assert s.B1[0, 0] == pytest.approx(imp / 4.0e5, rel=1e-14)


def test_paper_gains_give_paper_design_matrices() -> None:
    s = sandwiched_system(PHYS, 0.1, "paper")
    m = validate_design(s, PAPER_GAINS)
    assert m.Abar0[0, 0] == pytest.approx(-0.90395, abs=1e-5)
    assert m.Abar1[0, 0] == pytest.approx(-0.69011, abs=1e-5)
    assert m.Ahat0[0, 0] == pytest.approx(-1.66095, abs=1e-5)
    assert m.Ahat1[0, 0] == pytest.approx(-2.8668e4, rel=1e-4)
    # Eigenvalues recomputed independently: Abar1 = A1 - e^{tau A1} L1 C1 e^{-tau A1}
    # has the eigenvalues of A1 - L1 C1.
    assert np.linalg.eigvals(m.Abar1)[0] == pytest.approx(s.A1[0, 0] - 0.1 * 2.0, rel=1e-12)


@pytest.mark.parametrize(
    ("gain", "value", "fragment"),
    [
        ("L0", -0.5, "L0 = -0.5 must exceed -0.401977 so that Abar0 is Hurwitz"),
        ("L1", -0.3, "L1 = -0.3 must exceed -0.245057 so that Abar1 is Hurwitz"),
        ("F0", -9.0e5, "F0 = -900000 must exceed -803954 so that Ahat0 is Hurwitz"),
        ("F1", 60.0, "F1 = 60 must be below 49.5791 so that Ahat1 is Hurwitz"),
    ],
)
def test_each_non_hurwitz_gain_has_its_own_message(gain: str, value: float, fragment: str) -> None:
    s = sandwiched_system(PHYS, 0.1, "paper")
    g = PAPER_GAINS.as_dict()
    g[gain] = value
    with pytest.raises(GainError, match=fragment.replace("(", r"\(")):
        design_matrices(s, Gains.scalar(**g))


def test_paper_F1_rejected_for_passive_sign() -> None:
    s = sandwiched_system(PHYS, 0.1, "passive")
    with pytest.raises(GainError, match="F1 = -2.9e[+]06 must exceed -51.5791"):
        design_matrices(s, PAPER_GAINS)


def test_assumption_1_violated() -> None:
    s = replace(sandwiched_system(PHYS, 0.1), p=-2.0)
    with pytest.raises(AssumptionError, match=r"Assumption 1: \|p q\| = 2 must be below exp"):
        check_assumptions(s)
    with pytest.raises(AssumptionError, match="Assumption 1: q = 0"):
        check_assumptions(replace(sandwiched_system(PHYS, 0.1), q=0.0))


def test_assumption_2_violated() -> None:
    s = sandwiched_system(PHYS, 0.1)
    unstab = replace(s, A0=np.array([[0.5]]), B0=np.array([[0.0]]))
    with pytest.raises(AssumptionError, match=r"Assumption 2: \(A0, B0\) stabilisable"):
        check_assumptions(unstab)
    undet = replace(s, A1=np.array([[0.5]]), C1=np.array([[0.0]]))
    with pytest.raises(AssumptionError, match=r"Assumption 2: \(A1, C1\) detectable"):
        check_assumptions(undet)


def test_assumptions_3_and_4_violated_by_right_half_plane_zero() -> None:
    s = sandwiched_system(PHYS, 0.1)
    # Two-state proximal ODE whose transfer C0 (sI - A0)^-1 B0 = (s - 1)/((s+1)(s+2)).
    a = np.array([[0.0, 1.0], [-2.0, -3.0]])
    b = np.array([[0.0], [1.0]])
    c = np.array([[-1.0, 1.0]])
    zeros = invariant_zeros(a, b, c)
    assert zeros.real == pytest.approx([1.0])
    bad3 = replace(s, A0=a, B0=b, C0=c, E0=np.zeros((2, 1)))
    with pytest.raises(AssumptionError, match="Assumption 3"):
        check_assumptions(bad3)
    bad4 = replace(s, A1=a, B1=b, C1=c)
    with pytest.raises(AssumptionError, match="Assumption 4"):
        check_assumptions(bad4)


def test_paper_system_satisfies_assumptions_both_signs() -> None:
    for sign in ("paper", "passive"):
        check_assumptions(sandwiched_system(PHYS, 0.1, sign))  # type: ignore[arg-type]


def test_bad_physical_parameters_named() -> None:
    with pytest.raises(ModelError, match=r"rho = -1.0 must be a finite positive number"):
        PhysicalParameters(rho=-1.0)
    with pytest.raises(ModelError, match="static tension T0"):
        derived_constants(PhysicalParameters(ML=1.0e5))
    with pytest.raises(ModelError, match="payload_sign"):
        sandwiched_system(PHYS, 0.1, "upside-down")  # type: ignore[arg-type]
