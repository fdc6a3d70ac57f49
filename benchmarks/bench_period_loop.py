"""The 3-process loop at its control period, as ``dcv-run`` runs it (prints figures; not a
test).

For each case, ``dcv-run --mode processes`` (plant_sim, observer, controller and the
recorder in this process) records a bag, and ``dcv-analyze``'s summary of it gives
``control_period_s``, ``real_time_factor`` (simulated over the plant's wall time between
its first and last batch), ``loop_latency_p50_s``/``p99_s`` (measured by the plant: sample
out -> force taking effect) and ``deadline_misses``. For realtime runs, also the p99 of
the latencies of the first and the last 10 s, the miss ratio (misses over periods), the
machine's busy and steal share during the run and the nodes' nonzero fault counters
(``node_faults``: a lost batch shows as the observer's ``missing``/``force_holds``).

Usage::

    .venv/bin/python benchmarks/bench_period_loop.py [--lockstep-s 10] [--realtime-s 60]
        [--repeat 3] [--priority 0,20] [--record]

``--record`` writes the figures (10 ms and 1 ms lockstep RTF, the realtime runs at the
default priority) to ``benchmarks/results/bench_period_loop.json`` (``docs/figures.md``).
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import tempfile
from pathlib import Path

import numpy as np
from figures import Recorder, add_record_flag

from dcv_control.apps.run_summary import summarize
from dcv_control.core.schema import SimConfig
from dcv_control.io.recorded_run import load_run
from dcv_control.ros.system import run_system

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / "params" / "dcv_paper.yaml"


def _run(overrides: dict[str, object], domain: int) -> tuple[dict[str, object], np.ndarray]:
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    bag = Path(tempfile.mkdtemp(prefix="dcv-bench-")) / "bag"
    run_system(PARAMS, bag, overrides=overrides)
    run = load_run(bag, progress=False)
    lat = run.loop.latency_s if run.loop is not None else np.zeros(0)
    return summarize(run), lat


def _cpu_ticks() -> list[int]:
    """The machine's ``cpu`` line of /proc/stat (user nice system idle iowait irq softirq
    steal ...), in ticks; [] where there is none."""
    try:
        with open("/proc/stat") as f:
            return [int(v) for v in f.readline().split()[1:]]
    except OSError:
        return []


def _machine(before: list[int]) -> str:
    """``busy B %, steal S %`` of all cores since ``before``: steal is the time the
    hypervisor gave this VM's cores to others (a shared host), the figure that decides
    whether a wake-up waits."""
    after = _cpu_ticks()
    if not before or len(after) < 8:
        return "cpu n/a"
    d = [a - b for a, b in zip(after, before, strict=False)]
    total = max(1, sum(d[:8]))
    busy = total - d[3] - d[4] - d[7]
    load = os.getloadavg()[0]
    return f"busy {100 * busy / total:.0f} %, steal {100 * d[7] / total:.1f} %, load {load:.1f}"


def _fmt(x: object, scale: float = 1.0, spec: str = ".2f") -> str:
    return "n/a" if x is None else format(float(x) * scale, spec)  # type: ignore[arg-type]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--lockstep-s", type=float, default=10.0)
    parser.add_argument("--realtime-s", type=float, default=60.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--periods", default="0.01,0.001")
    parser.add_argument(
        "--priority",
        default=str(SimConfig().realtime_priority),
        help="sim.realtime_priority of the realtime runs (default: the schema's), e.g. "
        "0,20: each run of --repeat once per value, alternated (SCHED_FIFO needs root)",
    )
    add_record_flag(parser)
    args = parser.parse_args()
    rec = Recorder("bench_period_loop")
    try:
        _lockstep(args, rec)
        _realtime(args, rec)
    finally:
        if args.record:
            rec.write()


def _lockstep(args: argparse.Namespace, rec: Recorder) -> None:
    """The lockstep runs at each of ``--periods``."""
    # a domain of its own: test_system.py uses 200-229, the other tests 1-101 and 130-189;
    # another system on the same domain would exchange messages with this one
    base = 102 + random.SystemRandom().randrange(26)
    periods = [float(p) for p in args.periods.split(",")] if args.lockstep_s > 0 else []
    for period in periods:  # --lockstep-s 0: realtime only
        rtf, p50 = [], []
        for i in range(args.repeat):
            over = {"sim.duration": args.lockstep_s, "controller.period": period}
            s, _lat = _run(over, base)
            rtf.append(float(s["real_time_factor"] or 0.0))  # type: ignore[arg-type]
            if s["loop_latency_p50_s"] is not None:
                p50.append(1e3 * float(s["loop_latency_p50_s"]))  # type: ignore[arg-type]
            print(
                f"lockstep period {1e3 * period:g} ms run {i + 1}: RTF {rtf[-1]:.2f}, latency "
                f"p50 {_fmt(s['loop_latency_p50_s'], 1e3, '.3f')} ms, p99 "
                f"{_fmt(s['loop_latency_p99_s'], 1e3, '.3f')} ms, misses {s['deadline_misses']}",
                flush=True,
            )
        print(f"lockstep {1e3 * period:g} ms: RTF best {max(rtf):.2f}, median "
              f"{statistics.median(rtf):.2f}", flush=True)  # fmt: skip
        if round(period * 1e3) in (1, 10):
            rec.add(f"lockstep_rtf_{round(period * 1e3)}ms", rtf, "x")
        if round(period * 1e3) == 10 and p50:
            rec.add("lockstep_latency_p50_ms", p50, "ms")


def _realtime(args: argparse.Namespace, rec: Recorder) -> None:
    """The realtime runs at each of ``--priority``; the default priority is recorded."""
    if args.realtime_s <= 0:
        return
    base = 102 + random.SystemRandom().randrange(26)  # a domain of its own, as above
    p99, ratio, miss_pct = [], [], []
    priorities = [int(p) for p in args.priority.split(",")]
    for i, priority in ((i, p) for i in range(args.repeat) for p in priorities):
        over = {"sim.duration": args.realtime_s, "sim.mode": "realtime"}
        over["sim.realtime_priority"] = priority
        ticks = _cpu_ticks()
        s, lat = _run(over, base + 1)
        machine = _machine(ticks)
        n10 = max(1, lat.size * 10 // max(1, int(args.realtime_s)))
        first, last = lat[:n10], lat[-n10:]
        periods = args.realtime_s / float(s["control_period_s"] or 0.01)  # type: ignore[arg-type]
        miss = int(s["deadline_misses"] or 0)  # type: ignore[call-overload]
        print(
            f"realtime {args.realtime_s:g} s priority {priority} run {i + 1}: RTF "
            f"{_fmt(s['real_time_factor'], 1.0, '.3f')}, latency p50 "
            f"{_fmt(s['loop_latency_p50_s'], 1e3, '.3f')} ms, p99 "
            f"{_fmt(s['loop_latency_p99_s'], 1e3, '.3f')} ms; p99 first 10 s "
            f"{1e3 * np.percentile(first, 99):.3f} ms, last 10 s "
            f"{1e3 * np.percentile(last, 99):.3f} ms; deadline misses {miss} of "
            f"{periods:.0f} periods ({100 * miss / periods:.3f} %); machine {machine}; "
            f"faults {s['node_faults'] or 'none'}",
            flush=True,
        )
        if priority == SimConfig().realtime_priority and s["loop_latency_p99_s"] is not None:
            p99.append(1e3 * float(s["loop_latency_p99_s"]))  # type: ignore[arg-type]
            ratio.append(float(np.percentile(last, 99) / np.percentile(first, 99)))
            miss_pct.append(100 * miss / periods)
    if p99 and args.realtime_s >= 60:  # the targets are for 60 s runs
        rec.add("realtime_p99_ms", p99, "ms")
        rec.add("realtime_p99_last_over_first", ratio, "")
        rec.add("realtime_miss_percent", miss_pct, "%")


if __name__ == "__main__":
    main()
