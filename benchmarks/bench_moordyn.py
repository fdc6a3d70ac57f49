"""Benchmark: a 120 s closed-loop ``dcv-sim`` on the MoorDyn plant, end to end.

Runs the command itself (``python -m dcv_control.apps.sim_cli``, what the ``dcv-sim``
console script calls) as a fresh process: ``--plant moordyn --disturbance off
--payload-sign passive --duration 120 --json`` with the default segments and MoorDyn
step, the default law (the paper's). End to end: the process start and imports, the
law's design (warm disk cache after the first run), MoorDyn's start (input file, initial
data on the nodes) and the run with the runner's per-step series. Target: at least 10x
real time. Prints best and median wall time of ``--runs`` runs, the real-time factor of
each, the segments and the steps. The machine is shared: the median is the figure under
load, the best the figure closest to an idle machine; the process's CPU time is printed too
(what one idle core would take).

Usage: ``.venv/bin/python benchmarks/bench_moordyn.py [--duration 120] [--runs 3]
[--control paper] [--params F] [--record]`` (``--record``: the real-time factors of a
default run, 120 s and the paper's law, into ``benchmarks/results/bench_moordyn.json``).
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time

from figures import Recorder, add_record_flag

from dcv_control.core.config import scenario_from_params


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(
    duration: float, control: str, params: list[str]
) -> tuple[float, float, dict[str, object]]:
    """One ``dcv-sim`` process: its wall and CPU time (s) and its JSON summary."""
    cmd = [sys.executable, "-m", "dcv_control.apps.sim_cli", "--plant", "moordyn"]
    cmd += ["--disturbance", "off", "--payload-sign", "passive", "--control", control]
    cmd += ["--duration", f"{duration:g}", "--json"]
    for p in params:
        cmd += ["--params", p]
    start, cpu0 = time.perf_counter(), _children_cpu()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall, cpu = time.perf_counter() - start, _children_cpu() - cpu0
    if proc.returncode != 0:
        raise SystemExit(f"dcv-sim failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
    summary = json.loads(proc.stdout)
    return wall, cpu, {k: v for k, v in summary.items() if not isinstance(v, (list, dict))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--control", default="paper")
    parser.add_argument("--params", action="append", default=[])
    add_record_flag(parser)
    args = parser.parse_args(argv)
    default = args.duration == 120.0 and args.control == "paper" and not args.params
    if args.record and not default:
        parser.error("--record measures the default run: 120 s, --control paper, no --params")
    rec = Recorder("bench_moordyn")
    sc = scenario_from_params({"sim.plant": "moordyn"})
    steps = round(args.duration / sc.grid.dt)
    substeps = max(1, -(-sc.grid.dt // sc.moordyn.dt))
    runs = [run_once(args.duration, args.control, args.params) for _ in range(args.runs)]
    walls = [w for w, _, _ in runs]
    cpus = [c for _, c, _ in runs]
    best, median = min(walls), statistics.median(walls)
    print(
        f"dcv-sim --plant moordyn ({args.control}), {args.duration:g} s simulated, "
        f"{sc.moordyn.segments} segments, model step {sc.grid.dt * 1e3:.4f} ms, MoorDyn step "
        f"{sc.grid.dt / substeps * 1e3:.4f} ms ({int(substeps)} per model step), {steps} steps"
    )
    print(
        f"wall best {best:.2f} s ({args.duration / best:.1f}x real time), median "
        f"{median:.2f} s ({args.duration / median:.1f}x); runs: "
        + ", ".join(f"{w:.2f} s ({args.duration / w:.1f}x)" for w in walls)
    )
    print(
        f"CPU time of the process: best {min(cpus):.2f} s ({args.duration / min(cpus):.1f}x), "
        f"median {statistics.median(cpus):.2f} s (what an idle core gives)"
    )
    print(f"b_L(end) = {runs[0][2]['payload_displacement_final_m']:.4f} m")
    if args.record:
        rec.add("moordyn_rtf_120s", [args.duration / w for w in walls], "x")
        rec.add("moordyn_cpu_rtf_120s", [args.duration / c for c in cpus], "x")
        print(f"recorded {rec.write()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
