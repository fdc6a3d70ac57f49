"""``dcv-analyze BAG``: offline analysis of a recorded DCV run (no ROS needed).

Reads a rosbag2 bag directory (MCAP, as :mod:`dcv_control.io.recording` writes it)
and reports the figures of Section 6 of Wang & Krstic:

* a summary table (default), or ``--json``: one JSON object (see :func:`summarize`);
* ``--csv FILE``: ``t_s, crane_velocity_mps, payload_velocity_mps,
  payload_displacement_m, cable_energy_J, force_N`` on the force's time base
  (see :func:`resample_on_force`);
* ``--plots DIR``: PNG figures like the paper's (see :func:`write_plots`);
* ``--compare BAG2``: a second run, drawn on the same axes and reported alongside.

Layers: :func:`~dcv_control.io.recorded_run.load_run` (the bag reader) /
:func:`~dcv_control.apps.run_summary.summarize` (the numbers) /
:func:`~dcv_control.apps.run_plots.write_plots` (the figures) raise
:class:`~dcv_control.io.bag_reader.AnalysisError`; :func:`command` maps it to exit
code 2 and a one-line message; :func:`main` is the console entry point.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from dcv_control.apps import animate
from dcv_control.apps.estimate_figures import ESTIMATE_TABLE
from dcv_control.apps.estimate_plots import write_estimate_plot
from dcv_control.apps.run_plots import write_plots
from dcv_control.apps.run_summary import summarize, write_csv
from dcv_control.io.bag_reader import AnalysisError
from dcv_control.io.recorded_run import load_run

__all__ = ["EXIT_INCOMPLETE", "build_parser", "command", "format_table", "main"]

#: Exit code of ``dcv-analyze`` for a run that is incomplete (ended before its duration,
#: marked incomplete by its recorder, or salvaged from a truncated file).
EXIT_INCOMPLETE = 3


# --------------------------------------------------------------------------- report


_TABLE = (
    ("control_law", "control law", ""),
    ("plant_params", "plant's own parameters (mismatch)", ""),
    ("complete", "complete run", ""),
    ("t_end_s", "end time", "s"),
    ("duration_requested_s", "duration requested", "s"),
    ("steps", "truth samples", ""),
    ("payload_displacement_final_m", "payload displacement b_L(t_end)", "m"),
    ("payload_within_tolerance", "within +-2.5 m tolerance", ""),
    ("crane_velocity_final_mps", "crane velocity X(t_end)", "m/s"),
    ("payload_velocity_final_mps", "payload velocity Y(t_end)", "m/s"),
    ("cable_energy_initial_J", "cable energy E(0)", "J"),
    ("cable_energy_final_J", "cable energy E(t_end)", "J"),
    ("energy_decay_rate_per_s", "energy decay rate lambda (2nd half)", "1/s"),
    ("payload_displacement_max_abs_after_12s_m", "max |b_L| for t >= 12 s", "m"),
    ("state_decay_rate_per_s", "state norm decay rate (fit)", "1/s"),
    ("force_max_abs_N", "max |U|", "N"),
    ("force_final_abs_N", "|U(t_end)|", "N"),
    ("observer_error_linf_final", "observer error max|.| (last)", ""),
)


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, (int, str)):
        return str(v)
    if isinstance(v, dict):
        return ", ".join(f"{k.split('.', 1)[1]} = {_fmt(x)}" for k, x in v.items()) or "-"
    return f"{v:.6g}"


def _cell(summary: dict[str, Any], key: str) -> str:
    if key == "payload_within_tolerance" and summary.get("complete") is False:
        return "incomplete"
    return _fmt(summary.get(key))


def format_table(summaries: Sequence[dict[str, Any]]) -> str:
    """The terminal table of one or more summaries (one column per run)."""
    names = [Path(s["bag"]).name for s in summaries]
    rows = [("", "", *names)]
    for key, label, unit in _TABLE:
        rows.append((label, unit, *(_cell(s, key) for s in summaries)))
    for key, label, unit in ESTIMATE_TABLE:  # the estimator's rows where a run has them
        if any(s.get(key) is not None for s in summaries):
            rows.append((label, unit, *(_cell(s, key) for s in summaries)))
    rows.append(("", "", *("" for _ in summaries)))
    topics = sorted({k for s in summaries for k in s["topics"]})
    for topic in topics:
        rows.append((f"messages {topic}", "", *(str(s["topics"].get(topic, 0)) for s in summaries)))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for r in rows:
        cells = [r[0].ljust(widths[0]), r[1].ljust(widths[1])]
        cells += [c.rjust(w) for c, w in zip(r[2:], widths[2:], strict=True)]
        lines.append("  ".join(cells).rstrip())
    return "\n".join(lines)


# --------------------------------------------------------------------------- CLI


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``dcv-analyze``."""
    p = argparse.ArgumentParser(
        prog="dcv-analyze",
        description="Summarise, export and plot a recorded DCV run (rosbag2 MCAP bag).",
    )
    p.add_argument("bag", help="bag directory (holding metadata.yaml)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--csv", metavar="FILE", help="write the resampled time series to FILE")
    p.add_argument("--plots", metavar="DIR", help="write PNG figures to DIR")
    p.add_argument("--compare", metavar="BAG2", help="second run: reported and drawn alongside")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="always show the progress bar on stderr",
    )
    bar.add_argument(
        "--no-progress", dest="progress", action="store_false", help="never show the progress bar"
    )
    animate.add_arguments(p)
    return p


def command(
    argv: Sequence[str] | None = None, out: TextIO | None = None, err: TextIO | None = None
) -> int:
    """Run ``dcv-analyze``; returns an exit code (message on ``err``).

    0: read and summarised; 2: a bad bag or output; 3 (:data:`EXIT_INCOMPLETE`): the run
    (the first bag) is incomplete, so its verdict is not a pass (see :func:`completeness`).
    """
    out = out if out is not None else sys.stdout
    err = err if err is not None else sys.stderr
    args = build_parser().parse_args(argv)
    try:
        run = load_run(args.bag, progress=args.progress, stream=err)
        other = load_run(args.compare, progress=args.progress, stream=err) if args.compare else None
        for r in (run, other):
            for w in r.warnings if r else []:
                err.write(f"dcv-analyze: warning: {w}\n")
        summary = summarize(run)
        other_summary = summarize(other) if other is not None else None
        if args.csv:
            n = write_csv(run, args.csv)
            err.write(f"dcv-analyze: wrote {n} rows to {args.csv}\n")
        if args.plots:
            files = write_plots(run, args.plots, other=other)
            files += write_estimate_plot(run, args.plots)
            err.write(f"dcv-analyze: wrote {len(files)} figures to {args.plots}\n")
        animate.from_args(args, err)
    except (AnalysisError, animate.AnimationError) as exc:
        err.write(f"dcv-analyze: error: {exc}\n")
        return 2
    if args.json:
        doc = dict(summary)
        if other_summary is not None:
            doc["compare"] = other_summary
        out.write(json.dumps(doc, indent=2) + "\n")
    else:
        out.write(format_table([s for s in (summary, other_summary) if s is not None]) + "\n")
    if summary["complete"] is False:
        err.write(
            f"dcv-analyze: incomplete run: {summary['incomplete_reason']}; not scored "
            f"(exit {EXIT_INCOMPLETE})\n"
        )
        return EXIT_INCOMPLETE
    return 0


def main(argv: Sequence[str] | None = None) -> None:
    """Console entry point ``dcv-analyze``."""
    sys.exit(command(argv))


if __name__ == "__main__":  # pragma: no cover
    main()
