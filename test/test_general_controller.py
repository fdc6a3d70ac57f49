"""The paper's law for general systems: the DCV's forces, G(s), the law's realisation T(s),
and closed loops on random systems."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dcv_control.core.config import load_scenario
from dcv_control.core.controller import target_coefficients, transfer_G
from dcv_control.core.controller_kernels import solve_controller_kernels
from dcv_control.core.general.controller import (
    VectorController,
    VectorControllerError,
    VectorEstimate,
    _filter_polynomials,
    law_realisation,
    transfer_G_vector,
    vector_target,
)
from dcv_control.core.general.controller_kernels import solve_vector_controller_kernels
from dcv_control.core.general.draw import draw_system
from dcv_control.core.general.plant import VectorPlant, state_norm
from dcv_control.core.general.system import GeneralSystem, check_system
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.loop import ClosedLoop
from dcv_control.core.model import DEFAULT_GAINS, design_matrices
from dcv_plant_sim.core.plant import Plant


def _grid(N: int) -> CharacteristicGrid:
    return CharacteristicGrid(N=N, dt=1.0 / N, dx=1.0 / N, n_delay=0, tau=0.0, tau_requested=0.0)


def test_dcv_forces_through_the_vector_code_equal_the_paper_law() -> None:
    """n = m = 1: the vector law fed the observer's estimates gives the paper law's forces
    (laws/paper.py through ClosedLoop, default scenario, 1.5 s, a force every 10 steps)."""
    sc = load_scenario(None)
    loop = ClosedLoop.for_law("paper", sc.law_context())
    plant = Plant(sc)
    vc = VectorController(
        GeneralSystem.from_sandwiched(sc.system),
        sc.grid,
        sc.gains,
        omega_c=30.0,
        zeta=1.0,
        period=sc.period_steps * sc.grid.dt,
    )
    paper, vector = [], []
    for _ in range(1500):
        start = loop.period_start
        U = loop.command(plant.measurement())
        if start:
            est = loop.estimate
            assert est is not None
            vest = VectorEstimate(X=np.array([est.X]), Y=np.array([est.Y]), z=est.z, w=est.w)
            vector.append(vc.force(vest))
            paper.append(U)
        loop.apply(U)
        plant.step(U)
    p, v = np.array(paper), np.array(vector)
    assert p.size == 150 and float(np.max(np.abs(p))) > 1e5
    assert float(np.max(np.abs(p - v))) <= 1e-12 * float(np.max(np.abs(p)))


def test_scalar_target_coefficients_and_G() -> None:
    """The target coefficients equal the scalar ones, and so does G(s): both take
    eq:Gs's constant q1 C0^+ Kbar1(0) = kz / C0 (the coefficient of xi^ = C0 Z^; the scalar
    ``transfer_G`` once added kz = q1 Kbar1(0), the coefficient of Z^, a factor C0 = 2 too
    large for the DCV)."""
    dcv = GeneralSystem.dcv()
    vt = vector_target(dcv, DEFAULT_GAINS, solve_vector_controller_kernels(dcv, DEFAULT_GAINS, 203))
    st = target_coefficients(
        dcv.sandwiched(),
        DEFAULT_GAINS,
        solve_controller_kernels(dcv.sandwiched(), DEFAULT_GAINS, 203),
    )
    assert np.array_equal(vt.M_alpha[:, 0], st.M_alpha)
    assert np.array_equal(vt.M_beta[:, 0], st.M_beta)
    for a, b in (
        (vt.M_Y[0, 0], st.M_Y),
        (vt.N1[0], st.N1),
        (vt.N2[0], st.N2),
        (vt.kz[0, 0], st.kz),
    ):
        assert a == pytest.approx(b, rel=1e-14, abs=1e-18)
    om = np.linspace(0.0, 20.0, 41)
    gv = transfer_G_vector(dcv, vt, om)[:, 0]
    gs = transfer_G(dcv.sandwiched(), st, om)
    assert np.max(np.abs(gv - gs)) <= 1e-13 * np.max(np.abs(gs))


@pytest.mark.parametrize(("n", "m"), [(2, 3), (3, 2), (3, 3)])
def test_law_realisation_is_the_left_inverse(n: int, m: int) -> None:
    """T(jw) of the realisation equals -Omega W0^-1 C0 (jwI - Ahat0)^-1 (solves), and the
    closed target C0 (sI - Ahat0)^-1 (I + B0 T) = (1 - Omega) C0 (sI - Ahat0)^-1."""
    d = draw_system(seed=100 * n + m, n=n, m=m)
    s = d.system
    Ah0 = design_matrices(s.sandwiched(), d.gains).Ahat0
    law = law_realisation(s, Ah0, 7.0, 0.8, 0.01)
    rep = check_system(s)
    assert np.sort_complex(law.zeros) == pytest.approx(np.sort_complex(rep.zeros0), abs=1e-8)
    num, den = _filter_polynomials(7.0, 0.8, law.r)
    for w in (0.0, 0.3, 2.0, 11.0, 150.0):
        sv = 1j * w
        res = np.linalg.solve((sv * np.eye(n) - Ah0).T, s.C0[0].astype(complex))  # C0 R
        w0 = complex(res @ s.B0[:, 0])
        om = complex(np.polyval(num, sv) / np.polyval(den, sv))
        want = -om * res / w0
        got = law.C @ np.linalg.solve(sv * np.eye(law.A.shape[0]) - law.A, law.B)
        assert np.max(np.abs(got - want)) <= 1e-9 * np.max(np.abs(want))
        closed = res + w0 * got
        assert np.max(np.abs(closed - (1.0 - om) * res)) <= 1e-9 * np.max(np.abs(res))


def test_estimate_shape_is_checked() -> None:
    d = draw_system(seed=203, n=2, m=3)
    vc = VectorController(d.system, _grid(32), d.gains)
    bad = VectorEstimate(X=np.zeros(3), Y=np.zeros(3), z=np.zeros(33), w=np.zeros(33))
    with pytest.raises(VectorControllerError, match=r"shapes \(2,\), \(3,\), \(33,\)"):
        vc.force(bad)
    with pytest.raises(VectorControllerError, match="omega_c = -1.0 must be positive"):
        VectorController(d.system, _grid(32), d.gains, omega_c=-1.0)


def _fitted_rate(norms: np.ndarray, N: int, t_from: float) -> float:
    """Decay rate of the envelope (max over each round trip 2/q) from t_from on."""
    win = 2 * N
    env = np.array([norms[i : i + win].max() for i in range(0, norms.size - win + 1, win)])
    te = np.arange(env.size) * 2.0
    sel = te >= t_from
    return float(-np.polyfit(te[sel], np.log(env[sel]), 1)[0])


def test_closed_loop_on_a_random_n2_m3_system_decays() -> None:
    """Full-state feedback on a random system with n = 2, m = 3 (its open loop grows): the
    fitted rate against the target's bound min(PDE, Ahat0, Ahat1, invariant zeros)."""
    d = draw_system(seed=203, n=2, m=3)
    s, N = d.system, 64
    vc = VectorController(s, _grid(N), d.gains, omega_c=30.0)
    assert vc.eq_w[0] > 1.0
    x = np.linspace(0.0, 1.0, N + 1)
    rng = np.random.default_rng(1)
    start = (rng.normal(size=2), rng.normal(size=3), np.sin(np.pi * x), np.cos(np.pi * x))
    rates = {}
    for closed in (True, False):
        st = VectorEstimate(*(np.array(a, dtype=np.float64) for a in start))
        plant = VectorPlant(s, N, st)
        vc.reset()
        norms = np.empty(40 * N)
        for k in range(norms.size):
            U = vc.force(plant.state) if closed else 0.0
            assert math.isfinite(U)
            norms[k] = state_norm(plant.state, N)
            plant.step(U)
        rates[closed] = _fitted_rate(norms, N, 8.0)
    mats = design_matrices(s.sandwiched(), d.gains)
    pde = (s.c1 / s.q1 + s.c2 / s.q2 - math.log(abs(s.p * s.q))) / (1 / s.q1 + 1 / s.q2)
    ode = min(-np.max(np.linalg.eigvals(a).real) for a in (mats.Ahat0, mats.Ahat1))
    zero = -float(np.max(check_system(s).zeros0.real))
    bound = min(pde, ode, zero)
    assert rates[False] < 0.0  # the open loop grows
    assert 0.8 * bound <= rates[True] <= 1.2 * min(pde, ode), (rates, pde, ode, zero)
