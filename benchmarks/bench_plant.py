"""Plant benchmark: offline paper scenario (20 s, N = 2028) and cost per step against N.

Run: ``.venv/bin/python benchmarks/bench_plant.py [--record]``. Prints wall times (best of 3
and the worst, the machine may be shared); asserts nothing; ``--record`` writes the figures
to ``benchmarks/results/bench_plant.json`` (``docs/figures.md``). Target: >= 50x real time with the
disturbance on.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from figures import Recorder, add_record_flag

from dcv_control.core import jit
from dcv_control.core.config import Scenario, SimConfig, load_scenario
from dcv_control.core.discretisation import SandwichState, sandwich_step
from dcv_plant_sim.core.plant import Plant


def _time_run(plant: Plant, n_steps: int) -> float:
    t0 = time.perf_counter()
    plant.run(n_steps)
    return time.perf_counter() - t0


def paper_scenario(rec: Recorder) -> None:
    sc = load_scenario(validate=False)
    duration = sc.sim.duration
    print(
        f"paper scenario: N = {sc.grid.N}, dt = {sc.grid.dt:.7g} s, {duration:g} s simulated, "
        f"compiled hot loops: {jit.AVAILABLE} (DCV_NO_JIT=1 for the numpy path)"
    )
    for label, kw in (
        ("disturbance off", {"disturbance_enabled": False}),
        ("disturbance on (literal)", {"disturbance_scale": "literal"}),
        ("disturbance on (per_mass)", {"disturbance_scale": "per_mass"}),
        ("disturbance on, u(x,t) not tracked", {"track_displacement": False}),
    ):
        plant = Plant(sc, **kw)
        n = round(duration / plant.dt)
        walls = [_time_run(Plant(sc, **kw), n) for _ in range(3)]
        best, worst = min(walls), max(walls)
        if label == "disturbance on (per_mass)":  # the scenario's scale
            rec.add("plant_rtf_disturbance", [duration / w for w in walls], "x")
        print(
            f"  {label:36s} {best:7.3f} s wall  real-time factor {duration / best:6.1f}x  "
            f"{best / n * 1e6:6.2f} us/step  (worst of 3: {duration / worst:5.1f}x)"
        )


def cost_against_N(rec: Recorder) -> None:
    print("cost per step against N (plant with disturbance; bare sandwich_step without sources)")
    print(f"  {'N':>6s} {'plant us/step':>14s} {'step us':>9s} {'plant ns/node':>14s}")
    for N in (500, 1000, 2028, 4000, 8000):
        travel = Scenario().constants.travel_time
        sc = Scenario(sim=dataclasses.replace(SimConfig(), dt=travel / N), tau=0.0)
        plant = Plant(sc)
        n = max(2000, 4_000_000 // N)
        runs = [_time_run(Plant(sc), n) / n for _ in range(2)]
        t_plant = min(runs)
        if N == 2028:
            rec.add("plant_us_per_step_2028", [t * 1e6 for t in runs], "us")
        if N == 8000:
            rec.add("plant_ns_per_node_8000", [t / (N + 1) * 1e9 for t in runs], "ns")
        x = np.linspace(0.0, 1.0, sc.grid.N + 1)
        state = SandwichState(X=2.0, Y=-2.0, z=4 * np.sin(np.pi * x), w=4 * np.cos(np.pi * x))
        system, grid = sc.system, sc.grid
        t0 = time.perf_counter()
        for _ in range(n):
            state = sandwich_step(state, 0.0, system, grid)
        t_step = (time.perf_counter() - t0) / n
        print(
            f"  {plant.grid.N:6d} {t_plant * 1e6:14.2f} {t_step * 1e6:9.2f} "
            f"{t_plant / (N + 1) * 1e9:14.2f}"
        )


def main() -> None:
    """Print the plant figures (and record them with ``--record``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_record_flag(parser)
    args = parser.parse_args()
    rec = Recorder("bench_plant")
    paper_scenario(rec)
    cost_against_N(rec)
    if args.record:
        rec.write()


if __name__ == "__main__":
    main()
