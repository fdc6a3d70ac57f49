"""Sweep benchmark: ``dcv-sweep`` throughput on a LocalCluster, 1 and 2 workers.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [--runs 100] [--duration 20]``
(defaults: 8 runs of 5 s, a few minutes of CPU on a 2-core machine; the issue's figure
is ``--runs 100 --duration 20``). The runs differ in ``disturbance.seed`` only, so they
share one design: the design cache is filled first (one short run) and the figures are
the runs' throughput. Prints, for 1 and 2 workers: wall time, runs per second, runs per
worker-second (workers x wall, i.e. per CPU-second of the cluster) and the simulated
seconds per wall second; then the 2-worker speed-up. Asserts nothing. ``--record``
writes the 1-worker rate and the speed-up to ``benchmarks/results/bench_sweep.json``
(``docs/figures.md``).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from figures import Recorder, add_record_flag

from dcv_control.apps import sweep
from dcv_control.core.config import load_params_files


def _sweep(runs: int, duration: float, workers: int, out: Path) -> float:
    spec = sweep.SweepSpec(grid={"disturbance.seed": tuple(range(1, runs + 1))}, duration=duration)
    t0 = time.perf_counter()
    result = sweep.run_sweep(spec, out, workers=workers)
    wall = time.perf_counter() - t0
    bad = [r for r in result.rows if r["status"] != "ok"]
    if bad:
        print(f"  {len(bad)} runs not ok: {bad[0].get('error')}")
    return wall


def main() -> None:
    """Print the sweep figures."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=8)
    p.add_argument("--duration", type=float, default=5.0)
    add_record_flag(p)
    args = p.parse_args()
    rec = Recorder("bench_sweep")
    os.environ.setdefault("DCV_CACHE_DIR", tempfile.mkdtemp(prefix="dcv-bench-cache-"))
    with tempfile.TemporaryDirectory(prefix="dcv-bench-sweep-") as tmp:
        warm = sweep.run_point(load_params_files(None), {}, 0.05)  # fills the design cache
        print(f"design (cold, in this process): {warm['wall_s']:.1f} s")
        print(f"dcv-sweep: {args.runs} runs of {args.duration:g} s (seeds), one design")
        walls = {}
        for workers in (1, 2):
            wall = _sweep(args.runs, args.duration, workers, Path(tmp) / f"w{workers}")
            walls[workers] = wall
            print(
                f"  {workers} worker(s): {wall:7.1f} s wall, {args.runs / wall:5.2f} runs/s, "
                f"{args.runs / (workers * wall):5.3f} runs per worker-second, "
                f"{args.runs * args.duration / wall:6.1f} simulated s per wall s"
            )
        print(f"  speed-up 1 -> 2 workers: {walls[1] / walls[2]:.2f}x")
        rec.add("sweep_runs_per_worker_s_1", [args.runs / walls[1]], "runs/s")
        rec.add("sweep_speedup_2", [walls[1] / walls[2]], "x")
        if args.record:
            rec.write()


if __name__ == "__main__":
    main()
