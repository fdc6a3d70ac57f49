"""The PNG figures of a recorded run like Section 6 of Wang & Krstic
(``dcv-analyze --plots DIR``), one or two runs on the same axes (:func:`write_plots`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dcv_control.apps.run_summary import observer_scalar_errors
from dcv_control.core.model import PAYLOAD_TOLERANCE_M
from dcv_control.io.bag_reader import AnalysisError
from dcv_control.io.recorded_run import Run, StateSeries
from dcv_control.io.topics import TRUTH

__all__ = ["write_plots"]

FloatArray = NDArray[np.float64]


def _runs_label(run: Run) -> str:
    return run.path.name


def _heatmap(
    ax: Any, fig: Any, series: StateSeries, values: FloatArray, title: str, length_m: float | None
) -> None:
    top = length_m if length_m is not None else 1.0
    t0, t1 = float(series.t[0]), float(series.t[-1])
    if t1 <= t0:
        t1 = t0 + 1e-9
    vmax = float(np.nanmax(np.abs(values))) or 1.0
    im = ax.imshow(
        values.T,
        origin="lower",
        aspect="auto",
        extent=(t0, t1, 0.0, top),
        cmap="RdBu_r",
        vmin=-vmax,
        vmax=vmax,
        interpolation="nearest",
    )
    ax.set_xlabel("t (s)")
    ax.set_ylabel("depth x (m)" if length_m is not None else "x / L")
    ax.set_title(title)
    fig.colorbar(im, ax=ax, label="m/s")


class _Figures:
    """Writes the figures of one or two runs into a directory (one method per figure)."""

    def __init__(self, out: Path, runs: list[Run]) -> None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        self.plt = plt
        self.out = out
        self.runs = runs
        self.written: list[Path] = []

    def save(self, fig: Any, name: str) -> None:
        path = self.out / name
        fig.tight_layout()
        try:
            fig.savefig(path, dpi=110)
        except OSError as exc:
            raise AnalysisError(f"cannot write figure {str(path)!r}: {exc}") from exc
        finally:
            self.plt.close(fig)
        self.written.append(path)

    def line(self, title: str, ylabel: str, series: str) -> Any:
        fig, ax = self.plt.subplots(figsize=(7, 4))
        for r in self.runs:
            ax.plot(r.column("t"), r.column(series), label=_runs_label(r), lw=1.2)
        ax.set_xlabel("t (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        return fig, ax

    def energy(self) -> None:
        fig, ax = self.line(
            "Cable transverse oscillation energy",
            "rho/2 ||u_t||^2 + T0/2 ||u_x||^2 (J)",
            "cable_energy",
        )
        ax.legend()
        self.save(fig, "cable_energy.png")

    def displacement(self) -> None:
        fig, ax = self.line("Payload displacement b_L(t)", "b_L (m)", "payload_displacement")
        tol = PAYLOAD_TOLERANCE_M
        ax.axhspan(-tol, tol, color="tab:green", alpha=0.12, label=f"+-{tol:g} m tolerance")
        for y in (-tol, tol):
            ax.axhline(y, color="tab:green", ls="--", lw=0.8)
        ax.legend()
        self.save(fig, "payload_displacement.png")

    def force(self) -> None:
        fig, ax = self.plt.subplots(figsize=(7, 4))
        for r in self.runs:
            if r.force.size:
                ax.plot(r.force_t, r.force, label=_runs_label(r), lw=1.0)
            else:
                ax.plot(r.column("t"), r.column("force"), label=_runs_label(r), lw=1.0)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("U (N)")
        ax.set_title("Control force U(t) at the crane")
        ax.grid(alpha=0.3)
        ax.legend()
        self.save(fig, "control_force.png")

    def velocities(self) -> None:
        fig, axes = self.plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for r in self.runs:
            axes[0].plot(r.column("t"), r.column("crane_velocity"), label=_runs_label(r), lw=1.0)
            axes[1].plot(r.column("t"), r.column("payload_velocity"), label=_runs_label(r), lw=1.0)
        axes[0].set_ylabel("X = b0' (m/s)")
        axes[0].set_title("Crane velocity X(t) and payload velocity Y(t)")
        axes[1].set_ylabel("Y = b_L' (m/s)")
        axes[1].set_xlabel("t (s)")
        for a in axes:
            a.grid(alpha=0.3)
            a.legend()
        self.save(fig, "crane_payload_velocity.png")

    def heatmaps(self, run: Run, other: Run | None) -> None:
        for hr, name in ((run, "z_w_heatmap.png"), (other, "z_w_heatmap_compare.png")):
            if hr is None or hr.truth is None or hr.truth.t.size < 1:
                continue
            fig, axes = self.plt.subplots(1, 2, figsize=(11, 4))
            label = _runs_label(hr)
            _heatmap(axes[0], fig, hr.truth, hr.truth.z, f"z(x,t) {label}", hr.length_m)
            _heatmap(axes[1], fig, hr.truth, hr.truth.w, f"w(x,t) {label}", hr.length_m)
            self.save(fig, name)

    def observer_errors(self, with_est: list[Run]) -> None:
        fig, axes = self.plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for r in with_est:
            tx, ex = observer_scalar_errors(r)
            axes[0].plot(tx, ex[:, 0], label=f"X^ - X {_runs_label(r)}", lw=1.0)
            axes[0].plot(tx, ex[:, 1], label=f"Y^ - Y {_runs_label(r)}", lw=1.0)
            if r.matched is not None and r.matched_truth is not None:
                zt = np.max(np.abs(r.matched.z - r.matched_truth.z), axis=1)
                wt = np.max(np.abs(r.matched.w - r.matched_truth.w), axis=1)
                t = r.matched.t
                axes[1].semilogy(t, np.maximum(zt, 1e-300), label=f"||z~|| {_runs_label(r)}")
                axes[1].semilogy(t, np.maximum(wt, 1e-300), label=f"||w~|| {_runs_label(r)}")
        axes[0].set_ylabel("error (m/s)")
        axes[0].set_title("Observer errors")
        axes[1].set_ylabel("max over x (m/s)")
        axes[1].set_xlabel("t (s)")
        for a in axes:
            a.grid(alpha=0.3)
            if a.get_legend_handles_labels()[0]:
                a.legend(fontsize=8)
        self.save(fig, "observer_errors.png")

    def observer_error_heatmap(self, run: Run) -> None:
        m, mt = run.matched, run.matched_truth
        if m is None or mt is None:
            return
        fig, axes = self.plt.subplots(1, 2, figsize=(11, 4))
        _heatmap(axes[0], fig, m, m.z - mt.z, "observer error z^ - z", run.length_m)
        _heatmap(axes[1], fig, m, m.w - mt.w, "observer error w^ - w", run.length_m)
        self.save(fig, "observer_error_heatmap.png")


def write_plots(run: Run, directory: str | Path, *, other: Run | None = None) -> list[Path]:
    """PNG figures of Section 6; with ``other``, both runs on the same axes.

    Files: ``cable_energy.png``, ``payload_displacement.png`` (with the +-2.5 m
    band), ``control_force.png``, ``crane_payload_velocity.png`` (X and Y),
    ``z_w_heatmap.png`` (z and w over t and x, from /dcv/truth/state; also
    ``z_w_heatmap_compare.png`` for ``other``), and when estimates exist
    ``observer_errors.png`` (X, Y, ||z~||inf, ||w~||inf) and
    ``observer_error_heatmap.png`` (z~, w~ at the truth-state times).

    Raises
    ------
    AnalysisError
        If the directory cannot be created or a run has no truth summary.
    """
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AnalysisError(f"cannot create plot directory {str(out)!r}: {exc}") from exc
    runs = [r for r in (run, other) if r is not None]
    for r in runs:
        if r.summary.shape[0] == 0:
            raise AnalysisError(f"bag {str(r.path)!r} holds no {TRUTH.name} message")
    figs = _Figures(out, runs)
    figs.energy()
    figs.displacement()
    figs.force()
    figs.velocities()
    figs.heatmaps(run, other)
    with_est = [r for r in runs if r.estimate_t.size]
    if with_est:
        figs.observer_errors(with_est)
        figs.observer_error_heatmap(run)
    return figs.written
