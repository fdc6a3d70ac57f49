"""The percentiles of a sweep over seeds: per point of the other varied parameters, the
median, 95th percentile and maximum over the seeds of the estimator's figures
(``estimate_error_rms_m``, ``estimate_error_max_m``, the drift ratio
``estimate_drift_ratio`` = RMS[300 s, end] / RMS[60, 300] s, |``bias_error_relative``|;
:mod:`dcv_control.apps.estimate_figures`).

One seed's figures over a few hundred seconds of correlated error are random figures
themselves (``docs/sensing.md``): a criterion on them is a statement about their
distribution, which is what these percentiles estimate. ``dcv-sweep`` writes them to
``DIR/summary.json`` and prints them when its rows carry the figures.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dcv_control.apps.sweep_grid import SEED_NAMES

__all__ = ["SEED_FIGURES", "SUMMARY_FILE", "format_summary", "seed_percentiles", "write_summary"]

#: The figures summarised over the seeds (absolute values).
SEED_FIGURES: tuple[str, ...] = (
    "estimate_error_rms_m",
    "estimate_error_max_m",
    "estimate_drift_ratio",
    "bias_error_relative",
)
#: The file of the summary in the sweep's directory.
SUMMARY_FILE = "summary.json"


def _finite(values: Iterable[Any]) -> list[float]:
    out = []
    for v in values:
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            out.append(abs(float(v)))
    return out


def seed_percentiles(
    rows: Sequence[dict[str, Any]],
    names: Sequence[str],
    figures: Sequence[str] = SEED_FIGURES,
) -> list[dict[str, Any]]:
    """One entry per point of the varied parameters other than the seeds.

    Parameters
    ----------
    rows : the sweep's rows (only ``status == "ok"`` ones count).
    names : the varied parameter names (the grid's and the points'); those in
        :data:`~dcv_control.apps.sweep_grid.SEED_NAMES` are the seeds summarised over.
    figures : row keys to summarise.

    Returns
    -------
    list[dict]
        Per group: ``point`` (its parameter values), ``runs`` (ok rows) and ``figures``:
        for each figure F ``{"p50", "p95", "max", "runs"}`` of |F| over the runs that
        have it (numpy's linear percentile; None where no run has F).
    """
    others = [n for n in names if n not in SEED_NAMES]
    groups: dict[str, tuple[dict[str, Any], list[dict[str, Any]]]] = {}
    for row in rows:
        if row.get("status") != "ok":
            continue
        point = {n: row.get(n) for n in others}
        key = json.dumps(point, sort_keys=True, default=repr)
        groups.setdefault(key, (point, []))[1].append(row)
    out = []
    for point, members in groups.values():
        figs: dict[str, dict[str, Any]] = {}
        for fig in figures:
            vals = _finite(r.get(fig) for r in members)
            if vals:
                p50, p95 = (float(x) for x in np.percentile(vals, [50.0, 95.0]))
                figs[fig] = {"p50": p50, "p95": p95, "max": max(vals), "runs": len(vals)}
            else:
                figs[fig] = {"p50": None, "p95": None, "max": None, "runs": 0}
        out.append({"point": point, "runs": len(members), "figures": figs})
    return out


def write_summary(out: Path, rows: Sequence[dict[str, Any]], names: Sequence[str]) -> Path | None:
    """``out/summary.json`` (:func:`seed_percentiles`) if a row has one of the figures;
    the path written, else None."""
    if not any(_finite(r.get(f) for f in SEED_FIGURES) for r in rows):
        return None
    path = out / SUMMARY_FILE
    doc = {"figures": list(SEED_FIGURES), "groups": seed_percentiles(rows, names)}
    path.write_text(json.dumps(doc, indent=2) + "\n")
    return path


def format_summary(groups: Sequence[dict[str, Any]]) -> str:
    """Lines ``<point>: N runs; F p50 .. p95 .. max ..`` for the terminal."""
    lines = []
    for g in groups:
        point = ", ".join(f"{k}={v}" for k, v in g["point"].items())
        parts = [f"{point or 'all'}: {g['runs']} runs over the seeds"]
        for fig, st in g["figures"].items():
            if st["p95"] is not None:
                parts.append(f"{fig} p50 {st['p50']:.4g} p95 {st['p95']:.4g} max {st['max']:.4g}")
        lines.append("; ".join(parts))
    return "\n".join(lines)
