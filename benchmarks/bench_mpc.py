"""The ``mpc`` law: solve time (p50 / p99) and what it reaches within the crane's limits.

    python benchmarks/bench_mpc.py                    # 60 s, passive sign, N = 2028
    options: --duration S, --sign paper|passive, --dt 0.001, --solve-every M,
             --limits F,R,V,S (N, N/s, m/s, m; default 2.5e6,1e6,2,60)

One closed loop (the paper's initial data, no disturbance, output feedback through the
delay, the crane drive enforcing the limits) through :class:`ClosedLoop`: the solve
times of every OSQP call (wall, this machine: its load average is printed beside them),
the fallbacks, the force each period costs beside the control period, and b_L(20 s),
max |b_L| after 25 s and 45 s, the peak applied force, rate, speed and stroke.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from dcv_control.core.config import scenario_from_params
from dcv_control.core.loop import ClosedLoop
from dcv_plant_sim.core.backends import make_plant


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--sign", choices=("paper", "passive"), default="passive")
    ap.add_argument("--dt", type=float, default=1.0e-3)
    ap.add_argument("--solve-every", type=int, default=10)
    ap.add_argument("--limits", default="2.5e6,1e6,2,60")
    a = ap.parse_args()
    F, R, V, S = (float(x) for x in a.limits.split(","))
    sc = scenario_from_params({
        "controller.law": "mpc", "disturbance.enabled": False, "sim.dt": a.dt,
        "model.payload_sign": a.sign, "mpc.solve_every": a.solve_every,
        "crane.force_max": F, "crane.force_rate_max": R, "crane.speed_max": V,
        "crane.stroke": S,
    })  # fmt: skip
    t0 = time.perf_counter()
    loop = ClosedLoop.for_law("mpc", sc.law_context())
    design = time.perf_counter() - t0
    plant = make_plant(sc)
    n = round(a.duration / sc.grid.dt)
    U, X, b0, bL = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    t0 = time.perf_counter()
    for k in range(n):
        u = loop.command(plant.measurement(), plant.measurements())
        U[k] = plant.step(u)
        loop.apply(U[k])
        tr = plant.truth
        X[k], b0[k], bL[k] = tr.X, tr.b0, tr.b_L
    wall = time.perf_counter() - t0
    law = loop.law
    times = 1e3 * np.array(law.solve_times)  # type: ignore[attr-defined]
    d = law.diagnostics()
    t = (np.arange(n) + 1) * sc.grid.dt
    print(
        f"N = {sc.grid.N}, control period {1e3 * sc.control_period:.1f} ms, a solve every "
        f"{a.solve_every} periods, {d['mpc_modes']} modes, step {d['mpc_step_s']:.3f} s; "
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    print(
        f"solve (ms): p50 {np.percentile(times, 50):.2f}, p99 {np.percentile(times, 99):.2f}, "
        f"max {times.max():.2f} over {times.size} solves; failed {d['mpc_failed']}, late "
        f"{d['mpc_late']}, fallbacks {d['mpc_fallbacks']}; design {design:.2f} s; closed "
        f"loop real-time factor {a.duration / wall:.1f}"
    )
    print(
        f"b_L(20 s) {bL[round(20.0 / sc.grid.dt) - 1]:+.3f} m, max |b_L| after 25 s "
        f"{np.max(np.abs(bL[t >= 25.0])):.3f} m, after 45 s {np.max(np.abs(bL[t >= 45.0])):.3f} m"
        if a.duration > 45.0
        else f"b_L(end) {bL[-1]:+.3f} m"
    )
    print(
        f"peaks: force {np.max(np.abs(U)):.4g} N (limit {F:g}), rate "
        f"{np.max(np.abs(np.diff(U))) / sc.grid.dt:.4g} N/s ({R:g}), speed "
        f"{np.max(np.abs(X)):.4g} m/s ({V:g}), stroke {np.max(np.abs(b0 - b0[0])):.4g} m ({S:g})"
    )


if __name__ == "__main__":
    main()
