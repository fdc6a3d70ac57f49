"""General system (X in R^n, Y in R^m): shapes, Assumptions 1-4 for vectors, the DCV case."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from dcv_control.core.general.draw import draw_system
from dcv_control.core.general.gains import place_gain, place_gains
from dcv_control.core.general.system import (
    MATRIX_ROLES,
    GeneralSystem,
    SystemShapeError,
    check_system,
    relative_degree,
    transfer_zeros,
)
from dcv_control.core.model import (
    AssumptionError,
    GainError,
    ModelError,
    PhysicalParameters,
    design_matrices,
    sandwiched_system,
)


def _base(n: int = 2, m: int = 3) -> GeneralSystem:
    """A hand-made system with n = 2, m = 3 that satisfies Assumptions 1-4."""
    return GeneralSystem(
        A0=[[0.0, 1.0], [-2.0, -3.0]],  # poles -1, -2
        E0=[0.3, -0.2],
        B0=[0.0, 1.0],
        C0=[1.0, 1.0],  # W0 = (s + 1)/((s + 1)(s + 2)): zero at -1
        A1=[[-1.0, 0.5, 0.0], [0.0, 0.2, 1.0], [0.0, 0.0, -0.5]],
        B1=[0.0, 1.0, 1.0],
        C1=[1.0, 1.0, 0.5],
        p=0.5,
        q=-0.8,
        q1=1.0,
        q2=1.0,
        c1=0.1,
        c2=0.05,
        tau=0.2,
        name="hand-2-3",
    )


def test_the_dcv_builds_from_the_model_and_passes() -> None:
    dcv = GeneralSystem.dcv()
    s = sandwiched_system(PhysicalParameters(), 0.1, "paper")
    assert (dcv.n, dcv.m) == (1, 1)
    for name in MATRIX_ROLES:
        assert np.array_equal(getattr(dcv, name), getattr(s, name)), name
    for name in ("p", "q", "q1", "q2", "c1", "c2", "tau", "length"):
        assert getattr(dcv, name) == getattr(s, name), name
    rep = check_system(dcv)
    assert (rep.relative_degree0, rep.relative_degree1) == (1, 1)
    assert rep.zeros0.size == 0 and rep.zeros1.size == 0  # n = m = 1, C B != 0: no zeros
    assert rep.pq_margin == pytest.approx(np.exp(2 * s.c1 / s.q1) - 1.0, rel=1e-14)
    back = dcv.sandwiched()
    for name in MATRIX_ROLES:
        assert np.array_equal(getattr(back, name), getattr(s, name)), name
    check_system(GeneralSystem.dcv(payload_sign="passive"))


def test_hand_system_passes_with_its_zeros() -> None:
    rep = check_system(_base())
    assert rep.zeros0 == pytest.approx(np.array([-1.0]), abs=1e-9)
    assert rep.relative_degree0 == 1 and rep.relative_degree1 == 1
    assert np.all(rep.zeros1.real < 0.0) and rep.zeros1.size == 2


@pytest.mark.parametrize("name", list(MATRIX_ROLES))
def test_wrong_shape_names_the_matrix_and_the_shape(name: str) -> None:
    base = _base()
    good = np.asarray(getattr(base, name))
    bad = np.zeros((good.shape[0] + 1, good.shape[1] + 1))
    if name in ("A0", "A1"):
        bad = np.zeros((good.shape[0], good.shape[1] + 1))  # not square
    with pytest.raises(SystemShapeError, match=rf"^{name} \(") as info:
        replace(base, **{name: bad})
    assert str(bad.shape) in str(info.value)
    assert isinstance(info.value, ValueError)


def test_non_finite_and_scalar_errors() -> None:
    with pytest.raises(SystemShapeError, match=r"B1 .* must be finite"):
        replace(_base(), B1=[0.0, np.nan, 1.0])
    with pytest.raises(ModelError, match="q2 = -1.0 must be positive"):
        replace(_base(), q2=-1.0)
    with pytest.raises(ModelError, match="tau = -0.1 s must be non-negative"):
        replace(_base(), tau=-0.1)
    with pytest.raises(ModelError, match="p = inf must be finite"):
        replace(_base(), p=float("inf"))


def test_flat_vectors_take_their_role_orientation() -> None:
    s = _base()
    assert s.E0.shape == (2, 1) and s.B0.shape == (2, 1) and s.C0.shape == (1, 2)
    assert s.B1.shape == (3, 1) and s.C1.shape == (1, 3)


def test_assumption_1_refusals() -> None:
    with pytest.raises(AssumptionError, match=r"Assumption 1: \|p q\| = 1.5 must be below"):
        check_system(replace(_base(), p=1.5, q=1.0))
    with pytest.raises(AssumptionError, match="Assumption 1: q = 0"):
        check_system(replace(_base(), q=0.0))


def test_assumption_2_refusals_name_the_pair() -> None:
    # an unstable mode (0.5) that B0 does not reach
    s = replace(_base(), A0=[[0.5, 0.0], [0.0, -1.0]], B0=[0.0, 1.0], C0=[1.0, 1.0])
    with pytest.raises(
        AssumptionError, match=r"\(A0, B0\) stabilisable.* at the eigenvalue s = 0.5"
    ):
        check_system(s)
    # a stable unreachable mode is fine for Assumption 2
    assert check_system(replace(s, A0=[[-0.5, 0.0], [0.0, -1.0]])).relative_degree0 == 1
    s = replace(
        _base(),
        A1=[[0.2, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -2.0]],
        B1=[1, 1, 1],
        C1=[0, 1, 1],
    )
    with pytest.raises(AssumptionError, match=r"\(A1, C1\) detectable.* = 2 < 3 .* s = 0.2"):
        check_system(s)


def test_assumption_3_refusals() -> None:
    # W0 = (s - 1)/((s + 1)(s + 2)): an invariant zero at s = 1
    s = replace(_base(), C0=[-1.0, 1.0])
    with pytest.raises(AssumptionError, match=r"Assumption 3: .*= 0 at s = 1 with Re"):
        check_system(s)
    # W0 identically zero: det vanishes for every s
    s = replace(_base(), A0=[[-1.0, 0.0], [0.0, -2.0]], B0=[1.0, 0.0], C0=[0.0, 1.0])
    with pytest.raises(AssumptionError, match=r"Assumption 3: .* vanishes for every s"):
        check_system(s)


def test_assumption_4_uses_the_delayed_output() -> None:
    # C1 (sI - A1)^-1 B1 with a zero at s = +0.5
    A1 = np.array([[0.0, 1.0], [-2.0, -3.0]])
    s = replace(_base(), A1=A1, B1=[0.0, 1.0], C1=[-0.5, 1.0], tau=0.0)
    with pytest.raises(AssumptionError, match=r"Assumption 4: .*C1 e\^\(-tau A1\)"):
        check_system(s)
    # the zero moves with tau: C1 e^{-tau A1} is the output that counts
    z_tau = transfer_zeros(A1, np.array([[0.0], [1.0]]), np.array([[-0.5, 1.0]]))
    assert z_tau is not None and z_tau[0].real == pytest.approx(0.5, abs=1e-9)


def test_dcv_with_position_states_breaks_assumption_2() -> None:
    """X = (b0', b0), Y = (b_L', b_L): the positions never reach z(0) or w(1) (the PDE
    runs on velocities), so (A0, C0) is not detectable at s = 0: refused with the paper's
    condition (docs/general_systems.md, presets)."""
    d = GeneralSystem.dcv()
    a0, e0, b0, c0 = d.A0[0, 0], d.E0[0, 0], d.B0[0, 0], d.C0[0, 0]
    a1, b1, c1 = d.A1[0, 0], d.B1[0, 0], d.C1[0, 0]
    s = replace(
        d,
        A0=[[a0, 0.0], [1.0, 0.0]],
        E0=[e0, 0.0],
        B0=[b0, 0.0],
        C0=[c0, 0.0],
        A1=[[a1, 0.0], [1.0, 0.0]],
        B1=[b1, 0.0],
        C1=[c1, 0.0],
    )
    with pytest.raises(AssumptionError, match=r"\(A0, C0\) detectable.* = 1 < 2 .* s = 0"):
        check_system(s)


def test_relative_degree_and_markov() -> None:
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    B = np.array([[0.0], [1.0]])
    assert relative_degree(A, B, np.array([[1.0, 0.0]])) == 2
    assert relative_degree(A, B, np.array([[0.0, 1.0]])) == 1
    assert transfer_zeros(A, B, np.array([[1.0, 0.0]])).size == 0  # type: ignore[union-attr]


@pytest.mark.parametrize("n", [1, 2, 3])
@pytest.mark.parametrize("m", [1, 2, 3])
def test_random_draws_satisfy_the_assumptions(n: int, m: int) -> None:
    d = draw_system(seed=100 * n + m, n=n, m=m)
    assert (d.system.n, d.system.m) == (n, m)
    rep = check_system(d.system)
    assert np.all(rep.zeros0.real < 0.0) and np.all(rep.zeros1.real < 0.0)
    mats = design_matrices(d.system.sandwiched(), d.gains)
    for name in ("Abar0", "Abar1", "Ahat0", "Ahat1"):
        assert float(np.max(np.linalg.eigvals(getattr(mats, name)).real)) < 0.0


def test_place_gains_places_the_poles() -> None:
    s = _base()
    g = place_gains(s, ([-1.0, -2.0], [-1.0, -1.5, -2.0]), ([-0.5, -0.7], [-1.0, -1.2, -1.4]))
    mats = design_matrices(s.sandwiched(), g)
    assert np.sort(np.linalg.eigvals(mats.Abar1).real) == pytest.approx([-2.0, -1.5, -1.0])
    assert np.sort(np.linalg.eigvals(mats.Ahat0).real) == pytest.approx([-0.7, -0.5])
    with pytest.raises(GainError, match="F0: 1 poles given"):
        place_gain(s.A0, s.B0, [-1.0], "F0")
    with pytest.raises(GainError, match="L1: poles .* must be real, finite and negative"):
        place_gains(s, ([-1.0, -2.0], [-1.0, 0.5, -2.0]), ([-0.5, -0.7], [-1.0, -1.2, -1.4]))
