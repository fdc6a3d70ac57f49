"""Node parameters: descriptors, start-up failures of the installed executables, live sets.

Start-up failures run the colcon-installed executable
``install/dcv_crane/lib/dcv_crane/observer --ros-args --params-file BAD.yaml`` (as
``ros2 run`` would) and check that it exits non-zero with a message naming the parameter.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import install_prefix, private_ros_context

rclpy = pytest.importorskip("rclpy")

from rclpy.context import Context  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from dcv_control.ros.controller_node import ControllerNode  # noqa: E402
from dcv_control.ros.observer_node import ObserverNode  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
OBSERVER_EXE = install_prefix() / "lib" / "dcv_crane" / "observer"
CONTROLLER_EXE = OBSERVER_EXE.with_name("controller")


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["AMENT_PREFIX_PATH"] = str(install_prefix())
    env["ROS_DOMAIN_ID"] = str(91 + os.getpid() % 5)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def _params_file(tmp_path: Path, body: str) -> Path:
    indented = "".join(f"    {line}\n" for line in body.splitlines())
    path = tmp_path / "bad.yaml"
    path.write_text("/**:\n  ros__parameters:\n" + indented)
    return path


def _start(exe: Path, params: Path) -> subprocess.CompletedProcess[str]:
    """The installed executable started as ``ros2 run`` would, with one params file."""
    return subprocess.run(
        [str(exe), "--ros-args", "--params-file", str(params)],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


BAD_FILES = [
    ("wrong_type", "gains:\n  L0: fast", "gains.L0 = 'fast' must be a double"),
    ("int_for_double", "gains:\n  L1: 1", "gains.L1 = 1 must be a double"),
    ("missing_value", "gains:\n  L1:", "gains.L1 has no value"),
    ("typo", "sim:\n  durration: 5.0", "did you mean 'sim.duration'"),
    ("typo_node_param", "observer:\n  accel_limt: 10.0", "did you mean 'observer.accel_limit'"),
    ("bound", "sim:\n  truth_decimation: 0", "sim.truth_decimation = 0 must be >= 1"),
    ("hurwitz", "gains:\n  L1: -0.3", "L1 = -0.3 must exceed"),
]


@pytest.mark.skipif(not CONTROLLER_EXE.is_file(), reason="run tools/setup.sh (colcon build)")
def test_installed_controller_refuses_an_unknown_law(tmp_path: Path) -> None:
    """``controller.law`` names a registered law; the message lists the known ones."""
    from dcv_control.core.laws import law_names

    path = _params_file(tmp_path, "controller:\n  law: pid")
    run = _start(CONTROLLER_EXE, path)
    assert run.returncode == 2, run.stdout
    assert "controller.law = 'pid'" in run.stderr, run.stderr
    assert all(repr(name) in run.stderr for name in law_names()), run.stderr


@pytest.mark.skipif(not OBSERVER_EXE.is_file(), reason="run tools/setup.sh (colcon build)")
@pytest.mark.parametrize(("case", "body", "needle"), BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_installed_observer_refuses_bad_params(
    case: str, body: str, needle: str, tmp_path: Path
) -> None:
    path = _params_file(tmp_path, body)
    run = _start(OBSERVER_EXE, path)
    assert run.returncode != 0, run.stdout
    assert needle in run.stderr, run.stderr


@pytest.mark.skipif(not OBSERVER_EXE.is_file(), reason="run tools/setup.sh (colcon build)")
@pytest.mark.parametrize("what", ["malformed", "missing"])
def test_installed_observer_refuses_bad_file(what: str, tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    if what == "malformed":
        path.write_text("/**:\n  ros__parameters:\n    gains: [L0: 0.05\n")
        needle = "is not valid YAML"
    else:
        needle = "does not exist"
    run = subprocess.run(
        [str(OBSERVER_EXE), "--ros-args", "--params-file", str(path)],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert run.returncode != 0
    assert needle in run.stderr and str(path) in run.stderr, run.stderr


def test_dcv_run_refuses_existing_bag(tmp_path: Path) -> None:
    out = tmp_path / "bag"
    out.mkdir()
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "dcv_control.ros.system",
            "--out",
            str(out),
            "--duration",
            "0.01",
            "--discovery-wait",
            "1",
        ],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert run.returncode == 2
    assert "exists; refusing to overwrite it" in run.stderr
    assert not any(out.iterdir())


@pytest.fixture
def context() -> Iterator[Context]:
    with private_ros_context(96 + os.getpid() % 5) as ctx:
        yield ctx


def test_descriptors_and_live_sets_on_observer(context: Context) -> None:
    node = ObserverNode(context=context)
    try:
        d = {p: node.describe_parameter(p) for p in ("model.L", "sim.dt", "delay.tau")}
        assert all(x.read_only for x in d.values())
        assert "(m)" in d["model.L"].description
        assert d["model.L"].floating_point_range[0].from_value == 0.0
        assert math.isinf(d["model.L"].floating_point_range[0].to_value)
        dec = node.describe_parameter("sim.truth_decimation")
        assert dec.integer_range[0].from_value == 1
        assert not node.describe_parameter("gains.L1").read_only
        assert node.describe_parameter("gains.F0").read_only  # the observer does not use F0
        assert "(1/s)" in node.describe_parameter("gains.L0").description

        (r,) = node.set_parameters([Parameter("model.L", value=500.0)])
        assert not r.successful and "read-only" in r.reason
        (r,) = node.set_parameters([Parameter("observer.accel_limit", value=-1.0)])
        assert not r.successful and "out of range" in r.reason
        (r,) = node.set_parameters([Parameter("gains.L0", value="fast")])
        assert not r.successful
        before = node.gains.as_dict()
        (r,) = node.set_parameters([Parameter("gains.L1", value=-0.3)])
        assert not r.successful
        assert "L1 = -0.3 must exceed" in r.reason and "Abar1" in r.reason
        assert node.gains.as_dict() == before
        assert node.get_parameter("gains.L1").value == before["L1"]
        assert not node.tuning.build.running
        (r,) = node.set_parameters([Parameter("gains.L1", value=0.2)])
        assert r.successful
        assert node.tuning.build.running or node.tuning.build.status == "ready"
    finally:
        node.destroy_node()


def test_controller_rejects_non_hurwitz_gain(context: Context) -> None:
    node = ControllerNode(context=context)
    try:
        assert not node.describe_parameter("gains.F1").read_only
        assert node.describe_parameter("model.M0").read_only
        before = node.law.context.gains.as_dict()
        (r,) = node.set_parameters([Parameter("gains.F1", value=60.0)])
        assert not r.successful and "F1 = 60" in r.reason, r.reason
        (r,) = node.set_parameters([Parameter("controller.filter_omega_c", value=-1.0)])
        assert not r.successful and "controller.filter_omega_c out of range" in r.reason
        assert node.law.context.gains.as_dict() == before
        assert not node.tuning.build.running
    finally:
        node.destroy_node()
