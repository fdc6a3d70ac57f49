"""``dcv-suite``: the realistic scenario suite, every scenario x law x seed on Dask.

::

    dcv-suite [--seeds N] [--laws mpc,positioning,paper,off] [--scenarios a,b,...]
              [--duration S] [--set NAME=VALUE ...] [--scheduler ADDRESS] [--workers N]
              [--no-frontier] --out DIR

The scenarios are the params files ``params/scenarios/<name>.yaml`` of
:data:`~dcv_control.apps.suite_cases.SUITE` (``paper_ideal``, ``paper_real``,
``current_hold``, ``relocate``; docs/suite.md). Every run is a point of one
:func:`dcv_control.apps.sweep.run_sweep` over the defaults (the scenario's file values,
``--set`` values, the law and the seed's variations,
:func:`~dcv_control.apps.suite_cases.seed_values`), so the runs share the sweep's Dask
cluster (a ``LocalCluster`` of ``--workers`` processes, or ``--scheduler``), journal and
resume: DIR/runs is a sweep directory. Beside the runs, on the client, the frontier of each
scenario (:class:`~dcv_control.apps.frontier_limits.LimitedFrontier` on its design model
and crane limits, a Dask task on the same cluster, computed once and cached in
DIR/frontier/<name>.json).

Output: DIR/<scenario>.md and DIR/<scenario>.json (the table of
:func:`~dcv_control.apps.suite_table.scenario_table`) and DIR/suite.md (all of them).
A run that raised or ended non-finite is a row with its status and error.

Layers: :func:`run_suite` (library; raises :class:`SuiteError`), :func:`command` (exit
code), :func:`main` (console script). Nothing here imports ROS.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dcv_control.apps.suite_cases import (
    DEFAULT_LAWS,
    SUITE,
    SuiteCase,
    SuiteError,
    case_params,
    suite_points,
)
from dcv_control.apps.suite_table import (
    BANDS,
    PLANT_KEY,
    T_CHECK_S,
    render_markdown,
    run_metrics,
    scenario_table,
    suite_extra,
)
from dcv_control.apps.sweep import SweepSpec, read_series, run_id, run_sweep
from dcv_control.apps.sweep_grid import SweepError, parse_vary

__all__ = [
    "FRONTIER_HORIZON_S",
    "PLANT_PREFIX",
    "SuiteError",
    "SuiteResult",
    "command",
    "frontier_figures",
    "frontier_params",
    "main",
    "run_suite",
]

#: The frontier's horizon: the run's duration, at most this (s).
FRONTIER_HORIZON_S = 120.0
#: The frontier's input slot (s).
FRONTIER_SLOT_S = 0.25
#: Bump when the frontier's figures change meaning: cached ones are then recomputed.
_FRONTIER_VERSION = 2
#: Prefix of the plant frontier's figures (:mod:`dcv_control.apps.frontier_plant`).
PLANT_PREFIX = PLANT_KEY


@dataclass
class SuiteResult:
    """Outcome of :func:`run_suite`.

    Attributes
    ----------
    tables : scenario -> its table (:func:`~dcv_control.apps.suite_table.scenario_table`).
    rows : every run's sweep row.
    not_ok : runs whose status is not ``ok``.
    wall_s : wall time (s).
    """

    tables: dict[str, dict[str, Any]]
    rows: list[dict[str, Any]]
    not_ok: int
    wall_s: float
    paths: dict[str, Path] = field(default_factory=dict)


# ---------------------------------------------------------------------------- frontier


def frontier_params(params: Mapping[str, Any]) -> dict[str, Any]:
    """The scenario the frontier reads: the design model (linear, no disturbance) from
    rest-or-the-paper's-data shifted rigidly by minus the final set point, so that the
    target is 0 (a lateral translation of crane, cable and payload at rest is an
    equilibrium of the linear model)."""
    target = float(params.get("controller.payload_setpoint", 0.0))
    out = dict(params) | {
        "sim.plant": "linear",
        "initial.settled": False,
        "disturbance.enabled": False,
    }
    for name in ("initial.b0", "initial.bL"):
        out[name] = float(params.get(name, 0.0)) - target
    return out


#: Parameter prefixes the frontier does not read (the law's and the estimator's, the
#: sensors': it has full knowledge and finds its own input): left out of its cache key.
_NOT_FRONTIER = ("mpc.", "positioning.", "kalman.", "observer.", "accelerometer.",
                 "position_fix.", "crane_state.", "setpoint.", "gains.")  # fmt: skip


def _frontier_inputs(params: Mapping[str, Any]) -> dict[str, Any]:
    """The frontier's scenario without the parameters it does not read (its cache key);
    of the ``controller.*`` ones it reads the target only."""
    return {
        k: v
        for k, v in frontier_params(params).items()
        if not k.startswith(_NOT_FRONTIER)
        and (not k.startswith("controller.") or k == "controller.payload_setpoint")
    }


def frontier_figures(case: SuiteCase, params: Mapping[str, Any]) -> dict[str, float | None]:
    """The frontier's figures under the table's metric names: best |b_L(20 s)|, the
    least band on each window (to the horizon), the earliest hold of each band (s; inf:
    never), and ``horizon_s``.

    The horizon is the run's duration, at most FRONTIER_HORIZON_S; a window starting at
    or after it has no figure; a scenario without crane limits has none at all. Cached on
    disk by the package's design cache (kind ``suite-frontier``, keyed by the frontier's
    scenario, slot, horizon and windows)."""
    import numpy as np

    from dcv_control.core import design_cache
    from dcv_control.core.config import scenario_from_params

    limits = scenario_from_params(frontier_params(params)).crane
    names = ("force_max", "force_rate_max", "speed_max", "stroke")
    if all(limits.bound(n) is None for n in names):
        return {}  # no crane limits: every band is reachable at once, no frontier to draw
    doc = json.dumps(_frontier_inputs(params), sort_keys=True, default=repr)
    parts = (_FRONTIER_VERSION, doc, case.windows, FRONTIER_SLOT_S, FRONTIER_HORIZON_S)

    def build() -> dict[str, Any]:
        figures = _compute_frontier(case, params)
        return {k: np.array([math.nan if v is None else v]) for k, v in figures.items()}

    arrays = design_cache.cached_arrays("suite-frontier", parts, build)
    return {k: (None if math.isnan(v[0]) else float(v[0])) for k, v in arrays.items()}


def _compute_frontier(case: SuiteCase, params: Mapping[str, Any]) -> dict[str, float | None]:
    from dcv_control.apps.frontier_limits import LimitedFrontier
    from dcv_control.core.config import scenario_from_params

    sc = scenario_from_params(frontier_params(params))
    horizon = min(float(sc.sim.duration), FRONTIER_HORIZON_S)
    ini = sc.initial
    if ini.z_amplitude == ini.w_amplitude == ini.b0 == ini.bL == 0.0:
        # at rest on its target: the zero input keeps the linear model there
        zero: dict[str, float | None] = {"abs_b_L_20s_m": 0.0} if T_CHECK_S <= horizon else {}
        zero |= {f"max_abs_from_{w:g}s_m": 0.0 for w in case.windows if w < horizon}
        zero |= {f"settle_{b:g}m_s": 0.0 for b in BANDS} | {"horizon_s": horizon}
        return zero | _plant_frontier(case, params, horizon)  # the plant may have a current
    f = LimitedFrontier(sc, slot=FRONTIER_SLOT_S, horizon=horizon)
    out: dict[str, float | None] = {}
    if T_CHECK_S <= horizon:
        out["abs_b_L_20s_m"] = f.best_at(T_CHECK_S)
    for w in case.windows:
        if w < horizon:
            out[f"max_abs_from_{w:g}s_m"] = f.hold_band_after(w)
    for band in BANDS:
        t = f.earliest_hold(band)
        out[f"settle_{band:g}m_s"] = math.inf if t is None else t
    out["horizon_s"] = horizon
    return out | _plant_frontier(case, params, horizon)


def _plant_frontier(
    case: SuiteCase, params: Mapping[str, Any], horizon: float
) -> dict[str, float | None]:
    """The figures of the best inputs found on the scenario's own plant (its current, its
    settled start; :class:`~dcv_control.apps.frontier_plant.PlantFrontier`), under
    :data:`PLANT_PREFIX` + the table's metric names; none for a linear plant (the design
    model's frontier is then the plant's)."""
    from dcv_control.apps.frontier_plant import PlantFrontier
    from dcv_control.core.config import scenario_from_params

    sc = scenario_from_params(dict(params))
    if sc.sim.plant == "linear":
        return {}
    f = PlantFrontier(sc, slot=FRONTIER_SLOT_S, horizon=horizon)
    out: dict[str, float | None] = {}
    if T_CHECK_S <= horizon:
        out["abs_b_L_20s_m"] = f.best_at(T_CHECK_S).value
    for w in case.windows:
        if w < horizon:
            out[f"max_abs_from_{w:g}s_m"] = f.hold_band_after(w).value
    for band in BANDS:
        t = f.earliest_hold(band)
        out[f"settle_{band:g}m_s"] = math.inf if t is None else t
    out["runs"] = float(f.runs)
    return {PLANT_PREFIX + k: v for k, v in out.items()}


def _frontier_key(case: SuiteCase, params: Mapping[str, Any]) -> str:
    doc = {"v": _FRONTIER_VERSION, "params": _frontier_inputs(params), "slot": FRONTIER_SLOT_S,
           "horizon": FRONTIER_HORIZON_S, "windows": case.windows}  # fmt: skip
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=repr).encode()).hexdigest()


def _read_frontier(out: Path, name: str, key: str) -> dict[str, Any] | None:
    """The cached figures of DIR/frontier/<name>.json if its key is ``key``."""
    path = out / "frontier" / f"{name}.json"
    if not path.is_file():
        return None
    cached = json.loads(path.read_text())
    if cached.get("key") != key:
        return None
    return {k: (math.inf if v == "never" else v) for k, v in cached["figures"].items()}


def _write_frontier(out: Path, name: str, key: str, figures: Mapping[str, Any]) -> None:
    path = out / "frontier" / f"{name}.json"
    path.parent.mkdir(exist_ok=True)
    never = {k: ("never" if v == math.inf else v) for k, v in figures.items()}
    path.with_suffix(".tmp").write_text(json.dumps({"key": key, "figures": never}, indent=1))
    os.replace(path.with_suffix(".tmp"), path)


@contextmanager
def _scheduler(scheduler: str | None, workers: int) -> Iterator[str]:
    """The address of ``scheduler``, else of a LocalCluster of ``workers`` processes
    (closed on exit): the runs and the frontiers share it."""
    if scheduler is not None:
        yield scheduler
        return
    if workers < 1:
        raise SuiteError(f"--workers = {workers} must be >= 1")
    import dask
    from dask.distributed import LocalCluster

    # A frontier's LP (HiGHS, through scipy) holds the GIL for the whole solve, minutes on
    # a busy machine: its worker sends no heartbeat meanwhile, and the scheduler's default
    # time-to-live would restart the worker and run the task again, forever. The cluster
    # is this process's own, so its workers are not presumed dead for being busy.
    with dask.config.set({"distributed.scheduler.worker-ttl": None}):
        cluster = LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
    try:
        yield str(cluster.scheduler_address)
    finally:
        cluster.close()


# ---------------------------------------------------------------------------- suite


def run_suite(
    out: str | os.PathLike[str],
    *,
    scenarios: Sequence[str] = tuple(SUITE),
    laws: Sequence[str] = DEFAULT_LAWS,
    seeds: int = 1,
    duration: float | None = None,
    overrides: Mapping[str, Any] | None = None,
    scheduler: str | None = None,
    workers: int = 2,
    frontier: bool = True,
    progress: bool = False,
) -> SuiteResult:
    """Run the suite into ``out`` (resumed if it holds rows) and write its tables.

    Parameters
    ----------
    out : output directory.
    scenarios, laws : names (:data:`SUITE`, :func:`dcv_control.core.laws.law_names`).
    seeds : seeds 0 .. seeds - 1 per scenario and law (>= 1).
    duration : run length (s) of every run; None: each scenario's ``sim.duration``.
    overrides : parameter values over every scenario's file (after it, before the seed's).
    scheduler, workers : as :func:`dcv_control.apps.sweep.run_sweep`.
    frontier : compute (or read the cached) frontier of each scenario.
    progress : a progress bar of the runs on stderr.

    Raises
    ------
    SuiteError
        Naming a bad scenario, law, seed count, duration, override or output directory.
    """
    t0 = time.perf_counter()
    runs = suite_points(scenarios, laws, seeds, duration=duration, overrides=overrides)
    out_path = Path(out)
    try:
        out_path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SuiteError(f"--out {str(out_path)!r} cannot be created: {exc}") from exc
    spec = SweepSpec(grid={}, points=tuple(r.point for r in runs), extra=suite_extra)
    with _scheduler(scheduler, workers) as address:
        figures, client, pending = {}, None, {}
        if frontier:
            from dask.distributed import Client

            client = Client(address)  # type: ignore[no-untyped-call]
            for name in dict.fromkeys(scenarios):
                params = case_params(name, overrides) | (
                    {} if duration is None else {"sim.duration": float(duration)}
                )
                key = _frontier_key(SUITE[name], params)
                cached = _read_frontier(out_path, name, key)
                if cached is not None:
                    figures[name] = cached
                else:  # a task beside the runs, on the same workers
                    task = client.submit(frontier_figures, SUITE[name], params, pure=False)
                    pending[name] = (key, task)
        try:
            sweep = run_sweep(spec, out_path / "runs", scheduler=address, progress=progress)
            for name, (key, task) in pending.items():
                figures[name] = _frontier_result(task)
                if "error" not in figures[name]:
                    _write_frontier(out_path, name, key, figures[name])
        except SweepError as exc:
            raise SuiteError(str(exc)) from exc
        finally:
            if client is not None:
                client.close()  # type: ignore[no-untyped-call]
    base = _base_params()
    by_id = {r["run_id"]: r for r in sweep.rows}
    rows = [by_id[run_id(base, r.point, None, suite_extra)] for r in runs]
    tables, paths = _write_tables(out_path, scenarios, laws, seeds, runs, rows, figures)
    return SuiteResult(
        tables=tables,
        rows=rows,
        not_ok=sum(r.get("status") != "ok" for r in rows),
        wall_s=time.perf_counter() - t0,
        paths=paths,
    )


def _frontier_result(fut: Any) -> dict[str, Any]:
    """The frontier's figures, or its error (a frontier that fails loses no run)."""
    try:
        return dict(fut.result())
    except Exception as exc:  # the table says why the frontier is missing
        return {"error": f"{type(exc).__name__}: {exc}"}


def _base_params() -> dict[str, Any]:
    from dcv_control.core.config import load_params_files

    return load_params_files(None)


def _write_tables(
    out: Path,
    scenarios: Sequence[str],
    laws: Sequence[str],
    seeds: int,
    runs: Sequence[Any],
    rows: Sequence[dict[str, Any]],
    figures: Mapping[str, Mapping[str, Any]],
) -> tuple[dict[str, dict[str, Any]], dict[str, Path]]:
    """DIR/<scenario>.md, DIR/<scenario>.json and DIR/suite.md."""
    tables: dict[str, dict[str, Any]] = {}
    paths: dict[str, Path] = {}
    texts = []
    for name in dict.fromkeys(scenarios):
        case = SUITE[name]
        entries = []
        for run, row in zip(runs, rows, strict=True):
            if run.scenario != name:
                continue
            ok = row.get("status") == "ok"
            metrics = run_metrics(case, row, read_series(out / "runs", row)) if ok else None
            entries.append((run.law, run.seed, row, metrics))
        table = scenario_table(case, laws, entries, figures.get(name))
        table["seeds"] = seeds
        tables[name] = table
        text = render_markdown(table, seeds)
        texts.append(text)
        paths[f"{name}.md"] = out / f"{name}.md"
        paths[f"{name}.md"].write_text(text)
        paths[f"{name}.json"] = out / f"{name}.json"
        paths[f"{name}.json"].write_text(json.dumps(_json_safe(table), indent=1) + "\n")
    paths["suite.md"] = out / "suite.md"
    paths["suite.md"].write_text("# dcv-suite\n\n" + "\n".join(texts))
    return tables, paths


def _json_safe(value: Any) -> Any:
    """inf (a band that never holds) and NaN as null: the JSON is standard."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


# ---------------------------------------------------------------------------- CLI


def build_parser() -> argparse.ArgumentParser:
    """The ``dcv-suite`` argument parser."""
    p = argparse.ArgumentParser(prog="dcv-suite", description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 per run (default 1)")
    p.add_argument("--laws", default=",".join(DEFAULT_LAWS), help="comma-separated laws")
    p.add_argument("--scenarios", default=",".join(SUITE), help="comma-separated scenarios")
    p.add_argument("--duration", type=float, help="run length in s (default: each file's)")
    p.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE",
        help="a parameter value over every scenario (repeatable), e.g. sim.plant=linear",
    )  # fmt: skip
    p.add_argument("--scheduler", help="address of a running Dask scheduler")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--no-frontier", action="store_true", help="skip the frontier")
    p.add_argument("--out", required=True, help="output directory (resumed if it has rows)")
    return p


def _overrides(texts: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for text in texts:
        try:
            name, values = parse_vary(text)
        except SweepError as exc:
            raise SuiteError(str(exc).replace("--vary", "--set")) from exc
        if len(values) != 1:
            raise SuiteError(f"--set {text!r} must give one value")
        out[name] = values[0]
    return out


def command(argv: Sequence[str] | None = None) -> int:
    """``dcv-suite``; returns 0, 1 if a run did not end ok, 2 on a bad argument."""
    args = build_parser().parse_args(argv)
    try:
        result = run_suite(
            args.out,
            scenarios=[s.strip() for s in args.scenarios.split(",") if s.strip()],
            laws=[s.strip() for s in args.laws.split(",") if s.strip()],
            seeds=args.seeds,
            duration=args.duration,
            overrides=_overrides(args.set),
            scheduler=args.scheduler,
            workers=args.workers,
            frontier=not args.no_frontier,
            progress=sys.stderr.isatty(),
        )
    except SuiteError as exc:
        print(f"dcv-suite: {exc}", file=sys.stderr)
        return 2
    print(
        f"dcv-suite: {len(result.rows)} runs, {result.not_ok} not ok, "
        f"{result.wall_s:.1f} s; {result.paths['suite.md']}"
    )
    return 0 if result.not_ok == 0 else 1


def main() -> None:
    """Console script ``dcv-suite``."""
    sys.exit(command())
