"""The figures of a ``dcv-suite`` run and its tables.

In the run's task (:func:`suite_extra`, a ``SweepSpec.extra``): the crane's peaks (the
applied force, its rate between model steps, the crane speed, the stroke from the start
position by the crane velocity integrated with the trapezoid rule) and b_L every
``SERIES_STEP_S`` seconds. On the client (:func:`run_metrics`), from that series and the
run's set point (``setpoint.initial`` before ``setpoint.move_at``, then
``controller.payload_setpoint``), with e = b_L - target:

- ``abs_b_L_20s_m``: |e(20 s)|;
- ``max_abs_from_<W>s_m``: max |e| on [W, end] for each window start W of the scenario;
- ``settle_<B>m_s``: the earliest time (s after the set point's move) from which |e| <= B
  to the end (B = 2.5 m, 0.5 m; never: no number);
- ``reach_<B>m_s``, ``max_abs_after_reach_m`` (a scenario whose set point moves): the
  first time |e| <= B, and max |e| from then on.

:func:`scenario_table` gathers p50 / p95 over the seeds per law (runs that ended ok), with
the frontier beside them; :func:`render_markdown` writes it. Nothing here imports ROS.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.suite_cases import SuiteCase

if TYPE_CHECKING:
    from dcv_control.apps.runner import RunResult

__all__ = [
    "BANDS",
    "METRIC_LABELS",
    "SERIES_STEP_S",
    "T_CHECK_S",
    "metric_keys",
    "render_markdown",
    "run_metrics",
    "scenario_table",
    "suite_extra",
]

#: Step of the stored b_L series (s).
SERIES_STEP_S = 0.05
#: The instant of the paper's criterion (s).
T_CHECK_S = 20.0
#: The settling bands (m).
BANDS = (2.5, 0.5)
_PEAKS = (
    "force_peak_N",
    "force_rate_peak_Nps",
    "speed_peak_mps",
    "stroke_peak_m",
    "limit_overrun_steps",
)
FloatArray = NDArray[np.float64]


def suite_extra(result: RunResult) -> dict[str, Any]:
    """The run's crane peaks (scalars) and its b_L series (arrays; module docstring)."""
    t, force, X = result.t, result.force, result.X
    dt = float(t[1] - t[0]) if t.size > 1 else math.nan
    every = max(1, round(SERIES_STEP_S / dt)) if t.size > 1 else 1
    stroke = np.concatenate(([0.0], np.cumsum(0.5 * (X[1:] + X[:-1]) * dt)))
    rate = np.abs(np.diff(force)) / dt if t.size > 1 else np.zeros(1)
    return {
        "force_peak_N": float(np.max(np.abs(force))),
        "force_rate_peak_Nps": float(np.max(rate)) if rate.size else 0.0,
        "speed_peak_mps": float(np.max(np.abs(X))),
        "stroke_peak_m": float(np.max(np.abs(stroke))),
        "limit_overrun_steps": float(
            result.counts.get("crane_speed_over", 0) + result.counts.get("crane_stroke_over", 0)
        ),
        "t_s": np.ascontiguousarray(t[::every]),
        "b_L_m": np.ascontiguousarray(result.b_L[::every]),
    }


def metric_keys(case: SuiteCase) -> list[str]:
    """The metric names of ``case`` in table order."""
    keys = ["abs_b_L_20s_m", *(f"max_abs_from_{w:g}s_m" for w in case.windows)]
    keys += [f"settle_{b:g}m_s" for b in BANDS]
    if case.reach_band is not None:
        keys += [f"reach_{case.reach_band:g}m_s", "max_abs_after_reach_m"]
    return keys + list(_PEAKS)


#: Row labels of the markdown table.
METRIC_LABELS = {
    "abs_b_L_20s_m": "abs b_L(20 s) (m)",
    "force_peak_N": "peak force (MN)",
    "force_rate_peak_Nps": "peak force rate (MN/s)",
    "speed_peak_mps": "peak crane speed (m/s)",
    "stroke_peak_m": "peak stroke (m)",
    "limit_overrun_steps": "steps ended past the speed or stroke limit",
    "max_abs_after_reach_m": "max abs b_L after reaching (m)",
}


def _label(key: str) -> str:
    if key in METRIC_LABELS:
        return METRIC_LABELS[key]
    if key.startswith("max_abs_from_"):
        return f"max abs b_L on [{key[13:-3]} s, end] (m)"
    if key.startswith("settle_"):
        return f"settled within {key[7:-3]} m from (s)"
    return f"first within {key[6:-3]} m at (s)"


def _settle(t: FloatArray, err: FloatArray, band: float, t0: float) -> float:
    """The earliest time (s after t0) from which |err| <= band to the end; inf if never."""
    out = np.flatnonzero(err > band)
    if out.size == 0:
        return 0.0
    last = int(out[-1])
    return math.inf if last + 1 >= t.size else max(0.0, float(t[last + 1]) - t0)


def run_metrics(
    case: SuiteCase, row: Mapping[str, Any], series: Mapping[str, FloatArray]
) -> dict[str, float | None]:
    """The figures of one ok run (module docstring); None where a window lies past its end."""
    t = np.asarray(series["t_s"], dtype=float)
    b = np.asarray(series["b_L_m"], dtype=float)
    move = float(row.get("setpoint.move_at", 0.0))
    target = np.where(
        t < move - 1e-12,
        float(row.get("setpoint.initial", 0.0)),
        float(row.get("controller.payload_setpoint", 0.0)),
    )
    err = np.abs(b - target)
    out: dict[str, float | None] = {k: float(row[k]) for k in _PEAKS if row.get(k) is not None}
    i20 = int(np.argmin(np.abs(t - T_CHECK_S)))
    out["abs_b_L_20s_m"] = float(err[i20]) if t[-1] >= T_CHECK_S - 1e-9 else None
    for w in case.windows:
        sel = t >= w - 1e-9
        out[f"max_abs_from_{w:g}s_m"] = float(np.max(err[sel])) if sel.any() else None
    after = t >= move - 1e-12
    for band in BANDS:
        out[f"settle_{band:g}m_s"] = _settle(t[after], err[after], band, move)
    if case.reach_band is not None:
        inside = np.flatnonzero(after & (err <= case.reach_band))
        key = f"reach_{case.reach_band:g}m_s"
        if inside.size:
            out[key] = float(t[inside[0]]) - move
            out["max_abs_after_reach_m"] = float(np.max(err[inside[0] :]))
        else:
            out[key], out["max_abs_after_reach_m"] = math.inf, None
    return out


def _percentiles(values: Sequence[float | None]) -> dict[str, float | None]:
    """p50 and p95 (linear) of the values given; inf (never) orders last."""
    vals = [v for v in values if v is not None]
    if not vals:
        return {"p50": None, "p95": None}
    big = 1.0e300  # inf stands in for "never": ordered last, returned as inf
    arr = np.array([big if math.isinf(v) else v for v in vals])
    p = np.percentile(arr, [50.0, 95.0])
    return {
        k: (math.inf if v >= 0.5 * big else float(v))
        for k, v in zip(("p50", "p95"), p, strict=True)
    }


def scenario_table(
    case: SuiteCase,
    laws: Sequence[str],
    runs: Sequence[tuple[str, int, Mapping[str, Any], Mapping[str, float | None] | None]],
    frontier: Mapping[str, float | None] | None,
) -> dict[str, Any]:
    """The table of one scenario: per law its metrics' p50 / p95 over the ok runs and
    every run's status; ``runs`` holds (law, seed, row, metrics or None)."""
    keys = metric_keys(case)
    table: dict[str, Any] = {"scenario": case.name, "what": case.what, "metrics": keys}
    table["frontier"] = dict(frontier or {})
    table["laws"] = {}
    for law in laws:
        mine = sorted((r for r in runs if r[0] == law), key=lambda r: r[1])
        ok = [m for _, _, row, m in mine if row.get("status") == "ok" and m is not None]
        stats = {k: _percentiles([m.get(k) for m in ok]) for k in keys}
        status = [
            {"seed": seed, "status": row.get("status"), "error": row.get("error", ""),
             "run_id": row.get("run_id"), "wall_s": row.get("wall_s")}
            for _, seed, row, _ in mine
        ]  # fmt: skip
        table["laws"][law] = {"ok": len(ok), "runs": len(mine), "stats": stats, "status": status}
    return table


#: Prefix of the plant frontier's figures in a table's ``frontier`` (``suite.PLANT_PREFIX``).
PLANT_KEY = "plant:"


def _cell(key: str, v: float | None) -> str:
    if v is None:
        return "-"
    if math.isinf(v):
        return "never"
    if key in ("force_peak_N", "force_rate_peak_Nps"):
        return f"{v / 1e6:.3g}"
    return f"{v:.3g}" if abs(v) < 100 else f"{v:.1f}"


def render_markdown(table: Mapping[str, Any], seeds: int) -> str:
    """The scenario's table as markdown: rows the metrics, columns the frontier and each
    law (p50 / p95 over the seeds; one value with one seed), then the runs not ok."""
    laws = list(table["laws"])
    front = table["frontier"]
    on_plant = any(k.startswith(PLANT_KEY) for k in front)
    head = "| metric | frontier | " + ("frontier (plant) | " if on_plant else "")
    lines = [f"## {table['scenario']}: {table['what']}", "",
             f"Seeds 0..{seeds - 1}; each cell p50 / p95 over the seeds that ended ok.", "",
             head + " | ".join(laws) + " |",
             "|---|---|" + ("---|" if on_plant else "") + "---|" * len(laws)]  # fmt: skip
    for key in table["metrics"]:
        cells = [_cell(key, front.get(key))]
        if on_plant:
            cells.append(_cell(key, front.get(PLANT_KEY + key)))
        for law in laws:
            s = table["laws"][law]["stats"][key]
            p50, p95 = _cell(key, s["p50"]), _cell(key, s["p95"])
            cells.append(p50 if seeds == 1 or p50 == p95 else f"{p50} / {p95}")
        lines.append(f"| {_label(key)} | " + " | ".join(cells) + " |")
    ok = [f"{table['laws'][law]['ok']}/{table['laws'][law]['runs']}" for law in laws]
    lines.append("| runs ok | | " + " | ".join(ok) + " |")
    if table["frontier"].get("error"):
        lines += ["", f"Frontier not computed: {table['frontier']['error']}"]
    elif "horizon_s" in table["frontier"]:
        lines += ["", f"Frontier: design model, horizon {table['frontier']['horizon_s']:g} s."]
        if on_plant:
            lines += ["Frontier (plant): the best input found on the plant itself by "
                      f"sequential linear programming ({front.get(PLANT_KEY + 'runs', 0):g} "
                      "plant runs): attained, so an upper bound on the plant's best."]  # fmt: skip
    else:
        lines += ["", "Frontier: none (no crane limits: any band is reachable at once)."]
    bad = [(law, s) for law in laws for s in table["laws"][law]["status"] if s["status"] != "ok"]
    if bad:
        lines += ["", "Runs not ok:", ""]
        lines += [f"- {law}, seed {s['seed']}: {s['status']}: {s['error']}" for law, s in bad]
    return "\n".join(lines) + "\n"
