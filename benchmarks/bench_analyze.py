"""Benchmark: record a 20 s run at the paper's rate, then time ``dcv-analyze`` on it.

The run is the paper scenario's plant (N = 2028 cells, dt = 1.0001 ms, so about
20 000 steps), open loop without disturbance, with a fixed force profile:
per step /clock, /dcv/payload/accel, /dcv/crane/force, /dcv/truth/summary;
/dcv/truth/state every 100 steps; /dcv/observer/state every ``--estimate-every``
steps (full arrays, 33 kB each); /diagnostics every second. Target: analysis
(``--json --csv``) within 10 s. Prints the figures; asserts nothing.

Usage: ``.venv/bin/python benchmarks/bench_analyze.py [--duration 20] [--estimate-every 100]
[--record]`` (``--record``: the analysis time to ``benchmarks/results/bench_analyze.json``,
``docs/figures.md``).
"""

from __future__ import annotations

import argparse
import io
import math
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from figures import Recorder, add_record_flag

from dcv_control.apps.analyze import command
from dcv_control.core.config import load_scenario
from dcv_control.io import wire
from dcv_control.io.recording import BagRecorder
from dcv_control.io.topics import (
    ACCEL,
    CLOCK,
    DIAGNOSTICS,
    ESTIMATE,
    FORCE,
    TRUTH,
    TRUTH_STATE,
)


def record(bag: Path, duration: float, decimation: int, estimate_every: int) -> int:
    """Record the run; returns the number of steps."""
    from dcv_plant_sim.core.plant import Plant

    scenario = load_scenario()
    plant = Plant(scenario, disturbance_enabled=False)
    steps = round(duration / plant.dt)
    v = np.zeros(plant.n_delay + 1)
    with BagRecorder(bag, handle_signals=False) as rec:
        for k in range(steps + 1):
            o = plant.outputs()
            U = 2.0e5 * math.sin(2.0 * o.t) * math.exp(-0.2 * o.t)
            ns = wire.seconds_to_ns(o.t)
            rec.write(CLOCK, ns, wire.clock(ns))
            if k >= plant.n_delay:  # no sample is taken before t = 0
                taken = ns - wire.seconds_to_ns(plant.grid.tau)
                rec.write(ACCEL, ns, wire.imu(max(taken, 0), o.measurement))
            rec.write(FORCE, ns, wire.wrench(ns, U))
            summary = (o.t, o.X, o.Y, o.b0, o.b_L, o.cable_energy, o.payload_acceleration, U)
            rec.write(TRUTH, ns, wire.truth_summary(summary))
            if k % estimate_every == 0:
                est = wire.estimate(o.t, o.X, o.Y, o.b_L, plant.z, plant.w, v)
                rec.write(ESTIMATE, ns, est)
            if k % decimation == 0:
                state = wire.truth_state(o.t, o.X, o.Y, o.b0, o.b_L, plant.z, plant.w)
                rec.write(TRUTH_STATE, ns, state)
            if k % 1000 == 0:
                diag = wire.diagnostic_array(ns, [wire.DiagnosticStatus("plant_sim")])
                rec.write(DIAGNOSTICS, ns, diag)
            if k < steps:
                plant.step(U)
    return steps


def main() -> None:
    """Record, analyse, print timings."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    p.add_argument("--decimation", type=int, default=100, help="truth state every N steps")
    p.add_argument("--estimate-every", type=int, default=100, help="estimate every N steps")
    p.add_argument("--plots", action="store_true", help="also time --plots")
    add_record_flag(p)
    args = p.parse_args()
    rec = Recorder("bench_analyze")
    tmp = Path(tempfile.mkdtemp(prefix="bench_analyze_"))
    try:
        bag = tmp / "run"
        t0 = time.perf_counter()
        steps = record(bag, args.duration, args.decimation, args.estimate_every)
        t_rec = time.perf_counter() - t0
        size = sum(f.stat().st_size for f in bag.iterdir())
        print(
            f"recorded {steps} steps ({args.duration:g} s sim) in {t_rec:.2f} s wall, "
            f"bag {size / 1e6:.1f} MB in {len(list(bag.glob('*.mcap')))} files"
        )
        out, err = io.StringIO(), io.StringIO()
        t0 = time.perf_counter()
        rc = command(
            [str(bag), "--json", "--csv", str(tmp / "run.csv"), "--no-progress"], out=out, err=err
        )
        t_an = time.perf_counter() - t0
        if rc != 0:
            sys.exit(f"analysis failed: {err.getvalue()}")
        print(f"dcv-analyze --json --csv: {t_an:.2f} s (target <= 10 s)")
        rec.add("analyze_s", [t_an], "s")
        if args.plots:
            t0 = time.perf_counter()
            rc = command(
                [str(bag), "--plots", str(tmp / "plots"), "--no-progress"],
                out=io.StringIO(),
                err=err,
            )
            print(f"dcv-analyze --plots: {time.perf_counter() - t0:.2f} s (rc {rc})")
        if args.record:
            rec.write()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
