"""The table of current figures: what the benchmarks record and ``docs/figures.md``.

A benchmark run with ``--record`` writes its figures to ``benchmarks/results/<bench>.json``
through :class:`Recorder` (merged by figure: a run that measures only some figures keeps
the others). Each figure carries its best and median over the runs, the unit, the number
of runs, the command that measured it, the host and the load average over the run.

``python benchmarks/figures.py`` prints the table generated from those files;
``--write`` writes it to ``docs/figures.md``. The rows are :data:`CATALOGUE`, in its
order: a figure no benchmark has recorded says so instead of showing a number.
``test/test_figures_doc.py`` checks that the committed ``docs/figures.md`` is what the
generator makes of the committed JSON files.

To add a figure: add a :class:`Figure` to :data:`CATALOGUE` (key, benchmark, what it is,
its target) and ``Recorder.add`` it in the benchmark under the same key.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "CATALOGUE",
    "DOC",
    "RESULTS",
    "Figure",
    "Recorder",
    "add_record_flag",
    "host_facts",
    "load_results",
    "render",
]

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
DOC = ROOT / "docs" / "figures.md"
NOT_MEASURED = "not measured in this table yet"


@dataclass(frozen=True)
class Figure:
    """One row of the table.

    Parameters
    ----------
    key : str
        The figure's name in ``benchmarks/results/<bench>.json``.
    bench : str
        The benchmark script's stem (``bench_plant``) that records it.
    what : str
        What is measured, with its unit.
    target : str
        The target it is held against, or ``reported`` when it has none.
    """

    key: str
    bench: str
    what: str
    target: str


CATALOGUE: tuple[Figure, ...] = (
    Figure("plant_rtf_disturbance", "bench_plant",
           "plant alone, 20 s paper scenario, disturbance on (per_mass), u(x,t) tracked: "
           "real-time factor",
           ">= 50x"),
    Figure("plant_us_per_step_2028", "bench_plant",
           "plant step with the disturbance, N = 2028 (us)", "reported"),
    Figure("plant_ns_per_node_8000", "bench_plant",
           "plant step with the disturbance per node, N = 8000 (ns)", "reported"),
    Figure("control_step_us", "bench_controller",
           "`Controller.force`, N = 2028 (us)", "<= 50 us"),
    Figure("observer_step_us", "bench_observer",
           "observer update + advance, N = 2028 (us)", "<= 100 us"),
    Figure("observer_kernel_solve_s", "bench_observer",
           "observer kernel solve, N = 2028, no cache (s)", "<= 5 s"),
    Figure("closed_loop_rtf_disturbance", "bench_closed_loop",
           "offline closed loop (paper law), 20 s, disturbance on: real-time factor",
           ">= 20x"),
    Figure("closed_loop_rtf_no_disturbance", "bench_closed_loop",
           "offline closed loop (paper law), 20 s, disturbance off: real-time factor",
           "reported"),
    Figure("loop_us_per_step", "bench_closed_loop",
           "closed-loop step, disturbance on: plant + observer + law + bookkeeping (us)",
           "reported"),
    Figure("lockstep_rtf_10ms", "bench_period_loop",
           "3-process lockstep `dcv-run`, 10 ms control period: real-time factor", ">= 3"),
    Figure("lockstep_rtf_1ms", "bench_period_loop",
           "3-process lockstep `dcv-run`, 1 ms control period: real-time factor",
           "reported"),
    Figure("lockstep_latency_p50_ms", "bench_period_loop",
           "3-process lockstep, 10 ms period: loop latency p50 (ms)", "reported"),
    Figure("realtime_p99_ms", "bench_period_loop",
           "realtime 60 s: loop latency p99 (ms)", "<= 5 ms"),
    Figure("realtime_p99_last_over_first", "bench_period_loop",
           "realtime 60 s: p99 of the last 10 s over p99 of the first 10 s", "<= 1.5"),
    Figure("realtime_miss_percent", "bench_period_loop",
           "realtime 60 s: deadline misses (% of periods)", "<= 0.1 %"),
    Figure("sim_warm_s", "bench_startup",
           "`dcv-sim --duration 20 --control paper --disturbance off --json`, warm cache (s)",
           "<= 2 s"),
    Figure("sim_cold_s", "bench_startup", "the same, empty design cache (s)", "<= 10 s"),
    Figure("sim_command_warm_s", "bench_startup",
           "`dcv-sim --duration 20 --out DIR` (bag written), warm cache (s)", "reported"),
    Figure("start_controller_s", "bench_startup",
           "controller node: process start to ready, warm cache (s)", "<= 1 s"),
    Figure("start_observer_s", "bench_startup",
           "observer node: process start to ready, warm cache (s)", "<= 1 s"),
    Figure("start_plant_sim_s", "bench_startup",
           "plant_sim node: process start to ready, warm cache (s)", "<= 1 s"),
    Figure("positioning_step_us", "bench_positioning",
           "positioning law `force`, placing gains, N = 2028 (us)", "<= 10 us"),
    Figure("positioning_step_blend_us", "bench_positioning",
           "positioning law `force` past the absorber's ramp, N = 2028 (us)", "<= 10 us"),
    Figure("analyze_s", "bench_analyze",
           "`dcv-analyze --json --csv` of a 20 s bag (s)", "<= 10 s"),
    Figure("estimate_encode_typed_us", "bench_msgs",
           "estimate message (default grid, about 33 kB) encode, typed CDR (us)", "reported"),
    Figure("estimate_decode_typed_us", "bench_msgs",
           "the same, decode (us)", "reported"),
    Figure("sweep_runs_per_worker_s_1", "bench_sweep",
           "`dcv-sweep`, 1 worker: runs per worker-second", "reported"),
    Figure("sweep_speedup_2", "bench_sweep",
           "`dcv-sweep`: speed-up from 1 to 2 workers", "reported"),
    Figure("moordyn_rtf_120s", "bench_moordyn",
           "`dcv-sim --plant moordyn`, 120 s closed loop (paper law), default segments and "
           "moordyn.dt, end to end: real-time factor", ">= 10x"),
    Figure("moordyn_cpu_rtf_120s", "bench_moordyn",
           "the same, simulated time over the process's CPU time", "reported"),
)  # fmt: skip


def host_facts() -> str:
    """The host in one line: cores, system, Python and numpy versions."""
    try:
        import numpy

        np_version = numpy.__version__
    except ImportError:  # pragma: no cover - numpy is a dependency
        np_version = "n/a"
    return (
        f"{os.cpu_count()} cores, {platform.system()} {platform.machine()}, "
        f"Python {platform.python_version()}, numpy {np_version}"
    )


def add_record_flag(parser: argparse.ArgumentParser) -> None:
    """Add ``--record`` (write the figures to ``benchmarks/results/``) to a parser."""
    parser.add_argument(
        "--record",
        action="store_true",
        help="write the figures to benchmarks/results/<bench>.json (docs/figures.md: "
        "python benchmarks/figures.py --write)",
    )


class Recorder:
    """Collects one benchmark run's figures and merges them into its JSON file.

    Parameters
    ----------
    bench : str
        The benchmark's stem (``bench_plant``); the file is ``<results>/<bench>.json``.
    results : Path, optional
        The directory of the JSON files (default ``benchmarks/results``).

    Notes
    -----
    The load average is read when the recorder is made and when it writes, so each
    figure shows the machine's load over the run that measured it.
    """

    def __init__(self, bench: str, results: Path = RESULTS) -> None:
        keys = {f.key for f in CATALOGUE if f.bench == bench}
        if not keys:
            raise ValueError(f"bench = {bench!r} has no figure in CATALOGUE")
        self.bench, self.path, self._keys = bench, results / f"{bench}.json", keys
        self._load_start = os.getloadavg()[0]
        self._command = " ".join(["benchmarks/" + Path(sys.argv[0]).name, *sys.argv[1:]])
        self._figures: dict[str, dict[str, object]] = {}

    def add(self, key: str, values: list[float], unit: str = "") -> None:
        """Record a figure from its per-run values (best = the least disturbed run).

        Parameters
        ----------
        key : str
            A key of :data:`CATALOGUE` for this benchmark.
        values : list of float
            One value per run, in ``unit``; best is the smallest for a time (unit ``s``,
            ``ms``, ``us``, ``ns``, ``%``) and the largest otherwise.
        unit : str
            The unit shown beside the numbers (``x`` for a real-time factor).
        """
        if key not in self._keys:
            raise ValueError(f"key = {key!r} is not a figure of {self.bench} in CATALOGUE")
        if not values:
            raise ValueError(f"values of {key!r} must hold at least one run")
        ordered = sorted(float(v) for v in values)
        lower_is_better = unit in ("s", "ms", "us", "ns", "%", "")
        n = len(ordered)
        median = ordered[n // 2] if n % 2 else 0.5 * (ordered[n // 2 - 1] + ordered[n // 2])
        self._figures[key] = {
            "best": ordered[0] if lower_is_better else ordered[-1],
            "median": median,
            "unit": unit,
            "runs": n,
        }

    def write(self) -> Path:
        """Merge the figures into ``<bench>.json`` (other figures kept) and return its path."""
        load = f"{self._load_start:.1f} -> {os.getloadavg()[0]:.1f}"
        stamp = {
            "command": self._command,
            "host": host_facts(),
            "load": load,
            "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d"),
        }
        old: dict[str, dict[str, object]] = {}
        if self.path.exists():
            old = json.loads(self.path.read_text())
        old.update({k: {**v, **stamp} for k, v in self._figures.items()})
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text(json.dumps(old, indent=1, sort_keys=True) + "\n")
        print(f"recorded {sorted(self._figures)} in {self.path}")
        return self.path


def load_results(results: Path = RESULTS) -> dict[str, dict[str, dict[str, object]]]:
    """Every ``<bench>.json`` under ``results``, by benchmark stem."""
    return {p.stem: json.loads(p.read_text()) for p in sorted(results.glob("*.json"))}


def _num(x: object) -> str:
    v = float(x)  # type: ignore[arg-type]
    return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"


def render(results: dict[str, dict[str, dict[str, object]]]) -> str:
    """``docs/figures.md`` from the recorded figures (see :func:`load_results`)."""
    lines = [
        "# Current figures",
        "",
        "Generated by `python benchmarks/figures.py --write` from `benchmarks/results/*.json`,",
        "which the benchmarks write when run with `--record` (do not edit by hand). Best is",
        "the least disturbed run, median the middle one; the machine may be shared, so the",
        "load average over the run stands beside each figure. What each benchmark measures",
        "and where the time goes: `docs/performance.md`.",
        "",
        "| figure | best | median | target | command | host | load | date |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for f in CATALOGUE:
        rec = results.get(f.bench, {}).get(f.key)
        if rec is None:
            lines.append(f"| {f.what} | {NOT_MEASURED} | | {f.target} | "
                         f"`benchmarks/{f.bench}.py --record` | | | |")  # fmt: skip
            continue
        unit = str(rec["unit"])
        sep = "" if unit in ("x", "%", "") else " "
        lines.append(
            f"| {f.what} | {_num(rec['best'])}{sep}{unit} | {_num(rec['median'])}{sep}{unit} "
            f"(n = {rec['runs']}) | {f.target} | `{rec['command']}` | {rec['host']} | "
            f"{rec['load']} | {rec['date']} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    """Print the table, or write it to ``docs/figures.md`` with ``--write``."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help=f"write {DOC.relative_to(ROOT)}")
    args = p.parse_args()
    text = render(load_results())
    if args.write:
        DOC.write_text(text)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
