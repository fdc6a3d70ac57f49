"""``dcv-sweep``: parameter sweeps of offline runs on Dask (robustness maps).

::

    dcv-sweep [--params F ...] --vary NAME=V1,V2,... [--vary ...] [--grid FILE.yaml]
              [--duration S] [--scheduler ADDRESS] [--workers N] [--map X,Y] --out DIR

NAME is a flat parameter name of the params YAML (``gains.F0``, ``model.ML``,
``disturbance.seed``, ``disturbance.enabled``, ``sim.dt``, ...; ``plant.model.ML`` (any
``plant.*`` name of docs/parameters.md) for a value of the plant only, the model keeping
its own; see
:func:`dcv_control.core.config.known_parameter_names`) or ``control`` (the law: ``paper``
or ``off``). The grid is the Cartesian product of the values (``--grid`` is a YAML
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
(``--retry-errors`` runs the error rows again).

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
import csv
import difflib
import hashlib
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Callable, Generator, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:
    from dcv_control.apps.runner import RunResult

#: ``SweepSpec.extra``: more columns (scalars) and series (numpy arrays) of a finished run.
Extra = Callable[["RunResult"], dict[str, Any]]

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
]

#: The pseudo-parameter naming the law (run_scenario's ``control``).
CONTROL = "control"
#: Prefix of a plant-only physical parameter (``plant.model.ML``): the plant runs on it,
#: the observer and the law keep the model's value (``dcv-sim --plant-params``).
PLANT = "plant."
ROWS_FILE = "rows.jsonl"
PARQUET_FILE = "results.parquet"
CSV_FILE = "results.csv"
SERIES_DIR = "series"
#: Rewrite the Parquet/CSV tables at least this often while a sweep runs (s).
TABLE_INTERVAL_S = 5.0


class SweepError(ValueError):
    """A sweep argument (parameter name, value list, grid file, output dir) is invalid."""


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


# ------------------------------------------------------------------------------- grid


def _parse_value(text: str) -> Any:
    """``true``/``false`` -> bool, integers -> int, other numbers -> float, else the text
    (so ``off`` stays the law name, not YAML 1.1's False)."""
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text.strip()


def _check_name(name: str) -> None:
    from dcv_control.core.schema import PLANT_SCHEMA, scope_names

    known = [*scope_names("scenario", "controller"), CONTROL, *PLANT_SCHEMA]
    if name not in known:
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise SweepError(f"--vary name {name!r} is not a parameter{hint}")


def _check_values(name: str, values: Sequence[Any]) -> tuple[Any, ...]:
    if not values:
        raise SweepError(f"--vary {name} needs at least one value")
    for v in values:
        if not isinstance(v, (bool, int, float, str)):
            raise SweepError(f"--vary {name}: value {v!r} must be a number, bool or string")
    from dcv_control.core.laws import law_names

    if name == CONTROL and any(v not in law_names() for v in values):
        raise SweepError(f"--vary control = {list(values)} must be among {law_names()}")
    return tuple(values)


def parse_vary(text: str) -> tuple[str, tuple[Any, ...]]:
    """``NAME=V1,V2,...`` -> (NAME, values) with YAML scalars (1e5, true, paper).

    Raises
    ------
    SweepError
        If there is no ``=``, the name is unknown or a value list is empty.
    """
    name, sep, rest = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise SweepError(f"--vary {text!r} must read NAME=V1,V2,...")
    _check_name(name)
    values = [_parse_value(v.strip()) for v in rest.split(",") if v.strip()]
    return name, _check_values(name, values)


def load_grid_file(path: str | os.PathLike[str]) -> dict[str, tuple[Any, ...]]:
    """A YAML mapping NAME -> list of values (or one value) as a grid.

    Raises
    ------
    SweepError
        If the file is missing, not a mapping, or names an unknown parameter.
    """
    p = Path(path)
    if not p.is_file():
        raise SweepError(f"--grid file {str(p)!r} does not exist")
    doc = yaml.safe_load(p.read_text())
    if not isinstance(doc, dict) or not doc:
        raise SweepError(f"--grid file {str(p)!r} must map parameter names to value lists")
    grid: dict[str, tuple[Any, ...]] = {}
    for name, values in doc.items():
        _check_name(str(name))
        vals = values if isinstance(values, list) else [values]
        vals = [_coerce_yaml(v) for v in vals]
        if name == CONTROL:
            vals = ["off" if v is False else v for v in vals]
        grid[str(name)] = _check_values(str(name), vals)
    return grid


def _coerce_yaml(v: Any) -> Any:
    if v is False or v is True:  # YAML 1.1 reads off/on as bools; control = off is meant
        return v
    return _parse_value(v) if isinstance(v, str) else v


def expand_grid(grid: dict[str, tuple[Any, ...]]) -> list[dict[str, Any]]:
    """Cartesian product of the grid, the first name varying slowest."""
    names = list(grid)
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*grid.values())]


def effective_params(base: dict[str, Any], point: dict[str, Any]) -> dict[str, Any]:
    """The flat parameters of a run: ``base`` with the point's values on top (an integer
    given for a double of ``base`` becomes a float); ``control`` is an alias of
    ``controller.law`` (default: the base's law, else paper)."""
    params = dict(base)
    for k, v in point.items():
        if isinstance(params.get(k), float) and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        params["controller.law" if k == CONTROL else k] = v
    params.setdefault("controller.law", "paper")
    params.pop(CONTROL, None)
    return params


def run_id(
    base: dict[str, Any],
    point: dict[str, Any],
    duration: float | None,
    extra: Extra | None = None,
) -> str:
    """SHA-256 (hex, 16 chars) of the run's effective parameters, duration and ``extra``
    function (by name): the same run has the same id whichever names the grid varies."""
    doc: dict[str, Any] = {"params": effective_params(base, point), "duration": duration}
    if extra is not None:
        doc["extra"] = f"{extra.__module__}.{extra.__qualname__}"
    text = json.dumps(doc, sort_keys=True, default=repr, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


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


def _store_series(out: Path, row: dict[str, Any]) -> dict[str, Any]:
    """Move the row's arrays to ``DIR/series/<run_id>.npz`` (atomic); the row names it."""
    series = row.pop("series", None)
    if series:
        import numpy as np

        folder = out / SERIES_DIR
        folder.mkdir(exist_ok=True)
        path = folder / f"{row['run_id']}.npz"
        tmp = path.with_suffix(".tmp.npz")
        np.savez(tmp, **series)
        os.replace(tmp, path)
        row["series_file"] = f"{SERIES_DIR}/{path.name}"
    return row


def read_series(out: str | os.PathLike[str], row: dict[str, Any]) -> dict[str, Any]:
    """The arrays stored for ``row`` (name -> numpy array; empty if it has none)."""
    name = row.get("series_file")
    if not name:
        return {}
    import numpy as np

    with np.load(Path(out) / name) as data:
        return {k: data[k] for k in data.files}


def read_rows(out: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Rows of DIR's journal (a torn last line of an interrupted sweep is skipped)."""
    path = Path(out) / ROWS_FILE
    rows: list[dict[str, Any]] = []
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and "run_id" in row:
                rows.append(row)
    return rows


def _write_tables(out: Path, rows: list[dict[str, Any]]) -> dict[str, Path]:
    """results.parquet and results.csv from ``rows`` (each written atomically)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    arrays = []
    for c in columns:
        values = [r.get(c) for r in rows]
        try:
            arrays.append(pa.array(values))
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed types: the column as text
            arrays.append(pa.array([None if v is None else str(v) for v in values]))
    table = pa.Table.from_arrays(arrays, names=columns)
    paths = {"parquet": out / PARQUET_FILE, "csv": out / CSV_FILE}
    pq.write_table(table, paths["parquet"].with_suffix(".parquet.tmp"))
    os.replace(paths["parquet"].with_suffix(".parquet.tmp"), paths["parquet"])
    tmp = paths["csv"].with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows({c: _csv_value(r.get(c)) for c in columns} for r in rows)
    os.replace(tmp, paths["csv"])
    return paths


def _csv_value(v: Any) -> Any:
    return "" if v is None else v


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
            _check_name(name)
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
    paths = _write_tables(out_path, ordered)
    return SweepResult(
        rows=ordered,
        computed=len(todo),
        skipped=len(plan.points) - len(todo),
        wall_s=time.perf_counter() - t0,
        paths=paths,
    )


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
                row = _store_series(out, row)
                journal.write(json.dumps(row, allow_nan=True) + "\n")
                journal.flush()
                os.fsync(journal.fileno())
                plan.done[row["run_id"]] = row
                if bar is not None:
                    bar.update(1)
                if time.monotonic() - last > TABLE_INTERVAL_S:
                    _write_tables(out, [plan.done[r] for r in plan.ids if r in plan.done])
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


def robustness_map(
    rows: Sequence[dict[str, Any]],
    x: str,
    y: str,
    path: str | os.PathLike[str],
    *,
    value: str = "payload_displacement_final_m",
    title: str | None = None,
    tolerance: float | None = 2.5,
) -> Path:
    """Heat map of |value| over two varied parameters (PNG); error cells are left blank.

    Parameters
    ----------
    rows : sweep rows (``status`` ``ok`` cells are drawn); other varied parameters must
        be fixed (one row per (x, y) cell), else :class:`SweepError`.
    x, y : parameter names (columns of the rows).
    path : PNG file to write.
    value : summary column (default |b_L(t_end)| in m).
    tolerance : draw the contour |value| = tolerance (m), None for none.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    xs = sorted({r[x] for r in rows if x in r})
    ys = sorted({r[y] for r in rows if y in r})
    if not xs or not ys:
        raise SweepError(f"robustness map: rows have no column {x!r} or {y!r}")
    grid = np.full((len(ys), len(xs)), np.nan)
    for r in rows:
        i, j = ys.index(r[y]), xs.index(r[x])
        if not math.isnan(grid[i, j]):
            raise SweepError(f"robustness map: two rows at {x} = {r[x]}, {y} = {r[y]}")
        ok = r.get("status") == "ok" and r.get(value) is not None
        grid[i, j] = abs(float(r[value])) if ok else np.inf
    grid[np.isinf(grid)] = np.nan
    fig, ax = plt.subplots(figsize=(1.2 * len(xs) + 3.0, 0.8 * len(ys) + 2.0))
    im = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto")
    ax.set_xticks(range(len(xs)), [f"{v:.4g}" if isinstance(v, float) else str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:.4g}" if isinstance(v, float) else str(v) for v in ys])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    for (i, j), v in np.ndenumerate(grid):
        ax.text(j, i, "error" if np.isnan(v) else f"{v:.3g}", ha="center", va="center",
                color="w" if np.isnan(v) or v < np.nanmean(grid) else "k", fontsize=8)  # fmt: skip
    if tolerance is not None and np.nanmin(grid) < tolerance < np.nanmax(grid):
        ax.contour(grid, levels=[tolerance], colors="r", linewidths=1.5)
    fig.colorbar(im, ax=ax, label=f"|{value}|")
    ax.set_title(title or f"|{value}| over {x} x {y}")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


# -------------------------------------------------------------------------------- CLI


def build_parser() -> argparse.ArgumentParser:
    """The ``dcv-sweep`` argument parser."""
    p = argparse.ArgumentParser(prog="dcv-sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("--params", action="append", default=[], help="params YAML (repeatable)")
    p.add_argument("--vary", action="append", default=[], help="NAME=V1,V2,... (repeatable)")
    p.add_argument("--grid", help="YAML mapping NAME -> list of values")
    p.add_argument("--duration", type=float, help="run length in s (default: sim.duration)")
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
