"""Observer cost: update + advance per step, and kernel solve time, against N.

Run: ``.venv/bin/python benchmarks/bench_observer.py [--record]``. Targets at N = 2028: a
step <= 100 us, a kernel solve <= 5 s. Prints figures only (no assertions); ``--record``
writes the N = 2028 figures to ``benchmarks/results/bench_observer.json``
(``docs/figures.md``).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from figures import Recorder, add_record_flag

from dcv_control.core.config import default_params_path, load_scenario
from dcv_control.core.observer import Observer
from dcv_control.core.observer_kernels import solve_observer_kernels


def main() -> None:
    """Print the observer figures (and record the N = 2028 ones with ``--record``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_record_flag(parser)
    args = parser.parse_args()
    rec = Recorder("bench_observer")
    base = load_scenario(default_params_path())
    T = base.constants.travel_time
    print(f"{'N':>6} {'n_delay':>8} {'kernel solve (s)':>17} {'set-up (s)':>11} {'step (us)':>10}")
    for N in (256, 512, 1024, 2028, 4056):
        dt = T / N
        nd = max(1, round(base.tau / dt))
        sc = dataclasses.replace(base, sim=dataclasses.replace(base.sim, dt=dt), tau=nd * dt)
        t0 = time.perf_counter()
        kern = solve_observer_kernels(sc.system, sc.gains.L0, N, use_cache=False)
        t_kernel = time.perf_counter() - t0
        t0 = time.perf_counter()
        obs = Observer(sc.system, sc.grid, sc.gains, kernels=kern)
        t_setup = time.perf_counter() - t0
        n_steps = 3000
        for _ in range(200):  # warm-up, past the first tau
            obs.update(0.01)
            obs.advance(0.0)
        runs = []
        for _ in range(3):
            t0 = time.perf_counter()
            for _ in range(n_steps):
                obs.update(0.01)
                obs.advance(1.0e3)
            runs.append((time.perf_counter() - t0) / n_steps)
        best = min(runs)
        if N == 2028:
            rec.add("observer_step_us", [r * 1e6 for r in runs], "us")
            rec.add("observer_kernel_solve_s", [t_kernel], "s")
        print(f"{N:>6} {nd:>8} {t_kernel:>17.3f} {t_setup:>11.3f} {best * 1e6:>10.1f}")
    if args.record:
        rec.write()


if __name__ == "__main__":
    main()
