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
