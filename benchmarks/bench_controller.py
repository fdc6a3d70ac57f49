"""Controller benchmark: control step time at N = 2028 and kernel solve time against N.

Run: .venv/bin/python benchmarks/bench_controller.py [--full-loop] [--record]
Prints figures only (no assertions); ``--record`` writes the control step to
``benchmarks/results/bench_controller.json`` (``docs/figures.md``). ``--full-loop`` also
runs the nominal closed loop on the default grid for 20 s (full-state and, if available,
output feedback) and prints b_L(20 s) and the fitted decay rate.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

import numpy as np
from figures import Recorder

from dcv_control.core.config import load_scenario
from dcv_control.core.controller import TUNED_GAINS, Controller, best_target_rate
from dcv_control.core.controller_kernels import clear_cache, solve_controller_kernels


def bench_step(rec: Recorder) -> None:
    sc = replace(load_scenario(validate=False), gains=TUNED_GAINS)
    t0 = time.perf_counter()
    ctrl = Controller(sc.system, sc.grid, TUNED_GAINS)
    t_init = time.perf_counter() - t0
    d = ctrl.diagnostics
    print(
        f"N = {sc.grid.N}, dt = {sc.grid.dt:.7g} s; start-up {t_init:.2f} s "
        f"(kernel solve {d.kernel_solve_time:.3f} s)"
    )
    print(
        f"M_max = {d.M_max:.6f} 1/s at omega = {d.M_max_result.omega_at_max:.3g} rad/s, "
        f"omega_c = {d.omega_c} rad/s, eq:w margin {d.eq_w.margin:.3f}, "
        f"paper omega_c = {d.omega_c_paper:.4f} rad/s"
    )
    print("worst kernel residual", f"{max(d.residuals.values()):.2e}")
    rng = np.random.default_rng(0)

    class Est:
        X = 0.3
        Y = -0.2
        z = rng.standard_normal(sc.grid.N + 1)
        w = rng.standard_normal(sc.grid.N + 1)

    est = Est()
    for _ in range(1000):
        ctrl.force(est)
    reps, runs = 20000, []
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(reps):
            ctrl.force(est)
        runs.append((time.perf_counter() - t0) / reps)
    per = min(runs)
    rec.add("control_step_us", [r * 1e6 for r in runs], "us")
    print(f"control step: {per * 1e6:.1f} us per force() call at N = {sc.grid.N} (target <= 50 us)")


def bench_kernels() -> None:
    sc = load_scenario(validate=False)
    print("kernel solve time against N (F1 = 0):")
    for n in (128, 256, 512, 1024, 2028, 4056):
        clear_cache()
        t0 = time.perf_counter()
        solve_controller_kernels(sc.system, TUNED_GAINS, n)
        print(f"  N = {n:5d}: {time.perf_counter() - t0:.3f} s")
    clear_cache()


def full_loop() -> None:
    from dcv_control.apps.runner import feedback_step
    from dcv_control.core.laws import make_law
    from dcv_control.core.loop import ClosedLoop
    from dcv_control.core.observer import Observer
    from dcv_plant_sim.core.plant import Plant

    for sign in ("paper", "passive"):
        sc = replace(load_scenario(validate=False), payload_sign=sign, gains=TUNED_GAINS)
        law = make_law("paper", sc.law_context())
        for mode in ("open", "full", "output"):
            plant = Plant(sc, disturbance_enabled=False)
            loop = None
            if mode == "output":
                loop = ClosedLoop(law, Observer(sc.system, sc.grid, TUNED_GAINS))
            law.reset()
            n = round(20.0 / sc.grid.dt)
            t0 = time.perf_counter()
            for _ in range(n):
                feedback_step(plant, None if mode == "open" else law, loop)
            wall = time.perf_counter() - t0
            print(
                f"{sign:7s} {mode:6s}: b_L(20 s) = {plant.b_L:+.3f} m (tolerance 2.5 m), "
                f"X = {plant.X:+.3e}, Y = {plant.Y:+.3e}, wall {wall:.1f} s, best rate "
                f"{best_target_rate(sc.system, TUNED_GAINS):.4f} 1/s"
            )


if __name__ == "__main__":
    recorder = Recorder("bench_controller")
    bench_step(recorder)
    bench_kernels()
    if "--full-loop" in sys.argv:
        full_loop()
    if "--record" in sys.argv:
        recorder.write()
