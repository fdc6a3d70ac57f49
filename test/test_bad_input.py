"""Bad input gives one line naming the parameter or path (exit 2), never a traceback;
every dcv-sim bag says whether it is complete; a killed dcv-sim leaves an incomplete bag."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from dcv_control.apps.analyze import EXIT_INCOMPLETE
from dcv_control.apps.run_summary import summarize
from dcv_control.core.config import ConfigError, load_params_file
from dcv_control.io.recorded_run import load_run
from dcv_control.io.recording import RecordingError, check_output_path

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "params" / "dcv_paper.yaml"


def _params(tmp_path: Path, body: str, name: str = "p.yaml") -> Path:
    path = tmp_path / name
    path.write_text("/**:\n  ros__parameters:\n" + body)
    return path


def _sim(*argv: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "dcv_control.apps.sim_cli", *argv],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
        cwd=ROOT,
    )


def test_duplicate_key_is_refused_naming_it(tmp_path: Path) -> None:
    path = _params(tmp_path, "    gains:\n      F0: 1.0\n      L1: 0.1\n      F0: 2.0\n")
    with pytest.raises(ConfigError, match=r"key 'F0' is given twice \(lines 4 and 6\)"):
        load_params_file(path)
    # the same key in two different mappings is not a duplicate
    ok = _params(tmp_path, "    gains:\n      F0: 1.0\n    sim:\n      F0x: 2.0\n", "ok.yaml")
    assert load_params_file(ok) == {"gains.F0": 1.0, "sim.F0x": 2.0}


def test_binary_file_and_directory_as_params(tmp_path: Path) -> None:
    binary = tmp_path / "b.yaml"
    binary.write_bytes(b"\x7fELF\x02\x01\x01\x00" + bytes(range(128, 256)))
    with pytest.raises(ConfigError, match="is not a text .UTF-8. file"):
        load_params_file(binary)
    with pytest.raises(ConfigError, match="is a directory"):
        load_params_file(tmp_path)


def test_output_path_checks(tmp_path: Path) -> None:
    regular = tmp_path / "file"
    regular.write_text("x")
    with pytest.raises(RecordingError, match="is not a directory"):
        check_output_path(regular / "bag")
    with pytest.raises(RecordingError, match="too long"):
        check_output_path(tmp_path / ("a" * 300))
    with pytest.raises(RecordingError, match="at most 244 bytes"):
        check_output_path(tmp_path / ("a" * 250))
    with pytest.raises(RecordingError, match="exists"):
        check_output_path(regular)
    assert check_output_path(tmp_path / "new" / "bag") == tmp_path / "new" / "bag"


@pytest.mark.parametrize(
    ("extra", "body", "needle"),
    [
        ([], "    sim:\n      duration: 1.0e12\n", "sim.duration = 1000000000000.0 s must lie"),
        (
            ["--duration", "0.01"],
            "    initial:\n      z_amplitude: 1.0e300\n",
            "initial.z_amplitude = 1e+300 gives a non-finite initial state",
        ),
        (["--out", "{tmp}/file/bag"], "", "is not a directory"),
        (["--out", "{tmp}/" + "n" * 300], "", "too long"),
        ([], "    gains:\n      F0: 1.0\n      F0: 2.0\n", "key 'F0' is given twice"),
    ],
)
def test_dcv_sim_bad_input_one_line(
    tmp_path: Path, extra: list[str], body: str, needle: str
) -> None:
    (tmp_path / "file").write_text("x")
    argv = ["--params", str(PAPER)]
    if body:
        argv += ["--params", str(_params(tmp_path, body))]
    argv += [a.replace("{tmp}", str(tmp_path)) for a in extra]
    before = set(os.listdir(tmp_path))
    out = _sim(*argv, timeout=120)
    assert out.returncode == 2, out.stderr[-2000:]
    assert needle in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr
    assert set(os.listdir(tmp_path)) == before  # nothing left on disk


def test_dcv_sim_bag_is_marked_complete(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    out = _sim("--duration", "0.05", "--out", str(bag), "--json")
    assert out.returncode == 0, out.stderr[-2000:]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    custom = meta["rosbag2_bagfile_information"]["custom_data"]
    assert custom["complete"] == "true"
    assert float(custom["duration_requested_s"]) == pytest.approx(0.05, abs=1e-3)
    doc = summarize(load_run(bag, progress=False))
    assert doc["complete"] is True
    assert doc["t_end_s"] == pytest.approx(float(custom["t_end_s"]), abs=1e-9)
    assert isinstance(doc["payload_within_tolerance"], bool)


def test_killed_dcv_sim_is_incomplete_and_not_scored(tmp_path: Path) -> None:
    """SIGKILL of dcv-sim after its first second: the bag opens, is marked incomplete, and
    dcv-analyze exits 3 with no verdict."""
    bag = tmp_path / "bag"
    proc = subprocess.Popen(
        [sys.executable, "-m", "dcv_control.apps.sim_cli", "--duration", "60", "--out", str(bag)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            meta = bag / "metadata.yaml"
            if meta.is_file():
                info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
                if info["relative_file_paths"]:
                    break
            time.sleep(0.1)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
    out = subprocess.run(
        [sys.executable, "-m", "dcv_control.apps.analyze", str(bag), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == EXIT_INCOMPLETE, out.stderr[-2000:]
    doc = json.loads(out.stdout)
    assert doc["complete"] is False and doc["payload_within_tolerance"] is None
    assert doc["duration_requested_s"] == pytest.approx(60.0, abs=1e-2)
    assert doc["t_end_s"] < doc["duration_requested_s"]
    assert "incomplete run" in out.stderr


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--out", "{tmp}/file/bag"], "is not a directory"),
        (["--out", "{tmp}/bag", "--duration", "1.0e12"], "sim.duration = 1000000000000.0 s"),
        (["--out", "{tmp}/bag", "--params", "{tmp}"], "is a directory"),
        (["--out", "{tmp}/bag", "--wall-timeout", "-1"], "--wall-timeout = -1.0 s"),
        (["--out", "{tmp}/bag", "--discovery-wait", "nan"], "--discovery-wait = nan s"),
    ],
)
def test_dcv_run_bad_input_before_any_work(tmp_path: Path, argv: list[str], needle: str) -> None:
    """dcv-run checks its output path and resource bounds before ROS starts: one line."""
    (tmp_path / "file").write_text("x")
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 40))
    out = subprocess.run(
        [sys.executable, "-m", "dcv_control.ros.system"]
        + [a.replace("{tmp}", str(tmp_path)) for a in argv],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        env=env,
    )
    assert out.returncode == 2, out.stderr[-2000:]
    assert needle in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert sorted(os.listdir(tmp_path)) == ["file"]
