"""General controller kernels: the residual criterion (<= 1e-6, observed order 2) at finer N.

Run: .venv/bin/python benchmarks/bench_general_residuals.py [--dims 1,3] [--N 512,1024,2048,4096]
Prints figures only (no assertions). Per seeded draw ``draw_system(100 n + m, n, m)`` (the
draws of ``test/test_general_kernels.py`` and ``docs/general_systems.md`` section 3): the
worst PDE/ODE/Volterra residual of ``vector_kernel_residuals`` per N and its key, the observed
order log2(r(N/2)/r(N)), the error constant r N^2 of every key at the finest N (a key whose
constant is the largest sets the N the criterion needs: N_1e-6 = N sqrt(r / 1e-6)), and the
draw's quantities that scale that constant: q, the largest |K2|, |J2|, the solve time, and
rho, the spectral radius of M = (B1 C1 / q - A1) / q1: for c1 = c2 = 0,
lambda(x) = (C1 - q F1) e^{-M (1-x)} (``core.general.reference``), and J2, K2 are built from
lambda, so the kernels vary on the scale 1/rho and a second-order stencil's relative error is
about (rho h)^2 times a constant: the ratio C / rho^2 is printed.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from dcv_control.core.general.controller_kernels import (
    solve_vector_controller_kernels,
    vector_kernel_residuals,
)
from dcv_control.core.general.draw import draw_system

ALGEBRAIC = ("bc_K3_y1", "bc_J2_y1", "bc_gamma1", "bc_lambda1", "bc_J3_diag", "bc_K2_diag")
TARGET = 1.0e-6


def bench(n: int, m: int, sizes: list[int]) -> list[str]:
    d = draw_system(seed=100 * n + m, n=n, m=m)
    s = d.system
    head = f"n = {n}, m = {m} (seed {100 * n + m}): q = {s.q:.4g}, 1/|q| = {1 / abs(s.q):.3g}"
    lines = [f"{head}, c1 = {s.c1:.3g}, c2 = {s.c2:.3g}"]
    worst: list[float] = []
    last: dict[str, float] = {}
    for N in sizes:
        t0 = time.perf_counter()
        k = solve_vector_controller_kernels(d.system, d.gains, N)
        solve_s = time.perf_counter() - t0
        res = vector_kernel_residuals(k)
        field = {key: v for key, v in res.items() if key not in ALGEBRAIC}
        key = max(field, key=lambda name: field[name])
        worst.append(field[key])
        algebraic = max(res[a] for a in ALGEBRAIC)
        order = math.log2(worst[-2] / worst[-1]) if len(worst) > 1 else math.nan
        lines.append(
            f"  N = {N:5d}: worst {worst[-1]:.2e} ({key}), order {order:.3f}, algebraic "
            f"{algebraic:.1e}, max|K2| {np.max(np.abs(k.K2)):.3g}, max|J2| "
            f"{np.max(np.abs(k.J2)):.3g}, solve {solve_s:.1f} s"
        )
        last, last_N = field, N
    M = (np.outer(s.B1[:, 0], s.C1[0]) / s.q - s.A1) / s.q1
    rho = float(np.max(np.abs(np.linalg.eigvals(M))))
    lines.append(
        f"  rho(M) = {rho:.3g}: eig(M) = {np.round(np.linalg.eigvals(M), 3).tolist()}, "
        f"worst r N^2 / rho^2 = {worst[-1] * last_N**2 / rho**2:.3f}"
    )
    consts = sorted(((v * last_N**2, key) for key, v in last.items()), reverse=True)
    top = ", ".join(f"{key} {c:.3g}" for c, key in consts[:5])
    lines.append(f"  error constants r N^2 at N = {last_N}: {top}")
    need = last_N * math.sqrt(worst[-1] / TARGET)
    lines.append(f"  N for <= {TARGET:g} at order 2: {need:.0f}")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--dims", default="1,3", help="n,m pairs: '1,3' or '1,3;2,2' or 'all'")
    parser.add_argument("--N", default="512,1024,2048,4096", help="grid sizes, ascending")
    args = parser.parse_args()
    if args.dims == "all":
        dims = [(n, m) for n in (1, 2, 3) for m in (1, 2, 3)]
    else:
        dims = [tuple(int(v) for v in p.split(",")) for p in args.dims.split(";")]  # type: ignore[misc]
    sizes = [int(v) for v in args.N.split(",")]
    for n, m in dims:
        print("\n".join(bench(n, m, sizes)), flush=True)


if __name__ == "__main__":
    main()
