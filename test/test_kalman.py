"""``observer.estimator: kalman``: the acceptance criteria of issue 24 on the linear plant
under the positioning law (coarse grid, sim.dt = 0.01 s, no disturbance), and its
delayed-fix bookkeeping (docs/sensing.md)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.sensing_study import run_sensing, sensing_figures, window_errors
from dcv_control.core.config import load_params_files, scenario_from_params
from dcv_control.core.estimators import make_estimator
from dcv_control.core.estimators.kalman import KalmanEstimator
from dcv_control.core.measurement import Measurement

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "params" / "dcv_paper.yaml"
COARSE = {
    "sim.dt": 0.01,
    "controller.period": 0.01,
    "controller.law": "positioning",
    "disturbance.enabled": False,
}


def _scenario(preset: str, **values: object):
    files = [PAPER, ROOT / "params" / "sensors" / f"{preset}.yaml"]
    return scenario_from_params(load_params_files(files) | COARSE | dict(values))


@pytest.mark.parametrize(
    ("preset", "rms_max", "max_max"),
    [("nav_usbl", 1.0, 3.0), ("tactical_lbl", 0.15, 1.0), ("mems_usbl", 1.5, 4.5)],
)
def test_preset_error_bounds_on_60_600_s(preset: str, rms_max: float, max_max: float) -> None:
    s = run_sensing(_scenario(preset), 600.0)
    fig = sensing_figures(s)
    assert fig["estimate_error_rms_m"] <= rms_max
    assert fig["estimate_error_max_m"] <= max_max
    # no drift: the late RMS at most 1.1 x the early one
    assert fig["estimate_error_rms_late_m"] <= 1.1 * fig["estimate_error_rms_early_m"]
    assert fig["fixes_fused"] == fig["fixes_received"] >= 295
    sd = np.sqrt(s.variance[s.t >= 60.0])
    err = np.abs(s.b_L_hat - s.b_L)[s.t >= 60.0]
    assert np.mean(err <= 2.0 * sd) >= 0.9  # the published variance covers the error
    if preset == "nav_usbl":
        late = s.t >= 300.0
        assert np.max(np.abs(s.bias_hat[late] - s.bias[late]) / np.abs(s.bias[late])) <= 0.2


def test_outliers_are_gated() -> None:
    s = run_sensing(_scenario("nav_usbl", **{"position_fix.outlier_rate": 0.05}), 400.0)
    outliers = sum(abs(m.value[0] - s.b_L[round(m.sample_time / s.t[1])]) > 15.0 for m in s.fixes)
    assert outliers >= 5
    assert outliers <= s.counts["fixes_gated"] <= outliers + 3
    rms, mx = window_errors(s, 60.0)
    assert rms <= 1.0 and mx <= 3.0


def test_outage_grows_the_covariance_without_a_jump_at_the_return() -> None:
    sc = _scenario(
        "nav_usbl", **{"position_fix.outage_start": 200.0, "position_fix.outage_duration": 30.0}
    )
    s = run_sensing(sc, 260.0)
    dt = s.t[1]
    last = max(m.sample_time for m in s.fixes if m.sample_time < 200.0)
    first = min(m.arrival_time for m in s.fixes if m.sample_time >= 230.0)
    k0, k1 = round((last + 2.0) / dt), round(first / dt)
    var = s.variance[k0:k1]
    assert np.all(np.diff(var) > 0.0)  # no fix: the variance grows at every step
    assert var[-1] > 1.3 * var[0]
    err = s.b_L_hat - s.b_L
    assert np.all(np.abs(err[k0:k1]) <= 3.0 * np.sqrt(var))
    # the first fix after the outage moves the estimate by less than its own std
    jump = abs(err[k1] - err[k1 - 1])
    assert jump < math.sqrt(var[-1])
    assert abs(err[k1 + 10]) <= 3.0 * math.sqrt(s.variance[k1 + 10])


def _fix_run(fixes_at: dict[int, list[Measurement]], n: int = 600) -> KalmanEstimator:
    """A kalman estimator fed n synthetic samples (0.01 sin t m/s^2) and the fixes of
    ``fixes_at`` (step -> fixes arriving then)."""
    sc = _scenario("nav_usbl")
    est = make_estimator("kalman", sc.estimator_context())
    assert isinstance(est, KalmanEstimator)
    dt = sc.grid.dt
    for k in range(n):
        est.update(0.01 * math.sin(k * dt), fixes_at.get(k, []))
        est.advance(0.0)
    return est


def test_a_late_fix_is_fused_at_its_sample_time() -> None:
    """The same fix delivered 0.8 s late leaves the estimator where the fix delivered
    without latency (fused once the filter's axis reached it) does."""
    dt = _scenario("nav_usbl").grid.dt
    s = 200 * dt
    fix = Measurement("position_fix", s, s, (0.7,), (4.0,))
    late = Measurement("position_fix", s, s + 0.8, (0.7,), (4.0,))
    now = _fix_run({200: [fix]})
    later = _fix_run({280: [late]})
    none = _fix_run({})
    assert now.counts["fixes_fused"] == later.counts["fixes_fused"] == 1
    assert np.allclose(now.filter.x, later.filter.x, rtol=0, atol=1e-12)
    assert np.allclose(now.filter.P, later.filter.P, rtol=1e-12, atol=1e-18)
    # the filter's state is the same; the paper observer it aids took the corrected
    # velocity 0.8 s later (its cable state is not re-propagated): b_L^ differs by its
    # prediction over tau only
    assert now.estimate.b_L_hat == pytest.approx(later.estimate.b_L_hat, abs=1e-5)
    assert abs(now.estimate.b_L_hat - none.estimate.b_L_hat) > 1e-3  # the fix mattered
    assert now.estimate.b_L_variance < none.estimate.b_L_variance


def test_out_of_order_and_stale_fixes_are_refused_by_name() -> None:
    dt = _scenario("nav_usbl").grid.dt
    a = Measurement("position_fix", 300 * dt, 320 * dt, (0.5,), (4.0,))
    older = Measurement("position_fix", 250 * dt, 330 * dt, (0.5,), (4.0,))
    stale = Measurement("position_fix", 10 * dt, 580 * dt, (0.5,), (4.0,))  # 5.7 s > history
    est = _fix_run({320: [a], 330: [older], 580: [stale]})
    assert est.counts == {
        "fixes_received": 3,
        "missing_samples": 0,
        "crane_fused": 0,
        "fixes_fused": 1,
        "fixes_gated": 0,
        "fixes_stale": 1,
        "fixes_out_of_order": 1,
    }


def test_without_fixes_and_bias_kalman_is_the_paper_observer() -> None:
    """Ideal accelerometer, no fix: the filter's bias stays 0 and its estimate is the
    paper observer's (same integrator, same observer), the paper's variance NaN."""
    sc = _scenario("ideal")
    ctx = sc.estimator_context()
    paper, kalman = make_estimator("paper", ctx), make_estimator("kalman", ctx)
    dt = sc.grid.dt
    for k in range(500):
        a = 0.05 * math.cos(0.7 * k * dt)
        e1, e2 = paper.update(a), kalman.update(a)
        paper.advance(1.0e5)
        kalman.advance(1.0e5)
    assert math.isnan(e1.b_L_variance) and e2.b_L_variance > 0.0
    assert e2.b_L_hat == pytest.approx(e1.b_L_hat, abs=1e-9)
    assert e2.Y == pytest.approx(e1.Y, abs=1e-12)
    assert np.allclose(e2.z, e1.z, atol=1e-9) and np.allclose(e2.w, e1.w, atol=1e-9)


def test_the_estimate_message_carries_the_variance_and_old_messages_decode() -> None:
    from dcv_control.io import wire
    from dcv_control.io.estimate_msg import estimate_from_message, estimate_message

    sc = _scenario("nav_usbl")
    est = make_estimator("kalman", sc.estimator_context())
    e = est.update(0.0)
    N, nd = sc.grid.N, sc.grid.n_delay
    got = estimate_from_message(estimate_message(e), n_cells=N, n_delay=nd)
    assert got.b_L_variance == e.b_L_variance > 0.0
    paper = make_estimator("paper", sc.estimator_context()).update(0.0)
    assert math.isnan(
        estimate_from_message(estimate_message(paper), n_cells=N, n_delay=nd).b_L_variance
    )
    # a message recorded before the fields were appended ends after v: NaN, the rest
    # intact; one recorded before crane_position has the variance
    data = estimate_message(e)
    old = estimate_from_message(data[:-16], n_cells=N, n_delay=nd)
    assert math.isnan(old.b_L_variance) and old.b_L_hat == e.b_L_hat
    older = estimate_from_message(data[:-8], n_cells=N, n_delay=nd)
    assert older.b_L_variance == e.b_L_variance and math.isnan(older.b0_hat)
    trailing = wire.decode_state(wire.ESTIMATE_TYPE, data).trailing
    assert trailing[0] == e.b_L_variance and math.isnan(trailing[1])  # no crane readings


def test_dcv_sim_bag_analysis_reports_the_estimate_error(tmp_path: Path) -> None:
    """dcv-sim with nav_usbl records the fixes in the batches and the estimates;
    dcv-analyze's summary gives the estimate error on [60 s, end] and the fixes."""
    import yaml

    from dcv_control.apps.run_summary import summarize
    from dcv_control.apps.sim_cli import command
    from dcv_control.io.recorded_run import load_run

    coarse = tmp_path / "coarse.yaml"
    body: dict[str, dict[str, object]] = {}
    for key, value in COARSE.items():
        section, name = key.split(".")
        body.setdefault(section, {})[name] = value
    coarse.write_text(yaml.safe_dump({"/**": {"ros__parameters": body}}))
    nav = ROOT / "params" / "sensors" / "nav_usbl.yaml"
    bag = tmp_path / "bag"
    args = ["--params", str(PAPER), "--params", str(coarse), "--params", str(nav)]
    assert command([*args, "--disturbance", "off", "--duration", "80.0", "--out", str(bag)]) == 0
    summary = summarize(load_run(bag))
    assert summary["position_fixes_received"] == pytest.approx(40, abs=1)
    assert 0.0 < summary["estimate_error_rms_m"] <= 1.0
    assert summary["estimate_error_rms_m"] <= summary["estimate_error_max_m"] <= 3.0
