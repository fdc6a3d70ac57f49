"""Fault matrix of ``dcv-run`` (processes mode): kills, stop signals, two systems.

Every case is a real ``dcv-run`` (a fresh process, its three node processes), all cases
started at once, each on its own ROS domain (150-199) except the two systems that share
one. A coarse grid (``sim.dt = 0.01``) keeps start-up short; runs that are killed get a
long duration (they end at the kill), so "mid-run" holds on a loaded machine too.
Process-gone checks poll with a generous bound: a behaviour, not a speed.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rclpy")

from dcv_control.apps.run_summary import summarize
from dcv_control.io.recorded_run import load_run

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "params" / "dcv_paper.yaml"
#: Bound of every wait (wall s); generous for a loaded 2-core machine.
PATIENCE_S = 240.0
GONE_S = 30.0


@dataclass
class Case:
    """One dcv-run and what is done to it."""

    name: str
    action: str  # kill:<node>, signal:<SIG>, refuse
    domain: int
    duration: float
    bag: Path
    proc: subprocess.Popen[str] | None = None
    children: dict[str, int] = field(default_factory=dict)
    stdout: str = ""
    stderr: str = ""

    @property
    def tmpdir(self) -> Path:
        """The TMPDIR of this dcv-run (it must be empty at the end)."""
        return self.bag.with_name(self.bag.name + "_tmp")


def _params(tmp_path: Path, duration: float) -> Path:
    path = tmp_path / f"fast_{duration:g}.yaml"
    path.write_text(
        f"/**:\n  ros__parameters:\n    sim:\n      dt: 0.01\n      duration: {float(duration)!r}\n"
    )
    return path


def _start(case: Case, tmp_path: Path) -> None:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(case.domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    case.tmpdir.mkdir()
    env["TMPDIR"] = str(case.tmpdir)  # where its dcv-run-* directory goes
    cmd = [sys.executable, "-m", "dcv_control.ros.system", "--params", str(PAPER)]
    cmd += ["--params", str(_params(tmp_path, case.duration)), "--out", str(case.bag)]
    if case.action == "refuse":  # nine systems start at once: discovery can take > 3 s
        cmd += ["--discovery-wait", "15"]
    case.proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def _children(pid: int) -> dict[str, int]:
    """Node name -> pid of the children of ``pid`` (from /proc)."""
    try:
        kids = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return {}
    out = {}
    for kid in kids:
        try:
            cmdline = Path(f"/proc/{kid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        for exe in ("plant_sim", "observer", "controller"):
            if any(part.endswith(exe.encode()) for part in cmdline):
                out[exe] = int(kid)
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _recording(bag: Path) -> bool:
    """The bag has a finished file: the run is past its first simulated second."""
    meta = bag / "metadata.yaml"
    try:
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
    except (OSError, yaml.YAMLError, TypeError, KeyError):
        return False
    return bool(info.get("relative_file_paths"))


def _finish(case: Case) -> int:
    assert case.proc is not None
    out, err = case.proc.communicate(timeout=PATIENCE_S)
    case.stdout, case.stderr = out, err
    return case.proc.returncode


@pytest.fixture(scope="module")
def matrix(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Case]:
    tmp = tmp_path_factory.mktemp("faults")
    base = 150 + os.getpid() % 40
    cases = [
        Case("kill_plant", "kill:plant_sim", base, 60.0, tmp / "kill_plant"),
        Case("kill_observer", "kill:observer", base + 1, 60.0, tmp / "kill_observer"),
        Case("kill_controller", "kill:controller", base + 2, 60.0, tmp / "kill_controller"),
        Case("sigint", "signal:SIGINT", base + 3, 60.0, tmp / "sigint"),
        Case("sigterm", "signal:SIGTERM", base + 4, 60.0, tmp / "sigterm"),
        Case("sighup", "signal:SIGHUP", base + 5, 60.0, tmp / "sighup"),
        Case("sigkill", "signal:SIGKILL", base + 6, 60.0, tmp / "sigkill"),
        Case("twin_a", "refuse", base + 7, 1.0, tmp / "twin_a"),
        Case("twin_b", "refuse", base + 7, 1.0, tmp / "twin_b"),
    ]
    for case in cases:
        _start(case, tmp)
    try:
        pending = [c for c in cases if c.action != "refuse"]
        deadline = time.monotonic() + PATIENCE_S
        while pending and time.monotonic() < deadline:
            for case in list(pending):
                assert case.proc is not None
                if case.proc.poll() is not None:
                    pending.remove(case)  # ended by itself: the assertions will say why
                elif _recording(case.bag):
                    case.children = _children(case.proc.pid)
                    kind, what = case.action.split(":")
                    if kind == "kill":
                        os.kill(case.children[what], signal.SIGKILL)
                    else:
                        case.proc.send_signal(signal.Signals[what])
                    pending.remove(case)
            time.sleep(0.05)
        for case in cases:
            _finish(case)
    finally:
        for case in cases:
            if case.proc is not None and case.proc.poll() is None:
                case.proc.kill()
                case.proc.wait()
    return {c.name: c for c in cases}


def _said(case: Case) -> str:
    """The head and tail of a run's stderr (a crash's thread dump comes first)."""
    err = case.stderr
    return err if len(err) <= 4000 else f"{err[:2000]}\n[...]\n{err[-2000:]}"


def _gone(pids: list[int]) -> list[int]:
    deadline = time.monotonic() + GONE_S
    while time.monotonic() < deadline:
        alive = [p for p in pids if _alive(p)]
        if not alive:
            return []
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


@pytest.mark.parametrize("node", ["plant_sim", "observer", "controller"])
def test_sigkill_of_a_node_fails_the_run(matrix: dict[str, Case], node: str) -> None:
    case = matrix[{"plant_sim": "kill_plant"}.get(node, f"kill_{node}")]
    assert case.children, f"the run ended before the kill: {_said(case)}"
    assert case.proc is not None and case.proc.returncode == 1, _said(case)
    assert f"{node} was killed by SIGKILL" in case.stderr
    assert "marked incomplete" in case.stderr and "Traceback" not in case.stderr
    doc = summarize(load_run(case.bag, progress=False))  # readable
    assert doc["complete"] is False and doc["payload_within_tolerance"] is None
    assert doc["t_end_s"] < doc["duration_requested_s"]
    assert _gone(list(case.children.values())) == []


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM", "SIGHUP"])
def test_stop_signal_stops_every_node(matrix: dict[str, Case], sig: str) -> None:
    case = matrix[sig.lower()]
    assert set(case.children) == {"plant_sim", "observer", "controller"}, _said(case)
    assert case.proc is not None
    assert case.proc.returncode == 128 + signal.Signals[sig].value, _said(case)
    assert _gone(list(case.children.values())) == []
    assert f"stopped by {sig}" in case.stderr
    for bad in ("Traceback", "[FATAL]", "KeyboardInterrupt"):
        assert bad not in case.stderr, _said(case)
    assert summarize(load_run(case.bag, progress=False))["complete"] is False


def test_sigkill_of_dcv_run_takes_its_nodes_along(matrix: dict[str, Case]) -> None:
    case = matrix["sigkill"]
    assert set(case.children) == {"plant_sim", "observer", "controller"}, _said(case)
    assert case.proc is not None and case.proc.returncode == -signal.SIGKILL
    assert _gone(list(case.children.values())) == []  # parent-death signal / poll


def test_two_systems_on_one_domain_second_refused(matrix: dict[str, Case]) -> None:
    a, b = matrix["twin_a"], matrix["twin_b"]
    assert a.proc is not None and b.proc is not None
    codes = sorted([a.proc.returncode, b.proc.returncode])
    assert codes == [0, 2], a.stderr[-2000:] + b.stderr[-2000:]
    ran, refused = (a, b) if a.proc.returncode == 0 else (b, a)
    assert f"ROS_DOMAIN_ID={a.domain}" in refused.stderr
    assert "another DCV system" in refused.stderr
    assert not refused.bag.exists()
    run = load_run(ran.bag, progress=False)
    doc = summarize(run)
    assert doc["complete"] is True
    n = round(doc["t_end_s"] / doc["dt_s"])
    # the bag holds this system's messages only: one clock and one force per step
    assert run.counts["/clock"] == n + 1
    assert run.counts["/dcv/crane/force"] == n


def test_no_temporary_directory_left_behind(matrix: dict[str, Case]) -> None:
    """Not after a kill of a node, a stop signal, a refusal, nor SIGKILL of dcv-run."""
    left = {name: sorted(os.listdir(c.tmpdir)) for name, c in matrix.items()}
    assert all(not v for v in left.values()), left
