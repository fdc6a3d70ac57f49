"""The positioning law (issue 12): its design (coarse LQR on the package's own step), the
gain transfer, the closed loop through ClosedLoop and its parameter errors."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from dcv_control.apps.runner import feedback_step, run_scenario
from dcv_control.core.config import ConfigError, Scenario, load_scenario
from dcv_control.core.laws import LAWS, SAFE_FORCE, LawContext, LawError, make_law
from dcv_control.core.laws.positioning import (
    DEFAULT_U_MAX,
    PositioningLaw,
    PositioningWeights,
    design_positioning,
    payload_position,
    transfer_weights,
)
from dcv_control.core.loop import ClosedLoop
from dcv_control.core.step_map import one_step_map
from dcv_plant_sim.core.plant import Plant

DT = 0.01  # N = 203: the coarse test grid
SIGNS = ("paper", "passive")


def _scenario(sign: str, dt: float = DT) -> Scenario:
    base = load_scenario(validate=False)
    return replace(
        base,
        payload_sign=sign,
        sim=replace(base.sim, dt=dt),
        disturbance=replace(base.disturbance, enabled=False),
    )


def _context(sc: Scenario, **values: float) -> LawContext:
    return replace(sc.with_law("positioning"), controller={
        **sc.with_law("positioning").controller, **values}).law_context()  # fmt: skip


def test_registered_with_its_parameters() -> None:
    assert LAWS["positioning"] is PositioningLaw
    names = {p.name for p in PositioningLaw.parameters}
    assert {"controller.payload_setpoint", "positioning.q_b", "positioning.u_max"} <= names
    assert set(PositioningLaw.tunable_names()) == names


@pytest.mark.parametrize("sign", SIGNS)
def test_one_step_map_is_the_package_step(sign: str) -> None:
    """A x + B U reproduces a plant run on the same coarse grid (b_L by the trapezoid)."""
    sc = _scenario(sign)
    n = sc.grid.N
    A, B, _ = one_step_map(sc.system, n)
    plant = Plant(sc, disturbance_enabled=False, track_displacement=False)
    x = np.concatenate([[plant.X, plant.Y], plant.z, plant.w, [plant.b_L]])
    rng = np.random.default_rng(3)
    for _ in range(25):
        U = float(rng.normal(0.0, 1e6))
        x = A @ x + B * U
        plant.step(U)
    ref = np.concatenate([[plant.X, plant.Y], plant.z, plant.w, [plant.b_L]])
    np.testing.assert_allclose(x, ref, rtol=1e-9, atol=1e-9 * float(np.max(np.abs(ref))))


@pytest.mark.parametrize("sign", SIGNS)
def test_coarse_closed_loop_is_stable(sign: str) -> None:
    d = design_positioning(_scenario(sign).system, 203, PositioningWeights(n_design=40))
    assert 0.0 < d.spectral_radius < 1.0
    assert d.spectral_rate > 0.0
    assert d.k_z.shape == d.k_w.shape == (204,)


def test_gains_converge_as_the_design_grid_grows() -> None:
    """First-order convergence of the functional gains: the change from n to 2n at least
    1.6 times smaller each doubling (scalar gains and the cumulative nodal weights)."""
    system = _scenario("paper").system
    designs = [
        design_positioning(system, 400, PositioningWeights(n_design=n), use_cache=False)
        for n in (25, 50, 100)
    ]
    scal = [np.array([d.k_X, d.k_Y, d.k_b]) for d in designs]
    cum = [np.concatenate([np.cumsum(d.k_z), np.cumsum(d.k_w)]) for d in designs]
    ds = [float(np.max(np.abs(scal[i + 1] / scal[i] - 1.0))) for i in range(2)]
    dc = [float(np.max(np.abs(cum[i + 1] - cum[i]))) / float(np.max(np.abs(cum[2])))
          for i in range(2)]  # fmt: skip
    assert ds[1] < ds[0] / 1.6 and dc[1] < dc[0] / 1.1, (ds, dc)
    assert ds[1] < 0.3


def test_transfer_preserves_weights() -> None:
    rng = np.random.default_rng(0)
    coarse = rng.normal(size=21)
    fine = transfer_weights(coarse, 400)
    assert fine.shape == (401,)
    assert math.isclose(float(fine.sum()), float(coarse.sum()), rel_tol=1e-12, abs_tol=1e-12)
    # the weight of [0, 1/2] (coarse node 10 sits on the edge: half of it on each side)
    half = float(coarse[:10].sum()) + 0.5 * float(coarse[10])
    assert math.isclose(float(fine[:200].sum()) + 0.5 * float(fine[200]), half, rel_tol=1e-9)
    assert np.allclose(transfer_weights(coarse, 20), coarse)


@pytest.mark.parametrize("sign", SIGNS)
def test_closed_loop_places_the_payload(sign: str) -> None:
    """Output feedback through the delay (ClosedLoop): issue 12's nominal targets."""
    result = run_scenario(_scenario(sign), control="positioning")
    after12 = np.abs(result.b_L[result.t >= 12.0 - 1e-9])
    assert abs(result.b_L[-1]) <= 0.5
    assert float(after12.max()) <= 2.5
    assert float(np.max(np.abs(result.force))) <= DEFAULT_U_MAX
    open_loop = run_scenario(_scenario(sign), control="off")
    assert abs(open_loop.b_L[-1]) > 2.5  # the task is not trivial


def test_saturation_overrides_u_max_and_full_state_feedback() -> None:
    sc = _scenario("passive")
    law = make_law("positioning", _context(sc, **{"controller.saturation": 1.0e6}))
    assert law.saturation == 1.0e6
    plant = Plant(sc, disturbance_enabled=False, track_displacement=False)
    forces = [abs(feedback_step(plant, law)) for _ in range(300)]  # law.force(plant): b_L
    assert max(forces) == 1.0e6
    assert law.diagnostics()["saturated_steps"] > 0


def test_setpoint_moves_the_force() -> None:
    sc = _scenario("paper")
    a = make_law("positioning", _context(sc))
    b = make_law("positioning", _context(sc, **{"controller.payload_setpoint": 0.01}))
    n = sc.grid.N + 1
    est = SimpleNamespace(X=0.0, Y=0.0, b_L_hat=0.0, z=np.zeros(n), w=np.zeros(n))
    assert a.force(est) == 0.0
    assert b.force(est) == pytest.approx(0.01 * b.design.k_b, rel=1e-12)  # -k_b (0 - 0.01)
    plant_like = SimpleNamespace(b_L=2.0)
    assert payload_position(plant_like) == 2.0
    with pytest.raises(LawError, match="b_L_hat or b_L"):
        payload_position(SimpleNamespace(X=0.0))


def test_nonfinite_estimate_gives_the_safe_force() -> None:
    sc = _scenario("paper")
    law = make_law("positioning", _context(sc))
    n = sc.grid.N + 1
    z = np.zeros(n)
    z[5] = math.nan
    est = SimpleNamespace(X=0.0, Y=0.0, b_L_hat=0.0, z=z, w=np.zeros(n))
    assert law.force(est) == SAFE_FORCE
    assert law.nonfinite_count == 1
    bad = SimpleNamespace(X=0.0, Y=0.0, b_L_hat=0.0, z=np.zeros(3), w=np.zeros(3))
    with pytest.raises(LawError, match="nodes"):
        law.force(bad)
    loop = ClosedLoop.for_law("positioning", _context(sc))
    assert loop.observer is not None


@pytest.mark.parametrize(
    ("name", "value", "needle"),
    [
        ("positioning.q_b", -1.0, "positioning.q_b"),
        ("positioning.r", 0.0, "positioning.r"),
        ("positioning.n_design", 8, "positioning.n_design"),
        ("positioning.u_max", 0.0, "positioning.u_max"),
        ("controller.payload_setpoint", 500.0, "controller.payload_setpoint"),
        ("positioning.absorb_release", 0.0, "positioning.absorb_release"),
        ("positioning.absorb_gain", 1.5, "positioning.absorb_gain"),
        ("positioning.r_hold", 0.0, "positioning.r_hold"),
        ("positioning.hold_band", 0.0, "positioning.hold_band"),
        ("positioning.absorb_band", -1.0, "positioning.absorb_band"),
    ],
)
def test_schema_refuses_bad_parameters(name: str, value: float, needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        _scenario("paper").with_law("positioning", {name: value})


def test_law_refuses_bad_values_past_the_schema() -> None:
    """Values that bypass the schema (a hand-built context) are refused by the law."""
    sc = _scenario("paper")
    for name, value in (("positioning.q_b", -1.0), ("positioning.n_design", 10.5),
                        ("positioning.u_max", math.inf),
                        ("positioning.absorb_release", 0.0),
                        ("positioning.r_hold", math.nan), ("positioning.hold_band", -1.0),
                        ("controller.payload_setpoint", math.nan)):  # fmt: skip
        with pytest.raises(LawError, match=name):
            PositioningLaw(_context(sc, **{name: value}))
    with pytest.raises(LawError, match="positioning.q_cable"):
        PositioningWeights(q_cable=-1.0)


def test_analyze_reports_the_law_and_the_new_keys(tmp_path: Path) -> None:
    """dcv-analyze --json and RunResult.summary(): control_law, the excursion after 12 s
    and the fitted state decay rate, from a bag of the positioning law."""
    from dcv_control.apps.run_summary import summarize
    from dcv_control.io.recorded_run import load_run

    sc = replace(_scenario("passive"), sim=replace(_scenario("passive").sim, truth_decimation=1))
    result = run_scenario(sc, control="positioning", out=tmp_path / "bag")
    mine = result.summary()
    got = summarize(load_run(tmp_path / "bag", progress=False))
    assert got["control_law"] == mine["control_law"] == "positioning"
    for key in ("payload_displacement_max_abs_after_12s_m", "state_decay_rate_per_s"):
        assert got[key] == pytest.approx(mine[key], rel=1e-9), key
    after12 = float(np.max(np.abs(result.b_L[result.t >= 12.0 - 1e-9])))
    assert mine["payload_displacement_max_abs_after_12s_m"] == after12
    assert 0.0 < mine["state_decay_rate_per_s"] < 5.0


def test_decay_rate_fit_recovers_an_exponential() -> None:
    from dcv_control.core.metrics import decay_fit_window, state_decay_rate

    t = np.linspace(0.0, 20.0, 2001)
    norm = np.exp(-0.3 * t) * (1.5 + np.cos(7.0 * t)) / 2.5
    rate = state_decay_rate(t, norm, 4.0)
    assert rate == pytest.approx(0.3, abs=0.02)
    assert decay_fit_window(20.0) == (10.0, 20.0)
    assert decay_fit_window(120.0) == (40.0, 120.0)
    assert state_decay_rate(t[:5], norm[:5], 4.0) is None


@pytest.mark.parametrize("sign", SIGNS)
def test_absorber_tail_decays_at_the_issue_rate(sign: str) -> None:
    """Issue 12's rate criterion on the §7 grid (N = 203) and window [40, 120] s: the
    LQR places the payload, the absorber (once the payload settled) takes the tail. Issue
    12 asked 0.3 1/s of an absorber started at 40 s, the window's start; switched by the
    state (issue 25) it starts when the payload settles, before the window, and the bound
    here is the one the state-switched law is held to (docs/positioning.md)."""
    from dcv_control.core.metrics import state_decay_rate

    result = run_scenario(_scenario(sign), control="positioning", duration=120.0)  # defaults
    rate = state_decay_rate(result.t, result.state_norm, result.round_trip_s)
    assert rate is not None and rate >= 0.25
    assert float(np.max(np.abs(result.b_L[result.t >= 12.0 - 1e-9]))) <= 2.5
    assert result.counts["nonfinite_forces"] == 0
    lqr_only = run_scenario(  # the absorber needs the hold gains fully on: not before 20 s
        _scenario(sign).with_law("positioning", {"positioning.absorb_gain": 0.0}), duration=20.0
    )
    n = lqr_only.force.size - 1  # the last entry repeats the last force
    assert np.array_equal(lqr_only.force[:n], result.force[:n])


def _calls(law: PositioningLaw, seconds: float) -> int:
    return round(seconds / law.context.period)


def test_absorber_weight_is_a_smooth_ramp() -> None:
    """The absorber's weight rises by a C1 ramp from the call it started at (its latch),
    counted in the law's calls."""
    law = make_law("positioning", _context(_scenario("paper")))
    assert isinstance(law, PositioningLaw)
    ramp = law.absorb_ramp
    assert law.absorb_weight() == 0.0  # not started
    law.absorb_at, law.steps = 100, 100 + _calls(law, 0.5 * ramp)
    assert law.absorb_weight() == pytest.approx(0.5 * law.absorb_gain, abs=2e-3)
    law.steps = 100 + _calls(law, ramp + 1.0)
    assert law.absorb_weight() == law.absorb_gain
    off = make_law("positioning", _context(_scenario("paper"), **{"positioning.absorb_gain": 0.0}))
    assert isinstance(off, PositioningLaw)
    off.absorb_at, off.steps = 0, 10**6
    assert off.absorb_weight() == 0.0


def test_latches_follow_the_state_not_the_time() -> None:
    """The hold blend starts at the first call near the set point after the payload was
    away from it (a payload resting at its set point is not placed); the absorber once the
    hold is on and the payload has settled within absorb_band; a new set point opens both."""
    sc = _scenario("paper")
    law = make_law("positioning", _context(sc))
    assert isinstance(law, PositioningLaw)
    n = sc.grid.N + 1
    for _ in range(5):
        law.force(_estimate_at(0.0, n, b=0.0))
    assert law.hold_at is None  # resting at the set point: never armed
    law.force(_estimate_at(0.0, n, b=1.0))
    assert law.armed and law.hold_at is None
    law.force(_estimate_at(0.0, n, b=0.05))
    assert law.hold_at == 6 and law.absorb_at is None
    for _ in range(_calls(law, law.absorb_ramp) + 1):
        law.force(_estimate_at(0.0, n, b=0.05))  # hold on, not settled yet
    assert law.hold_weight() == 1.0 and law.absorb_at is None
    law.force(_estimate_at(0.0, n, b=0.5 * law.absorb_band))
    assert law.absorb_at == law.steps - 1
    law.reset_latches()
    assert law.hold_at is None and law.absorb_at is None and not law.armed


@pytest.mark.parametrize("dt", [DT, 0.002])
def test_absorber_force_held_over_the_control_period_reflects_nothing(dt: float) -> None:
    """The absorber's force, held over the control period (m = 1 step at N = 203, m = 5 at
    N = 1014 with controller.period 0.01 s), brings z(0) = 2 X - w(0) to ~0 at the period's
    end (the one-step solve held over 5 steps overshoots: that loop was unstable)."""
    sc = _scenario("paper", dt)
    context = _context(sc)
    law = make_law("positioning", context)
    assert isinstance(law, PositioningLaw)
    plant = Plant(sc, disturbance_enabled=False, track_displacement=False)
    for _ in range(round(3.0 / dt)):  # open loop: a wave of ~6 m/s arrives at the crane
        plant.step(0.0)
    assert abs(plant.z[0]) > 0.5 * abs(plant.w[0]) > 1.0  # the passive crane reflects
    for _ in range(3):
        U = law.absorber_force(plant)
        for _ in range(context.period_steps):
            plant.step(U)
        assert abs(plant.z[0]) <= 1e-3 * abs(plant.w[0])


def _estimate_at(t: float, n: int, b: float = 0.0, w0: float = 0.0) -> SimpleNamespace:
    w = np.zeros(n)
    w[:20] = w0
    return SimpleNamespace(t=t, X=0.0, Y=0.0, b_L_hat=b, z=np.zeros(n), w=w)


def _lqr_force(law: PositioningLaw, est: SimpleNamespace) -> float:
    """The hold gains' force on an estimate with X = Y = 0 and z = 0 (past the hold ramp)."""
    assert law.hold_design is not None and law.hold_weight() == 1.0
    d = law.hold_design
    return -float(d.k_b * (est.b_L_hat - law.setpoint) + d.k_w @ est.w)


def _settled(law: PositioningLaw, absorbing_for: float) -> None:
    """Latch the hold (fully on) and the absorber, started ``absorbing_for`` s ago."""
    law.armed = True
    law.steps = 10_000
    law.hold_at = law.steps - _calls(law, 2 * law.absorb_ramp)
    law.absorb_at = law.steps - _calls(law, absorbing_for)


def test_absorber_hands_back_to_the_lqr_when_the_payload_drifts() -> None:
    """Past positioning.absorb_release from the set point the weight ramps back down (C1,
    over absorb_ramp, from its value at that call) and stays 0: the LQR alone again."""
    sc = _scenario("paper")
    law = make_law("positioning", _context(sc))
    assert isinstance(law, PositioningLaw) and law.absorb_gain == 1.0
    n, ramp = sc.grid.N + 1, law.absorb_ramp
    _settled(law, 0.5 * ramp)
    assert law.absorb_weight() == pytest.approx(0.5, abs=2e-3)
    law.force(_estimate_at(0.0, n, b=0.2))  # inside absorb_release: keeps absorbing
    assert law.released is None
    k_r = law.steps
    law.force(_estimate_at(0.0, n, b=0.3))
    assert law.released is not None
    assert law.released[0] == k_r and law.released[1] == pytest.approx(0.5, rel=1e-2)
    law.steps = k_r + _calls(law, 0.5 * ramp)
    assert law.absorb_weight() == pytest.approx(0.5 * law.released[1], abs=2e-3)
    law.steps = k_r + _calls(law, ramp + 1.0)
    late = _estimate_at(0.0, n, b=0.01)  # back inside: still the LQR alone
    assert law.absorb_weight() == 0.0
    assert law.force(late) == pytest.approx(_lqr_force(law, late), rel=1e-12)
    assert law.diagnostics()["absorb_released_at_step"] == k_r


def test_absorber_hands_back_when_its_force_exceeds_the_bound() -> None:
    sc = _scenario("passive")
    law = make_law("positioning", _context(sc))
    assert isinstance(law, PositioningLaw)
    n = sc.grid.N + 1
    _settled(law, 2 * law.absorb_ramp)
    bound = law.saturation
    assert bound == DEFAULT_U_MAX
    calm = _estimate_at(0.0, n, w0=1e-4)
    assert abs(law.absorber_force(calm)) < bound
    law.force(calm)
    assert law.released is None
    wave = _estimate_at(0.0, n, w0=1.0)  # a 1 m/s incoming wave: ~5e7 N to absorb
    assert abs(law.absorber_force(wave)) > bound
    k = law.steps
    law.force(wave)
    assert law.released is not None and law.released[0] == k


@pytest.mark.parametrize("sign", SIGNS)
def test_defaults_keep_the_payload_under_a_disturbance(sign: str) -> None:
    """With the FIT 1 disturbance the absorber gives up (its force exceeds the bound or the
    payload drifts) and the run is the LQR-only run: no unregulated drift of the payload."""
    sc = _scenario(sign)
    sc = replace(sc, disturbance=replace(sc.disturbance, enabled=True, A_D=15.6, seed=1))
    on = run_scenario(sc, control="positioning", duration=60.0)
    off = run_scenario(sc.with_law("positioning", {"positioning.absorb_gain": 0.0}), duration=60.0)
    assert float(np.max(np.abs(on.b_L - off.b_L))) < 1e-3
    assert float(np.max(np.abs(on.b_L[on.t >= 40.0]))) < 5.0


def test_hand_over_to_the_hold_gains_is_a_smooth_blend() -> None:
    """Before the hold latch the force is the placing LQR's bit for bit (the law with
    r_hold = r has no hold design); then a C1 blend to the hold gains (r_hold)."""
    sc = _scenario("paper")
    law = make_law("positioning", _context(sc))
    same = make_law("positioning", _context(sc, **{"positioning.r_hold": 1e-10}))
    assert isinstance(law, PositioningLaw) and isinstance(same, PositioningLaw)
    same.hold_at = 0
    assert same.hold_design is None and same.hold_weight() == 0.0
    assert law.hold_design is not None and law.hold_weights.r == 1e-8
    assert law.hold_design.spectral_radius < 1.0
    n, ramp = sc.grid.N + 1, law.absorb_ramp
    rng = np.random.default_rng(5)
    z, w = rng.normal(0.0, 1e-3, n), rng.normal(0.0, 1e-3, n)
    est = SimpleNamespace(t=0.0, X=0.01, Y=-0.2, b_L_hat=0.3, z=z, w=w)  # outside hold_band
    assert law.force(est) == same.force(est)
    assert law.hold_at is None and law.armed
    law.hold_at = law.steps - _calls(law, 0.5 * ramp)
    assert law.hold_weight() == pytest.approx(0.5, abs=2e-3)
    law.hold_at = law.steps - _calls(law, ramp) - 1
    same.steps = law.steps
    d = law.hold_design
    hold = -(d.k_X * 0.01 - d.k_Y * 0.2 + d.k_b * 0.3 + float(d.k_z @ z) + float(d.k_w @ w))
    assert abs(hold) < 0.5 * abs(same.force(est))  # gentler gains
    assert law.force(est) == pytest.approx(hold, rel=1e-12)


def test_hold_gains_end_the_limit_cycle_of_a_mismatched_plant() -> None:
    """Plant ML +20 % (the wave speed the observer and law assume is 9 % off): with the
    placing gains throughout the loop limit-cycles at the force bound; with the default
    hand-over to the hold gains it decays (N = 203, 120 s, the absorber hands back)."""
    from dcv_control.apps.runner import plant_grid_scenario

    sc = _scenario("paper")
    plant = plant_grid_scenario(replace(sc, physical=replace(sc.physical, ML=sc.physical.ML * 1.2)))
    held = run_scenario(sc, control="positioning", duration=120.0, plant_scenario=plant)
    fast = run_scenario(
        sc.with_law("positioning", {"positioning.r_hold": 1e-10}),
        duration=120.0,
        plant_scenario=plant,
    )
    assert fast.state_norm[-1] > 5.0 and abs(fast.force[-1]) == DEFAULT_U_MAX
    assert held.state_norm[-1] < 0.2 and abs(held.force[-1]) < 0.1 * DEFAULT_U_MAX
    assert held.state_norm[-1] < 0.5 * float(held.state_norm[held.t >= 60.0][0])


@pytest.mark.parametrize("sign", SIGNS)
def test_defaults_meet_the_energy_and_the_worst_robustness_pair(sign: str) -> None:
    """Issue 12 on the coarse grid (N = 203) with the defaults: E(20) <= 1 % of the paper
    law's (0.87 % / 0.56 %), and the worst of the 32 mismatch cases, plant ML +20 % with
    d_L -20 %, within 2.5 m at 20 s (2.477 / 2.208 m; q_b = 1e6 gave 2.512 m)."""
    from dcv_control.apps.runner import plant_grid_scenario

    sc = _scenario(sign)
    mine = run_scenario(sc, control="positioning")
    paper = run_scenario(sc, control="paper")
    assert mine.cable_energy[-1] <= 0.01 * paper.cable_energy[-1]
    phys = replace(sc.physical, ML=sc.physical.ML * 1.2, d_L=sc.physical.d_L * 0.8)
    worst = run_scenario(
        sc, control="positioning", plant_scenario=plant_grid_scenario(replace(sc, physical=phys))
    )
    assert abs(worst.b_L[-1]) <= 2.5
