"""The colcon install resolves each executable the way ``ros2 run`` does."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest
from conftest import install_prefix

ROOT = Path(__file__).resolve().parent.parent
PREFIX = install_prefix()


def console_scripts() -> list[str]:
    text = (ROOT / "setup.py").read_text()
    block = text.split("CONSOLE_SCRIPTS = [", 1)[1].split("]", 1)[0]
    return re.findall(r'"([A-Za-z0-9_\-]+) = ', block)


@pytest.fixture(scope="module")
def ament_env() -> dict[str, str]:
    if not PREFIX.is_dir():
        pytest.fail(f"{PREFIX} is missing: run tools/setup.sh (it runs colcon build)")
    env = dict(os.environ)
    env["AMENT_PREFIX_PATH"] = str(PREFIX)
    return env


def test_console_scripts_listed() -> None:
    names = console_scripts()
    assert "dcv-constants" in names
    assert len(names) == len(set(names))


@pytest.mark.parametrize("exe", console_scripts())
def test_ros2_run_lookup_and_help(exe: str, ament_env: dict[str, str]) -> None:
    # ros2 run: get_package_prefix(pkg) + lib/<pkg>/<exe>, must be an executable file.
    code = (
        "from ament_index_python.packages import get_package_prefix\n"
        "print(get_package_prefix('dcv_crane'))\n"
    )
    out = subprocess.run(
        [os.sys.executable, "-c", code], env=ament_env, capture_output=True, text=True, check=True
    )
    prefix = Path(out.stdout.strip())
    assert prefix == PREFIX
    path = prefix / "lib" / "dcv_crane" / exe
    assert path.is_file(), f"{path} missing: rebuild with tools/setup.sh"
    assert os.access(path, os.X_OK)
    run = subprocess.run(
        [str(path), "--help"], env=ament_env, capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 0, run.stderr
    assert "usage" in run.stdout.lower()


def test_share_holds_params_and_msg_docs(ament_env: dict[str, str]) -> None:
    code = (
        "from ament_index_python.packages import get_package_share_directory\n"
        "print(get_package_share_directory('dcv_crane'))\n"
    )
    out = subprocess.run(
        [os.sys.executable, "-c", code], env=ament_env, capture_output=True, text=True, check=True
    )
    share = Path(out.stdout.strip())
    assert (share / "params" / "dcv_paper.yaml").is_file()
    assert (share / "package.xml").is_file()
    assert any((share / "msg_docs").glob("*.md"))


def test_package_xml_names_every_ros_interface_package_imported() -> None:
    """Every ``<pkg>.msg`` / ``<pkg>.srv`` the package imports (and ``lifecycle_msgs``
    behind ``rclpy.lifecycle``) is an ``exec_depend`` of package.xml (rosdep installs it)."""
    deps = set(
        re.findall(r"<exec_depend>([^<]+)</exec_depend>", (ROOT / "package.xml").read_text())
    )
    used: set[str] = set()
    for folder in ("dcv_control", "dcv_plant_sim"):
        for path in (ROOT / folder).rglob("*.py"):
            text = path.read_text()
            used |= set(re.findall(r"^\s*from ([a-z_]+)\.(?:msg|srv) import", text, re.M))
            if re.search(r"^\s*from rclpy\.lifecycle import", text, re.M):
                used.add("lifecycle_msgs")
    assert used and not used - deps, f"missing exec_depend: {sorted(used - deps)}"
