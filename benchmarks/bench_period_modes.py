"""Modes of the control-period map (issue 12, ``docs/positioning.md``, the decay rate at
the 10 ms period): modal controllability, the rate no law can beat, the force bound.

    python benchmarks/bench_period_modes.py            # N = 203 (m = 1), N = 1014 (m = 5)
    python benchmarks/bench_period_modes.py --full     # + N = 2028 (m = 10): a 4060 eig,
                                                       #   4-5 min on one core
    options: --signs paper passive, --period 0.01, --u-max 6.7e6, --rate 0.3

For each grid: the slowest open-loop rate among modes with modal controllability below
1e-4 / 1e-6 / 1e-8 / 1e-10 (inf: none), a table of rate against controllability, the
weakest mode, the amplitudes above which the force bound forbids the target rate, the
largest initial modal content of the paper's data among weak modes, the lower bound on
the state norm any law within the bound leaves at 40 and 120 s, and the eig time. Set
OPENBLAS_NUM_THREADS=1 on a shared machine (threads slow the eig down several times).
"""

from __future__ import annotations

import argparse
import itertools
import time
from dataclasses import replace

import numpy as np

from dcv_control.core.config import load_scenario
from dcv_control.core.period_modes import PeriodModes, period_modes
from dcv_plant_sim.core.plant import paper_initial_state

BANDS = (0.0, 1e-12, 1e-10, 1e-8, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1.01)


def analyse(sign: str, dt: float, period: float) -> tuple[PeriodModes, float]:
    sc = load_scenario(validate=False)
    sc = replace(sc, payload_sign=sign, sim=replace(sc.sim, dt=dt))  # type: ignore[arg-type]
    N = sc.grid.N
    m = max(1, round(period / sc.grid.dt))
    s0 = paper_initial_state(sc)
    x0 = np.concatenate([[s0.X, s0.Y], s0.z, s0.w])
    t0 = time.perf_counter()
    pm = period_modes(sc.system, N, m, initial=x0)
    return pm, time.perf_counter() - t0


def report(pm: PeriodModes, sign: str, seconds: float, u_max: float, rate: float) -> None:
    md = pm.modes
    c = pm.controllability
    content = pm.initial_content
    assert content is not None
    print(
        f"\n## {sign} sign, N = {pm.N}, m = {pm.m} (period {pm.period * 1e3:.2f} ms), "
        f"eig {seconds:.1f} s"
    )
    for thr in (1e-4, 1e-6, 1e-8, 1e-10):
        count = int(np.sum(md & (c < thr)))
        print(
            f"slowest rate among modes with controllability < {thr:.0e}: "
            f"{pm.uncontrollable_rate(thr):.5f} 1/s ({count} modes)"
        )
    print("| controllability | modes | rate (1/s) | abs f (Hz) | max initial content (m/s) |")
    print("|---|---|---|---|---|")
    for lo, hi in itertools.pairwise(BANDS):
        s = md & (c >= lo) & (c < hi)
        if np.any(s):
            f = np.abs(pm.frequencies[s])
            print(
                f"| [{lo:.0e}, {hi:.0e}) | {int(s.sum())} | {pm.rates[s].min():.4f}-"
                f"{pm.rates[s].max():.4f} | {f.min():.1f}-{f.max():.1f} | "
                f"{content[s].max():.2e} |"
            )
    i = int(np.flatnonzero(md)[np.argmin(c[md])])
    lam = pm.eigenvalues[i]
    print(
        f"weakest: controllability {c[i]:.3e} (one step: {pm.step_controllability[i]:.3e}), "
        f"f {pm.frequencies[i]:.3f} Hz, |lambda| - 1 = {abs(lam) - 1:.2e}, "
        f"|lambda + 1| = {abs(lam + 1):.2e}, rate {pm.rates[i]:.3e} 1/s, "
        f"initial content {content[i]:.2e} m/s"
    )
    lim = pm.amplitude_limit(rate, u_max)
    for k in np.argsort(lim)[:4]:
        print(
            f"  above {lim[k]:.2e} m/s no |U| <= {u_max:.3g} N decays it at {rate} 1/s: "
            f"f {pm.frequencies[k]:.2f} Hz, controllability {c[k]:.2e}, "
            f"initial content {content[k]:.2e} m/s"
        )
    for t in (20.0, 40.0, 120.0):
        v, k = pm.norm_lower_bound(t, u_max)
        print(
            f"  state norm at {t:.0f} s >= {v:.3e} m/s for every law (mode f "
            f"{pm.frequencies[k]:.2f} Hz)"
        )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--full", action="store_true", help="also N = 2028 (dt = 1 ms)")
    p.add_argument("--signs", nargs="+", default=["paper", "passive"])
    p.add_argument("--period", type=float, default=0.01, help="control period (s)")
    p.add_argument("--u-max", type=float, default=6.7e6, help="force bound (N)")
    p.add_argument("--rate", type=float, default=0.3, help="target decay rate (1/s)")
    a = p.parse_args()
    dts = [0.01, 0.002] + ([0.001] if a.full else [])
    for sign in a.signs:
        for dt in dts:
            pm, sec = analyse(sign, dt, a.period)
            report(pm, sign, sec, a.u_max, a.rate)


if __name__ == "__main__":
    main()
