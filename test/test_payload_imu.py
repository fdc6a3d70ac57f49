"""``/dcv/payload/imu``: the accelerometer as ``sensor_msgs/Imu`` beside the batch (its
newest sample per period, stamped at its sample time, covariance from the noise model),
and in a ``dcv-sim`` bag with the true and estimated bias in /diagnostics."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from dcv_control.core.config import load_params_files, scenario_from_params
from dcv_control.core.measurement import Measurement
from dcv_control.io import topics, wire
from dcv_control.io.wire_sensors import PeriodSensors, accelerometer_variance, imu_messages

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "params" / "dcv_paper.yaml"
COARSE = {
    "sim.dt": 0.01,
    "controller.period": 0.05,
    "controller.law": "positioning",
    "disturbance.enabled": False,
}


def _scenario(preset: str = "mems_usbl", **values: object):
    files = [PAPER, ROOT / "params" / "sensors" / f"{preset}.yaml"]
    return scenario_from_params(load_params_files(files) | COARSE | dict(values))


def _batch(k_sample: int, samples: tuple[float, ...], stamp_ns: int = 7) -> wire.AccelBatch:
    return wire.AccelBatch(k_sample, samples, k_sample, (), 0.01, stamp_ns=stamp_ns)


def test_variance_is_the_white_noise_of_one_sample() -> None:
    sc = _scenario(**{"accelerometer.quantisation": 1.0e-3, "sim.measurement_noise_std": 2e-3})
    dt = sc.grid.dt
    nd = sc.accelerometer.noise_density
    want = nd**2 / dt + 1.0e-6 / 12.0 + 4.0e-6
    assert accelerometer_variance(sc, dt) == pytest.approx(want, rel=1e-12)
    assert accelerometer_variance(_scenario("ideal"), dt) == 0.0
    with pytest.raises(ValueError, match="dt = 0.0 s must be positive"):
        accelerometer_variance(sc, 0.0)


def test_imu_is_the_newest_finite_sample_at_its_sample_time() -> None:
    dt, n_delay = 0.01, 10
    [(spec, log_ns, data)] = imu_messages(_batch(20, (0.1, 0.2, math.nan)), dt, n_delay, 2.5e-3)
    assert spec is topics.PAYLOAD_IMU and log_ns == 7
    msg = wire.decode(spec.msgtype, data)
    assert msg.header.frame_id == "payload"
    # the last sample is lost: the one before, arrived at step 21, taken at step 11
    assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == wire.seconds_to_ns(11 * dt)
    assert msg.linear_acceleration.x == 0.2
    assert msg.linear_acceleration_covariance[0] == 2.5e-3
    assert msg.orientation_covariance[0] == -1.0 and msg.angular_velocity_covariance[0] == -1.0
    assert (msg.orientation.x, msg.orientation.w) == (0.0, 1.0)
    # none for samples taken before t = 0, or lost
    assert imu_messages(_batch(5, (0.1, 0.2)), dt, n_delay, 1.0) == []
    assert imu_messages(_batch(30, (math.nan,)), dt, n_delay, 1.0) == []
    # taken at exactly t = 0 is published
    assert len(imu_messages(_batch(9, (0.1, 0.2)), dt, n_delay, 1.0)) == 1
    # a run started at t_0 = 1000 s (sim.start_time): stamps on its clock
    [(_s, _l, data)] = imu_messages(_batch(20, (0.1,)), dt, n_delay, 1.0, start_time=1000.0)
    msg = wire.decode(topics.PAYLOAD_IMU.msgtype, data)
    stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    assert stamp == wire.seconds_to_ns(1000.0 + 10 * dt)


def test_period_sensors_adds_the_imu_after_the_readings() -> None:
    sc = _scenario()
    ps = PeriodSensors(sc, sc.grid)
    assert ps.variance == accelerometer_variance(sc, sc.grid.dt) > 0.0
    fix = Measurement("position_fix", 0.5, 1.2, (1.5,), (4.0,))
    batch = wire.AccelBatch(200, (0.3,), 200, (), sc.grid.dt, stamp_ns=9, measurements=(fix,))
    got = ps.messages(batch)
    assert [spec for spec, _log, _d in got] == [topics.POSITION_FIX, topics.PAYLOAD_IMU]


def test_dcv_sim_bag_records_the_imu_and_the_bias(tmp_path: Path) -> None:
    """Every period's newest sample is on /dcv/payload/imu, logged with its batch and
    stamped n_delay steps before the step it arrived at; /diagnostics holds the true bias
    and the kalman's estimate and counts."""
    from rosbags.highlevel import AnyReader

    from dcv_control.apps.runner import run_scenario
    from dcv_control.io.recorded_run import load_run

    sc = _scenario()
    bag = tmp_path / "bag"
    run_scenario(sc, duration=6.0, out=bag)
    batches: dict[int, wire.AccelBatch] = {}
    imus: list[tuple[int, object]] = []
    with AnyReader([bag], default_typestore=wire.typestore()) as reader:
        names = (topics.ACCEL_BATCH.name, topics.PAYLOAD_IMU.name)
        conns = [c for c in reader.connections if c.topic in names]
        assert {c.msgtype for c in conns} >= {"sensor_msgs/msg/Imu"}
        for conn, log_ns, raw in reader.messages(connections=conns):
            if conn.topic == topics.ACCEL_BATCH.name:
                batches[log_ns] = wire.decode_accel_batch(raw, conn.msgtype)
            else:
                imus.append((log_ns, reader.deserialize(raw, conn.msgtype)))
    n_delay, dt = sc.grid.n_delay, sc.grid.dt
    expected = [b for b in batches.values() if b.samples and b.k_sample + len(b.samples) > n_delay]
    assert len(imus) == len(expected) > 100
    for log_ns, msg in imus:
        b = batches[log_ns]
        k = b.k_sample + len(b.samples) - 1
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert stamp == wire.seconds_to_ns((k - n_delay) * dt)
        assert msg.linear_acceleration.x == b.samples[-1]
        assert msg.linear_acceleration_covariance[0] == accelerometer_variance(sc, dt)
    diag = load_run(bag, progress=False).diagnostics["dcv/offline_runner"]
    bias = sc.accelerometer.bias
    assert abs(float(diag["accelerometer_bias"]) - bias) < 0.01 * bias  # 5 s of walk
    assert np.isfinite(float(diag["bias_estimate"])) and float(diag["bias_std"]) > 0.0
    assert int(diag["fixes_received"]) == int(diag["fixes_fused"]) >= 1
