"""Cost of the ``kalman`` estimator's step at the default grid, and its long runs.

Part 1 (always): at the paper's grid (N = 2028, dt = 1.0001 ms) the estimator of
``params/sensors/nav_usbl.yaml`` takes synthetic samples and a USBL fix every 2 s arriving
0.87 s late (each fix re-propagates the ring over its latency); the time of every
``update`` + ``advance`` is measured and its median, p99 and max printed beside the paper
observer's. Target: p99 <= 2 ms (the issue's bound; a control period is 10 ms).

Part 2 (``--runs``): the three presets for 600 s on the linear plant under the positioning
law at the default grid (each a few minutes), their figures of ``docs/sensing.md``.

Part 3 (``--seeds K``): the presets for 600 s on the coarse grid of the tests (sim.dt =
0.01 s; ``--default-grid``: 1 ms) for seeds 0..K-1 (``disturbance.seed`` and
``sim.noise_seed`` as ``dcv-sim --seed`` sets them): the 95th percentile over the seeds of
each figure, and of the worst relative bias error after 300 s; the median, worst and
pooled (RMS over all seeds) late/early ratio of the no-drift criterion.

Usage: ``.venv/bin/python benchmarks/bench_kalman.py [--steps 20000] [--runs]
[--seeds K [--default-grid]]``.
Prints wall and thread-CPU figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from dcv_control.apps.sensing_study import run_sensing, sensing_figures
from dcv_control.core.config import load_params_files, scenario_from_params
from dcv_control.core.estimators import make_estimator
from dcv_control.core.measurement import Measurement

ROOT = Path(__file__).resolve().parents[1]


def step_times(name: str, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Wall and thread-CPU seconds of each update + advance of estimator ``name`` over
    ``steps`` steps (CPU time leaves out the preemption of a shared machine)."""
    files = [ROOT / "params" / "dcv_paper.yaml", ROOT / "params" / "sensors" / "nav_usbl.yaml"]
    sc = scenario_from_params(load_params_files(files))
    est = make_estimator(name, sc.estimator_context())
    dt = sc.grid.dt
    latency, period = round(0.87 / dt), round(2.0 / dt)
    wall, cpu = np.empty(steps), np.empty(steps)
    for k in range(steps):
        fixes = []
        if k >= latency and (k - latency) % period == 0:
            s = (k - latency) * dt
            fixes.append(Measurement("position_fix", s, k * dt, (0.1 * math.sin(s),), (4.0,)))
        t0, c0 = time.perf_counter(), time.thread_time()
        est.update(0.01 * math.sin(k * dt), fixes)
        est.advance(1.0e3)
        wall[k], cpu[k] = time.perf_counter() - t0, time.thread_time() - c0
    return wall, cpu


def long_runs() -> dict[str, dict[str, float | int]]:
    """The presets for 600 s at the default grid (positioning law, no disturbance)."""
    out = {}
    for preset in ("nav_usbl", "tactical_lbl", "mems_usbl"):
        files = [ROOT / "params" / "dcv_paper.yaml", ROOT / "params" / "sensors" / f"{preset}.yaml"]
        params = load_params_files(files) | {
            "controller.law": "positioning",
            "disturbance.enabled": False,
        }
        out[preset] = sensing_figures(run_sensing(scenario_from_params(params), 600.0))
        print(preset, json.dumps(out[preset]), flush=True)
    return out


def seed_study(seeds: int, default_grid: bool = False) -> None:
    """Part 3 of the module docstring (``default_grid``: at sim.dt = 1 ms)."""
    from dcv_control.apps.sim_cli import noise_seed_of

    grid = {} if default_grid else {"sim.dt": 0.01, "controller.period": 0.01}
    for preset in ("nav_usbl", "tactical_lbl", "mems_usbl"):
        files = [ROOT / "params" / "dcv_paper.yaml", ROOT / "params" / "sensors" / f"{preset}.yaml"]
        rows, squares = [], []
        for seed in range(seeds):
            params = (
                load_params_files(files)
                | grid
                | {
                    "controller.law": "positioning",
                    "disturbance.enabled": False,
                    "disturbance.seed": seed,
                    "sim.noise_seed": noise_seed_of(seed),
                }
            )
            s = run_sensing(scenario_from_params(params), 600.0)
            fig = sensing_figures(s)
            late = s.t >= 300.0
            worst = float(np.max(np.abs(s.bias_hat[late] - s.bias[late]) / np.abs(s.bias[late])))
            early_rms, late_rms = (
                fig["estimate_error_rms_early_m"],
                fig["estimate_error_rms_late_m"],
            )
            squares.append((early_rms**2, late_rms**2))
            rows.append((fig["estimate_error_rms_m"], fig["estimate_error_max_m"],
                         late_rms / early_rms, worst))  # fmt: skip
        table = np.array(rows)
        p95 = np.percentile(table, 95, axis=0)
        pooled = math.sqrt(
            float(np.mean([q[1] for q in squares]) / np.mean([q[0] for q in squares]))
        )
        print(
            f"{preset:>12} over {seeds} seeds, p95: rms {p95[0]:.3f} m, max {p95[1]:.3f} m, "
            f"late/early rms {p95[2]:.3f}, bias error after 300 s {100 * p95[3]:.1f} %; "
            f"late/early median {np.median(table[:, 2]):.3f}, worst {table[:, 2].max():.3f}, "
            f"pooled {pooled:.3f}",
            flush=True,
        )


def main() -> None:
    """Print the step figures (and the long runs with ``--runs``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--runs", action="store_true")
    parser.add_argument("--seeds", type=int, default=0)
    parser.add_argument("--default-grid", action="store_true", help="--seeds at sim.dt 1 ms")
    args = parser.parse_args()
    for name in ("paper", "kalman"):
        for clock, t in zip(("wall", "cpu"), step_times(name, args.steps), strict=True):
            t = t[200:] * 1e6
            p50, p99, mx = np.percentile(t, 50), np.percentile(t, 99), float(t.max())
            print(f"{name:>7} {clock:>4}: step median {p50:8.1f} us, p99 {p99:8.1f} us, "
                  f"max {mx:8.1f} us")  # fmt: skip
    if args.runs:
        long_runs()
    if args.seeds:
        seed_study(args.seeds, args.default_grid)


if __name__ == "__main__":
    main()
