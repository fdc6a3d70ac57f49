"""dcv-run lowers its own threads' priority (the recorder) in realtime runs."""

from __future__ import annotations

import os
import sys
import threading

import pytest

pytest.importorskip("rclpy")

from dcv_control.ros.system import lowered_priority

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="per-thread nice")


def _nice(tid: int) -> int:
    return os.getpriority(os.PRIO_PROCESS, tid)


def test_every_thread_raised_then_restored() -> None:
    """Inside the block every thread of the process runs 5 nicer (a waiting thread as well
    as the caller); after it the old values are back (as root: lowering a nice value back
    needs privilege, without it they stay raised)."""
    release = threading.Event()
    started = threading.Event()
    box: dict[str, int] = {}

    def idle() -> None:
        box["tid"] = threading.get_native_id()
        started.set()
        release.wait()

    worker = threading.Thread(target=idle)
    worker.start()
    started.wait()
    me, other = threading.get_native_id(), box["tid"]
    before = {me: _nice(me), other: _nice(other)}
    try:
        with lowered_priority(5):
            for tid, nice in before.items():
                assert _nice(tid) == min(19, nice + 5)
        if os.geteuid() == 0:
            assert {me: _nice(me), other: _nice(other)} == before
    finally:
        release.set()
        worker.join()


def test_zero_increment_changes_nothing() -> None:
    me = threading.get_native_id()
    before = _nice(me)
    with lowered_priority(0):
        assert _nice(me) == before
    assert _nice(me) == before


_FIFO_CHILD = r"""
import os, sys, threading
from dcv_control.ros.ros_io import normal_scheduling, realtime_scheduling
started, release = threading.Event(), threading.Event()
box = {}
def waiting():
    box["tid"] = threading.get_native_id()
    started.set()
    release.wait()
def later():
    box["later"] = os.sched_getscheduler(0)
    normal_scheduling()
    box["normal"] = os.sched_getscheduler(0)
t = threading.Thread(target=waiting)
t.start()
started.wait()
note = realtime_scheduling(3)
tids = [int(x) for x in os.listdir("/proc/self/task")]
fifo = all(os.sched_getscheduler(x) == os.SCHED_FIFO for x in tids)
prio = {os.sched_getparam(x).sched_priority for x in tids}
u = threading.Thread(target=later)
u.start()
u.join()
release.set()
t.join()
inherited = box["later"] == os.SCHED_FIFO
print(note is None, fifo, sorted(prio), inherited, box["normal"] == os.SCHED_OTHER, note)
"""


def test_realtime_scheduling_moves_every_thread_to_fifo() -> None:
    """In a process of its own: every existing thread (a waiting one too) runs SCHED_FIFO
    at the priority, a thread started later inherits it and normal_scheduling takes it
    back out; without the privilege the call says why and changes nothing."""
    import subprocess

    out = subprocess.run(
        [sys.executable, "-c", _FIFO_CHILD], capture_output=True, text=True, timeout=120, check=True
    ).stdout.split(maxsplit=5)
    applied, fifo, prio, inherited, normal = out[:5]
    if applied == "True":
        assert (fifo, prio, inherited, normal) == ("True", "[3]", "True", "True")
    else:  # no CAP_SYS_NICE here
        assert "sim.realtime_priority 3 not applied" in out[5]


def test_realtime_priority_out_of_range_is_refused_naming_it() -> None:
    from dcv_control.ros.ros_io import realtime_scheduling

    with pytest.raises(ValueError, match=r"sim.realtime_priority = 100 must be in \[1, 99\]"):
        realtime_scheduling(100)
