"""``dcv-sweep``: parameter sweeps of offline runs on Dask (robustness maps).

::

    dcv-sweep [--params F ...] --vary NAME=V1,V2,... [--vary ...] [--grid FILE.yaml]
              [--duration S] [--scheduler ADDRESS] [--workers N] [--map X,Y] --out DIR

NAME is a flat parameter name of the params YAML (``gains.F0``, ``model.ML``,
``disturbance.seed``, ``disturbance.enabled``, ``sim.dt``, ...; ``plant.model.ML`` (any
``plant.*`` name of docs/parameters.md) for a value of the plant only, the model keeping
its own; see
:func:`dcv_control.core.config.known_parameter_names`), ``control`` (the law: ``paper``
or ``off``) or ``seed`` (one run's seed as ``dcv-sim --seed``: ``disturbance.seed`` and
``sim.noise_seed``, every random source; a seed outside [0, 2^31 - 1] exits 2). The
grid is the Cartesian product of the values (``--grid`` is a YAML
mapping NAME -> list, merged under the ``--vary`` options). Every point is one
:func:`dcv_control.apps.runner.run_scenario` of the layered params files with the
point's values on top, run as a task on ``dask.distributed``: a ``LocalCluster`` of
``--workers`` processes by default, or the scheduler at ``--scheduler ADDRESS``.

Output (DIR): one row per run in ``results.parquet`` (pyarrow) and ``results.csv``:
``run_id`` (SHA-256 of the base parameters, the point and the duration), the varied
parameters, ``status`` (``ok``; ``failed``: the run ended with non-finite values;
``error``: it raised), ``error`` (the message), ``wall_s`` (the task's wall time, design
included), ``cpu_s`` (its CPU time) and every key of
:meth:`~dcv_control.apps.runner.RunResult.summary` (its ``status`` as ``exit_status``).
Each finished row is appended to ``rows.jsonl`` at once, so an interrupted sweep keeps its
rows; a sweep started again on the same DIR runs only the points with no row
(``--retry-errors`` runs the error rows again). When the rows carry the estimator's
figures (``observer.estimator: kalman``), ``summary.json`` holds their median, 95th
percentile and maximum over the seeds per point of the other varied parameters
(:mod:`dcv_control.apps.sweep_summary`), also printed.

As a library, a :class:`SweepSpec` may also list explicit ``points`` (runs that are not a
Cartesian product) and an ``extra`` function of the finished
:class:`~dcv_control.apps.runner.RunResult`, called in the task: its scalars become
columns of the row, its numpy arrays (time series) are stored in
``DIR/series/<run_id>.npz`` (read back with :func:`read_series`).

Layers: :func:`run_sweep` (library; raises :class:`SweepError`), :func:`command`
(exit code), :func:`main` (console script). :func:`robustness_map` draws a heat map of
|value| over two varied parameters.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Generator, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dcv_control.apps.sweep_grid import (
    CONTROL,
    PLANT,
    Extra,
    SweepError,
    check_name,
    effective_params,
    expand_grid,
    load_grid_file,
    parse_vary,
    run_id,
)
from dcv_control.apps.sweep_map import robustness_map
from dcv_control.apps.sweep_store import (
    ROWS_FILE,
    read_rows,
    read_series,
    store_series,
    write_tables,
)
from dcv_control.apps.sweep_summary import format_summary, seed_percentiles, write_summary

__all__ = [
    "CONTROL",
    "SweepError",
    "SweepResult",
    "SweepSpec",
    "command",
    "effective_params",
    "expand_grid",
    "load_grid_file",
    "main",
    "parse_vary",
    "read_rows",
    "read_series",
    "robustness_map",
    "run_id",
    "run_point",
    "run_sweep",
    "seed_summary",
]

#: Rewrite the Parquet/CSV tables at least this often while a sweep runs (s).
TABLE_INTERVAL_S = 5.0


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep.

    Attributes
    ----------
    grid : parameter name -> values (order kept: the first name varies slowest).
    params : params YAML files layered in order (empty: the installed dcv_paper.yaml).
    duration : run length (s); None: ``sim.duration`` of the params.
    points : explicit points (name -> value), run after the grid's product.
    extra : module-level function of the run's result, called in the task (it must be
        importable on the workers): scalars become columns, numpy arrays are stored as
        the run's series (:func:`read_series`). Part of the run id when given.
    """

    grid: dict[str, tuple[Any, ...]]
    params: tuple[str, ...] = ()
    duration: float | None = None
    points: tuple[dict[str, Any], ...] = ()
    extra: Extra | None = None


@dataclass
class SweepResult:
    """Outcome of :func:`run_sweep`.

    Attributes
    ----------
    rows : every row of DIR (earlier ones included), in grid order.
    computed, skipped : runs done now / found in DIR already.
    wall_s : wall time of this call (s).
    """

    rows: list[dict[str, Any]]
    computed: int
    skipped: int
    wall_s: float
    paths: dict[str, Path] = field(default_factory=dict)


# -------------------------------------------------------------------------------- run


def _plant_scenario(params: dict[str, Any], plant_values: dict[str, Any]) -> Any:
    """The plant's scenario: the run's parameters with the plant-only physics on top, on
    its own grid (:func:`dcv_plant_sim.core.mismatch.plant_scenario`, as ``dcv-sim
    --plant-params`` builds it)."""
    from dcv_control.core.schema import PLANT_SCHEMA
    from dcv_plant_sim.core.mismatch import plant_scenario

    def typed(key: str, v: Any) -> Any:  # 5e5 read as an int is a double parameter's value
        double = PLANT_SCHEMA[key].kind == "double"
        return float(v) if double and isinstance(v, int) and not isinstance(v, bool) else v

    return plant_scenario(
        params | {PLANT + k: typed(PLANT + k, v) for k, v in plant_values.items()}
    )


def run_point(
    base: dict[str, Any],
    point: dict[str, Any],
    duration: float | None,
    extra: Extra | None = None,
) -> dict[str, Any]:
    """One run (a Dask task): the row of ``point``; never raises (errors become rows).

    The arrays of ``extra`` travel in the row under ``"series"`` (the client stores them).
    """
    t0, cpu0 = time.perf_counter(), time.process_time()
    row: dict[str, Any] = {"run_id": run_id(base, point, duration, extra), **point}
    try:
        from dcv_control.apps.runner import run_scenario
        from dcv_control.core.config import scenario_from_params

        plant_values = {k.removeprefix(PLANT): v for k, v in point.items() if k.startswith(PLANT)}
        model_point = {k: v for k, v in point.items() if not k.startswith(PLANT)}
        params = effective_params(base, model_point)
        scenario = scenario_from_params(params)
        plant = _plant_scenario(params, plant_values) if plant_values else None
        result = run_scenario(scenario, duration=duration, plant_scenario=plant)
        summary = result.summary()
        more = extra(result) if extra is not None else {}
    except Exception as exc:  # a failed run is a row, never a lost sweep
        row |= {"status": "error", "error": f"{type(exc).__name__}: {exc}"}
    else:
        row |= {"status": "ok" if summary["status"] == 0 else "failed", "error": ""}
        row |= {("exit_status" if k == "status" else k): v for k, v in summary.items()}
        row |= _split_extra(more)
    row["wall_s"] = time.perf_counter() - t0
    row["cpu_s"] = time.process_time() - cpu0
    return row


def _split_extra(more: dict[str, Any]) -> dict[str, Any]:
    """The columns of ``extra``'s output, its arrays gathered under ``"series"``."""
    import numpy as np

    cols = {k: v for k, v in more.items() if not isinstance(v, np.ndarray)}
    series = {k: v for k, v in more.items() if isinstance(v, np.ndarray)}
    return cols | ({"series": series} if series else {})


@dataclass
class _Plan:
    base: dict[str, Any]
    points: list[dict[str, Any]]
    ids: list[str]
    done: dict[str, dict[str, Any]]
    todo: list[int]


def _plan(spec: SweepSpec, out: Path, retry_errors: bool) -> _Plan:
    from dcv_control.core.config import ConfigError, load_params_files

    if not spec.grid and not spec.points:
        raise SweepError("the sweep needs at least one --vary NAME=V1,... (or --grid)")
    if spec.duration is not None and not (math.isfinite(spec.duration) and spec.duration > 0):
        raise SweepError(f"--duration = {spec.duration!r} s must be positive")
    try:
        base = load_params_files(list(spec.params) or None)
    except ConfigError as exc:
        raise SweepError(f"--params: {exc}") from exc
    for p in spec.points:
        for name in p:
            check_name(name)
    points = [*(expand_grid(spec.grid) if spec.grid else []), *map(dict, spec.points)]
    ids = [run_id(base, p, spec.duration, spec.extra) for p in points]
    done = {r["run_id"]: r for r in read_rows(out)}
    if retry_errors:
        done = {k: r for k, r in done.items() if r.get("status") != "error"}
    todo = [i for i, rid in enumerate(ids) if rid not in done]
    return _Plan(base, points, ids, done, todo)


def run_sweep(
    spec: SweepSpec,
    out: str | os.PathLike[str],
    *,
    scheduler: str | None = None,
    workers: int = 2,
    progress: bool = False,
    retry_errors: bool = False,
) -> SweepResult:
    """Run every grid point with no row in ``out`` on Dask; write the tables.

    Parameters
    ----------
    spec : the grid, params files and duration (s).
    out : output directory (created).
    scheduler : address of a running Dask scheduler; None: a LocalCluster of ``workers``
        single-threaded worker processes.
    workers : number of local worker processes (>= 1).
    progress : show a tqdm progress bar (on stderr).
    retry_errors : run points whose row has status ``error`` again.

    Raises
    ------
    SweepError
        Bad grid, duration, params files, output directory or worker count.
    """
    if workers < 1:
        raise SweepError(f"--workers = {workers} must be >= 1")
    t0 = time.perf_counter()
    out_path = Path(out)
    try:
        out_path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError(f"--out {str(out_path)!r} cannot be created: {exc}") from exc
    plan = _plan(spec, out_path, retry_errors)
    todo = [plan.points[i] for i in plan.todo]
    if todo:
        rows = _dask_rows(plan.base, todo, spec, scheduler, workers)
        try:
            _collect(out_path, plan, rows, progress)
        finally:
            rows.close()  # shuts the cluster down at once, also on an interrupt
    ordered = [plan.done[rid] for rid in plan.ids if rid in plan.done]
    paths = write_tables(out_path, ordered)
    summary = write_summary(out_path, ordered, _varied_names(spec))
    if summary is not None:
        paths["summary"] = summary
    return SweepResult(
        rows=ordered,
        computed=len(todo),
        skipped=len(plan.points) - len(todo),
        wall_s=time.perf_counter() - t0,
        paths=paths,
    )


def _varied_names(spec: SweepSpec) -> list[str]:
    """The names the grid and the explicit points vary, in order."""
    names = list(spec.grid)
    for p in spec.points:
        names += [n for n in p if n not in names]
    return names


def seed_summary(result: SweepResult, spec: SweepSpec) -> list[dict[str, Any]]:
    """The percentiles over the seeds of ``result``'s rows
    (:func:`dcv_control.apps.sweep_summary.seed_percentiles`)."""
    return seed_percentiles(result.rows, _varied_names(spec))


def _collect(out: Path, plan: _Plan, rows: Iterable[dict[str, Any]], progress: bool) -> None:
    """Append each finished row to the journal at once; refresh the tables now and then."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(plan.todo), unit="run", file=sys.stderr)
    last = time.monotonic()
    path = out / ROWS_FILE
    torn = path.is_file() and path.stat().st_size > 0 and not path.read_bytes().endswith(b"\n")
    try:
        with path.open("a") as journal:
            if torn:  # the last line of an interrupted sweep: end it (read_rows skips it)
                journal.write("\n")
            for row in rows:
                row = store_series(out, row)
                journal.write(json.dumps(row, allow_nan=True) + "\n")
                journal.flush()
                os.fsync(journal.fileno())
                plan.done[row["run_id"]] = row
                if bar is not None:
                    bar.update(1)
                if time.monotonic() - last > TABLE_INTERVAL_S:
                    write_tables(out, [plan.done[r] for r in plan.ids if r in plan.done])
                    last = time.monotonic()
    finally:
        if bar is not None:
            bar.close()


def _dask_rows(
    base: dict[str, Any],
    points: list[dict[str, Any]],
    spec: SweepSpec,
    scheduler: str | None,
    workers: int,
) -> Generator[dict[str, Any], None, None]:
    """Rows in completion order; a task lost with its worker becomes an error row."""
    from dask.distributed import Client, LocalCluster, as_completed

    if scheduler is not None:
        client = Client(scheduler)
        cluster = None
    else:
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
    try:
        duration, extra = spec.duration, spec.extra
        futures = {
            client.submit(run_point, base, p, duration, extra, pure=False): p for p in points
        }
        for fut in as_completed(futures):
            exc = fut.exception()
            if exc is None:
                yield fut.result()
            else:
                p = futures[fut]
                yield {
                    "run_id": run_id(base, p, duration, extra),
                    **p,
                    "status": "error",
                    "error": f"task lost: {type(exc).__name__}: {exc}",
                }
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# -------------------------------------------------------------------------------- map

# -------------------------------------------------------------------------------- CLI


def build_parser() -> argparse.ArgumentParser:
    """The ``dcv-sweep`` argument parser."""
    p = argparse.ArgumentParser(prog="dcv-sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("--params", action="append", default=[], help="params YAML (repeatable)")
    p.add_argument("--vary", action="append", default=[], help="NAME=V1,V2,... (repeatable)")
    p.add_argument("--grid", help="YAML mapping NAME -> list of values")
    p.add_argument("--duration", type=float, help="run length in s (default: sim.duration)")
    p.add_argument(
        "--plant", metavar="NAME", help="plant backend of every run (sim.plant; or --vary it)"
    )
    p.add_argument("--scheduler", help="address of a running Dask scheduler")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--retry-errors", action="store_true", help="run error rows again")
    p.add_argument("--map", help="X,Y: write DIR/map.png of |b_L(t_end)| over X x Y")
    p.add_argument("--out", required=True, help="output directory (resumed if it has rows)")
    return p


def command(argv: Sequence[str] | None = None) -> int:
    """``dcv-sweep``; returns 0, 1 if a run did not end ok, 2 on a bad argument."""
    args = build_parser().parse_args(argv)
    try:
        grid = load_grid_file(args.grid) if args.grid else {}
        for text in args.vary:
            name, values = parse_vary(text)
            grid[name] = values
        if args.plant is not None:
            if "sim.plant" in grid:
                raise SweepError("--plant and --vary sim.plant: give one of them")
            grid["sim.plant"] = parse_vary(f"sim.plant={args.plant}")[1]
        spec = SweepSpec(grid=grid, params=tuple(args.params), duration=args.duration)
        result = run_sweep(
            spec,
            args.out,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=sys.stderr.isatty(),
            retry_errors=args.retry_errors,
        )
        if args.map:
            x, _, y = args.map.partition(",")
            robustness_map(result.rows, x.strip(), y.strip(), Path(args.out) / "map.png")
        if "summary" in result.paths:
            print(format_summary(seed_summary(result, spec)))
    except SweepError as exc:
        print(f"dcv-sweep: {exc}", file=sys.stderr)
        return 2
    bad = sum(r.get("status") != "ok" for r in result.rows)
    print(
        f"dcv-sweep: {len(result.rows)} rows ({result.computed} run now, {result.skipped} "
        f"found), {bad} not ok, {result.wall_s:.1f} s; {result.paths['parquet']}"
    )
    return 0 if bad == 0 else 1


def main() -> None:
    """Console script ``dcv-sweep``."""
    sys.exit(command())
