#!/usr/bin/env python3
"""Reproduction study of Wang & Krstic, Section 6: writes ``docs/reproduction.md`` and figures.

Run from the repository root::

    .venv/bin/python tools/reproduce.py            # full study (~5-8 min wall on 2 cores)
    .venv/bin/python tools/reproduce.py --quick    # smoke run (< 1 min), written elsewhere

Orchestration only: the study (cases, runs, metrics, fits) is
:mod:`dcv_control.apps.reproduction`, the report :mod:`dcv_control.apps.reproduction_report`.
The runs go through the sweep engine (:func:`dcv_control.apps.sweep.run_sweep`, a Dask
``LocalCluster`` of ``--workers`` processes) with the scenario of ``params/dcv_paper.yaml``;
``--runs DIR`` keeps them (rows and series) so that a second call reuses them. Every number
of ``docs/reproduction.md`` is computed; nothing in it is typed by hand.
"""

from __future__ import annotations

# ruff: noqa: E402  (BLAS thread variables must be set before numpy is imported)
import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from dcv_control.apps.reproduction import Plan, compute_study
from dcv_control.apps.reproduction_report import build_report, write_figures

REPO = Path(__file__).resolve().parent.parent
PARAMS = REPO / "params" / "dcv_paper.yaml"


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """The command line."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="short runs, 3 seeds, coarse grid")
    parser.add_argument("--workers", "--jobs", type=int, default=2,
                        help="Dask worker processes (default 2)")  # fmt: skip
    parser.add_argument(
        "--out-dir",
        type=Path,
        help="where reproduction.md and figures/ go"
        " (default docs/; --quick: /tmp/dcv_reproduction_quick)",
    )
    parser.add_argument(
        "--runs",
        type=Path,
        help="sweep directory of the runs (rows.jsonl, series/): finished runs are reused,"
        " new ones added (default: a temporary directory; the code must be unchanged)",
    )
    return parser.parse_args(argv)


def run(args: argparse.Namespace, runs_dir: Path) -> Path:
    """Run the study, draw the figures, write the report; returns its path."""
    default_out = Path("/tmp/dcv_reproduction_quick") if args.quick else REPO / "docs"
    out = args.out_dir or default_out
    plan = Plan.standard(args.quick, runs_dir, params=(str(PARAMS),), workers=args.workers,
                         progress=sys.stderr.isatty())  # fmt: skip
    t0 = time.perf_counter()
    study = compute_study(plan)
    print(f"{len(study.runs)} runs, {time.perf_counter() - t0:.0f} s wall", file=sys.stderr)
    write_figures(study, out / "figures")
    out.mkdir(parents=True, exist_ok=True)
    path = out / "reproduction.md"
    path.write_text(build_report(study))
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point."""
    args = parse_args(argv)
    if args.runs is not None:
        path = run(args, args.runs)
    else:
        with tempfile.TemporaryDirectory(prefix="dcv_reproduction_runs_") as tmp:
            path = run(args, Path(tmp))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
