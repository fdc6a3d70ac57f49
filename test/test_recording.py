"""BagRecorder: write, then read back with rosbags AnyReader and with mcap + mcap_ros2."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml

from dcv_control.io import wire
from dcv_control.io.recording import ACTIVE_DIR, BagRecorder, RecordingError, read_counts
from dcv_control.io.topics import (
    ACCEL,
    ALL_TOPICS,
    CLOCK,
    DIAGNOSTICS,
    ESTIMATE,
    FORCE,
    PARAMETER_EVENTS,
    TRUTH,
    TRUTH_STATE,
)

MS = 1_000_000


def read_anyreader(bag: Path) -> tuple[Counter[str], dict[str, str]]:
    """Per-topic counts (deserialising every message) and topic types via AnyReader."""
    from rosbags.highlevel import AnyReader

    counts: Counter[str] = Counter()
    with AnyReader([bag], default_typestore=wire.typestore()) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, _t, raw in reader.messages():
            if conn.msgtype != PARAMETER_EVENTS.msgtype:  # rosbags refuses fastrtps' tail
                reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] += 1
    return counts, types


def read_mcap(bag: Path) -> Counter[str]:
    """Per-topic counts over the files of metadata.yaml, decoded with mcap_ros2."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts: Counter[str] = Counter()
    for name in meta["relative_file_paths"]:
        with open(bag / name, "rb") as f:
            reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
            for _schema, channel, _msg, decoded in reader.iter_decoded_messages():
                assert decoded is not None
                counts[channel.topic] += 1
    return counts


def record_run(bag: Path, steps: int, **kwargs: object) -> dict[str, int]:
    """A synthetic run touching every topic; returns the recorder's counts."""
    z = np.linspace(0.0, 1.0, 9)
    with BagRecorder(bag, **kwargs) as rec:  # type: ignore[arg-type]
        rec.write(PARAMETER_EVENTS, 0, wire.parameter_event(0, "/controller", new={"F0": 1.0}))
        for k in range(steps):
            t = k * MS
            rec.write(CLOCK, t, wire.clock(t))
            rec.write(ACCEL, t, wire.imu(max(t - 100 * MS, 0), 0.1 * k))
            rec.write(FORCE, t, wire.wrench(t, 1e3 * k))
            rec.write(ESTIMATE, t, wire.estimate(t / 1e9, 1, 2, 3, z, z, z[:3]))
            rec.write(TRUTH, t, wire.truth_summary(np.full(8, k, dtype=float)))
            if k % 100 == 0:
                rec.write(TRUTH_STATE, t, wire.truth_state(t / 1e9, 1, 2, 3, 4, z, z))
            if k % 1000 == 0:
                rec.write(DIAGNOSTICS, t, wire.diagnostic_array(t, [wire.DiagnosticStatus("n")]))
        counts = rec.counts
    assert rec.closed
    return counts


def test_write_then_read_both_readers(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    counts = record_run(bag, 2500)
    assert counts[CLOCK.name] == 2500
    assert counts[TRUTH_STATE.name] == 25
    any_counts, types = read_anyreader(bag)
    assert dict(any_counts) == {k: v for k, v in counts.items() if v}
    assert read_mcap(bag) == any_counts
    assert read_counts(bag) == counts
    assert types == {s.name: s.msgtype for s in ALL_TOPICS}
    assert sorted(p.name for p in bag.iterdir()) == [
        "metadata.yaml",
        "run_0.mcap",
        "run_1.mcap",
        "run_2.mcap",
    ]


def test_metadata_lists_every_topic_with_type_and_qos(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    record_run(bag, 10, split_every_ns=None)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["run_0.mcap"]
    listed = {
        t["topic_metadata"]["name"]: t["topic_metadata"] for t in info["topics_with_message_count"]
    }
    assert set(listed) == {s.name for s in ALL_TOPICS}
    for spec in ALL_TOPICS:
        meta = listed[spec.name]
        assert meta["type"] == spec.msgtype
        assert meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"].startswith("RIHS01_")
        (qos,) = meta["offered_qos_profiles"]
        assert qos["depth"] == spec.depth
        assert qos["reliability"] == spec.reliability
        assert qos["durability"] == spec.durability
    # schemas are embedded as ros2msg
    from mcap.reader import make_reader

    with open(bag / "run_0.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
    assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}


def test_existing_path_refused_and_untouched(tmp_path: Path) -> None:
    bag = tmp_path / "run"
    bag.mkdir()
    (bag / "keep.txt").write_text("precious")
    with pytest.raises(RecordingError, match=r"run.*already exists"):
        BagRecorder(bag)
    assert [p.name for p in bag.iterdir()] == ["keep.txt"]


def test_errors_and_idempotent_close(tmp_path: Path) -> None:
    rec = BagRecorder(tmp_path / "b", topics=[CLOCK], handle_signals=False)
    with pytest.raises(RecordingError, match="not recorded"):
        rec.write(FORCE, 0, wire.wrench(0, 1.0))
    with pytest.raises(RecordingError, match="negative"):
        rec.write(CLOCK, -1, wire.clock(0))
    rec.write(CLOCK, 5, wire.clock(5))
    rec.close()
    rec.close()
    with pytest.raises(RecordingError, match="closed"):
        rec.write(CLOCK, 6, wire.clock(6))
    assert read_counts(tmp_path / "b") == {CLOCK.name: 1}


CHILD = textwrap.dedent(
    """
    import sys, time
    sys.modules["rclpy"] = None  # the recorder must not need ROS
    from dcv_control.io import wire
    from dcv_control.io.recording import BagRecorder
    from dcv_control.io.topics import CLOCK, FORCE, TRUTH
    import numpy as np
    MS = 1_000_000
    rec = BagRecorder(sys.argv[1])
    summary = np.zeros(8)
    try:
        for k in range(3500):
            t = k * MS
            rec.write(CLOCK, t, wire.clock(t))
            rec.write(FORCE, t, wire.wrench(t, float(k)))
            rec.write(TRUTH, t, wire.truth_summary(summary))
        print("ready", flush=True)
        while True:
            time.sleep(0.05)
    except KeyboardInterrupt:
        sys.exit(130)
    """
)


def _start_child(bag: Path) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(bag)], stdout=subprocess.PIPE, text=True, env=env
    )
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "ready"
    return proc


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_mid_run_closes_bag(tmp_path: Path, sig: signal.Signals) -> None:
    bag = tmp_path / "killed"
    proc = _start_child(bag)
    proc.send_signal(sig)
    rc = proc.wait(timeout=30)
    assert rc == (-signal.SIGTERM if sig == signal.SIGTERM else 130)
    counts, _types = read_anyreader(bag)
    assert counts == {CLOCK.name: 3500, FORCE.name: 3500, TRUTH.name: 3500}  # nothing lost
    assert read_mcap(bag) == counts
    assert not (bag / ACTIVE_DIR).exists()


def test_sigkill_mid_run_loses_at_most_last_second(tmp_path: Path) -> None:
    bag = tmp_path / "killed"
    proc = _start_child(bag)
    proc.kill()
    assert proc.wait(timeout=30) == -signal.SIGKILL
    counts, _types = read_anyreader(bag)
    assert read_mcap(bag) == counts
    # 3.5 s were written; files [0,1), [1,2), [2,3) s were finished
    assert counts == {CLOCK.name: 3000, FORCE.name: 3000, TRUTH.name: 3000}
    assert (bag / ACTIVE_DIR).is_dir()  # the unfinished file, ignored by rosbags' reader
    import io

    from dcv_control.apps.analyze import EXIT_INCOMPLETE, command

    out, err = io.StringIO(), io.StringIO()
    # dcv-analyze salvages its complete chunks; the run is incomplete, not scored
    assert command([str(bag), "--json"], out=out, err=err) == EXIT_INCOMPLETE
    assert "not closed cleanly" in err.getvalue()
    assert json.loads(out.getvalue())["complete"] is False


def test_recorder_imports_without_rclpy() -> None:
    code = (
        "import sys; sys.modules['rclpy'] = None\n"
        "import dcv_control.io.recording, dcv_control.io.wire, dcv_control.apps.analyze\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


DEFERRED_CHILD = textwrap.dedent(
    """
    import os, signal, sys
    from dcv_control.io import wire
    from dcv_control.io.recording import BagRecorder
    from dcv_control.io.topics import CLOCK
    rec = BagRecorder(sys.argv[1])
    for k in range(1500):
        rec.write(CLOCK, k * 1_000_000, wire.clock(k * 1_000_000))
    inner = rec._writer.write
    def write_and_get_killed(conn, ts, data):
        os.kill(os.getpid(), signal.SIGTERM)  # the handler runs inside this write
        inner(conn, ts, data)
    rec._writer.write = write_and_get_killed
    rec.write(CLOCK, 1_500_000_000, wire.clock(1_500_000_000))
    print("not reached", flush=True)
    """
)


def test_signal_inside_write_is_deferred_until_write_ends(tmp_path: Path) -> None:
    bag = tmp_path / "deferred"
    proc = subprocess.run(
        [sys.executable, "-c", DEFERRED_CHILD, str(bag)], capture_output=True, text=True
    )
    assert proc.returncode == -signal.SIGTERM, proc.stderr
    assert "not reached" not in proc.stdout
    counts, _types = read_anyreader(bag)
    assert counts == {CLOCK.name: 1501}  # the message in flight was written, then closed
    assert read_mcap(bag) == counts


@pytest.mark.skipif(
    __import__("importlib").util.find_spec("rclpy") is None, reason="rclpy not importable"
)
def test_rclpy_bytes_recorded_and_read_back(tmp_path: Path) -> None:
    """The ROS path: rclpy-serialised messages, read back by both readers and the decoders."""
    from geometry_msgs.msg import WrenchStamped
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue
    from rclpy.serialization import serialize_message

    from dcv_control.io.recorded_run import load_run
    from dcv_control.ros.interfaces import TruthSummary

    bag = tmp_path / "ros"
    with BagRecorder(bag, handle_signals=False) as rec:
        for k in range(10):
            t = k * MS
            m = WrenchStamped()
            m.header.stamp.nanosec = t
            m.header.frame_id = "crane"
            m.wrench.force.x = float(k)
            rec.write(FORCE, t, serialize_message(m))
            from dcv_crane_msgs.msg import TruthSample

            a = TruthSummary(steps=[TruthSample(t=k / 1e3, crane_velocity=1.0, force=float(k))])
            a.header.stamp.nanosec = t
            rec.write(TRUTH, t, serialize_message(a))
        ev = ParameterEvent(node="/controller")
        ev.changed_parameters = [
            Parameter(name="F0", value=ParameterValue(type=3, double_value=2.0))
        ]
        rec.write(PARAMETER_EVENTS, 9 * MS, serialize_message(ev))
    counts, _types = read_anyreader(bag)
    assert counts == {FORCE.name: 10, TRUTH.name: 10, PARAMETER_EVENTS.name: 1}
    assert read_mcap(bag) == counts
    run = load_run(bag, progress=False)
    np.testing.assert_array_equal(run.force, np.arange(10.0))
    np.testing.assert_array_equal(run.summary[:, 0], np.arange(10) / 1e3)
    from rosbags.highlevel import AnyReader

    with AnyReader([bag], default_typestore=wire.typestore()) as reader:
        conn = next(c for c in reader.connections if c.topic == PARAMETER_EVENTS.name)
        ((_c, _t, raw),) = list(reader.messages([conn]))
    assert (
        wire.decode(PARAMETER_EVENTS.msgtype, raw).changed_parameters[0].value.double_value == 2.0
    )


@pytest.mark.parametrize("seconds", [0, 1, 5])
def test_metadata_text_is_the_metadata(tmp_path: Path, seconds: int) -> None:
    """metadata.yaml, spliced from per-file fragments, parses to exactly the document
    rendered whole, with 0, 1 and 5 finished files and custom data."""
    with BagRecorder(tmp_path / "b", custom_data={"k": "v: 1"}, handle_signals=False) as rec:
        for s in range(seconds):
            for k in range(3):
                t = s * 1_000_000_000 + k * MS
                rec.write(CLOCK, t, wire.clock(t))
        if seconds:
            rec.write(CLOCK, seconds * 1_000_000_000, wire.clock(seconds * 1_000_000_000))
        text = (tmp_path / "b" / "metadata.yaml").read_text()
        assert yaml.safe_load(text) == yaml.safe_load(yaml.safe_dump(rec._metadata()))
        info = yaml.safe_load(text)["rosbag2_bagfile_information"]
        assert len(info["files"]) == len(info["relative_file_paths"]) == seconds
        assert [f["message_count"] for f in info["files"]] == [3] * seconds
    final = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())
    assert len(final["rosbag2_bagfile_information"]["files"]) == seconds + (1 if seconds else 0)
