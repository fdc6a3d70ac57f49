"""Namespaces and remapping: relative topic names, start-up waits on resolved names, two
systems in two namespaces on one ROS domain without cross-talk, bags of a namespaced
system read back under the root names."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import install_prefix

from dcv_control.apps.runner import run_scenario
from dcv_control.core.config import load_params_file, scenario_from_params
from dcv_control.io import topics, wire
from dcv_control.io.bag_reader import AnalysisError, bag_metadata, iter_messages
from dcv_control.io.recorded_run import load_run
from dcv_control.io.recording import BagRecorder, RecordingError, read_counts

ROOT = Path(__file__).resolve().parent.parent
DURATION = 0.3


def test_topic_names_relative_except_globals() -> None:
    for spec in topics.ALL_TOPICS:
        if spec.name in topics.GLOBAL_TOPIC_NAMES:
            assert spec.ros_name == spec.name
        else:
            assert spec.ros_name == spec.name[1:] and not spec.ros_name.startswith("/")
            assert spec.in_namespace("ship1") == "/ship1" + spec.name
            assert topics.canonical_topic(spec.in_namespace("/a/b")) == (spec.name, "/a/b")
            assert topics.canonical_topic(spec.name) == (spec.name, "/")
    assert topics.system_topic_name(topics.CLOCK, "ship1") == "/ship1/clock"
    assert topics.system_topic_name(topics.CLOCK, "/") == "/clock"
    assert topics.canonical_topic("/ship1/clock") == ("/clock", "/ship1")
    assert topics.canonical_topic("/parameter_events") == ("/parameter_events", None)
    assert topics.system_remaps("/") == []
    assert "__ns:=/ship1" in topics.system_remaps("ship1")


@pytest.mark.parametrize("bad", ["a//b", "1ship", "ship-1", "a/", "/a b"])
def test_bad_namespace_is_refused(bad: str) -> None:
    with pytest.raises(topics.NamespaceError, match="not a ROS namespace"):
        topics.normalise_namespace(bad)
    with pytest.raises(RecordingError, match="not a ROS namespace"):
        BagRecorder(Path("/nonexistent") / "x", namespace=bad)


def test_namespaced_bag_reads_under_root_names(tmp_path: Path) -> None:
    """Write then read: the bag names the topics in the namespace; readers map them back."""
    bag = tmp_path / "ns"
    with BagRecorder(bag, handle_signals=False, namespace="ship1") as rec:
        rec.write(topics.CLOCK, 0, wire.clock(0))
        rec.write(topics.FORCE, 0, wire.wrench(0, 5.0))
    counts = read_counts(bag)
    assert counts["/ship1/dcv/crane/force"] == 1 and counts["/ship1/clock"] == 1
    assert "/dcv/crane/force" not in counts
    info = bag_metadata(bag)
    got = [(t, raw) for t, raw in iter_messages(bag, info, [])]
    assert sorted(t for t, _ in got) == ["/clock", "/dcv/crane/force"]
    assert wire.decode_wrench(dict(got)["/dcv/crane/force"]) == (0, 5.0)


def test_bag_mixing_two_namespaces_is_refused(tmp_path: Path) -> None:
    bag = tmp_path / "mixed"
    with BagRecorder(bag, handle_signals=False, namespace="a") as rec:
        rec.write(topics.FORCE, 0, wire.wrench(0, 1.0))
    meta = bag / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    entries = doc["rosbag2_bagfile_information"]["topics_with_message_count"]
    other = json.loads(json.dumps(entries[0]))
    other["topic_metadata"]["name"] = other["topic_metadata"]["name"].replace("/a/", "/b/", 1)
    entries.append(other)
    meta.write_text(yaml.safe_dump(doc))
    with pytest.raises(AnalysisError, match=r"2 namespaces \(/a, /b\)"):
        bag_metadata(bag)


# ----------------------------------------------------------------------------- ROS
def _ros_env(domain_offset: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(170 + (os.getpid() * 3 + domain_offset) % 25)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(
        [str(install_prefix()), env.get("AMENT_PREFIX_PATH", "")]
    ).rstrip(os.pathsep)
    return env


def _params(tmp_path: Path, **extra: object) -> Path:
    from dcv_control.ros.system import write_run_params

    return write_run_params(
        ROOT / "params" / "dcv_paper.yaml",
        {
            "sim.duration": DURATION,
            "disturbance.scale": "per_mass",
            "sim.force_timeout": 60.0,  # a loaded machine must not make the plant hold
            **extra,
        },
        tmp_path,
    )


def _offline_forces(params: Path, tmp_path: Path) -> np.ndarray:
    scenario = scenario_from_params(load_params_file(params))
    return run_scenario(scenario, out=tmp_path / "offline").force


def test_two_namespaced_systems_on_one_domain(tmp_path: Path) -> None:
    """Two dcv-run at once in /ship_a and /ship_b on one domain: both complete, each bag
    holds only its own system (one /clock per period, its own parameter events) and both
    give the offline forces, as one system alone does."""
    pytest.importorskip("rclpy")
    params = _params(tmp_path)
    env = _ros_env(0)
    procs = {}
    for ns in ("ship_a", "ship_b"):
        cmd = [sys.executable, "-m", "dcv_control.ros.system", "--params", str(params)]
        cmd += ["--out", str(tmp_path / ns), "--mode", "composed", "--namespace", ns]
        procs[ns] = subprocess.Popen(
            cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
    outs = {ns: p.communicate(timeout=900) for ns, p in procs.items()}
    for ns, p in procs.items():
        assert p.returncode == 0, outs[ns][1][-3000:]
    offline = _offline_forces(params, tmp_path)
    scenario = scenario_from_params(load_params_file(params))
    n, m = offline.size - 1, scenario.period_steps
    periods = -(-n // m)
    scale = max(1.0, float(np.max(np.abs(offline))))
    for ns in ("ship_a", "ship_b"):
        counts = read_counts(tmp_path / ns)
        assert all(t.startswith(f"/{ns}/") or t == "/parameter_events" for t in counts), counts
        run = load_run(tmp_path / ns, progress=False)
        assert run.counts["/clock"] == periods + 1  # not the other plant's as well
        assert float(np.min(run.force_t)) == 0.0  # no message stamped before t = 0
        assert run.loop is not None and run.loop.applied.size == n
        assert float(np.max(np.abs(run.loop.applied - offline[:n]))) <= 1e-9 * scale
        assert float(np.max(np.abs(run.force - offline[:n:m]))) <= 1e-9 * scale
    events = _parameter_event_nodes(tmp_path / "ship_a")
    assert events and all(e.startswith("/ship_a/") for e in events), events


def _parameter_event_nodes(bag: Path) -> set[str]:
    info = bag_metadata(bag)
    return {
        wire.decode_parameter_event_node(raw)
        for _t, raw in iter_messages(bag, info, [], {topics.PARAMETER_EVENTS.name})
    }


def test_remapped_force_topic(tmp_path: Path) -> None:
    """The force topic remapped on every node (``-r dcv/crane/force:=ship/cmd_force``):
    the start-up waits count the remapped name, the run completes and the forces the plant
    held (reported in its batches) are the offline ones."""
    rclpy = pytest.importorskip("rclpy")
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from dcv_control.ros.interfaces import AccelBatch
    from dcv_control.ros.ros_io import qos_of

    params = _params(tmp_path, **{"sim.start_subscribers": 2})  # observer and this test
    env = _ros_env(7)
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    context = Context()
    rclpy.init(context=context)
    batches: list[wire.AccelBatch] = []
    procs: list[subprocess.Popen[bytes]] = []
    try:
        node = rclpy.create_node("remap_listener", context=context)
        node.create_subscription(
            AccelBatch,
            topics.ACCEL_BATCH.ros_name,
            lambda data: batches.append(wire.decode_accel_batch(data)),
            qos_of(topics.ACCEL_BATCH),
            raw=True,
        )
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        for exe in ("observer", "controller", "plant_sim"):
            cmd = [str(install_prefix() / "lib" / "dcv_crane" / exe), "--ros-args"]
            cmd += ["--params-file", str(params), "-r", "dcv/crane/force:=ship/cmd_force"]
            procs.append(subprocess.Popen(cmd, env=env))
        plant = procs[-1]
        done = threading.Event()
        threading.Thread(target=lambda: (plant.wait(), done.set()), daemon=True).start()
        hang_guard = time.monotonic() + 900.0  # a plant waiting on the wrong name hangs
        while not done.is_set():
            assert time.monotonic() < hang_guard, "plant_sim never finished (start-up wait)"
            executor.spin_once(timeout_sec=0.05)
        for _ in range(40):  # the last batches in flight
            executor.spin_once(timeout_sec=0.05)
        assert plant.returncode == 0
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
            p.wait(timeout=60)
        rclpy.shutdown(context=context)
    offline = _offline_forces(params, tmp_path)
    n = offline.size - 1
    applied = {b.k_force + i: f for b in batches for i, f in enumerate(b.forces)}
    assert sorted(applied) == list(range(n))
    held = np.array([applied[k] for k in range(n)])
    scale = max(1.0, float(np.max(np.abs(offline))))
    assert float(np.max(np.abs(held - offline[:n]))) <= 1e-9 * scale
