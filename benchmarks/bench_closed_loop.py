"""Closed-loop benchmark: offline plant + observer + controller, 20 s paper scenario.

Run: ``.venv/bin/python benchmarks/bench_closed_loop.py [--repeats 3] [--record]``. Prints the
real-time factor of :func:`dcv_control.apps.runner.run_scenario` (``control="paper"``, no
recording) with and without the disturbance, and the cost per step of each part (plant,
observer update + advance, controller) from a separately timed loop. Best of the repeats
and the spread (the machine is shared: figures fluctuate). Asserts nothing. Targets: the
closed loop >= 20x real time; observer <= 100 us, controller <= 50 us per step.
``--record`` writes the figures to ``benchmarks/results/bench_closed_loop.json``
(``docs/figures.md``).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from figures import Recorder, add_record_flag

from dcv_control.apps.runner import build_loop, run_scenario
from dcv_control.core import jit
from dcv_control.core.config import Scenario, load_scenario
from dcv_plant_sim.core.plant import Plant


def _with_disturbance(sc: Scenario, enabled: bool) -> Scenario:
    return dataclasses.replace(sc, disturbance=dataclasses.replace(sc.disturbance, enabled=enabled))


def real_time_factor(sc: Scenario, repeats: int, rec: Recorder) -> None:
    duration = sc.sim.duration
    for label, enabled in (("disturbance on", True), ("disturbance off", False)):
        s2 = _with_disturbance(sc, enabled)
        walls = [run_scenario(s2, control="paper").wall_time_s for _ in range(repeats)]
        best, worst, median = min(walls), max(walls), statistics.median(walls)
        key = "closed_loop_rtf_disturbance" if enabled else "closed_loop_rtf_no_disturbance"
        rec.add(key, [duration / w for w in walls], "x")
        print(
            f"  {label:16s} best {best:6.3f} s wall  real-time factor {duration / best:5.1f}x"
            f"  (median {duration / median:5.1f}x, spread {duration / worst:5.1f}x .. "
            f"{duration / best:5.1f}x)"
        )


def per_part(sc: Scenario, repeats: int, n_steps: int, rec: Recorder) -> None:
    print(f"  cost per step (best of {repeats} loops of {n_steps} steps, us):")
    print(f"  {'':16s} {'plant':>8s} {'observer':>9s} {'controller':>11s} {'loop':>8s}")
    for label, enabled in (("disturbance on", True), ("disturbance off", False)):
        s2 = _with_disturbance(sc, enabled)
        best: tuple[float, float, float, float] | None = None
        loops: list[float] = []
        for _ in range(repeats):
            plant = Plant(s2, track_displacement=False)  # as run_scenario
            loop = build_loop(s2)
            obs, ctl = loop.observer, loop.law
            assert obs is not None
            pc = time.perf_counter_ns
            tp = to = tc = 0
            t_start = pc()
            for _k in range(n_steps):
                t0 = pc()
                est = obs.update(plant.measurement())
                t1 = pc()
                U = ctl.force(est)
                t2 = pc()
                obs.advance(U)
                t3 = pc()
                plant.step(U)
                t4 = pc()
                to += (t1 - t0) + (t3 - t2)
                tc += t2 - t1
                tp += t4 - t3
            total = pc() - t_start
            r = (tp / n_steps / 1e3, to / n_steps / 1e3, tc / n_steps / 1e3, total / n_steps / 1e3)
            loops.append(r[3])
            if best is None or r[3] < best[3]:
                best = r
        assert best is not None
        if enabled:
            rec.add("loop_us_per_step", loops, "us")
        print(
            f"  {label:16s} {best[0]:8.1f} {best[1]:9.1f} {best[2]:11.1f} {best[3]:8.1f}"
            f"  (loop only: {1.0e6 * sc.grid.dt / best[3]:.1f}x real time)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--steps", type=int, default=5000, help="steps of the per-part loop")
    add_record_flag(parser)
    args = parser.parse_args()
    rec = Recorder("bench_closed_loop")
    sc = load_scenario(validate=False)
    build_loop(sc)  # warm the kernel caches (start-up is not timed)
    print(
        f"closed loop, paper scenario: N = {sc.grid.N}, dt = {sc.grid.dt:.7g} s, "
        f"{sc.sim.duration:g} s simulated, run_scenario(control='paper'), no recording, "
        f"compiled hot loops: {jit.AVAILABLE}"
    )
    real_time_factor(sc, args.repeats, rec)
    per_part(sc, args.repeats, args.steps, rec)
    if args.record:
        rec.write()


if __name__ == "__main__":
    main()
