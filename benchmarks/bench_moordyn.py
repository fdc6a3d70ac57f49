"""Benchmark: a 120 s closed loop on the MoorDyn plant, end to end, against real time.

The loop of ``dcv-sim`` (``dcv_plant_sim/apps/runner.py``: per model step the delayed
accelerometer sample, ``ClosedLoop.step``, the plant step under the held force, and the
run's series: X, Y, b_L, the cable energy and the state norm from the truth, every step),
on the backend ``make_plant`` builds for ``sim.plant: moordyn`` with the default
segments and time step, passive payload sign, no disturbance. End to end: the plant's
start (MoorDyn's input file, its start, the initial data on the nodes) and the law's
design (warm design cache after the first run) are inside the timing. Target: at least
10x real time. Prints best and median of ``--runs`` runs, the segments and the steps.

Usage: ``.venv/bin/python benchmarks/bench_moordyn.py [--duration 120] [--runs 3]
[--law paper] [--segments N]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from dcv_control.core.config import scenario_from_params
from dcv_control.core.loop import ClosedLoop
from dcv_control.core.metrics import state_norm
from dcv_plant_sim.core.backends import make_plant


def run_once(duration: float, law: str, segments: int | None) -> dict[str, float]:
    """One end-to-end run; wall time (s) and what it ran."""
    params = {
        "sim.plant": "moordyn",
        "model.payload_sign": "passive",
        "disturbance.enabled": False,
        "controller.law": law,
    }
    if segments is not None:
        params["moordyn.segments"] = segments
    start = time.perf_counter()
    scenario = scenario_from_params(params)
    plant = make_plant(scenario)
    loop = ClosedLoop.for_law(scenario.law, scenario.law_context())
    n = round(duration / plant.dt)
    energy = norm = 0.0
    for _ in range(n):
        truth = plant.truth
        energy = truth.cable_energy()
        norm = state_norm(truth.X, truth.Y, truth.z, truth.w)
        _ = (truth.b_L, truth.t)
        U = loop.step(plant.measurement())
        plant.step(U)
    wall = time.perf_counter() - start
    plant.close()  # type: ignore[attr-defined]
    return {
        "wall_s": wall,
        "steps": float(n),
        "segments": float(scenario.moordyn.segments),
        "dt_model_s": plant.dt,
        "dt_moordyn_s": plant.dt_moordyn,  # type: ignore[attr-defined]
        "b_L_end_m": plant.truth.b_L,
        "energy_J": energy,
        "norm": norm,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--law", default="paper")
    parser.add_argument("--segments", type=int, default=None)
    args = parser.parse_args(argv)
    results = [run_once(args.duration, args.law, args.segments) for _ in range(args.runs)]
    walls = [r["wall_s"] for r in results]
    best, median = min(walls), statistics.median(walls)
    r = results[0]
    print(
        f"MoorDyn closed loop ({args.law}), {args.duration:g} s simulated, "
        f"{int(r['segments'])} segments, model step {r['dt_model_s'] * 1e3:.4f} ms, MoorDyn "
        f"step {r['dt_moordyn_s'] * 1e3:.4f} ms, {int(r['steps'])} steps"
    )
    print(
        f"wall best {best:.2f} s ({args.duration / best:.1f}x real time), median "
        f"{median:.2f} s ({args.duration / median:.1f}x); runs: "
        + ", ".join(f"{w:.2f}" for w in walls)
    )
    print(f"b_L(end) = {r['b_L_end_m']:.4f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
