"""The figure of a fusing estimator (``dcv-analyze --plots DIR``): the payload's true
position, its estimate with the 2-sigma band of the estimate's variance, and the position
fixes at their sample times (``payload_estimate.png``; ``docs/sensing.md``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from dcv_control.io.bag_reader import AnalysisError
from dcv_control.io.recorded_run import Run

__all__ = ["ESTIMATE_PLOT", "write_estimate_plot"]

#: The figure's file name.
ESTIMATE_PLOT = "payload_estimate.png"


def write_estimate_plot(run: Run, directory: str | Path) -> list[Path]:
    """``payload_estimate.png`` in ``directory`` if the bag has an estimate with a
    variance or position fixes; top: truth b_L, estimate b_L^ with b_L^ +- 2 sigma (where
    the variance is stated) and the fixes (dots at their sample time); bottom: the error
    b_L^ - b_L with +- 2 sigma. Times in s after the run's start.

    Returns
    -------
    list[Path]
        The file written ([] if the bag has neither).

    Raises
    ------
    AnalysisError
        If the directory cannot be created.
    """
    fixes = [m for m in (run.loop.measurements if run.loop else ()) if m.sensor == "position_fix"]
    var = run.estimate_variance
    has_var = var.size == run.estimate_t.size and bool(np.any(np.isfinite(var)))
    t_truth = run.column("t")
    if not (fixes or has_var) or t_truth.size < 2 or run.estimate_t.size == 0:
        return []
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AnalysisError(f"cannot create plot directory {str(out)!r}: {exc}") from exc
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = float(t_truth[0])
    t = run.estimate_t - t0
    est = run.estimate_head[:, 2]
    truth = np.interp(run.estimate_t, t_truth, run.column("payload_displacement"))
    sigma = np.sqrt(np.where(np.isfinite(var) & (var >= 0.0), var, math.nan)) if has_var else None
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    top.plot(t_truth - t0, run.column("payload_displacement"), "k-", lw=1.0, label="truth b_L")
    top.plot(t, est, "C1-", lw=1.0, label="estimate b_L^")
    if sigma is not None:
        top.fill_between(t, est - 2 * sigma, est + 2 * sigma, color="C1", alpha=0.25,
                         label="b_L^ +- 2 sigma")  # fmt: skip
        bottom.fill_between(t, -2 * sigma, 2 * sigma, color="C1", alpha=0.25, label="+- 2 sigma")
    if fixes:
        ts = np.array([m.sample_time for m in fixes]) - t0
        top.plot(ts, [m.value[0] for m in fixes], "C0.", ms=3, label="position fixes")
    bottom.plot(t, est - truth, "C3-", lw=1.0, label="b_L^ - b_L")
    top.set_ylabel("payload displacement (m)")
    bottom.set_ylabel("estimate error (m)")
    bottom.set_xlabel("t since the run's start (s)")
    top.set_title(f"payload position estimate: {run.path.name}")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    path = out / ESTIMATE_PLOT
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]
