"""The positioning law (issue 12): timings and the tables of ``docs/positioning.md``.

    python benchmarks/bench_positioning.py               # timings (N = 2028)
    python benchmarks/bench_positioning.py --tables      # + nominal, frontier, robustness,
                                                         #   disturbance, decay tables (markdown)
    python benchmarks/bench_positioning.py --only decay  # the issue's decay-rate criterion
    options: --table-dt 0.002 (grid of the many runs), --seeds 20, --record (the control
    step to benchmarks/results/bench_positioning.json, docs/figures.md)

Timings: one ``force`` call at N = 2028 (best and median of 5 x 10000 calls on the
observer's estimate, at t = 0 (LQR) and past the absorber's ramp (blend)), the design
(placing and hold gains) without and with the cache, and the 20 s offline closed loop
(real-time factor). The tables run :func:`dcv_control.apps.runner.run_scenario` (output
feedback through the delay, the observer from its default initial estimate).
"""

from __future__ import annotations

import argparse
import itertools
import time
from dataclasses import replace
from types import SimpleNamespace
from typing import Any

import numpy as np
from figures import Recorder, add_record_flag

from dcv_control.apps.runner import plant_grid_scenario, run_scenario
from dcv_control.core.config import Scenario, load_scenario
from dcv_control.core.laws.positioning import (
    DEFAULT_R_HOLD,
    PositioningLaw,
    PositioningWeights,
    design_positioning,
)
from dcv_control.core.loop import ClosedLoop

LAWS = ("off", "paper", "positioning")
SIGNS = ("paper", "passive")
FIT1_A_D = 15.6  # docs/reproduction.md: the FIT 1 amplitude (open-loop b_L(20 s) = -4.11 m)


def base(sign: str, dt: float = 1.0e-3, disturbance: bool = False) -> Scenario:
    sc = load_scenario(validate=False)
    return replace(
        sc,
        payload_sign=sign,  # type: ignore[arg-type]
        sim=replace(sc.sim, dt=dt),
        disturbance=replace(sc.disturbance, enabled=disturbance),
    )


def timings(rec: Recorder) -> None:
    sc = base("paper")
    w = PositioningWeights()
    hold = replace(w, r=DEFAULT_R_HOLD)  # the law builds both: placing and hold gains
    t0 = time.perf_counter()
    design_positioning(sc.system, sc.grid.N, w, use_cache=False)
    design_positioning(sc.system, sc.grid.N, hold, use_cache=False)
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    design_positioning(sc.system, sc.grid.N, w)
    design_positioning(sc.system, sc.grid.N, w)
    t0 = time.perf_counter()
    design_positioning(sc.system, sc.grid.N, w)
    design_positioning(sc.system, sc.grid.N, hold)
    warm = time.perf_counter() - t0
    loop = ClosedLoop.for_law("positioning", sc.with_law("positioning").law_context())
    assert loop.observer is not None
    est = loop.observer.update(0.0)
    law = loop.law
    assert isinstance(law, PositioningLaw)
    # the same estimate, LQR alone, then with the absorber blend latched on (the payload
    # settled: hold and absorber started long ago)
    late = SimpleNamespace(t=0.0, X=est.X, Y=est.Y, b_L_hat=est.b_L_hat, z=est.z, w=est.w)
    steps = []
    for e in (est, late):
        reps = []
        if e is late:
            law.armed, law.hold_at, law.absorb_at = True, -(10**6), -(10**6)
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(10000):
                law.force(e)
            reps.append(1e6 * (time.perf_counter() - t0) / 10000)
        steps.append((min(reps), float(np.median(reps))))
        rec.add("positioning_step_us" if e is est else "positioning_step_blend_us", reps, "us")
    assert law.released is None
    r = run_scenario(sc, control="positioning")
    (lb, lm), (ab, am) = steps
    print(
        f"N = {sc.grid.N}: control step {lb:.2f} us best / {lm:.2f} us median (LQR), "
        f"{ab:.2f} / {am:.2f} us (absorber blend, m = {loop.period_steps}); design "
        f"{cold:.2f} s (no cache), {1e3 * warm:.1f} ms (cache); 20 s closed loop: wall "
        f"{r.wall_time_s:.2f} s, real-time factor {r.summary()['real_time_factor']:.1f}"
    )


def row(r: Any) -> dict[str, float]:
    s = r.summary()
    return {
        "b20": float(s["payload_displacement_final_m"]),
        "max12": float(s["payload_displacement_max_abs_after_12s_m"]),
        "umax": float(s["force_max_abs_N"]),
        "e20": float(s["cable_energy_final_J"]),
        "rate": float(s["state_decay_rate_per_s"] or np.nan),
    }


def nominal(dt: float) -> dict[tuple[str, str], dict[str, float]]:
    out = {(sg, law): row(run_scenario(base(sg, dt), control=law)) for sg in SIGNS for law in LAWS}
    print("\n| sign | law | b_L(20) (m) | max abs b_L, t >= 12 s (m) | max abs U (N) | E(20) (J) "
          "| E / E_paper | rate, fit [10, 20] s (1/s) |\n" + "|---" * 8 + "|")  # fmt: skip
    for (sg, law), v in out.items():
        ratio = v["e20"] / out[(sg, "paper")]["e20"]
        print(f"| {sg} | {law} | {v['b20']:+.3f} | {v['max12']:.3f} | {v['umax']:.3g} | "
              f"{v['e20']:.4g} | {ratio:.4f} | {v['rate']:.3f} |")  # fmt: skip
    return out


def frontier_rows(nom: dict[tuple[str, str], dict[str, float]]) -> None:
    from dcv_control.apps.frontier_lp import frontier
    from dcv_control.apps.frontier_response import free_response, pulse_response

    print("\n| sign | Umax (N) | frontier least abs b_L(20), t0 = 0 (m) | least Umax for 0 (N) "
          "| law abs b_L(20) (m) | law Umax / least Umax |\n|---|---|---|---|---|---|")  # fmt: skip
    for sg in SIGNS:
        sc = base(sg)
        f = frontier(sc, u_max=6.7e6, t0=0.0, response=pulse_response(sc), b_free=free_response(sc))
        b = abs(nom[(sg, "positioning")]["b20"])
        print(f"| {sg} | 6.7e6 | {f.least_abs_b_L:.3g} | {f.u_max_for_zero:.4g} | {b:.3f} | "
              f"{6.7e6 / f.u_max_for_zero:.2f} |")  # fmt: skip


def decay(dt: float = 0.01, duration: float = 120.0) -> None:
    """The issue's rate criterion: 120 s runs, the controller.md section 7 fit of the state
    norm over [40, 120] s (``state_decay_rate_per_s``), on its grid (N = 203: dt = 0.01,
    one step per control period), both signs, each law."""
    print("\n| sign | law | N | rate [40, 120] s (1/s) | b_L(120 s) (m) |\n|---|---|---|---|---|")
    for sg, law in itertools.product(SIGNS, LAWS):
        sc = base(sg, dt)
        sc = replace(sc, sim=replace(sc.sim, duration=duration))
        s = run_scenario(sc, control=law).summary()
        rate = s["state_decay_rate_per_s"]
        print(f"| {sg} | {law} | {sc.grid.N} | {_num(rate, '.3f')} | "
              f"{s['payload_displacement_final_m']:+.3g} |")  # fmt: skip


def _num(x: float | None, spec: str) -> str:
    return "n/a" if x is None else format(x, spec)


def robustness(dt: float) -> None:
    changes = {"ML": (0.8, 1.2), "d_L": (0.8, 1.2), "d_c": (0.8, 1.2), "L": (0.9, 1.1)}
    singles = [((k, f),) for k, fs in changes.items() for f in fs]
    pairs = [
        ((a, fa), (b, fb))
        for a, b in itertools.combinations(changes, 2)
        for fa in changes[a]
        for fb in changes[b]
    ]
    print("\n| plant change | paper sign: b_L(20), max t>=12 (m) | passive: same (m) |"
          "\n|---|---|---|")  # fmt: skip
    worst = {sg: (0.0, "") for sg in SIGNS}
    for case in singles + pairs:
        cells = []
        for sg in SIGNS:
            model = base(sg, dt)
            phys = replace(model.physical, **{k: getattr(model.physical, k) * f for k, f in case})
            plant = plant_grid_scenario(replace(model, physical=phys))
            v = row(run_scenario(model, control="positioning", plant_scenario=plant))
            cells.append(f"{v['b20']:+.3f}, {v['max12']:.2f}")
            if abs(v["b20"]) > worst[sg][0]:
                worst[sg] = (abs(v["b20"]), " ".join(f"{k} x{f:g}" for k, f in case))
        name = ", ".join(f"{k} x{f:g}" for k, f in case)
        if len(case) == 1:
            print(f"| {name} | " + " | ".join(cells) + " |")
    for sg, (b, name) in worst.items():
        print(
            f"| worst of all {len(singles) + len(pairs)} cases, {sg} sign | {b:.3f} m ({name}) | |"
        )


def disturbance(dt: float, seeds: int) -> None:
    print(
        "\n| A_D | law | within 2.5 m at 20 s | max abs U (N) | mean E(20) (J) |\n"
        + "|---" * 5
        + "|"
    )
    for a_d in (400.0, FIT1_A_D):
        for law in LAWS:
            vals = []
            for seed in range(1, seeds + 1):
                sc = base("paper", dt, disturbance=True)
                sc = replace(sc, disturbance=replace(sc.disturbance, A_D=a_d, seed=seed))
                vals.append(row(run_scenario(sc, control=law)))
            inside = np.mean([abs(v["b20"]) <= 2.5 for v in vals])
            umax = max(v["umax"] for v in vals)
            print(f"| {a_d:g} | {law} | {inside:.2f} | {umax:.3g} | "
                  f"{np.mean([v['e20'] for v in vals]):.4g} |")  # fmt: skip


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tables", action="store_true")
    p.add_argument("--table-dt", type=float, default=2.0e-3)
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument(
        "--only", choices=("nominal", "robustness", "disturbance", "decay"), default=None
    )
    add_record_flag(p)
    a = p.parse_args()
    if a.only is None:
        rec = Recorder("bench_positioning")
        timings(rec)
        if a.record:
            rec.write()
    if a.tables or a.only:
        if a.only in (None, "nominal"):
            frontier_rows(nominal(1.0e-3))
        if a.only in (None, "robustness"):
            robustness(a.table_dt)
        if a.only in (None, "disturbance"):
            disturbance(a.table_dt, a.seeds)
        if a.only in (None, "decay"):
            decay()


if __name__ == "__main__":
    main()
