"""The loop's real-time figures with and without the live view (prints figures; not a test).

``dcv-run`` (processes) runs the paper's scenario in lockstep and in realtime, each case
with and without ``--live``, interleaved (off, on, off, on, ...) so that the machine's
load drifts over both alike. With ``--live`` a WebSocket client subscribes to every
advertised channel and reads every message, the worst case for the recorder's process
(each message it receives is handed to the server); the client is a process of its own,
as the Foxglove app is. Figures per case: the lockstep
``real_time_factor`` and the realtime ``loop_latency_p99_s`` and ``deadline_misses`` of
``dcv-analyze``'s summary; medians over the repeats and the change with ``--live``.

Usage::

    .venv/bin/python benchmarks/bench_live.py [--lockstep-s 10] [--realtime-s 20]
        [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from dcv_control.apps.run_summary import summarize
from dcv_control.io import topics
from dcv_control.io.live import LiveView
from dcv_control.io.recorded_run import load_run
from dcv_control.ros.system import run_system

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "params" / "dcv_paper.yaml"
DOMAIN = 92


async def _read_all(port: int) -> None:
    """A Foxglove WebSocket client: subscribe to every channel advertised, read every
    message, print how many when the server closes."""
    import websockets

    frames, next_id = 0, 1
    url = f"ws://127.0.0.1:{port}"
    try:
        async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:  # type: ignore[list-item]
            print("connected", flush=True)
            async for frame in ws:
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg.get("op") == "advertise":
                        subs = [{"id": next_id + i, "channelId": ch["id"]}
                                for i, ch in enumerate(msg["channels"])]  # fmt: skip
                        next_id += len(subs)
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                else:
                    frames += 1
    except websockets.ConnectionClosed:
        pass
    print(frames, flush=True)


def _client(port: int) -> subprocess.Popen[str]:
    """The client in a process of its own (as the Foxglove app is), once connected."""
    code = f"import asyncio, bench_live; asyncio.run(bench_live._read_all({port}))"
    proc = subprocess.Popen(
        [sys.executable, "-c", code], cwd=Path(__file__).parent, stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "connected"
    return proc


def _run(mode: str, duration: float, live: bool) -> dict[str, Any]:
    bag = Path(tempfile.mkdtemp(prefix="dcv-bench-live-")) / "bag"
    overrides = {"sim.mode": mode, "sim.duration": duration}
    view = client = None
    frames = 0
    if live:
        view = LiveView((*topics.ALL_TOPICS, *topics.CABLE_TOPICS), 0)
        client = _client(view.port)
    try:
        run_system(PARAMS, bag, overrides=overrides, live=view)
    finally:
        if view is not None:
            view.close()
        if client is not None:
            out, _ = client.communicate(timeout=60)
            frames = int(out.split()[-1])
    summary = summarize(load_run(bag, progress=False))
    return {
        "rtf": float(summary["real_time_factor"]),
        "p99_ms": 1e3 * float(summary.get("loop_latency_p99_s") or float("nan")),
        "misses": int(summary.get("deadline_misses") or 0),
        "frames": frames,
    }


def main() -> None:
    """Run the cases, print one line per run and the medians."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lockstep-s", type=float, default=10.0)
    p.add_argument("--realtime-s", type=float, default=20.0)
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    os.environ["ROS_DOMAIN_ID"] = str(DOMAIN)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    results: dict[tuple[str, bool], list[dict[str, Any]]] = {}
    for mode, duration in (("lockstep", args.lockstep_s), ("realtime", args.realtime_s)):
        for i in range(args.repeat):
            for live in (False, True):
                r = _run(mode, duration, live)
                results.setdefault((mode, live), []).append(r)
                print(f"{mode:8s} live={live!s:5s} #{i}: {r}", flush=True)
    for mode, key, label in (("lockstep", "rtf", "RTF"), ("realtime", "p99_ms", "p99 (ms)")):
        off = statistics.median(r[key] for r in results[(mode, False)])
        on = statistics.median(r[key] for r in results[(mode, True)])
        print(f"{mode}: median {label} without --live {off:.3f}, with {on:.3f} "
              f"({100.0 * (on - off) / off:+.1f} %)")  # fmt: skip
    misses = {k: [r["misses"] for r in v] for k, v in results.items() if k[0] == "realtime"}
    print(f"realtime deadline misses per run: {misses}")


if __name__ == "__main__":
    main()
