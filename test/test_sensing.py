"""The sensor models: the accelerometer's errors on every backend, the acoustic position
fix, and the drift of the accelerometer alone (docs/sensing.md)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dcv_control.apps.sensing_study import run_sensing
from dcv_control.core.config import load_params_files, scenario_from_params
from dcv_control.core.schema_sensing import AccelerometerConfig, PositionFixConfig
from dcv_plant_sim.core.backends.linear import LinearPlant
from dcv_plant_sim.core.sensors.position_fix import PositionFixSensor

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "params" / "dcv_paper.yaml"
COARSE = {"sim.dt": 0.01, "controller.period": 0.01, "disturbance.enabled": False}


def _scenario(**values: object):
    params = load_params_files(PAPER) | COARSE | dict(values)
    return scenario_from_params(params)


def _samples(scenario, n: int) -> tuple[np.ndarray, np.ndarray, LinearPlant]:
    """Ideal and reported samples of n open-loop steps (the same plant, zero force)."""
    ideal = LinearPlant(replace(scenario, accelerometer=AccelerometerConfig()))
    real = LinearPlant(scenario)
    a, b = np.empty(n), np.empty(n)
    for k in range(n):
        a[k], b[k] = ideal.measurement(), real.measurement()
        assert real.measurement() == b[k] or math.isnan(b[k])  # one draw per step
        ideal.step(0.0)
        real.step(0.0)
    return a, b, real


def test_ideal_accelerometer_is_the_identity_and_draws_nothing() -> None:
    scenario = _scenario()
    plant = LinearPlant(scenario)
    state = plant.accelerometer.rng.bit_generator.state
    for _ in range(50):
        assert plant.measurement() == plant.hold.measurement()
        plant.step(1.0e5)
    assert not plant.accelerometer.active
    assert plant.accelerometer.rng.bit_generator.state == state


def test_accelerometer_bias_scale_noise_and_quantisation() -> None:
    dt = _scenario().grid.dt
    sc = _scenario(**{"accelerometer.bias": 0.01, "accelerometer.scale_factor": 0.02})
    a, b, _ = _samples(sc, 400)
    assert np.allclose(b, 1.02 * a + 0.01, rtol=0, atol=1e-12)
    density = 1.0e-3
    a, b, _ = _samples(_scenario(**{"accelerometer.noise_density": density}), 4000)
    std = float(np.std(b - a))
    assert std == pytest.approx(density / math.sqrt(dt), rel=0.05)
    lsb = 1.0e-3
    a, b, _ = _samples(_scenario(**{"accelerometer.quantisation": lsb}), 300)
    assert np.allclose(b / lsb, np.round(b / lsb), atol=1e-9)
    assert np.max(np.abs(b - a)) <= 0.5 * lsb + 1e-12


def test_accelerometer_random_walk_and_dropouts() -> None:
    walk = 1.0e-3
    dt = _scenario().grid.dt
    finals = []
    for seed in range(40):
        sc = _scenario(**{"accelerometer.bias_walk": walk, "sim.noise_seed": seed})
        plant = LinearPlant(sc)
        for _ in range(500):
            plant.measurement()
            plant.step(0.0)
        finals.append(plant.accelerometer.walk)
    # Var b_w(t) = walk^2 t: 40 walks of 500 steps, the std within 25 %
    assert float(np.std(finals)) == pytest.approx(walk * math.sqrt(500 * dt), rel=0.25)
    a, b, plant = _samples(_scenario(**{"accelerometer.dropout_rate": 0.1}), 3000)
    lost = np.isnan(b)
    assert plant.accelerometer.dropped == int(lost.sum())
    assert 0.08 < lost.mean() < 0.12
    assert np.array_equal(b[~lost], a[~lost])


def _fixes(**values: object):
    sc = _scenario(**{f"position_fix.{k}": v for k, v in values.items()})
    plant = LinearPlant(sc)
    sensor = PositionFixSensor(sc, sc.grid.dt)
    fixes, truth_at = [], {}
    for _ in range(round(400.0 / sc.grid.dt)):
        truth_at[round(plant.t / sc.grid.dt)] = (plant.truth.b_L, plant.truth.b0)
        fixes.extend(sensor.observe(plant.truth, plant.t))
        plant.step(0.0)
    return sc, sensor, fixes, truth_at


def test_position_fix_latency_period_and_usbl_noise() -> None:
    sc, _, fixes, truth_at = _fixes(processing_time=0.3)
    dt = sc.grid.dt
    assert len(fixes) == pytest.approx(400.0 / 2.0, abs=2)
    samples = np.array([m.sample_time for m in fixes])
    assert np.allclose(np.diff(samples), 2.0, atol=dt)
    L = sc.physical.L
    errors, latency = [], []
    for m in fixes:
        truth, b0 = truth_at[round(m.sample_time / dt)]
        slant = math.hypot(L, truth - b0)
        latency.append(m.arrival_time - m.sample_time - (slant / 1500.0 + 0.3))
        errors.append((m.value[0] - truth) / (0.002 * slant))
        assert m.variance[0] == pytest.approx((0.002 * slant) ** 2, rel=1e-3)
    assert min(latency) >= -0.5 * dt - 1e-9 and max(latency) <= 0.5 * dt + 1e-9
    assert float(np.std(errors)) == pytest.approx(1.0, rel=0.15)


def test_position_fix_lbl_outliers_dropouts_and_outage() -> None:
    sc, sensor, fixes, truth_at = _fixes(
        mode="lbl", sigma=0.2, outlier_rate=0.1, dropout_rate=0.1,
        outage_start=100.0, outage_duration=30.0,
    )  # fmt: skip
    dt = sc.grid.dt
    errors = np.array([m.value[0] - truth_at[round(m.sample_time / dt)][0] for m in fixes])
    big = np.abs(errors) > 10.0
    assert int(big.sum()) == sensor.counts["outliers"] > 5
    assert np.allclose(np.abs(errors[big]), 30.0, atol=1.5)
    assert float(np.std(errors[~big])) == pytest.approx(0.2, rel=0.2)
    assert len(fixes) == sensor.counts["taken"] - sensor.counts["lost"]
    assert sensor.counts["lost"] > 5
    assert not any(100.0 <= m.sample_time < 130.0 for m in fixes)
    again = _fixes(mode="lbl", sigma=0.2, outlier_rate=0.1, dropout_rate=0.1,
                   outage_start=100.0, outage_duration=30.0)[2]  # fmt: skip
    assert again == fixes  # seeded: the same run twice


def test_position_fix_refuses_a_bad_mode_and_period() -> None:
    sc = _scenario()
    with pytest.raises(ValueError, match="position_fix.period"):
        PositionFixSensor(replace(sc, position_fix=PositionFixConfig(period=1e-4)), 0.01)
    with pytest.raises(ValueError, match="position_fix.mode"):
        PositionFixSensor(replace(sc, position_fix=PositionFixConfig(mode="gps")), 0.01)


def test_accelerometer_alone_drifts_as_b_t2_over_2() -> None:
    """The paper's observer with a biased accelerometer, positioning law: the estimate's
    error is b t^2 / 2 (within 5 %): the reason for the position fix."""
    b = 0.01
    sc = _scenario(**{"accelerometer.bias": b, "controller.law": "positioning"})
    s = run_sensing(sc, 60.0)
    e = s.b_L_hat - s.b_L
    tau = sc.grid.tau
    for t in (20.0, 40.0, 59.0):
        k = round(t / sc.grid.dt)
        expected = b * (s.t[k] - tau) ** 2 / 2.0
        assert e[k] == pytest.approx(expected, rel=0.05), t


def _sim_json(*args: str) -> tuple[int, str, str]:
    import io
    from contextlib import redirect_stderr, redirect_stdout

    from dcv_control.apps.sim_cli import command

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            code = command(list(args))
        except SystemExit as exc:  # argparse
            code = int(exc.code or 0)
    return code, out.getvalue(), err.getvalue()


def test_seed_seeds_every_source_and_a_negative_seed_is_refused(tmp_path: Path) -> None:
    """--seed S seeds the sensors too: without a disturbance two runs of one seed are
    alike and another seed differs (the accelerometer's noise and walk, the fixes);
    --seed -1: exit 2 naming --seed."""
    import json

    import yaml

    params = tmp_path / "sensing.yaml"
    body = {k.split(".")[0]: {} for k in COARSE}
    for key, value in COARSE.items():
        body[key.split(".")[0]][key.split(".")[1]] = value
    body["accelerometer"] = {"noise_density": 1.0e-3, "bias_walk": 1.0e-4}
    body["sim"] |= {"sensors": "position_fix"}
    params.write_text(yaml.safe_dump({"/**": {"ros__parameters": body}}))
    base = ("--params", str(PAPER), "--params", str(params), "--duration", "5.0", "--json")
    runs = []
    for seed in ("3", "3", "4"):
        code, out, _ = _sim_json(*base, "--seed", seed, "--disturbance", "off")
        assert code == 0
        runs.append(json.loads(out))
    keys = ("payload_displacement_final_m", "force_max_abs_N")
    assert [runs[0][k] for k in keys] == [runs[1][k] for k in keys]
    assert [runs[0][k] for k in keys] != [runs[2][k] for k in keys]
    code, _, err = _sim_json(*base, "--seed", "-1")
    assert code == 2 and "--seed = -1" in err


def test_seed_sets_the_noise_seed_apart_from_the_disturbance_seed() -> None:
    from dcv_control.apps.sim_cli import SEED_MAX, noise_seed_of

    assert noise_seed_of(3) == 4 and noise_seed_of(SEED_MAX) == 0
