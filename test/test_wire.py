"""CDR builders: identical to rclpy's bytes, and round trips through the decoders."""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from dcv_control.io import wire
from dcv_control.io.topics import ALL_TOPICS, TRUTH_SUMMARY_LAYOUT
from dcv_control.io.wire_sensors import odometry, pose_with_covariance

HAVE_RCLPY = importlib.util.find_spec("rclpy") is not None
STAMPS = [0, 1, 999_999_999, 1_000_000_000, 20_001_087_922]


def _rclpy_time(stamp_ns: int) -> Any:
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def _rclpy_cases() -> list[tuple[str, bytes, Callable[[], Any]]]:
    """(name, our bytes, factory of the equal rclpy message)."""
    cases: list[tuple[str, bytes, Callable[[], Any]]] = []

    def clock_msg(s: int) -> Any:
        from rosgraph_msgs.msg import Clock

        return Clock(clock=_rclpy_time(s))

    def imu_msg(s: int, a: float, var: float) -> Any:
        from sensor_msgs.msg import Imu

        m = Imu()
        m.header.stamp = _rclpy_time(s)
        m.header.frame_id = "payload"
        m.orientation.w = 1.0
        m.orientation_covariance[0] = -1.0
        m.angular_velocity_covariance[0] = -1.0
        m.linear_acceleration.x = a
        m.linear_acceleration_covariance[0] = var
        return m

    def wrench_msg(s: int, f: float) -> Any:
        from geometry_msgs.msg import WrenchStamped

        m = WrenchStamped()
        m.header.stamp = _rclpy_time(s)
        m.header.frame_id = "crane"
        m.wrench.force.x = f
        return m

    def array_msg(data: list[float], label: str) -> Any:
        from std_msgs.msg import Float64MultiArray, MultiArrayDimension

        m = Float64MultiArray()
        m.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
        m.data = data
        return m

    from functools import partial

    for s in STAMPS:
        cases.append((f"clock{s}", wire.clock(s), partial(clock_msg, s)))
        cases.append(
            (
                f"imu{s}",
                wire.imu(s, -0.25 + s * 1e-12, accel_variance=0.01),
                partial(imu_msg, s, -0.25 + s * 1e-12, 0.01),
            )
        )
        cases.append(
            (
                f"wrench{s}",
                wire.wrench(s, 1.5e5 - s * 1e-9),
                partial(wrench_msg, s, 1.5e5 - s * 1e-9),
            )
        )
    rng = np.random.default_rng(3)
    for n, label in [(0, ""), (1, "a"), (3, "ab"), (8, "t,crane_velocity"), (17, "xyz")]:
        data = rng.normal(size=n).tolist()
        cases.append(
            (
                f"array{n}{label}",
                wire.float64_array(data, label),
                partial(array_msg, data, label),
            )
        )
    return cases + _typed_cases()


def _typed_cases() -> list[tuple[str, bytes, Callable[[], Any]]]:
    """The dcv_crane_msgs messages: our bytes and the equal rclpy message."""
    from functools import partial

    from dcv_control.ros import interfaces as msgs

    def header(m: Any, stamp_ns: int, frame: str) -> Any:
        m.header.stamp = _rclpy_time(stamp_ns)
        m.header.frame_id = frame
        return m

    def batch_msg(b: wire.AccelBatch) -> Any:
        m = msgs.AccelBatch(
            run_id=b.run_id,
            k_sample=b.k_sample,
            samples=list(b.samples),
            k_force=b.k_force,
            forces=list(b.forces),
            dt=b.dt,
            deadline_misses=b.deadline_misses,
            latency_s=b.latency_s,
            wall_s=b.wall_s,
        )
        return header(m, b.stamp_ns, "payload")

    def summary_msg(rows: np.ndarray, stamp_ns: int) -> Any:
        from dcv_crane_msgs.msg import TruthSample

        names = [n for n, _u in TRUTH_SUMMARY_LAYOUT]
        steps = [TruthSample(**dict(zip(names, r, strict=True))) for r in rows.tolist()]
        return header(msgs.TruthSummary(steps=steps), stamp_ns, "plant")

    def state_msg(cls: Any, frame: str, fields: dict[str, Any]) -> Any:
        return header(cls(**fields), wire.seconds_to_ns(fields["t"]), frame)

    rng = np.random.default_rng(5)
    cases: list[tuple[str, bytes, Callable[[], Any]]] = []
    for i, (ns, nf, run_id) in enumerate([(1, 0, ""), (10, 10, "3f9c0a7e12b4d5c6"), (0, 3, "x")]):
        b = wire.AccelBatch(
            k_sample=100 + i,
            samples=tuple(rng.normal(size=ns).tolist()),
            k_force=99 + i,
            forces=tuple(rng.normal(size=nf).tolist()),
            dt=1e-3,
            deadline_misses=i,
            latency_s=float("nan") if i == 0 else 0.002,
            wall_s=1.5 * i,
            stamp_ns=STAMPS[i + 1],
            run_id=run_id,
        )
        cases.append((f"batch{ns},{nf}", wire.accel_batch(b), partial(batch_msg, b)))
    for n in (1, 10):
        rows = rng.normal(size=(n, len(TRUTH_SUMMARY_LAYOUT)))
        stamp = wire.seconds_to_ns(float(rows[-1, 0]))
        cases.append((f"summary{n}", wire.truth_summary(rows), partial(summary_msg, rows, stamp)))
    z, w, v = rng.normal(size=11), rng.normal(size=11), rng.normal(size=4)
    est = {"t": 0.25, "crane_velocity": 1.0, "payload_velocity": -2.0}
    est |= {"payload_displacement": 3.0, "z": z, "w": w, "v": v, "run_id": "ab"}
    est |= {"payload_displacement_variance": 0.5, "crane_position": -7.5}
    cases.append(
        (
            "estimate",
            wire.estimate(0.25, 1.0, -2.0, 3.0, z, w, v, run_id="ab", bL_variance=0.5, b0=-7.5),
            partial(state_msg, msgs.ObserverEstimate, "cable", est),
        )
    )
    phys = {"t": 0.25, "crane_velocity": 1.0, "payload_velocity": -2.0}
    phys |= {"payload_displacement": 3.0, "cable_velocity": z, "cable_slope": w, "delay_line": v}
    cases.append(
        (
            "physical",
            wire.estimate_physical(0.25, 1.0, -2.0, 3.0, z, w, v),
            partial(state_msg, msgs.ObserverPhysical, "cable", phys),
        )
    )
    truth = {"t": 20.001, "crane_velocity": 1.0, "payload_velocity": -2.0}
    truth |= {"crane_displacement": 0.5, "payload_displacement": 3.0, "z": z, "w": w}
    cases.append(
        (
            "truth_state",
            wire.truth_state(20.001, 1.0, -2.0, 0.5, 3.0, z, w),
            partial(state_msg, msgs.TruthState, "plant", truth),
        )
    )
    return cases


def _assert_same_cdr(ours: bytes, theirs: bytes, msg: Any, name: str) -> None:
    """Equal bytes, except that rclpy's alignment padding is uninitialised where ours is 0."""
    from rclpy.serialization import deserialize_message

    assert len(ours) == len(theirs), name
    diff = [i for i in range(len(ours)) if ours[i] != theirs[i]]
    assert all(ours[i] == 0 for i in diff), (name, diff)
    # the differing bytes are padding: zeroing them in rclpy's bytes changes nothing
    msgtype = _msgtype(msg)
    assert wire.canonical(msgtype, theirs) == wire.canonical(msgtype, ours), name
    back = deserialize_message(ours, type(msg))
    assert back == msg or _nan_equal(back, msg), name


def _nan_equal(a: Any, b: Any) -> bool:
    """Messages equal field by field, NaN equal to NaN (latency_s of a batch)."""
    fields = a.get_fields_and_field_types()
    return all(
        np.array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f)), equal_nan=True)
        if isinstance(getattr(a, f), (float, np.ndarray, list))
        else getattr(a, f) == getattr(b, f)
        for f in fields
    )


def _msgtype(msg: Any) -> str:
    mod = type(msg).__module__.split(".")[0]
    return f"{mod}/msg/{type(msg).__name__}"


@pytest.mark.skipif(not HAVE_RCLPY, reason="rclpy not importable")
def test_hot_messages_identical_to_rclpy() -> None:
    from rclpy.serialization import serialize_message

    for name, ours, factory in _rclpy_cases():
        msg = factory()
        _assert_same_cdr(ours, serialize_message(msg), msg, name)


@pytest.mark.skipif(not HAVE_RCLPY, reason="rclpy not importable")
def test_diagnostics_and_parameter_event_identical_to_rclpy() -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue
    from rclpy.serialization import serialize_message

    stamp = 3_000_000_123
    ours = wire.diagnostic_array(
        stamp,
        [
            wire.DiagnosticStatus("plant_sim", wire.DIAG_OK, "running", "", {"steps": "3000"}),
            wire.DiagnosticStatus("observer", wire.DIAG_WARN, "late", "hw", {"a": "1", "b": "x"}),
        ],
    )
    m = DiagnosticArray()
    m.header.stamp = _rclpy_time(stamp)
    m.status = [
        DiagnosticStatus(
            level=bytes([0]),
            name="plant_sim",
            message="running",
            hardware_id="",
            values=[KeyValue(key="steps", value="3000")],
        ),
        DiagnosticStatus(
            level=bytes([1]),
            name="observer",
            message="late",
            hardware_id="hw",
            values=[KeyValue(key="a", value="1"), KeyValue(key="b", value="x")],
        ),
    ]
    _assert_same_cdr(ours, serialize_message(m), m, "diagnostics")

    ours = wire.parameter_event(
        stamp,
        "/controller",
        new={"gains.F0": 8.57e5, "enabled": True, "seed": 7, "mode": "lockstep"},
        changed={
            "gains.F1": -2.9e6,
            "v": [1.0, 2.0],
            "ia": [1, 2, 3],
            "sa": ["x", "yy"],
            "ba": [True, False, True],
            "by": b"\x01\x02",
        },
        deleted=["old"],
    )
    ev = ParameterEvent(stamp=_rclpy_time(stamp), node="/controller")
    ev.new_parameters = [
        Parameter(
            name="gains.F0",
            value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=8.57e5),
        ),
        Parameter(
            name="enabled", value=ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True)
        ),
        Parameter(
            name="seed", value=ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=7)
        ),
        Parameter(
            name="mode",
            value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="lockstep"),
        ),
    ]
    ev.changed_parameters = [
        Parameter(
            name="gains.F1",
            value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=-2.9e6),
        ),
        Parameter(
            name="v",
            value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=[1.0, 2.0]
            ),
        ),
        Parameter(
            name="ia",
            value=ParameterValue(
                type=ParameterType.PARAMETER_INTEGER_ARRAY, integer_array_value=[1, 2, 3]
            ),
        ),
        Parameter(
            name="sa",
            value=ParameterValue(
                type=ParameterType.PARAMETER_STRING_ARRAY, string_array_value=["x", "yy"]
            ),
        ),
        Parameter(
            name="ba",
            value=ParameterValue(
                type=ParameterType.PARAMETER_BOOL_ARRAY, bool_array_value=[True, False, True]
            ),
        ),
        Parameter(
            name="by",
            value=ParameterValue(
                type=ParameterType.PARAMETER_BYTE_ARRAY, byte_array_value=[b"\x01", b"\x02"]
            ),
        ),
    ]
    ev.deleted_parameters = [Parameter(name="old")]
    _assert_same_cdr(ours, serialize_message(ev), ev, "parameter_event")


def test_hot_messages_match_typestore() -> None:
    """Without rclpy: the struct encoders equal rosbags' serialisation."""
    ts = wire.typestore()
    T = ts.types
    for s in STAMPS:
        sec, nsec = wire.split_stamp(s)
        stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        assert wire.clock(s) == bytes(
            ts.serialize_cdr(T["rosgraph_msgs/msg/Clock"](clock=stamp), "rosgraph_msgs/msg/Clock")
        )
        dec = ts.deserialize_cdr(wire.imu(s, 2.5, accel_variance=0.04), "sensor_msgs/msg/Imu")
        assert (dec.header.stamp.sec, dec.header.stamp.nanosec) == (sec, nsec)
        assert dec.header.frame_id == "payload"
        assert dec.linear_acceleration.x == 2.5
        assert dec.orientation_covariance[0] == -1.0
        assert dec.angular_velocity_covariance[0] == -1.0
        assert dec.linear_acceleration_covariance[0] == 0.04
        dec = ts.deserialize_cdr(wire.wrench(s, -7.0), "geometry_msgs/msg/WrenchStamped")
        assert dec.wrench.force.x == -7.0
        assert dec.header.frame_id == "crane"
    for n in (0, 1, 5):
        data = np.arange(n, dtype=np.float64)
        ours = wire.float64_array(data, "lab")
        if n == 0:  # rmw_fastrtps' 4-byte zero tail for an empty float64[] (see wire.py)
            assert ours[-4:] == bytes(4)
            ours = ours[:-4]
        dim = T["std_msgs/msg/MultiArrayDimension"](label="lab", size=n, stride=n)
        msg = T["std_msgs/msg/Float64MultiArray"](
            layout=T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0), data=data
        )
        assert ours == bytes(ts.serialize_cdr(msg, "std_msgs/msg/Float64MultiArray"))


def test_no_stamp_before_zero() -> None:
    """Encoders refuse a stamp before t = 0 (rclpy's Time.from_msg raises on sec < 0);
    the decoders still read one from an older bag."""
    for encode in (wire.clock, lambda s: wire.imu(s, 0.0), lambda s: wire.wrench(s, 0.0)):
        with pytest.raises(wire.WireError, match="before t = 0"):
            encode(-1)
    ts = wire.typestore()
    T = ts.types
    old = T["rosgraph_msgs/msg/Clock"](clock=T["builtin_interfaces/msg/Time"](sec=-1, nanosec=9))
    raw = bytes(ts.serialize_cdr(old, "rosgraph_msgs/msg/Clock"))
    assert wire.decode_clock(raw) == -wire.NS_PER_S + 9


def test_round_trips() -> None:
    for s in STAMPS:
        assert wire.decode_clock(wire.clock(s)) == s
        sample = wire.decode_imu(wire.imu(s, -1.25, accel_variance=0.5))
        assert (sample.stamp_ns, sample.frame_id, sample.accel_x, sample.accel_variance) == (
            s,
            "payload",
            -1.25,
            0.5,
        )
        assert wire.decode_wrench(wire.wrench(s, 3.0e5)) == (s, 3.0e5)
    values = np.linspace(-1, 1, 2 * len(TRUTH_SUMMARY_LAYOUT))
    summary = wire.truth_summary(values, stamp_ns=7)
    np.testing.assert_array_equal(wire.decode_truth_summary(summary).reshape(-1), values)
    np.testing.assert_array_equal(wire.layout_vector(wire.TRUTH_SUMMARY_TYPE, summary), values)
    assert wire.decode(wire.TRUTH_SUMMARY_TYPE, summary).header.stamp.nanosec == 7

    z, w = np.linspace(0, 1, 11), np.linspace(1, 2, 11)
    state = wire.truth_state(0.5, 1.0, 2.0, 3.0, 4.0, z, w)
    vec = np.concatenate([[0.5, 1, 2, 3, 4, 10], z, w])
    np.testing.assert_array_equal(wire.layout_vector(wire.TRUTH_STATE_TYPE, state), vec)
    assert wire.from_layout_vector(wire.TRUTH_STATE_TYPE, vec) == state
    decoded = wire.decode_state(wire.TRUTH_STATE_TYPE, state)
    assert (decoded.stamp_ns, decoded.frame_id, decoded.run_id) == (500_000_000, "plant", "")

    v = np.arange(4.0)
    est = wire.estimate(0.5, 1.0, 2.0, 4.0, z, w, v, run_id="r1")
    vec = np.concatenate([[0.5, 1, 2, 4, 10, 3], z, w, v])
    np.testing.assert_array_equal(wire.layout_vector(wire.ESTIMATE_TYPE, est), vec)
    assert wire.decode_state(wire.ESTIMATE_TYPE, est).run_id == "r1"
    assert wire.from_layout_vector(wire.ESTIMATE_TYPE, vec) == wire.estimate(
        0.5, 1.0, 2.0, 4.0, z, w, v
    )
    phys = wire.estimate_physical(0.5, 1.0, 2.0, 4.0, z, w, v)
    np.testing.assert_array_equal(wire.layout_vector(wire.ESTIMATE_PHYSICAL_TYPE, phys), vec)
    assert wire.from_layout_vector(wire.ESTIMATE_PHYSICAL_TYPE, vec) == phys
    # the old layout: the same vectors in a Float64MultiArray
    old = wire.float64_array(vec, "t,X,Y,bL,N,n_delay,z[11],w[11],v[4]")
    np.testing.assert_array_equal(wire.layout_vector(wire.LEGACY_ARRAY_TYPE, old), vec)

    diag = wire.decode(
        "diagnostic_msgs/msg/DiagnosticArray",
        wire.diagnostic_array(
            5, [wire.DiagnosticStatus("n", wire.DIAG_ERROR, "m", "", {"k": "v"})]
        ),
    )
    assert diag.status[0].level == wire.DIAG_ERROR
    assert diag.status[0].values[0].key == "k"
    ev = wire.decode(
        "rcl_interfaces/msg/ParameterEvent",
        wire.parameter_event(5, "/n", changed={"gains.F0": 1.0}),
    )
    assert ev.node == "/n"
    assert ev.changed_parameters[0].value.double_value == 1.0


def test_builder_for_every_topic() -> None:
    """Every topic of topics.py has a builder whose bytes deserialise as its type."""
    z = np.zeros(5)
    builders = {
        "rosgraph_msgs/msg/Clock": wire.clock(1),
        "sensor_msgs/msg/Imu": wire.imu(1, 0.0),
        "geometry_msgs/msg/WrenchStamped": wire.wrench(1, 0.0),
        wire.ACCEL_BATCH_TYPE: wire.accel_batch(wire.AccelBatch(0, (0.0,), 0, (), 1e-3)),
        wire.ESTIMATE_TYPE: wire.estimate(0, 0, 0, 0, z, z, z[:2]),
        wire.ESTIMATE_PHYSICAL_TYPE: wire.estimate_physical(0, 0, 0, 0, z, z, z[:2]),
        wire.TRUTH_SUMMARY_TYPE: wire.truth_summary(np.zeros(8)),
        wire.TRUTH_STATE_TYPE: wire.truth_state(0, 0, 0, 0, 0, z, z),
        wire.TRUTH_TENSION_TYPE: wire.truth_tension(0, z, z),
        "diagnostic_msgs/msg/DiagnosticArray": wire.diagnostic_array(1, []),
        "rcl_interfaces/msg/ParameterEvent": wire.parameter_event(1, "/n"),
        "geometry_msgs/msg/PoseWithCovarianceStamped": pose_with_covariance(1, 0.5, 4.0),
        "nav_msgs/msg/Odometry": odometry(1, 0.1, 0.2, 1e-4, 2.5e-5),
    }
    ts = wire.typestore()
    for spec in ALL_TOPICS:
        wire.decode(spec.msgtype, builders[spec.msgtype])
        if spec.msgtype.startswith("dcv_crane_msgs/"):  # rosbags' strict decoder too
            ts.deserialize_cdr(builders[spec.msgtype], spec.msgtype)


def test_bad_bytes_raise_wire_error() -> None:
    with pytest.raises(wire.WireError, match="truncated"):
        wire.decode_float64_array(wire.float64_array([1.0, 2.0])[:-3])
    with pytest.raises(wire.WireError, match="CDR"):
        wire.decode_wrench(b"\x01\x00")
    with pytest.raises(wire.WireError, match="8 values"):
        wire.truth_summary([1.0, 2.0])
    with pytest.raises(wire.WireError):
        wire.decode("std_msgs/msg/Float64MultiArray", b"\x00\x01\x00\x00\xff")
    z = np.zeros(5)
    with pytest.raises(wire.WireError, match="truncated"):
        wire.decode_state(wire.ESTIMATE_TYPE, wire.estimate(0, 0, 0, 0, z, z, z)[:-1])
    with pytest.raises(wire.WireError, match="truncated"):
        wire.decode_accel_batch(wire.accel_batch(wire.AccelBatch(0, (1.0,), 0, (), 1e-3))[:-8])
    # recorded before crane_position was appended: the variance, and NaN for the position
    older = wire.decode_state(
        wire.ESTIMATE_TYPE, wire.estimate(0, 0, 0, 0, z, z, z, bL_variance=2.0)[:-8]
    )
    assert older.trailing[0] == 2.0 and np.isnan(older.trailing[1])
    with pytest.raises(wire.WireError, match="expected dcv_crane_msgs/msg/AccelBatch"):
        wire.decode_accel_batch(wire.clock(0), "rosgraph_msgs/msg/Clock")
    with pytest.raises(wire.WireError, match="not a dcv_crane_msgs state message"):
        wire.layout_vector("rosgraph_msgs/msg/Clock", wire.clock(0))
    with pytest.raises(wire.WireError, match="N \\+ 1 = 11"):
        wire.from_layout_vector(wire.TRUTH_STATE_TYPE, np.array([0, 0, 0, 0, 0, 10.0, 1.0]))


@pytest.mark.skipif(not HAVE_RCLPY, reason="rclpy not importable")
def test_nodes_diagnostics_bytes_read_by_rclpy() -> None:
    """The nodes publish their /diagnostics as CDR bytes (ros_io.diagnostics_msg): rclpy
    reads back the level (given as rclpy's bytes constant or an int), the strings and
    every value, stamped to the ns."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.serialization import deserialize_message

    from dcv_control.ros.ros_io import diagnostics_msg

    values = {"steps": 3000, "rate": "998.5", "ünï": 1.5e-7}
    for level, code in ((DiagnosticStatus.WARN, 1), (2, 2)):
        msg = deserialize_message(
            diagnostics_msg("dcv/x", level, "m é", values, 12.3), DiagnosticArray
        )
        (st,) = msg.status
        assert st.level == bytes([code]) and (st.name, st.message) == ("dcv/x", "m é")
        assert st.hardware_id == "sim"
        assert {kv.key: kv.value for kv in st.values} == {k: str(v) for k, v in values.items()}
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 300_000_000)
