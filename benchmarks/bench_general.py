"""General systems: kernel solves and one control step against n, m at N = 2028.

Run: .venv/bin/python benchmarks/bench_general.py [--N 2028] [--dims 1,2,3,4] [--reps 2000]
Prints figures only (no assertions). Per (n, m), a seeded random system
(:func:`dcv_control.core.general.draw.draw_system`): the controller-kernel solve
(``solve_vector_controller_kernels``), the observer-kernel solve (``solve_observer_kernels``,
no cache), one ``VectorController.force`` and one ``VectorObserver.update`` + ``advance``
(best and median of 5 batches of ``reps`` calls, microseconds per call). The
VectorController's start-up (M_max on 16001 frequencies) is not part of the step.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from dcv_control.core.general.controller import VectorController, VectorEstimate
from dcv_control.core.general.controller_kernels import solve_vector_controller_kernels
from dcv_control.core.general.draw import draw_system
from dcv_control.core.general.observer import VectorObserver
from dcv_control.core.grid import CharacteristicGrid
from dcv_control.core.observer_kernels import solve_observer_kernels


def _batches(fn: object, reps: int) -> tuple[float, float]:
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()  # type: ignore[operator]
        times.append((time.perf_counter() - t0) / reps * 1e6)
    return min(times), statistics.median(times)


def bench(n: int, m: int, N: int, reps: int) -> str:
    d = draw_system(seed=100 * n + m, n=n, m=m)
    s = d.system
    t0 = time.perf_counter()
    solve_vector_controller_kernels(s, d.gains, N)
    t_ck = time.perf_counter() - t0
    t0 = time.perf_counter()
    solve_observer_kernels(s.sandwiched(), d.gains.L0, N, use_cache=False)
    t_ok = time.perf_counter() - t0
    nd = round(s.tau * N * s.q1)
    grid = CharacteristicGrid(
        N=N, dt=1.0 / N, dx=1.0 / N, n_delay=nd, tau=nd / N, tau_requested=s.tau
    )
    vc = VectorController(s, grid, d.gains)
    rng = np.random.default_rng(0)
    est = VectorEstimate(
        X=rng.normal(size=n),
        Y=rng.normal(size=m),
        z=rng.normal(size=N + 1),
        w=rng.normal(size=N + 1),
    )
    c_best, c_med = _batches(lambda: vc.force(est), reps)
    obs = VectorObserver(s, d.gains, N, 0)  # nd = 0: every call is a delayed update

    def observer_step() -> None:
        obs.update((0.1, -0.2))
        obs.advance(1.0)

    o_best, o_med = _batches(observer_step, max(1, reps // 4))
    return (
        f"| {n} | {m} | {t_ck:.2f} | {t_ok:.2f} | {c_best:.1f} / {c_med:.1f} | "
        f"{o_best:.0f} / {o_med:.0f} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--N", type=int, default=2028)
    ap.add_argument("--dims", default="1,2,3,4")
    ap.add_argument("--reps", type=int, default=2000)
    args = ap.parse_args()
    dims = [int(v) for v in args.dims.split(",")]
    print(f"N = {args.N}")
    print("| n | m | controller kernels (s) | observer kernels (s) | force (us, best / median) "
          "| observer step (us, best / median) |")  # fmt: skip
    print("|---|---|---|---|---|---|")
    for n in dims:
        for m in dims:
            print(bench(n, m, args.N, args.reps), flush=True)


if __name__ == "__main__":
    main()
