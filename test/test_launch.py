"""``launch/dcv.launch.py`` where the ``launch`` package is absent (no PyPI wheel): its
structure is read from the source, and every executable and file it names must exist in
the install, found through the ament index as ``ros2 launch`` finds it."""

from __future__ import annotations

import ast
import os
from pathlib import Path

import pytest
from conftest import install_prefix

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "launch" / "dcv.launch.py"


def _constants() -> dict[str, object]:
    """The module-level constants of the launch file (PACKAGE, EXECUTABLES, ...)."""
    out: dict[str, object] = {}
    for node in ast.parse(LAUNCH.read_text()).body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target = node.targets[0]
            if isinstance(target, ast.Name) and target.id.isupper():
                out[target.id] = ast.literal_eval(node.value)
    return out


def test_launch_file_defines_the_entry_point_and_arguments() -> None:
    tree = ast.parse(LAUNCH.read_text())
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in funcs
    declared = {
        c.args[0].value
        for c in ast.walk(tree)
        if isinstance(c, ast.Call)
        and getattr(c.func, "id", "") == "DeclareLaunchArgument"
        and isinstance(c.args[0], ast.Constant)
    }
    assert declared == {"params_file", "namespace", "record", "bag"}
    used = {
        c.args[0].value
        for c in ast.walk(tree)
        if isinstance(c, ast.Call)
        and getattr(c.func, "id", "") == "LaunchConfiguration"
        and isinstance(c.args[0], ast.Constant)
    }
    assert used == declared  # every argument is used, none undeclared


def test_every_executable_and_file_named_is_installed() -> None:
    consts = _constants()
    assert consts["PACKAGE"] == "dcv_crane"
    prefix = install_prefix()
    if not prefix.is_dir():
        pytest.fail(f"{prefix} is missing: run tools/setup.sh (it runs colcon build)")
    lib = prefix / "lib" / "dcv_crane"
    for exe in consts["EXECUTABLES"]:  # type: ignore[attr-defined]
        path = lib / str(exe)
        assert path.is_file() and os.access(path, os.X_OK), path
    share = prefix / "share" / "dcv_crane"
    assert (share.joinpath(*consts["DEFAULT_PARAMS"])).is_file()  # type: ignore[misc]
    installed = share / "launch" / LAUNCH.name
    assert installed.is_file(), "launch file not installed: rebuild with tools/setup.sh"
    assert installed.read_text() == LAUNCH.read_text()


def test_the_lifecycle_node_is_the_managed_controller() -> None:
    from rclpy.lifecycle import LifecycleNode

    from dcv_control.ros.controller_node import ControllerNode

    assert tuple(_constants()["LIFECYCLE_NODES"]) == ("controller",)  # type: ignore[arg-type]
    assert issubclass(ControllerNode, LifecycleNode)


def test_launch_nodes_are_the_system_nodes() -> None:
    """The launch file starts the same executables as dcv-run."""
    from dcv_control.ros.system import EXECUTABLES

    assert tuple(_constants()["EXECUTABLES"]) == EXECUTABLES  # type: ignore[arg-type]
