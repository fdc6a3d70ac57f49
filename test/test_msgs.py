"""The typed interfaces of dcv_crane_msgs: bags of both writers read by both readers, the
old Float64MultiArray layout still analysed and replayed, run-id filtering in the nodes."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from conftest import private_ros_context

from dcv_control.io import msg_types, wire
from dcv_control.io.topics import (
    ACCEL_BATCH,
    ESTIMATE,
    TRUTH,
    TRUTH_STATE,
    TYPED_TOPICS,
    VIZ_TOPICS,
)

ROOT = Path(__file__).resolve().parents[1]
OLD_BAG = ROOT / "test" / "data" / "float64_layout_bag"
OLD_PARAMS = ROOT / "test" / "data" / "float64_layout_bag.params.yaml"
HAVE_RCLPY = __import__("importlib").util.find_spec("rclpy") is not None


def _meta_types(bag: Path) -> dict[str, str]:
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {
        t["topic_metadata"]["name"]: t["topic_metadata"]["type"]
        for t in info["topics_with_message_count"]
    }


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """dcv-sim of the old fixture's scenario, written with the typed messages."""
    bag = tmp_path_factory.mktemp("msgs") / "typed"
    params = ROOT / "params" / "dcv_paper.yaml"
    cmd = [sys.executable, "-m", "dcv_control.apps.sim_cli", "--params", str(params)]
    cmd += ["--params", str(OLD_PARAMS), "--out", str(bag)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return bag


def _analyze_json(bag: Path) -> dict[str, Any]:
    import io

    from dcv_control.apps.analyze import command

    out, err = io.StringIO(), io.StringIO()
    assert command([str(bag), "--json", "--no-progress"], out=out, err=err) == 0, err.getvalue()
    doc: dict[str, Any] = json.loads(out.getvalue())
    return doc


def _assert_same_summary(old: dict[str, Any], new: dict[str, Any], path: str = "") -> None:
    """Key by key: the same keys, equal values, floats to 1e-12 relative (the fixture bag
    was written on another machine: numpy's SIMD paths may round the last bit apart)."""
    assert sorted(old) == sorted(new), path
    for key, a in old.items():
        b, where = new[key], f"{path}/{key}"
        if isinstance(a, dict):
            _assert_same_summary(a, b, where)
        elif isinstance(a, float) and isinstance(b, float):
            assert math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-300), (where, a, b)
        else:
            assert a == b, (where, a, b)


def test_old_layout_bag_analysed_as_the_typed_one(sim_bag: Path) -> None:
    """The committed Float64MultiArray bag (dcv-sim before dcv_crane_msgs) and today's
    typed bag of the same scenario give the same dcv-analyze summary, key by key."""
    old_types, new_types = _meta_types(OLD_BAG), _meta_types(sim_bag)
    newer = [spec.name for spec in TYPED_TOPICS if spec.name not in old_types]
    assert newer == ["/dcv/truth/tension"]  # typed from the start, newer than the old bag
    for spec in TYPED_TOPICS:
        if spec.name not in newer:
            assert old_types[spec.name] == wire.LEGACY_ARRAY_TYPE
        assert new_types[spec.name] == spec.msgtype
    old, new = _analyze_json(OLD_BAG), _analyze_json(sim_bag)
    for name in [*newer, "/dcv/payload/imu"]:  # recorded in every bag since
        assert new["topics"].pop(name) > 0
    old.pop("bag")
    new.pop("bag")
    for spec in VIZ_TOPICS:  # the cable topics are newer than the old bag
        new["topics"].pop(spec.name)
    for name in ("/dcv/payload/position_fix", "/dcv/crane/odom"):  # topics added since
        assert new["topics"].pop(name) == 0  # no such sensor in the scenario
    _assert_same_summary(old, new)
    assert old["steps"] == 51 and old["topics"][ACCEL_BATCH.name] == 26


def test_old_layout_bag_replays_and_is_rewritten_typed(tmp_path: Path) -> None:
    """dcv-replay reproduces the old bag's forces; --out writes a typed bag that replays
    itself the same way."""
    from dcv_control.apps.replay import replay

    res = replay(OLD_BAG)
    assert res.status == 0 and res.reproduced, res.message
    out = tmp_path / "rewritten"
    again = replay(OLD_BAG, out=out)
    assert again.status == 0
    for spec in TYPED_TOPICS:
        assert _meta_types(out)[spec.name] == spec.msgtype
    third = replay(out)
    assert third.status == 0 and third.reproduced, third.message
    np.testing.assert_array_equal(third.recorded_force, res.replayed_force)


def _fields(msg: Any, names: list[str]) -> list[Any]:
    return [getattr(msg, n) for n in names]


def _read_rosbags(bag: Path, topics: set[str]) -> dict[str, list[Any]]:
    """Messages decoded by rosbags from the schemas the bag carries (a typestore without
    dcv_crane_msgs: AnyReader registers the types from the connections' ros2msg text)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out: dict[str, list[Any]] = {t: [] for t in topics}
    store = get_typestore(Stores.ROS2_JAZZY)
    assert "dcv_crane_msgs/msg/AccelBatch" not in store.types
    with AnyReader([bag], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _t, raw in reader.messages(connections=conns):
            out[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    return out


def _read_mcap(bag: Path, topics: set[str]) -> dict[str, list[Any]]:
    """Messages decoded by mcap-ros2-support from the embedded ros2msg schemas."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list[Any]] = {t: [] for t in topics}
    for f in sorted(bag.glob("*.mcap")):
        with f.open("rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for schema, channel, _m, decoded in reader.iter_decoded_messages(topics=list(topics)):
                assert schema is not None and schema.encoding == "ros2msg"
                out[channel.topic].append(decoded)
    return out


BATCH_FIELDS = ["run_id", "k_sample", "k_force", "dt", "deadline_misses", "wall_s"]


def _check_by_field_name(bag: Path, batches: list[wire.AccelBatch]) -> None:
    """Both readers decode the typed topics by field name, to the values written."""
    topics = {ACCEL_BATCH.name, TRUTH.name, ESTIMATE.name, TRUTH_STATE.name}
    for name, read in (("rosbags", _read_rosbags), ("mcap", _read_mcap)):
        got = read(bag, topics)
        assert len(got[ACCEL_BATCH.name]) == len(batches), name
        for msg, b in zip(got[ACCEL_BATCH.name], batches, strict=True):
            assert _fields(msg, BATCH_FIELDS) == _fields(b, BATCH_FIELDS), name
            assert list(msg.samples) == list(b.samples) and list(msg.forces) == list(b.forces)
            assert wire.join_stamp(msg.header.stamp.sec, msg.header.stamp.nanosec) == b.stamp_ns
            assert msg.header.frame_id == wire.PAYLOAD_FRAME
            assert math.isnan(msg.latency_s) == math.isnan(b.latency_s), name
        for msg in got[TRUTH.name]:
            assert len(msg.steps) >= 1 and msg.header.frame_id == wire.PLANT_FRAME, name
            stamp = wire.join_stamp(msg.header.stamp.sec, msg.header.stamp.nanosec)
            assert stamp == wire.seconds_to_ns(msg.steps[-1].t), name
        for msg in got[ESTIMATE.name]:
            assert len(msg.z) == len(msg.w) >= 2 and len(msg.v) >= 1, name
            stamp = wire.join_stamp(msg.header.stamp.sec, msg.header.stamp.nanosec)
            assert stamp == wire.seconds_to_ns(msg.t), name
        for msg in got[TRUTH_STATE.name]:
            assert len(msg.z) == len(msg.w) >= 2, name


def test_sim_bag_decodes_by_field_name_in_both_readers(sim_bag: Path) -> None:
    from rosbags.rosbag2 import Reader

    with Reader(sim_bag) as reader:
        conns = [c for c in reader.connections if c.topic == ACCEL_BATCH.name]
        batches = [wire.decode_accel_batch(raw) for _c, _t, raw in reader.messages(conns)]
        rihs = {c.topic: c.digest for c in reader.connections}
    assert batches and batches[0].forces == () and batches[1].forces
    _check_by_field_name(sim_bag, batches)
    ts = wire.typestore()
    for spec in TYPED_TOPICS:  # the bag's type hashes are the registered types'
        assert ts.hash_rihs01(spec.msgtype) == _metadata_hash(sim_bag, spec.name)
        assert rihs[spec.name]  # a schema per connection


def _metadata_hash(bag: Path, topic: str) -> str:
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    (entry,) = [
        t for t in info["topics_with_message_count"] if t["topic_metadata"]["name"] == topic
    ]
    return str(entry["topic_metadata"]["type_description_hash"])


def test_registered_hashes_equal_rosidl() -> None:
    """The types registered from the .msg text hash (RIHS01) as rosidl's build does."""
    from dcv_control.ros.interfaces import PREFIX

    ts = wire.typestore()
    for name in msg_types.MESSAGES:
        doc = json.loads((PREFIX / "share" / "dcv_crane_msgs" / "msg" / f"{name}.json").read_text())
        full = msg_types.msg_type(name)
        (ref,) = [h["hash_string"] for h in doc["type_hashes"] if h["type_name"] == full]
        assert ts.hash_rihs01(full) == ref, name


def test_msg_dir_missing_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Copied .msg files are used from DCV_CRANE_MSGS_DIR; a directory without them is
    skipped (the next place is tried)."""
    copy = tmp_path / "msg"
    shutil.copytree(msg_types.msg_dir(), copy)
    monkeypatch.setenv("DCV_CRANE_MSGS_DIR", str(copy))
    assert msg_types.msg_dir() == copy
    (copy / "AccelBatch.msg").unlink()
    assert msg_types.msg_dir() != copy


@pytest.mark.skipif(not HAVE_RCLPY, reason="rclpy not importable")
def test_rclpy_typed_messages_through_a_bag(tmp_path: Path) -> None:
    """The nodes' path: rclpy-serialised dcv_crane_msgs, recorded, read back by rosbags and
    mcap-ros2-support (by field name) and by dcv-analyze's decoders."""
    from rclpy.serialization import serialize_message

    from dcv_control.io.recording import BagRecorder
    from dcv_control.ros import interfaces as msgs

    rng = np.random.default_rng(11)
    bag = tmp_path / "ros"
    batches: list[wire.AccelBatch] = []
    z = rng.normal(size=9)
    with BagRecorder(bag, handle_signals=False) as rec:
        for k in range(12):
            t_ns = k * 10_000_000
            b = wire.AccelBatch(
                k * 10 + 1,
                tuple(rng.normal(size=10)),
                k * 10,
                tuple(rng.normal(size=10 * (k > 0))),
                1e-3,
                k,
                math.nan if k == 0 else 1e-3 * k,
                0.1 * k,
                t_ns,
                "3f9c0a7e12b4d5c6",
            )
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
            m.header.stamp.sec, m.header.stamp.nanosec = wire.split_stamp(t_ns)
            m.header.frame_id = wire.PAYLOAD_FRAME
            rec.write(ACCEL_BATCH, t_ns, serialize_message(m))
            batches.append(b)
            e = msgs.ObserverEstimate(run_id=b.run_id, t=t_ns / 1e9, z=z, w=z, v=z[:3])
            e.header.stamp = m.header.stamp
            e.header.frame_id = wire.CABLE_FRAME
            rec.write(ESTIMATE, t_ns, serialize_message(e))
            from dcv_crane_msgs.msg import TruthSample

            s = msgs.TruthSummary(steps=[TruthSample(t=t_ns / 1e9, force=float(k))])
            s.header = e.header
            s.header.frame_id = wire.PLANT_FRAME
            rec.write(TRUTH, t_ns, serialize_message(s))
    _check_by_field_name(bag, batches)
    from dcv_control.io.recorded_run import load_run

    run = load_run(bag, progress=False)
    np.testing.assert_array_equal(run.summary[:, -1], np.arange(12.0))
    np.testing.assert_array_equal(run.estimate_t, np.arange(12) / 100)


# --------------------------------------------------------------------------- run ids

SMALL = {"sim.dt": 0.01, "controller.period": 0.01, "sim.duration": 1.0}


@pytest.fixture
def ros_context() -> Iterator[Any]:

    with private_ros_context(150 + os.getpid() % 40) as ctx:
        yield ctx


def _spin_until(executor: Any, done: Callable[[], bool], what: str) -> None:
    """Spin until ``done()``; the bound only keeps a broken test from hanging."""
    for _ in range(20000):
        if done():
            return
        executor.spin_once(timeout_sec=0.01)
    raise AssertionError(f"never happened: {what}")


class _Probe:
    """A node with a publisher of ``msgtype`` on ``topic``, recording forces and the
    latest DiagnosticStatus per node."""

    def __init__(self, context: Any, msgtype: Any, topic: Any) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from rclpy.node import Node

        from dcv_control.io import topics
        from dcv_control.ros.ros_io import qos_of

        self.node = Node("probe", context=context)
        self.pub = self.node.create_publisher(msgtype, topic.name, qos_of(topic))
        self.forces: list[Any] = []
        self.diags: dict[str, Any] = {}
        self.node.create_subscription(WrenchStamped, topics.FORCE.name, self.forces.append, 10)
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name, self._diag, 10)

    def _diag(self, msg: Any) -> None:
        self.diags.update({st.name: st for st in msg.status})

    def values(self, name: str) -> dict[str, str]:
        return {kv.key: kv.value for kv in self.diags[name].values}


def _run_nodes(context: Any, nodes: list[Any], body: Callable[[Any], None]) -> None:
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=context)
    try:
        for n in nodes:
            executor.add_node(n)
        body(executor)
    finally:
        executor.shutdown()
        for n in nodes:
            n.destroy_node()


def _params(run_id: str) -> list[Any]:
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in SMALL.items()] + [Parameter("run_id", value=run_id)]


@pytest.mark.skipif(not HAVE_RCLPY, reason="rclpy not importable")
def test_observer_drops_and_counts_batches_of_another_run(ros_context: Any) -> None:
    """With run id 'mine', the observer drops two batches of run 'theirs', takes its own,
    and reports ``strangers: 2`` in /diagnostics at level WARN."""
    from diagnostic_msgs.msg import DiagnosticStatus

    from dcv_control.ros import interfaces as msgs
    from dcv_control.ros.observer_node import ObserverNode

    obs = ObserverNode(context=ros_context, parameter_overrides=_params("mine"))
    probe = _Probe(ros_context, msgs.AccelBatch, ACCEL_BATCH)

    def body(executor: Any) -> None:
        _spin_until(executor, lambda: probe.pub.get_subscription_count() >= 1, "matched")
        for run_id in ("theirs", "theirs", "mine"):  # one publisher: delivered in order
            b = wire.AccelBatch(0, (0.0,), 0, (), obs.grid.dt, stamp_ns=0, run_id=run_id)
            probe.pub.publish(wire.accel_batch(b))
        _spin_until(executor, lambda: obs.counts["batches"] == 1, "the own batch taken")
        assert obs.counts["strangers"] == 2 and obs.seq.started
        obs.publish_diagnostics(0.0)
        _spin_until(executor, lambda: "dcv/observer" in probe.diags, "the diagnostics")
        assert probe.values("dcv/observer")["strangers"] == "2"
        assert probe.diags["dcv/observer"].level == DiagnosticStatus.WARN
        assert "strangers" in probe.diags["dcv/observer"].message

    _run_nodes(ros_context, [obs, probe.node], body)


@pytest.mark.skipif(not HAVE_RCLPY, reason="rclpy not importable")
def test_controller_drops_and_counts_estimates_of_another_run(ros_context: Any) -> None:
    """With run id 'mine', the controller answers no estimate of run 'theirs' (counted
    ``strangers``, WARN in /diagnostics) and answers its own."""
    from diagnostic_msgs.msg import DiagnosticStatus

    from dcv_control.ros import interfaces as msgs
    from dcv_control.ros.controller_node import ControllerNode

    ctrl = ControllerNode(context=ros_context, parameter_overrides=_params("mine"))
    probe = _Probe(ros_context, msgs.ObserverEstimate, ESTIMATE)

    def body(executor: Any) -> None:
        _spin_until(
            executor,
            lambda: (
                probe.pub.get_subscription_count() >= 1 and ctrl.pub.get_subscription_count() >= 1
            ),
            "matched",
        )
        z, v = np.zeros(ctrl.grid.N + 1), np.zeros(ctrl.grid.n_delay + 1)
        probe.pub.publish(wire.estimate(0.0, 0.0, 0.0, 0.0, z, z, v, run_id="theirs"))
        _spin_until(executor, lambda: ctrl.counts["strangers"] == 1, "a stranger estimate")
        probe.pub.publish(wire.estimate(0.01, 0.0, 0.0, 0.0, z, z, v, run_id="mine"))
        _spin_until(executor, lambda: len(probe.forces) == 1, "the force for the own estimate")
        assert probe.forces[0].header.stamp.nanosec == 10_000_000
        assert probe.forces[0].header.frame_id == "crane@mine"
        assert ctrl.counts["estimates"] == 1
        # the first answered estimate publishes the diagnostics
        _spin_until(executor, lambda: "dcv/controller" in probe.diags, "the diagnostics")
        assert probe.values("dcv/controller")["strangers"] == "1"
        assert probe.diags["dcv/controller"].level == DiagnosticStatus.WARN

    _run_nodes(ros_context, [ctrl, probe.node], body)


@pytest.mark.skipif(not HAVE_RCLPY, reason="rclpy not importable")
def test_workspace_environment_alone_lets_a_child_use_the_messages(tmp_path: Path) -> None:
    """The variables of ``interfaces.workspace_environment`` (what the colcon hooks set)
    are enough for a process that never imports dcv_control: it imports the generated
    module and rclpy finds its typesupport. Prepending is idempotent."""
    from dcv_control.ros import interfaces

    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_LIBRARY_PATH")}
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)  # the child sets up the wheels' path
    env.pop("AMENT_PREFIX_PATH", None)
    interfaces.workspace_environment(env, interfaces.PREFIX)
    once = dict(env)
    interfaces.workspace_environment(env, interfaces.PREFIX)
    assert env == once
    assert env["AMENT_PREFIX_PATH"] == str(interfaces.PREFIX)
    assert env["LD_LIBRARY_PATH"].split(os.pathsep)[0] == str(interfaces.PREFIX / "lib")
    code = (
        "import sys, rclpy\n"
        "from rclpy.serialization import serialize_message\n"
        "from dcv_crane_msgs.msg import AccelBatch\n"
        "assert 'dcv_control' not in sys.modules\n"
        "rclpy.init(); node = rclpy.create_node('child')\n"
        "node.create_publisher(AccelBatch, 'x', 1)\n"
        "print(serialize_message(AccelBatch(run_id='r')).hex())\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, cwd=tmp_path, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr[-2000:]
    theirs = wire.decode_accel_batch(bytes.fromhex(out.stdout.strip()))
    assert theirs == wire.AccelBatch(0, (), 0, (), 0.0, latency_s=0.0, run_id="r")
